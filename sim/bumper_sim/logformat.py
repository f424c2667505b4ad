"""Conversions between MuJoCo's state and bumper's log conventions (docs/log-format.md).

MuJoCo: free-joint qpos = [p (world), quat (w, x, y, z)], qvel = [v (world, of the body origin),
w (body frame)]; joint order of the compiled model. Log: base.q* in (x, y, z, w), base.v* in the
base frame, base.w* in the base frame, joints by URDF name.
"""
from __future__ import annotations

import numpy as np

from .world import JOINTS, quat_to_rot


def base_from_mujoco(qpos, qvel):
    """(position, quat_xyzw, v_base_frame, w_base_frame) of the free joint at qpos[0:7], qvel[0:6]."""
    R = quat_to_rot(qpos[3:7])
    return (np.array(qpos[0:3]), np.array([qpos[4], qpos[5], qpos[6], qpos[3]]),
            R.T @ np.asarray(qvel[0:3]), np.array(qvel[3:6]))


def base_to_mujoco(pos, quat_xyzw, v_base, w_base):
    """Inverse of base_from_mujoco: (qpos[0:7], qvel[0:6])."""
    qwxyz = np.array([quat_xyzw[3], quat_xyzw[0], quat_xyzw[1], quat_xyzw[2]])
    R = quat_to_rot(qwxyz)
    return np.concatenate([pos, qwxyz]), np.concatenate([R @ np.asarray(v_base), w_base])


def row_from_state(world, qpos, qvel) -> dict:
    """Log columns (name -> value) of a MuJoCo state, noise-free."""
    p, quat, v, w = base_from_mujoco(qpos, qvel)
    row = {"base.px": p[0], "base.py": p[1], "base.pz": p[2], "base.qx": quat[0], "base.qy": quat[1],
           "base.qz": quat[2], "base.qw": quat[3], "base.vx": v[0], "base.vy": v[1], "base.vz": v[2],
           "base.wx": w[0], "base.wy": w[1], "base.wz": w[2]}
    for j in JOINTS:
        row[f"q.{j}"] = qpos[world.qadr[j]]
        row[f"v.{j}"] = qvel[world.vadr[j]]
    return row


def state_from_row(world, row: dict):
    """MuJoCo (qpos, qvel) of a log row."""
    qpos = np.zeros(world.model.nq)
    qvel = np.zeros(world.model.nv)
    g = lambda *ks: np.array([float(row[k]) for k in ks])
    qp, qv = base_to_mujoco(g("base.px", "base.py", "base.pz"), g("base.qx", "base.qy", "base.qz", "base.qw"),
                            g("base.vx", "base.vy", "base.vz"), g("base.wx", "base.wy", "base.wz"))
    qpos[0:7], qvel[0:6] = qp, qv
    for j in JOINTS:
        qpos[world.qadr[j]] = float(row[f"q.{j}"])
        qvel[world.vadr[j]] = float(row[f"v.{j}"])
    return qpos, qvel
