#!/usr/bin/env python3
"""Writes golden dynamics fixtures computed by Pinocchio (an independent implementation) for
bumper's Rust tests: crates/bumper-dynamics/tests/fixtures/<case>.json.

Each fixture holds, for >= 20 random states (q within limits, random base pose, random v and a):
M (symmetrised), h = C v + g, g, C (computeCoriolisMatrix: dM/dt = C + C^T), rnea(q, v, a),
frame placements and 6 x nv Jacobians (LOCAL_WORLD_ALIGNED and LOCAL) of named frames, and of
a point offset on a link. Vectors follow Pinocchio's velocity order, named in "dof_names"
(base.vx .. base.wz for the free flyer, then joint names); "q" is in bumper's convention
(base position, quaternion x y z w, then one angle per joint, also for continuous joints).

Run: tools/golden/run.sh  (creates .venv-golden with the pinned requirements)
"""
import json
import pathlib
import sys

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT = ROOT / "crates/bumper-dynamics/tests/fixtures"
N_STATES = 20

CASES = [
    {
        "name": "anymal_kinova",
        "urdf": "robots/anymal_kinova/anymal-kinova.urdf",
        "floating": True,
        "frames": ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT", "j2s6s200_end_effector",
                   "j2s6s200_link_4", "base"],
        "local_frames": ["LF_FOOT", "j2s6s200_end_effector"],
        "point": ["j2s6s200_link_4", [0.02, -0.03, 0.1]],
        "seed": 1,
    },
    {
        "name": "panda",
        "urdf": "robots/panda/panda.urdf",
        "floating": False,
        "frames": ["panda_link7", "panda_hand_tcp", "panda_leftfinger", "panda_link3"],
        "local_frames": ["panda_hand_tcp"],
        "point": ["panda_link5", [0.01, 0.05, -0.08]],
        "seed": 2,
    },
    {
        "name": "testbot_floating",
        "urdf": "crates/bumper-dynamics/tests/data/testbot.urdf",
        "floating": True,
        "frames": ["tool", "foot", "arm2", "arm_mount", "torso"],
        "local_frames": ["tool", "arm_mount"],
        "point": ["arm2", [0.1, -0.02, 0.03]],
        "seed": 3,
    },
    {
        "name": "testbot_fixed",
        "urdf": "crates/bumper-dynamics/tests/data/testbot.urdf",
        "floating": False,
        "frames": ["tool", "foot", "arm_mount"],
        "local_frames": ["tool"],
        "point": ["arm3", [0.02, 0.0, 0.01]],
        "seed": 4,
    },
]


def r(x):
    """Plain lists of floats with full precision."""
    return np.asarray(x, dtype=float).tolist()


def dof_names(model):
    names = []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nv == 6:
            names += ["base.vx", "base.vy", "base.vz", "base.wx", "base.wy", "base.wz"]
        else:
            names.append(model.names[j])
    return names


def random_state(model, rng, floating):
    """(q in bumper's convention, q for Pinocchio) at a random configuration."""
    q_b = []
    q_p = np.zeros(model.nq)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        iq = jm.idx_q
        if jm.nq == 7:
            pos = rng.uniform(-1.0, 1.0, 3)
            quat = rng.normal(size=4)
            quat /= np.linalg.norm(quat)
            q_p[iq:iq + 7] = np.concatenate([pos, quat])
            q_b += list(pos) + list(quat)
        elif jm.nq == 2:  # continuous: (cos, sin)
            th = rng.uniform(-np.pi, np.pi)
            q_p[iq:iq + 2] = [np.cos(th), np.sin(th)]
            q_b.append(th)
        else:
            lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
            if not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo > 4 * np.pi:
                lo, hi = -np.pi, np.pi
            th = rng.uniform(lo, hi)
            q_p[iq] = th
            q_b.append(th)
    return q_b, q_p


def frame_entry(model, data, fid, local):
    oMf = data.oMf[fid]
    e = {
        "position": r(oMf.translation),
        "rotation": r(oMf.rotation),
        "jacobian_local_world_aligned": r(
            pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)),
    }
    if local:
        e["jacobian_local"] = r(pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL))
    return e


def run_case(case):
    path = str(ROOT / case["urdf"])
    if case["floating"]:
        model = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    else:
        model = pin.buildModelFromUrdf(path)
    link, offset = case["point"]
    body = model.getFrameId(link, pin.BODY)
    bf = model.frames[body]
    probe = pin.Frame("probe", bf.parentJoint, body, bf.placement * pin.SE3(np.eye(3), np.array(offset)),
                      pin.FrameType.OP_FRAME)
    probe_id = model.addFrame(probe)
    data = model.createData()
    rng = np.random.default_rng(case["seed"])
    states = []
    for s in range(N_STATES):
        q_b, q = random_state(model, rng, case["floating"])
        if s == 0:  # a state at rest
            v = np.zeros(model.nv)
            a = np.zeros(model.nv)
        else:
            v = rng.normal(size=model.nv)
            a = rng.normal(size=model.nv)
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, v).copy()
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        C = pin.computeCoriolisMatrix(model, data, q, v).copy()
        tau = pin.rnea(model, data, q, v, a).copy()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        frames = {}
        for name in case["frames"]:
            fid = model.getFrameId(name, pin.BODY) if model.existFrame(name, pin.BODY) else model.getFrameId(name)
            frames[name] = frame_entry(model, data, fid, name in case["local_frames"])
        point = frame_entry(model, data, probe_id, True)
        point.update({"link": link, "offset": offset})
        states.append({
            "q": q_b, "v": r(v), "a": r(a),
            "mass_matrix": r(M), "nonlinear_effects": r(h), "gravity": r(g),
            "coriolis": r(C), "rnea": r(tau), "frames": frames, "point": point,
        })
    return {
        "generator": f"tools/golden/generate.py with pinocchio {pin.__version__}",
        "urdf": case["urdf"],
        "floating_base": case["floating"],
        "nq_pinocchio": model.nq,
        "nv": model.nv,
        "total_mass": float(pin.computeTotalMass(model)),
        "dof_names": dof_names(model),
        "states": states,
    }


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    only = set(sys.argv[1:])
    for case in CASES:
        if only and case["name"] not in only:
            continue
        fx = run_case(case)
        p = OUT / f"{case['name']}.json"
        p.write_text(json.dumps(fx, separators=(",", ":")))
        print(f"wrote {p.relative_to(ROOT)} ({p.stat().st_size // 1024} KiB, nv={fx['nv']})")


if __name__ == "__main__":
    main()
