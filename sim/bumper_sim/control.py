"""Controllers that make the seed's scenarios: stance, arm motion, trotting.

All run at the control rate (400 Hz, Ts = 2.5 ms by default) and return joint torques by name.
- Stance: joint PD around the standing pose with a feed-forward learnt while settling (the
  integral of the PD error, frozen), plus the arm's gravity/Coriolis feed-forward from the truth
  model (qfrc_bias), so that the arm holds its pose under gravity.
- Arm motion: the same, with the arm tracking smooth random joint trajectories (quintic
  segments between random waypoints within limits); `vdes` is the desired joint velocity.
- Trot: diagonal leg pairs alternately swing (hip/knee offsets) at a fixed period, in place.
"""
from __future__ import annotations

import mujoco
import numpy as np

from .world import ARM_JOINTS, JOINTS, LEG_JOINTS, STAND, World

GAINS = {  # (Kp N m/rad, Kd N m s/rad)
    "leg": (300.0, 8.0),
    "arm123": (100.0, 5.0),
    "wrist": (20.0, 0.5),
}


def gains(j: str):
    if j in LEG_JOINTS:
        return GAINS["leg"]
    if j in ARM_JOINTS[:3]:
        return GAINS["arm123"]
    return GAINS["wrist"]


def quintic(t, T):
    """Smooth 0 -> 1 profile with zero velocity/acceleration at both ends, and its derivative."""
    s = np.clip(t / T, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / T


class ArmTrajectory:
    """Random smooth joint trajectories for the arm, within a box around the standing pose."""

    def __init__(self, rng, amplitude=(0.6, 0.35, 0.35, 0.8, 0.5, 0.8), seg=(1.5, 3.0)):
        self.rng = rng
        self.amp = np.array(amplitude)
        self.seg = seg
        self.home = np.array([STAND[j] for j in ARM_JOINTS])
        self.a = self.home.copy()
        self.b = self._target()
        self.t0 = 0.0
        self.T = rng.uniform(*seg)

    def _target(self):
        return self.home + self.rng.uniform(-1, 1, 6) * self.amp

    def __call__(self, t):
        while t - self.t0 > self.T:
            self.t0 += self.T
            self.a, self.b = self.b, self._target()
            self.T = self.rng.uniform(*self.seg)
        s, ds = quintic(t - self.t0, self.T)
        return self.a + (self.b - self.a) * s, (self.b - self.a) * ds


class Controller:
    """Joint-space controller; `mode` is 'stance', 'arm_motion' or 'trot'."""

    def __init__(self, world: World, mode: str = "stance", seed: int = 0, trot_period: float = 0.6,
                 trot_lift: float = 0.25, raibert_gain: float = 0.2):
        self.w = world
        self.mode = mode
        self.rng = np.random.default_rng(seed + 1000)
        self.q_des = {j: STAND[j] for j in JOINTS}
        self.v_des = {j: 0.0 for j in JOINTS}
        self.ff = {j: 0.0 for j in LEG_JOINTS}
        self.integ = {j: 0.0 for j in LEG_JOINTS}
        self.learning = True
        self.arm = ArmTrajectory(self.rng) if mode == "arm_motion" else None
        self.trot_period = trot_period
        self.trot_lift = trot_lift
        self.t_motion = None
        # Foot placement of the trot (Raibert): joint offsets of each leg's HAA/HFE/KFE that move
        # its foot by the placement target, and the offsets held at the last touchdown.
        self.placement = {leg: np.zeros(3) for leg in ("LF", "LH", "RF", "RH")}
        self.touchdown = {leg: np.zeros(3) for leg in ("LF", "LH", "RF", "RH")}
        self.in_stance = {leg: False for leg in ("LF", "LH", "RF", "RH")}
        self.prev_offset = {leg: None for leg in ("LF", "LH", "RF", "RH")}
        self.raibert_gain = raibert_gain
        self.dt = 0.0025  # the control period; set by torques()

    def freeze_feedforward(self):
        """Ends settling: the leg integral becomes a constant feed-forward."""
        self.learning = False

    def start_motion(self, t):
        self.t_motion = t

    def desired(self, t):
        if self.t_motion is None or self.mode == "stance":
            return
        tm = t - self.t_motion
        if self.arm is not None:
            qa, va = self.arm(tm)
            for k, j in enumerate(ARM_JOINTS):
                self.q_des[j], self.v_des[j] = qa[k], va[k]
        if self.mode == "trot":
            ramp = min(1.0, tm / 2.0)
            ph = 2 * np.pi * tm / self.trot_period
            for leg, sign in [("LF", 1), ("RH", 1), ("RF", -1), ("LH", -1)]:
                # Swing during half a period: lift the foot by bending the knee more.
                s = max(0.0, sign * np.sin(ph)) * ramp
                ds = (sign * np.cos(ph) * 2 * np.pi / self.trot_period * ramp) if sign * np.sin(ph) > 0 else 0.0
                front = leg[1] == "F"
                kfe = STAND[f"{leg}_KFE"]
                hfe = STAND[f"{leg}_HFE"]
                dk = -self.trot_lift * 2 if front else self.trot_lift * 2
                dh = self.trot_lift if front else -self.trot_lift
                self.q_des[f"{leg}_KFE"] = kfe + dk * s
                self.q_des[f"{leg}_HFE"] = hfe + dh * s
                self.v_des[f"{leg}_KFE"] = dk * ds
                self.v_des[f"{leg}_HFE"] = dh * ds
                # Foot placement: a swinging foot moves towards where it should land, offset along
                # the base's horizontal velocity (Raibert's heuristic: the neutral point half a
                # stance ahead, plus a correcting term); after touchdown the offset is released over
                # the stance half, which moves the base over its feet. Without it the in-place trot
                # falls under a 15 N push on the arm (no balance otherwise: two feet on a line).
                swing_frac = (ph / np.pi) % 2.0  # 0..1: swing of LF/RH, 1..2: their stance
                if sign < 0:
                    swing_frac = (swing_frac + 1.0) % 2.0
                joints = [f"{leg}_HAA", f"{leg}_HFE", f"{leg}_KFE"]
                self.q_des[joints[0]], self.v_des[joints[0]] = STAND[joints[0]], 0.0
                if swing_frac < 1.0:
                    target = self._placement_offsets(leg, joints) * ramp
                    b, db = quintic(swing_frac, 1.0)
                    off = self.touchdown[leg] + (target - self.touchdown[leg]) * b
                    self.placement[leg] = off
                else:
                    if not self.in_stance[leg]:
                        self.touchdown[leg] = self.placement[leg].copy()
                    off = self.touchdown[leg] * (2.0 - swing_frac)
                self.in_stance[leg] = swing_frac >= 1.0
                prev = off if self.prev_offset[leg] is None else self.prev_offset[leg]
                self.prev_offset[leg] = off.copy()
                for k, j in enumerate(joints):
                    self.q_des[j] += off[k]
                    self.v_des[j] += (off[k] - prev[k]) / self.dt

    def _placement_offsets(self, leg: str, joints) -> np.ndarray:
        """Joint offsets (rad) that move the foot of `leg` horizontally by the placement target
        `raibert_gain * v_base` (world frame), from the foot's position Jacobian (truth model)."""
        m, d, w = self.w.model, self.w.data, self.w
        v = np.array([d.qvel[0], d.qvel[1], 0.0])  # free joint: world-frame linear velocity
        dp = self.raibert_gain * v
        foot = w.body[f"{leg}_FOOT"]
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, jacp, None, foot)
        jl = jacp[:, [w.vadr[j] for j in joints]]
        try:
            return np.linalg.solve(jl, dp)
        except np.linalg.LinAlgError:
            return np.zeros(3)

    def torques(self, t, q: dict, v: dict, dt: float):
        """Joint torques (N m) from measured joint positions/velocities (by name)."""
        self.dt = dt
        self.desired(t)
        d, w = self.w.data, self.w
        tau = {}
        for j in JOINTS:
            kp, kd = gains(j)
            e = self.q_des[j] - q[j]
            u = kp * e + kd * (self.v_des[j] - v[j])
            if j in LEG_JOINTS:
                if self.learning:
                    self.integ[j] += 0.5 * kp * e * dt * 10
                    self.ff[j] = self.integ[j]
                u += self.ff[j]
            else:
                u += d.qfrc_bias[w.vadr[j]]  # arm gravity + Coriolis feed-forward (truth model)
            tau[j] = u
        return tau
