"""Scenario runs: world + controller + collision schedule -> one log file (docs/log-format.md).

A scenario file (TOML, sim/scenarios/*.toml) sets the mode, the truth (model error, payloads,
gripper load), sensor noise and the collision pool; a run draws its collisions from it with a seed.
"""
from __future__ import annotations

import dataclasses
import gzip
import pathlib
import tomllib

import mujoco
import numpy as np

from . import collisions as col
from .control import Controller
from .logformat import base_from_mujoco
from .world import FEET, FT_FRAME, JOINTS, Truth, build

CONTROL_DT = 0.0025  # s, 400 Hz as in the thesis
SETTLE = 2.0         # s simulated before logging starts (controller learns its feed-forward)
QUIET = 4.0          # s logged before the first collision (pipeline warm-up)

DEFAULT_NOISE = {  # standard deviations of additive Gaussian sensor noise
    "q": 1e-4,      # rad
    "v": 5e-3,      # rad/s
    "tau": 0.1,     # N m
    "base_p": 1e-3,  # m
    "base_rot": 1e-3,  # rad
    "base_v": 5e-3,  # m/s
    "base_w": 5e-3,  # rad/s
    "ft_f": 0.3,    # N
    "ft_m": 0.01,   # N m
}


class RobotFell(RuntimeError):
    """The simulated robot tipped over (base tilt above `Scenario.max_tilt_deg`)."""


@dataclasses.dataclass
class Scenario:
    name: str
    mode: str = "stance"
    body_groups: tuple = ("arm",)          # which groups collisions hit: "arm", "base"
    arm_links: tuple = ("j2s6s200_link_2", "j2s6s200_link_3", "j2s6s200_link_4")
    base_links: tuple = ("base",)
    force_arm: tuple = (10.0, 55.0)
    force_base: tuple = (5.0, 165.0)
    # Caps on the horizontal part of a push (N; None: no cap): the world's joint-space controllers
    # have no balance control, and a standing robot tips over under ~80 N sideways on the base or
    # ~50 N sideways on the arm (the thesis's robot, heavier and balance-controlled, took 165 N).
    # A push whose horizontal part would exceed the cap is scaled down to it.
    force_horizontal_max_base: float | None = 60.0
    force_horizontal_max_arm: float | None = 35.0
    # A run in which the base tilts more than this (deg) is an error (the robot fell over: the
    # log would no longer be a collision experiment).
    max_tilt_deg: float = 30.0
    duration: tuple = (0.3, 6.0)
    gap: tuple = (2.0, 4.0)
    impact_fraction: float = 0.1
    payloads: tuple = ()
    gripper_load: float = 0.0
    mass_error: float = 0.05
    # Std (N m) of a constant offset of each logged joint torque (a torque sensor's calibration
    # offset: the static disturbance F_dis is meant to remove), drawn once per run from its own
    # seeded stream, so 0 leaves every other draw of the run as it was.
    tau_bias: float = 0.0
    noise: dict = dataclasses.field(default_factory=lambda: dict(DEFAULT_NOISE))
    timestep: float = 0.0005         # s, physics step
    control_dt: float = CONTROL_DT   # s, control and logging period (T_s of the estimators)
    # Explicit collisions instead of random ones: [{link, t_start, duration, magnitude,
    # direction (world, unit), point (link frame), rise, release}] (for tests).
    explicit: tuple = ()


def load_scenario(path) -> Scenario:
    path = pathlib.Path(path)
    raw = tomllib.loads(path.read_text())
    known = {f.name for f in dataclasses.fields(Scenario)}
    bad = set(raw) - known
    if bad:
        raise ValueError(f"{path}: unknown keys {sorted(bad)} (known: {sorted(known)})")
    if raw.get("mode", "stance") not in ("stance", "arm_motion", "trot"):
        raise ValueError(f"{path}: mode must be stance, arm_motion or trot, got {raw['mode']!r}")
    noise = dict(DEFAULT_NOISE)
    noise.update(raw.pop("noise", {}))
    sc = Scenario(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in raw.items()}, noise=noise)
    sc.payloads = tuple(dict(p) for p in sc.payloads)
    sc.explicit = tuple(dict(e) for e in sc.explicit)
    return sc


def columns(ft: bool, debug: bool):
    cols = ["t", "base.px", "base.py", "base.pz", "base.qx", "base.qy", "base.qz", "base.qw",
            "base.vx", "base.vy", "base.vz", "base.wx", "base.wy", "base.wz"]
    for j in JOINTS:
        cols += [f"q.{j}", f"v.{j}", f"tau.{j}", f"vdes.{j}"]
    cols += [f"contact.{f}" for f in FEET]
    cols += ["mode"]
    if ft:
        cols += ["ft.fx", "ft.fy", "ft.fz", "ft.mx", "ft.my", "ft.mz"]
    cols += ["gt.fx", "gt.fy", "gt.fz", "gt.link", "gt.px", "gt.py", "gt.pz", "gt.label"]
    if debug:
        # Test-only: noise-free LOCAL_WORLD_ALIGNED twist of the end-effector frame from MuJoCo.
        cols += ["dbg.ee.vx", "dbg.ee.vy", "dbg.ee.vz", "dbg.ee.wx", "dbg.ee.wy", "dbg.ee.wz"]
    return cols


def schedule(sc: Scenario, world, rng, n: int, label_prefix: str):
    """n collisions on the scenario's body groups, separated by collision-free gaps."""
    m = world.model
    if sc.explicit:
        out = []
        for k, e in enumerate(sc.explicit):
            c = col.Collision(e["link"], np.array(e.get("point", [0.0, 0.0, 0.0]), dtype=float),
                              np.array(e["direction"], dtype=float) / np.linalg.norm(e["direction"]),
                              float(e["magnitude"]), float(e["t_start"]), float(e["duration"]),
                              f"{label_prefix}-c{k}", float(e.get("rise", 0.3)), float(e.get("release", 0.3)), 0.0)
            c.world_dir = True
            out.append(c)
        return out, max(c.t_start + c.duration for c in out) + 3.0
    out, t = [], QUIET
    for k in range(n):
        group = sc.body_groups[k % len(sc.body_groups)]
        links = sc.arm_links if group == "arm" else sc.base_links
        link = links[rng.integers(len(links))]
        b = world.body[link]
        arm = group == "arm"
        c = col.make_collision(rng, link, group, t, f"{label_prefix}-c{k}", sc.force_arm if arm else sc.force_base,
                               sc.duration, sc.impact_fraction, link_com=m.body_ipos[b],
                               horizontal_max=sc.force_horizontal_max_arm if arm else sc.force_horizontal_max_base)
        out.append(c)
        t += c.duration + rng.uniform(*sc.gap)
    return out, t


def run(sc: Scenario, out_path, seed: int, n_collisions: int, label: str, debug_columns: bool = False,
        noise_free: bool = False, extra_time: float = 2.0, max_time: float | None = None) -> dict:
    """Simulates one run and writes its log; returns a summary."""
    rng = np.random.default_rng(seed)
    truth = Truth(seed=seed, mass_error=sc.mass_error, payloads=list(sc.payloads), gripper_load=sc.gripper_load)
    w = build(truth, timestep=sc.timestep)
    m, d = w.model, w.data
    w.settle_pose()
    ctl = Controller(w, sc.mode, seed=seed)
    dt = sc.control_dt
    sub = int(round(dt / m.opt.timestep))
    if sub < 1 or abs(sub * m.opt.timestep - dt) > 1e-12:
        raise ValueError(f"{sc.name}: control_dt {dt} must be a multiple of the physics timestep {m.opt.timestep}")
    noise = {k: (0.0 if noise_free else v) for k, v in sc.noise.items()}
    colls, t_end = schedule(sc, w, rng, n_collisions, label)
    t_end += extra_time
    if max_time is not None:
        t_end = min(t_end, max_time)
    effort = {j: m.actuator_forcerange[w.act[j], 1] for j in JOINTS}
    ft_bias = np.concatenate([rng.normal(0, 2.0, 3), rng.normal(0, 0.1, 3)]) if w.ft else None
    bias_rng = np.random.default_rng([seed, 0xB1A5])
    tau_bias = {j: (bias_rng.normal(0, sc.tau_bias) if sc.tau_bias else 0.0) for j in JOINTS}
    ft_ids = None
    if w.ft:
        ft_ids = (m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_force")],
                  m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_torque")])
    ee = w.body[FT_FRAME]
    foot_geom_to_name = {g: f for f, g in w.foot_geoms.items()}
    cols = columns(w.ft, debug_columns)
    out_path = pathlib.Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    opener = gzip.open if out_path.suffix == ".gz" else open
    tau_cmd = {j: 0.0 for j in JOINTS}
    # Number formats: noisy sensor values need no more digits than their noise; noise-free (test)
    # logs keep full precision.
    precise = noise_free or debug_columns
    fq, fp, fv = ("%.12g", "%.12g", "%.12g") if precise else ("%.8g", "%.7g", "%.6g")
    # Settle: the controller learns its leg feed-forward, no logging.
    t = -SETTLE
    n_settle = int(round(SETTLE / dt))
    for _ in range(n_settle):
        q = {j: d.qpos[w.qadr[j]] for j in JOINTS}
        v = {j: d.qvel[w.vadr[j]] for j in JOINTS}
        for j, u in ctl.torques(t, q, v, dt).items():
            d.ctrl[w.act[j]] = u
        for _ in range(sub):
            mujoco.mj_step(m, d)
        t += dt
    ctl.freeze_feedforward()
    ctl.start_motion(0.0)
    n_ticks = int(round(t_end / dt))
    ci = 0
    n_gt_ticks = 0
    max_tilt = 0.0
    with opener(out_path, "wt", newline="") as fh:
        fh.write(",".join(cols) + "\n")
        for k in range(n_ticks):
            t = k * dt
            # --- measure (with noise) ---
            qj = {j: d.qpos[w.qadr[j]] + rng.normal(0, noise["q"]) if noise["q"] else d.qpos[w.qadr[j]] for j in JOINTS}
            vj = {j: d.qvel[w.vadr[j]] + rng.normal(0, noise["v"]) if noise["v"] else d.qvel[w.vadr[j]] for j in JOINTS}
            pos, quat_xyzw, v_base, w_base = base_from_mujoco(d.qpos, d.qvel)
            pos = pos + rng.normal(0, noise["base_p"], 3)
            if noise["base_rot"]:
                qw = np.array([quat_xyzw[3], *quat_xyzw[:3]])
                dq = np.zeros(4)
                axis = rng.normal(0, 1, 3)
                mujoco.mju_axisAngle2Quat(dq, axis / np.linalg.norm(axis), rng.normal(0, noise["base_rot"]))
                mujoco.mju_mulQuat(qw, qw.copy(), dq)
                quat_xyzw = np.array([qw[1], qw[2], qw[3], qw[0]])
            v_base = v_base + rng.normal(0, noise["base_v"], 3)
            w_base = w_base + rng.normal(0, noise["base_w"], 3)
            # --- control (from the measured state, as on a robot) ---
            tau = ctl.torques(t, qj, vj, dt)
            for j, u in tau.items():
                u = float(np.clip(u, -effort[j], effort[j]))
                tau_cmd[j] = u
                d.ctrl[w.act[j]] = u
            # --- collision ground truth for this tick ---
            while ci < len(colls) and t > colls[ci].t_start + colls[ci].duration:
                ci += 1
            c = colls[ci] if ci < len(colls) and t >= colls[ci].t_start else None
            f, p = col.apply(m, d, w.body[c.link], c, t) if c else (np.zeros(3), np.zeros(3))
            active = c is not None and np.linalg.norm(f) > 0
            n_gt_ticks += int(active)
            qw_, qx_, qy_, qz_ = d.qpos[3:7]
            tilt = float(np.degrees(np.arccos(np.clip(1.0 - 2.0 * (qx_ * qx_ + qy_ * qy_), -1.0, 1.0))))
            max_tilt = max(max_tilt, tilt)
            if tilt > sc.max_tilt_deg:
                raise RobotFell(f"{label}: the robot fell over at t = {t:.3f} s (base tilt {tilt:.1f} deg > "
                                f"max_tilt_deg {sc.max_tilt_deg}); last collision: "
                                f"{colls[min(ci, len(colls) - 1)].label if colls else 'none'}")
            contact = {f_: 0 for f_ in FEET}
            for i in range(d.ncon):
                g = d.contact[i].geom
                for gg in (g[0], g[1]):
                    if gg in foot_geom_to_name:
                        contact[foot_geom_to_name[gg]] = 1
            vals = [f"{t:.6f}"] + [fp % x for x in pos] + [fq % x for x in quat_xyzw] + [fv % x for x in (*v_base, *w_base)]
            for j in JOINTS:
                tau_j = (tau_cmd[j] + rng.normal(0, noise["tau"]) if noise["tau"] else tau_cmd[j]) + tau_bias[j]
                vals += [fq % qj[j], fv % vj[j], fv % tau_j, fv % ctl.v_des[j]]
            vals += [str(contact[f_]) for f_ in FEET]
            vals.append(sc.mode)
            if w.ft:
                # sensordata is from the last physics substep (0.5 ms old: sensor latency).
                # MuJoCo gives the wrench the robot exerts on the load; the sensor reports the
                # load's wrench on the robot (its negative), plus a constant offset and noise.
                fa, ta = ft_ids
                raw = -np.concatenate([d.sensordata[fa:fa + 3], d.sensordata[ta:ta + 3]]) + ft_bias
                raw[:3] += rng.normal(0, noise["ft_f"], 3) if noise["ft_f"] else 0.0
                raw[3:] += rng.normal(0, noise["ft_m"], 3) if noise["ft_m"] else 0.0
                vals += [fv % x for x in raw]
            if active:
                vals += [fv % x for x in f] + [c.link] + [fp % x for x in p] + [c.label]
            else:
                vals += ["0", "0", "0", "", "0", "0", "0", ""]
            if debug_columns:
                res = np.zeros(6)
                # cvel is from the start of the last substep: recompute it for the logged state.
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                mujoco.mj_comVel(m, d)
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, ee, res, 0)  # XBODY: body frame origin (BODY is the COM)
                vals += [f"{x:.12g}" for x in (*res[3:], *res[:3])]
            fh.write(",".join(vals) + "\n")
            # --- step the physics, re-applying the collision wrench at the moving point ---
            for s in range(sub):
                if c is not None:
                    col.apply(m, d, w.body[c.link], c, t + s * m.opt.timestep)
                mujoco.mj_step(m, d)
            d.xfrc_applied[:] = 0.0
    return {"file": str(out_path), "ticks": n_ticks, "collisions": len(colls), "gt_ticks": n_gt_ticks,
            "duration_s": t_end, "mode": sc.mode, "max_tilt_deg": round(max_tilt, 2)}
