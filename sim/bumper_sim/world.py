"""The MuJoCo world: the bundled URDF plus the *truth* the estimator does not know.

Built from the same URDF the estimator loads (robots/anymal_kinova/anymal-kinova.urdf), with
- a free joint on the root link, a floor, and contacts only between the four foot spheres and the floor;
- one motor per joint, force-limited to the URDF effort limit;
- per-body mass / COM / inertia perturbations (seeded, +-`mass_error`), joint Coulomb friction
  (`frictionloss`), viscous damping and rotor armature: model error the estimator must be robust to;
- optional unmodeled payloads (bodies welded to a link, absent from the URDF);
- optional gripper load carried through a 6-axis F/T sensor (MuJoCo force/torque sensors on a site
  between the last arm link and the load).

Conventions handled here (see docs/log-format.md): MuJoCo quaternions are (w, x, y, z) and the
free-joint linear velocity is in the world frame; bumper's log wants (x, y, z, w) and base-frame
velocities. MuJoCo's joint order differs from the URDF's (and from bumper's); everything is
addressed by joint name.
"""
from __future__ import annotations

import dataclasses
import pathlib

import mujoco
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
URDF = ROOT / "robots/anymal_kinova/anymal-kinova.urdf"

FEET = ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT"]
LEG_JOINTS = [f"{leg}_{j}" for leg in ["LF", "LH", "RF", "RH"] for j in ["HAA", "HFE", "KFE"]]
ARM_JOINTS = [f"j2s6s200_joint_{i}" for i in range(1, 7)]
JOINTS = LEG_JOINTS + ARM_JOINTS
ARM_LINKS = {"upperarm": "j2s6s200_link_2", "forearm": "j2s6s200_link_3", "wrist": "j2s6s200_link_4",
             "hand": "j2s6s200_link_6"}
# Last arm link and the URDF frame at which the F/T sensor sits (its axes are the sensor's axes).
FT_PARENT = "j2s6s200_link_6"
FT_FRAME = "j2s6s200_end_effector"

# SRDF pose "standing_with_arm_up" of example-robot-data.
STAND = {
    "LF_HAA": -0.1, "LF_HFE": 0.7, "LF_KFE": -1.0, "RF_HAA": 0.1, "RF_HFE": 0.7, "RF_KFE": -1.0,
    "LH_HAA": -0.1, "LH_HFE": -0.7, "LH_KFE": 1.0, "RH_HAA": 0.1, "RH_HFE": -0.7, "RH_KFE": 1.0,
    "j2s6s200_joint_1": 3 * np.pi / 2, "j2s6s200_joint_2": 7 * np.pi / 6, "j2s6s200_joint_3": np.pi / 3,
    "j2s6s200_joint_4": 0.0, "j2s6s200_joint_5": 2 * np.pi / 3, "j2s6s200_joint_6": 0.0,
}


@dataclasses.dataclass
class Truth:
    """What MuJoCo simulates and the estimator does not know (all seeded)."""
    seed: int = 0
    mass_error: float = 0.05          # relative, uniform in [-e, e], per body: mass, inertia, COM shift
    com_shift: float = 0.005          # m, uniform per axis
    friction_leg: float = 0.8         # N m, Coulomb (frictionloss)
    friction_arm: float = 0.25        # N m
    damping_leg: float = 0.3          # N m s/rad
    damping_arm: float = 0.1
    armature_leg: float = 0.02        # kg m^2, rotor inertia
    armature_arm: float = 0.01
    payloads: list = dataclasses.field(default_factory=list)  # [{"link": str, "mass": kg, "offset": [3]}]
    gripper_load: float = 0.0         # kg carried through the F/T sensor (0: no sensor)
    gripper_com: tuple = (0.0, 0.0, 0.06)  # m, COM of the load in the sensor frame


@dataclasses.dataclass
class World:
    model: mujoco.MjModel
    data: mujoco.MjData
    truth: Truth
    qadr: dict      # joint name -> qpos address
    vadr: dict      # joint name -> dof address
    act: dict       # joint name -> actuator index
    body: dict      # body name -> id
    foot_geoms: dict  # foot name -> geom id
    floor: int
    ft: bool

    def settle_pose(self, base_height: float | None = None):
        """Puts the robot in the standing pose with its feet on the floor, at rest."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[3:7] = [1, 0, 0, 0]
        for j, val in STAND.items():
            d.qpos[self.qadr[j]] = val
        d.qpos[2] = 1.0
        mujoco.mj_kinematics(m, d)
        r = m.geom_size[self.foot_geoms[FEET[0]], 0]
        lowest = min(d.geom_xpos[g][2] for g in self.foot_geoms.values()) - r
        d.qpos[2] = 1.0 - lowest if base_height is None else base_height
        mujoco.mj_forward(m, d)


def _urdf_for_mujoco() -> str:
    txt = URDF.read_text()
    i = txt.index(">", txt.index("<robot")) + 1
    block = '\n<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="true"/></mujoco>\n'
    txt = txt[:i] + block + txt[i:]
    # The dummy base inertia (1e-6 everywhere) is not positive definite: MuJoCo needs the
    # off-diagonals zeroed (bumper's estimator keeps the URDF as it is; 1e-6 is negligible).
    txt = txt.replace('ixx="1e-6" ixy="1e-6" ixz="1e-6" iyy="1e-6" iyz="1e-6" izz="1e-6"',
                      'ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"')
    return txt


def build(truth: Truth | None = None, timestep: float = 0.0005) -> World:
    truth = truth or Truth()
    rng = np.random.default_rng(truth.seed)
    spec = mujoco.MjSpec.from_string(_urdf_for_mujoco())
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.body("base").add_freejoint(name="root_joint")
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], friction=[1.0, 0.005, 1e-4])
    # Contacts: only feet against the floor.
    for g in spec.geoms:
        is_foot = g.parent.name in FEET and g.type == mujoco.mjtGeom.mjGEOM_SPHERE
        if g.name == "floor":
            g.contype, g.conaffinity = 1, 0
        elif is_foot:
            g.contype, g.conaffinity = 0, 1
            g.name = g.parent.name + "_sphere"
            g.condim = 3
        else:
            g.contype, g.conaffinity = 0, 0
    for j in spec.joints:
        if j.type == mujoco.mjtJoint.mjJNT_FREE:
            continue
        leg = j.name in LEG_JOINTS
        j.frictionloss = truth.friction_leg if leg else truth.friction_arm
        j.damping = [truth.damping_leg if leg else truth.damping_arm, 0.0, 0.0]  # (linear, 2 poly terms)
        j.armature = truth.armature_leg if leg else truth.armature_arm
        a = spec.add_actuator(name=j.name, target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        effort = float(j.actfrcrange[1]) if j.actfrcrange[1] > 0 else 80.0
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-effort, effort]
    for p in truth.payloads:
        b = spec.body(p["link"])
        off = p.get("offset", [0.0, 0.0, 0.0])
        pb = b.add_body(name=f"payload_{p['link']}", pos=off, mass=p["mass"], inertia=[2e-4, 2e-4, 2e-4])
        pb.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0], contype=0, conaffinity=0, mass=0)
        pb.explicitinertial = True
    ft = truth.gripper_load > 0
    if ft:
        # The load hangs below the sensor; the sensor site sits at the end-effector frame of the URDF.
        ee = spec.body(FT_FRAME)
        lb = ee.add_body(name="gripper_load", pos=[0, 0, 0])
        lb.mass = truth.gripper_load
        lb.ipos = list(truth.gripper_com)
        lb.inertia = [4e-4, 4e-4, 4e-4]
        lb.explicitinertial = True
        lb.add_site(name="ft_site", pos=[0, 0, 0])
        spec.add_sensor(name="ft_force", type=mujoco.mjtSensor.mjSENS_FORCE, objtype=mujoco.mjtObj.mjOBJ_SITE,
                        objname="ft_site")
        spec.add_sensor(name="ft_torque", type=mujoco.mjtSensor.mjSENS_TORQUE, objtype=mujoco.mjtObj.mjOBJ_SITE,
                        objname="ft_site")
    m = spec.compile()
    # Model error: perturb every real body of the robot (not payloads, not the F/T load).
    for b in range(1, m.nbody):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)
        if name.startswith("payload_") or name == "gripper_load" or m.body_mass[b] < 1e-3:
            continue
        s = 1.0 + rng.uniform(-truth.mass_error, truth.mass_error)
        m.body_mass[b] *= s
        m.body_inertia[b] *= s * (1.0 + rng.uniform(-truth.mass_error, truth.mass_error, 3) * 0.5)
        m.body_ipos[b] += rng.uniform(-truth.com_shift, truth.com_shift, 3)
    d = mujoco.MjData(m)
    mujoco.mj_setConst(m, d)
    name = lambda t, i: mujoco.mj_id2name(m, t, i)
    qadr = {name(mujoco.mjtObj.mjOBJ_JOINT, j): int(m.jnt_qposadr[j]) for j in range(m.njnt)}
    vadr = {name(mujoco.mjtObj.mjOBJ_JOINT, j): int(m.jnt_dofadr[j]) for j in range(m.njnt)}
    act = {name(mujoco.mjtObj.mjOBJ_ACTUATOR, a): a for a in range(m.nu)}
    body = {name(mujoco.mjtObj.mjOBJ_BODY, b): b for b in range(m.nbody)}
    foot_geoms = {f: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f + "_sphere") for f in FEET}
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert all(g >= 0 for g in foot_geoms.values()), foot_geoms
    return World(m, d, truth, qadr, vadr, act, body, foot_geoms, floor, ft)


def quat_wxyz_to_xyzw(q):
    return np.array([q[1], q[2], q[3], q[0]])


def quat_to_rot(q_wxyz):
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.asarray(q_wxyz, dtype=float))
    return r.reshape(3, 3)
