#!/usr/bin/env python3
"""Times Pinocchio (Python bindings, C++ inside) on the bundled anymal-kinova, the same
algorithms as crates/bumper-dynamics/benches/dynamics.rs. Prints JSON {name: median ns per call}.
Each figure includes the ~0.2-0.3 us cost of one Python call into the bindings."""
import json
import pathlib
import sys
import timeit

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parents[2]
FRAMES = ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT", "j2s6s200_link_4"]


def main():
    model = pin.buildModelFromUrdf(str(ROOT / "robots/anymal_kinova/anymal-kinova.urdf"), pin.JointModelFreeFlyer())
    data = model.createData()
    rng = np.random.default_rng(0)
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    q[3:7] /= np.linalg.norm(q[3:7])
    v = rng.normal(size=model.nv)
    a = rng.normal(size=model.nv)
    fids = [model.getFrameId(f, pin.BODY) for f in FRAMES]
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def jac():
        pin.computeJointJacobians(model, data, q)
        for f in fids:
            pin.getFrameJacobian(model, data, f, LWA)

    cases = {
        "crba": lambda: pin.crba(model, data, q),
        "rnea": lambda: pin.rnea(model, data, q, v, a),
        "nonlinear_effects": lambda: pin.nonLinearEffects(model, data, q, v),
        "gravity": lambda: pin.computeGeneralizedGravity(model, data, q),
        "coriolis_matrix": lambda: pin.computeCoriolisMatrix(model, data, q, v),
        "joint_jacobians_only": lambda: pin.computeJointJacobians(model, data, q),
        "jacobians": jac,
        "python_call_overhead": lambda: pin.SE3.Identity(),
    }
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
    out = {}
    for name, f in cases.items():
        f()
        runs = timeit.repeat(f, number=n, repeat=7)
        out[name] = float(np.median(runs)) / n * 1e9
    print(json.dumps({"pinocchio": pin.__version__, "median_ns": out}))


if __name__ == "__main__":
    main()
