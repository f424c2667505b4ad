"""Collisions with exact ground truth: force profiles applied at a point on a named link.

A push is like a human's (Paper 2 Sec. IV, Table I): smooth rise, hold with variation, release;
durations 0.3-6 s; magnitudes 5-165 N on the base, 10-55 N on the arm, with the horizontal part
capped where the simulated robot would tip over (see `Scenario.force_horizontal_max_base`). A
short impact (< 0.3 s) is a half-sine pulse. The force is applied in the world frame at a point fixed on the link, through
`xfrc_applied` with the moment about the body's centre of mass, so MuJoCo sees exactly the wrench
(F, (p - c) x F).
"""
from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

# Points on the bodies (link frame, m) and the outward normals of the faces they lie on. The base
# box of the URDF is 0.531 x 0.27 x 0.24 m centred at z = 0.08.
BASE_FACES = [
    (np.array([0.0, 0.135, 0.08]), np.array([0, 1.0, 0])),    # left side
    (np.array([0.0, -0.135, 0.08]), np.array([0, -1.0, 0])),  # right side
    (np.array([0.2655, 0.0, 0.08]), np.array([1.0, 0, 0])),   # front
    (np.array([-0.2655, 0.0, 0.08]), np.array([-1.0, 0, 0])),  # back
    (np.array([0.0, 0.0, 0.2]), np.array([0, 0, 1.0])),       # top
]


@dataclasses.dataclass
class Collision:
    link: str              # URDF link (= MuJoCo body) that is hit
    point: np.ndarray      # contact point in the link frame (m)
    direction: np.ndarray  # unit force direction in the world frame (pushing into the body)
    magnitude: float       # peak-ish force (N)
    t_start: float         # s
    duration: float        # s
    label: str
    rise: float = 0.3
    release: float = 0.3
    ripple: float = 0.1    # relative variation during the hold
    ripple_hz: float = 0.7
    phase: float = 0.0
    impact: bool = False

    def magnitude_at(self, t: float) -> float:
        s = t - self.t_start
        if s < 0 or s > self.duration:
            return 0.0
        if self.impact:
            return self.magnitude * np.sin(np.pi * s / self.duration)
        if s < self.rise:
            g = 0.5 - 0.5 * np.cos(np.pi * s / self.rise)
        elif s > self.duration - self.release:
            g = 0.5 + 0.5 * np.cos(np.pi * (s - (self.duration - self.release)) / self.release)
        else:
            g = 1.0
        hold = 1.0 + self.ripple * np.sin(2 * np.pi * self.ripple_hz * s + self.phase)
        return self.magnitude * g * hold


def make_collision(rng, link: str, group: str, t_start: float, label: str, force: tuple, duration: tuple,
                   impact_fraction: float, link_com=None, horizontal_max: float | None = None) -> Collision:
    """A random push (or impact) on `link`; `horizontal_max` (N) caps the horizontal part of its
    peak (base pushes: of the face normal, the base being about level)."""
    impact = rng.uniform() < impact_fraction
    dur = rng.uniform(0.08, 0.3) if impact else rng.uniform(*duration)
    mag = rng.uniform(*force)
    if group == "base":
        pt, n = BASE_FACES[rng.integers(len(BASE_FACES))]
        pt = pt + rng.uniform(-0.05, 0.05, 3) * (1 - np.abs(n))
        local_dir = -n  # pushes into the face; rotated to world at apply time (stored local here)
        direction = local_dir
        world_dir = False
    else:
        # Arm: from the side (horizontal) or from the top (downward), in world axes.
        if rng.uniform() < 0.3:
            direction = np.array([0.0, 0.0, -1.0]) + rng.uniform(-0.3, 0.3, 3) * np.array([1, 1, 0])
        else:
            a = rng.uniform(0, 2 * np.pi)
            direction = np.array([np.cos(a), np.sin(a), rng.uniform(-0.3, 0.3)])
        pt = (np.zeros(3) if link_com is None else np.asarray(link_com)) + rng.uniform(-0.02, 0.02, 3)
        world_dir = True
    direction = direction / np.linalg.norm(direction)
    horizontal = float(np.hypot(direction[0], direction[1]))
    if horizontal_max is not None and mag * horizontal > horizontal_max:
        mag = horizontal_max / horizontal
    rise = min(0.4 * dur, rng.uniform(0.15, 0.6))
    release = min(0.3 * dur, rng.uniform(0.1, 0.5))
    ripple = rng.uniform(0.0, 0.2)
    mag = mag / (1.0 + ripple)  # so that the peak stays within the range
    c = Collision(link, pt, direction, mag, t_start, dur, label, rise, release, ripple,
                  rng.uniform(0.3, 1.5), rng.uniform(0, 2 * np.pi), impact)
    c.world_dir = world_dir
    return c


def apply(model, data, body_id: int, c: Collision | None, t: float):
    """Sets xfrc_applied for the collision at time t; returns (force_world, point_world) or zeros."""
    data.xfrc_applied[:] = 0.0
    if c is None:
        return np.zeros(3), np.zeros(3)
    mag = c.magnitude_at(t)
    if mag <= 0.0:
        return np.zeros(3), np.zeros(3)
    R = data.xmat[body_id].reshape(3, 3)
    p = data.xpos[body_id] + R @ c.point
    d = c.direction if getattr(c, "world_dir", True) else R @ c.direction
    f = mag * d
    com = data.xipos[body_id]
    data.xfrc_applied[body_id, :3] = f
    data.xfrc_applied[body_id, 3:] = np.cross(p - com, f)
    return f, p


def body_force_torque_check(model, data, body_id, f, p):
    """The generalised force MuJoCo's own mj_applyFT gives for (f at p) on the body: for tests."""
    qfrc = np.zeros(model.nv)
    mujoco.mj_applyFT(model, data, f, np.zeros(3), p, body_id, qfrc)
    return qfrc
