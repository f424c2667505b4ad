"""How far one held push tilts the simulated robot: the measurements behind the push caps.

  cd sim && $PY tools/probe_push.py stance base 0,1,0 60,70,80,90
  cd sim && $PY tools/probe_push.py trot j2s6s200_link_4 0,1,0 15,20,25

Arguments: mode (stance | arm_motion | trot), link, world direction x,y,z, magnitudes (N). Each
magnitude is one run: quiet until 4 s, then the push held 4 s (0.3 s rise and release); the
line printed is the run's largest base tilt (deg; about 180 when the robot fell over).
"""
from __future__ import annotations

import pathlib
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

from bumper_sim.scenario import Scenario, run  # noqa: E402


def main(argv):
    if len(argv) != 4:
        print(__doc__, file=sys.stderr)
        return 2
    mode, link, direction, magnitudes = argv
    d = [float(x) for x in direction.split(",")]
    out = pathlib.Path(tempfile.mkdtemp()) / "probe.csv"
    for f in (float(x) for x in magnitudes.split(",")):
        push = {"link": link, "t_start": 4.0, "duration": 4.0, "magnitude": f, "direction": d,
                "point": [0.0, 0.0, 0.08] if link == "base" else [0.0, 0.0, 0.0], "rise": 0.3, "release": 0.3}
        sc = Scenario(name="probe", mode=mode, explicit=(push,), max_tilt_deg=180.0)
        res = run(sc, out, seed=1, n_collisions=1, label="probe/a")
        print(f"{mode} {link} {d} {f:g} N: max tilt {res['max_tilt_deg']:.1f} deg", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
