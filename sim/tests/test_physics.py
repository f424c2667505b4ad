"""Physics sanity of the world: equilibrium, force balance with an applied collision, conventions."""
import os
import mujoco
import numpy as np

from bumper_sim import collisions as col
from bumper_sim.control import Controller
from bumper_sim.logformat import row_from_state, state_from_row
from bumper_sim.world import FEET, JOINTS, Truth, build


def stand(w, seconds=3.0, mode="stance"):
    m, d = w.model, w.data
    w.settle_pose()
    ctl = Controller(w, mode)
    t = 0.0
    for k in range(int(seconds / 0.0025)):
        q = {j: d.qpos[w.qadr[j]] for j in JOINTS}
        v = {j: d.qvel[w.vadr[j]] for j in JOINTS}
        for j, u in ctl.torques(t, q, v, 0.0025).items():
            d.ctrl[w.act[j]] = u
        for _ in range(5):
            mujoco.mj_step(m, d)
        t += 0.0025
    return ctl


def test_static_equilibrium_feet_carry_the_weight():
    w = build(Truth(seed=3))
    stand(w)
    m, d = w.model, w.data
    fz = 0.0
    for i in range(d.ncon):
        f = np.zeros(6)
        mujoco.mj_contactForce(m, d, i, f)
        fz += f[0] * d.contact[i].frame[2]  # normal force, world z component
    weight = m.body_subtreemass[w.body["base"]] * -m.opt.gravity[2]
    assert d.ncon == 4
    assert abs(fz - weight) < 0.01 * weight, (fz, weight)


def test_applied_collision_force_balances_in_mujoco():
    w = build(Truth(seed=4))
    stand(w, 1.0)
    m, d = w.model, w.data
    c = col.Collision("j2s6s200_link_3", np.array([0.01, 0.02, -0.05]), np.array([0.0, 1.0, 0.0]), 30.0, 0.0, 2.0,
                      "t", 0.2, 0.2, 0.0)
    mujoco.mj_forward(m, d)  # kinematics of the current state, which apply() reads
    f, p = col.apply(m, d, w.body[c.link], c, 1.0)
    assert abs(np.linalg.norm(f) - 30.0) < 1e-9
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    # M qacc + bias = actuator + passive + constraint + J^T F (xfrc_applied)
    lhs = M @ d.qacc + d.qfrc_bias - d.qfrc_actuator - d.qfrc_passive - d.qfrc_constraint
    jt_f = col.body_force_torque_check(m, d, w.body[c.link], f, p)
    assert np.allclose(lhs, jt_f, atol=1e-8), np.abs(lhs - jt_f).max()
    assert np.linalg.norm(jt_f) > 1.0


def test_log_row_round_trip_reproduces_mujoco_state():
    w = build(Truth(seed=5))
    rng = np.random.default_rng(0)
    m = w.model
    for _ in range(20):
        qpos = rng.normal(size=m.nq)
        qpos[3:7] /= np.linalg.norm(qpos[3:7])
        qvel = rng.normal(size=m.nv)
        row = row_from_state(w, qpos, qvel)
        # what a CSV writer/reader does to the numbers
        row = {k: float(f"{v:.17g}") for k, v in row.items()}
        q2, v2 = state_from_row(w, row)
        assert np.allclose(q2, qpos, atol=1e-14) and np.allclose(v2, qvel, atol=1e-13)
        # base-frame linear velocity: R^T v_world
        d = w.data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        R = d.xmat[w.body["base"]].reshape(3, 3)
        assert np.allclose([row["base.vx"], row["base.vy"], row["base.vz"]], R.T @ qvel[:3], atol=1e-13)
        assert np.allclose([row["base.qx"], row["base.qy"], row["base.qz"], row["base.qw"]],
                           [qpos[4], qpos[5], qpos[6], qpos[3]])


def test_trot_alternates_diagonal_pairs_and_stays_up_for_a_minute():
    w = build(Truth(seed=6))
    m, d = w.model, w.data
    ctl = stand(w, 2.0)
    ctl.freeze_feedforward()
    ctl.mode = "trot"
    ctl.start_motion(0.0)
    t, two, checked = 0.0, 0, 0
    pairs = set()
    for k in range(int(60.0 / 0.0025)):
        q = {j: d.qpos[w.qadr[j]] for j in JOINTS}
        v = {j: d.qvel[w.vadr[j]] for j in JOINTS}
        for j, u in ctl.torques(t, q, v, 0.0025).items():
            d.ctrl[w.act[j]] = u
        for _ in range(5):
            mujoco.mj_step(m, d)
        t += 0.0025
        if k % 8:
            continue
        checked += 1
        feet = {f for f, g in w.foot_geoms.items() if any(g in (d.contact[i].geom[0], d.contact[i].geom[1]) for i in range(d.ncon))}
        if len(feet) == 2:
            two += 1
            pairs.add(tuple(sorted(feet)))
        assert d.qpos[2] > 0.4 and abs(d.qpos[3]) > 0.99, f"fell at t = {t:.2f} s"
    assert two > 0.5 * checked, (two, checked)
    assert pairs <= {("LF_FOOT", "RH_FOOT"), ("LH_FOOT", "RF_FOOT")}, pairs
    assert d.qpos[2] > 0.4 and abs(d.qpos[3]) > 0.99


def test_runs_are_deterministic_for_a_seed_and_follow_the_control_rate(tmp_path):
    import gzip

    from bumper_sim.scenario import load_scenario, run

    sc = load_scenario(__import__("pathlib").Path(__file__).parent.parent / "scenarios/gripper_stance.toml")
    a, b = tmp_path / "a.csv.gz", tmp_path / "b.csv.gz"
    run(sc, a, 7, 1, "det/a", max_time=0.5)
    run(sc, b, 7, 1, "det/a", max_time=0.5)
    ta, tb = gzip.open(a, "rt").read(), gzip.open(b, "rt").read()
    assert ta == tb
    sc.control_dt = 0.005
    run(sc, b, 7, 1, "det/a", max_time=0.5)
    rows = gzip.open(b, "rt").read().splitlines()
    assert len(rows) == 1 + 100 and rows[2].startswith("0.005000,")


def _push_run(tmp_path, mode, link, direction, magnitude, **kw):
    from bumper_sim.scenario import Scenario, run

    sc = Scenario(name="push", mode=mode, explicit=({"link": link, "t_start": 4.5, "duration": 3.0, "magnitude": magnitude,
                                                      "direction": direction, "rise": 0.3, "release": 0.3},), **kw)
    return run(sc, tmp_path / "push.csv", seed=1, n_collisions=1, label="push/a")


def test_trot_keeps_its_feet_under_a_sideways_arm_push(tmp_path):
    # The trot balances by foot placement: a 20 N sideways push on the forearm held for 3 s
    # (the trot scenario's largest horizontal push) leaves it standing.
    res = _push_run(tmp_path, "trot", "j2s6s200_link_3", [0.0, 1.0, 0.0], 20.0)
    assert res["max_tilt_deg"] < 30.0, res


def test_a_run_in_which_the_robot_tips_over_is_an_error(tmp_path):
    import pytest

    from bumper_sim.scenario import RobotFell

    # 120 N sideways on the base tips the standing robot (the scenarios cap such pushes).
    with pytest.raises(RobotFell, match="fell over"):
        _push_run(tmp_path, "stance", "base", [0.0, 1.0, 0.0], 120.0)


def test_horizontal_pushes_are_capped_where_the_robot_would_tip():
    from bumper_sim import collisions as col

    rng = np.random.default_rng(5)
    for k in range(200):
        c = col.make_collision(rng, "base", "base", 0.0, f"c{k}", (5.0, 165.0), (0.3, 6.0), 0.1, horizontal_max=60.0)
        peak = c.magnitude * (1.0 + c.ripple)
        assert peak * np.hypot(c.direction[0], c.direction[1]) <= 60.0 + 1e-9


def test_torque_bias_shifts_each_logged_torque_by_a_constant_and_nothing_else(tmp_path):
    import csv
    import gzip

    from bumper_sim.scenario import load_scenario, run

    sc = load_scenario(__import__("pathlib").Path(__file__).parent.parent / "scenarios/stance_noload.toml")
    a, b = tmp_path / "a.csv.gz", tmp_path / "b.csv.gz"
    run(sc, a, 11, 1, "bias/a", max_time=0.5)
    sc.tau_bias = 1.0
    run(sc, b, 11, 1, "bias/a", max_time=0.5)
    ra, rb = (list(csv.DictReader(gzip.open(p, "rt"))) for p in (a, b))
    assert len(ra) == len(rb) > 100
    shifts = []
    for col_ in ra[0]:
        if col_.startswith("tau."):
            da = np.array([float(r[col_]) for r in ra])
            d = np.array([float(r[col_]) for r in rb]) - da
            # The same offset at every tick (up to the log's rounding to 6 significant digits).
            assert np.ptp(d) <= 2e-5 * max(1.0, np.abs(da).max()), col_
            shifts.append(d.mean())
        else:
            assert [r[col_] for r in ra] == [r[col_] for r in rb], col_
    shifts = np.array(shifts)
    # One draw per joint from N(0, 1 N m): 18 joints, all different, spread like the std.
    assert len(shifts) == len(JOINTS) and len(set(np.round(shifts, 4))) == len(JOINTS)
    assert 0.4 < shifts.std() < 1.8


def test_openblas_kernels_are_pinned_so_logs_do_not_depend_on_the_cpu():
    # The kernels OpenBLAS runs, read from the library numpy loaded, in a fresh interpreter that
    # imports bumper_sim first (as `python -m bumper_sim` does) and in this one (conftest).
    import subprocess
    import sys

    probe = (
        "import bumper_sim, ctypes, glob, os, numpy\n"
        "lib = ctypes.CDLL(glob.glob(os.path.dirname(numpy.__file__) + '.libs/libscipy_openblas*.so')[0])\n"
        "lib.scipy_openblas_get_corename64_.restype = ctypes.c_char_p\n"
        "print(lib.scipy_openblas_get_corename64_().decode())\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    with open("/proc/cpuinfo") as f:
        flags = next((line.split() for line in f if line.startswith("flags")), [])
    want = "Haswell" if {"avx2", "fma"} <= set(flags) else None
    core = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True)
    if want:
        assert core.stdout.strip() == want, core.stdout + core.stderr
        assert os.environ.get("OPENBLAS_CORETYPE") == want
