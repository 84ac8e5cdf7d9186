"""Whole-body QP (slipctl.control.wbc) checked against Pinocchio independently of the QP:
the returned (a, τ, f) satisfy the full-model dynamics (pin.rnea), the contact acceleration
constraints (pin classical accelerations), unilateral/friction/torque bounds, and a feasible
torso target is met."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from slipctl.control.wbc import (
    ContactPoint,
    JointTask,
    WbcParameters,
    WbcReference,
    WholeBodyController,
)
from slipctl.gait.foot_trajectory import JointSwingTrajectory, quintic_coefficients
from slipctl.multibody import load_human

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module")
def human():
    return load_human()


def _contact_rows(human, q, name, radius):
    m, d = human.model, human.model.createData()
    J = pin.computeFrameJacobian(m, d, q, human.frame_id(name), LWA)
    return np.vstack([J[0] - radius * J[4], J[2]])


def _point_accel(human, q, v, a, name, radius):
    """Acceleration of the rolling-contact rows, by Pinocchio: classical acceleration of the
    sphere centre, minus R times the angular acceleration for the x row."""
    m, d = human.model, human.model.createData()
    pin.forwardKinematics(m, d, q, v, a)
    pin.updateFramePlacements(m, d)
    fid = human.frame_id(name)
    acc = pin.getFrameClassicalAcceleration(m, d, fid, LWA)
    return np.array([acc.linear[0] - radius * acc.angular[1], acc.linear[2]])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_qp_solution_satisfies_full_dynamics_and_contacts(human, seed):
    rng = np.random.default_rng(seed)
    q = human.standing_configuration(
        knee_flexion=0.3 + 0.2 * rng.random(), stance_width=0.2, height_above_ground=-0.002
    )
    v = 0.05 * rng.standard_normal(human.nv)
    radius = {c.name: c.radius for c in human.contact_spheres}
    wbc = WholeBodyController(human, WbcParameters(lock_midfoot=False, contact_kd=0.0))
    target = np.array([0.2, -0.3, 0.05]) * rng.standard_normal(3)
    contacts = (
        ContactPoint("left_heel"),
        ContactPoint("left_metatarsal", tangential=False),
        ContactPoint("right_heel"),
        ContactPoint("right_metatarsal", tangential=False),
    )
    cmd = wbc.compute(q, v, WbcReference(target, contacts))
    # dynamics: rnea(q, v, a) = tau + midfoot spring + Σ Jᵀ f (independent of the QP rows)
    m, d = human.model, human.model.createData()
    gen = cmd.tau.copy()
    gen[human.midfoot_v] += human.midfoot_torque(q, v)
    for c in contacts:
        gen += _contact_rows(human, q, c.name, radius[c.name]).T @ cmd.contact_forces[c.name]
    assert np.abs(pin.rnea(m, d, q, v, cmd.accel) - gen).max() < 1e-6
    # contacts held: heel rolls (x) and stays (z); metatarsal stays (z)
    for c in contacts:
        acc = _point_accel(human, q, v, cmd.accel, c.name, radius[c.name])
        assert abs(acc[1]) < 1e-6
        if c.tangential:
            assert abs(acc[0]) < 1e-6
    # feasible torso target met, forces unilateral and in the friction cone, torques bounded
    assert np.abs(cmd.torso_acc_pred - target).max() < 1e-3
    for side in ("left", "right"):
        fz = sum(cmd.contact_forces[f"{side}_{p}"][1] for p in ("heel", "metatarsal"))
        fx = sum(cmd.contact_forces[f"{side}_{p}"][0] for p in ("heel", "metatarsal"))
        assert (
            min(cmd.contact_forces[f"{side}_heel"][1], cmd.contact_forces[f"{side}_metatarsal"][1])
            >= -1e-6
        )
        assert abs(fx) <= wbc.params.friction * fz + 1e-6
    act = human.actuated_v
    assert np.all(np.abs(cmd.tau[act]) <= human.effort_limit[act] + 1e-6)
    # net vertical force = total weight + m a_com (momentum balance)
    com_acc = pin.centerOfMass(m, d, q, v, cmd.accel)  # noqa: F841 (fills d.acom)
    fz_tot = sum(f[1] for f in cmd.contact_forces.values())
    assert fz_tot == pytest.approx(human.mass * (9.81 + d.acom[0][2]), rel=1e-6)


def test_force_bound_and_locked_midfoot(human):
    q = human.standing_configuration(knee_flexion=0.3, height_above_ground=-0.002)
    v = np.zeros(human.nv)
    wbc = WholeBodyController(human)  # midfoot locked (default)
    cps = (
        ContactPoint("left_heel", fz_max=100.0),
        ContactPoint("left_metatarsal", fz_max=100.0, tangential=False),
        ContactPoint("right_heel"),
        ContactPoint("right_metatarsal", tangential=False),
    )
    cmd = wbc.compute(q, v, WbcReference(np.zeros(3), cps, posture=q.copy()))
    assert cmd.contact_forces["left_heel"][1] <= 100.0 + 1e-6
    assert cmd.contact_forces["left_metatarsal"][1] <= 100.0 + 1e-6
    assert np.abs(cmd.accel[human.midfoot_v]).max() < 1e-8


def test_joint_task_tracked_when_unconstrained(human):
    """Swing-leg joint task: with the leg free, the QP realises the commanded accelerations."""
    q = human.standing_configuration(knee_flexion=0.2, height_above_ground=-0.002)
    v = np.zeros(human.nv)
    leg = human.leg_v("right")
    idx = (leg.hip, leg.knee, leg.ankle)
    want = np.array([-2.0, 3.0, -1.0])
    wbc = WholeBodyController(human)
    cps = (ContactPoint("left_heel"), ContactPoint("left_metatarsal", tangential=False))
    task = JointTask(idx, q[list(idx)], np.zeros(3), want, 0.0, 0.0, weight=10.0)
    cmd = wbc.compute(q, v, WbcReference(np.zeros(3), cps, joint_tasks=(task,)))
    assert np.abs(cmd.accel[list(idx)] - want).max() < 0.05


def test_quintic_boundary_conditions():
    c = quintic_coefficients(0.1, -0.5, 2.0, 0.7, 0.3, -1.0, 0.4)
    T = 0.4
    pos = sum(c[k] * T**k for k in range(6))
    vel = sum(k * c[k] * T ** (k - 1) for k in range(1, 6))
    acc = sum(k * (k - 1) * c[k] * T ** (k - 2) for k in range(2, 6))
    assert (c[0], c[1], 2 * c[2]) == pytest.approx((0.1, -0.5, 2.0))
    assert (pos, vel, acc) == pytest.approx((0.7, 0.3, -1.0), abs=1e-12)


def test_joint_swing_is_c2_and_keeps_moving_after_the_end():
    tr = JointSwingTrajectory(
        1.0,
        0.5,
        np.array([0.3, 0.2, 0.4]),
        np.array([-2.0, 3.0, 0.0]),
        np.array([-0.4, 0.1, 0.0]),
        np.array([1.2, 0.0, -1.2]),
    )
    q0, v0, a0 = tr.sample(1.0)
    assert q0 == pytest.approx([0.3, 0.2, 0.4]) and v0 == pytest.approx([-2.0, 3.0, 0.0])
    eps = 1e-6
    qa, va, aa = tr.sample(1.5 - eps)
    qb, vb, ab = tr.sample(1.5 + eps)
    assert np.abs(qa - qb).max() < 1e-5 and np.abs(va - vb).max() < 1e-4
    assert np.abs(aa).max() < 1e-3 and np.abs(ab).max() < 1e-12
    q2, v2, _ = tr.sample(1.7)
    assert q2 == pytest.approx(tr.q1 + 0.2 * tr.v1) and v2 == pytest.approx(tr.v1)
    # finite-difference velocity inside the swing
    t = 1.23
    dq = (tr.sample(t + 1e-6)[0] - tr.sample(t - 1e-6)[0]) / 2e-6
    assert np.abs(dq - tr.sample(t)[1]).max() < 1e-5


def test_diagonal_cost_path_equals_matrix_path(human, monkeypatch):
    """The per-entry (diagonal) cost assembly and the matrix one give the same QP, bit for bit
    (each entry receives the same terms in the same order), over a warm-started sequence."""
    import slipctl.control.wbc as wbc_mod

    rng = np.random.default_rng(7)
    leg = human.leg_v("right")
    idx = (leg.hip, leg.knee, leg.ankle)
    cps = (ContactPoint("left_heel"), ContactPoint("left_metatarsal", tangential=False))
    fast, general = WholeBodyController(human), WholeBodyController(human)
    fast.use_kernel = False  # the numpy diagonal path (the compiled one: the test below)
    q0 = human.standing_configuration(knee_flexion=0.3, height_above_ground=-0.002)
    for _ in range(5):
        q = q0 + 0.01 * rng.standard_normal(human.nq)
        v = 0.1 * rng.standard_normal(human.nv)
        task = JointTask(idx, q[list(idx)] + 0.05, np.zeros(3), rng.standard_normal(3), 400, 40, 30)
        ref = WbcReference(0.3 * rng.standard_normal(3), cps, posture=q0, joint_tasks=(task,))
        a = fast.compute(q, v, ref)
        with monkeypatch.context() as m:
            m.setattr(wbc_mod, "_simple_joint_tasks", lambda tasks: False)
            b = general.compute(q, v, ref)
        assert np.array_equal(a.tau, b.tau) and np.array_equal(a.accel, b.accel)
        assert a.iterations == b.iterations and a.status == b.status
        for name in a.contact_forces:
            assert np.array_equal(a.contact_forces[name], b.contact_forces[name])


@pytest.mark.parametrize("lock_midfoot", [True, False])
def test_compiled_assembly_equals_numpy_assembly(human, lock_midfoot):
    """The compiled QP assembly (slipctl.control._wbc_kernel) writes the same QP as the numpy
    path — H, g, A, b, C, bounds and the torque map to 1e-12 relative — at random states with
    rolling and normal-only points, anchors, a torque-rate bound, posture and joint tasks; and
    both controllers then give the same torques to the QP tolerance."""
    from slipctl.control import _wbc_kernel
    from slipctl.control.wbc import WbcParameters

    if _wbc_kernel.load_kernel() is None:
        pytest.skip("no C compiler")
    rng = np.random.default_rng(11)
    params = WbcParameters(lock_midfoot=lock_midfoot, contact_kp=50.0, torque_rate_limit=2e4)
    fast, slow = WholeBodyController(human, params), WholeBodyController(human, params)
    slow.use_kernel = False
    leg = human.leg_v("right")
    idx = (leg.hip, leg.knee, leg.ankle)
    q0 = human.standing_configuration(knee_flexion=0.3, height_above_ground=-0.002)
    sets = (
        (ContactPoint("left_heel", fz_max=900.0, anchor=np.array([0.01, np.nan])),),
        (
            ContactPoint("left_heel", anchor=np.array([-0.02, 0.05])),
            ContactPoint("left_metatarsal", fz_max=300.0, tangential=False),
            ContactPoint("right_heel", fz_max=0.0),
        ),
    )
    compiled = solved = 0
    for i in range(12):
        q = q0 + 0.01 * rng.standard_normal(human.nq)
        v = 0.1 * rng.standard_normal(human.nv)
        task = JointTask(idx, q[list(idx)] + 0.05, np.zeros(3), rng.standard_normal(3), 400, 40, 3)
        ref = WbcReference(
            0.3 * rng.standard_normal(3),
            sets[i % 2],
            posture=q0 if i % 3 else None,
            joint_tasks=(task,) if i % 4 else (),
        )
        if fast._tau_prev is not None:  # the same rate bound (the QPs differ at 1e-8)
            slow._tau_prev = fast._tau_prev.copy()
        a, b = fast.compute(q, v, ref), slow.compute(q, v, ref)
        key = tuple([(c.name, c.tangential) for c in ref.contacts])
        la, lb = fast._layouts[key], slow._layouts[key]
        compiled += la.k_ctx is not None
        for name in ("H", "g", "A", "b", "C", "lo", "hi", "T"):
            x, y = getattr(la, name), getattr(lb, name)
            assert np.abs(x - y).max() <= 1e-12 * (1.0 + np.abs(y).max()), name
        if a.status == b.status == "PROXQP_SOLVED":  # (a random state may be borderline)
            np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-5)
            solved += 1
    assert compiled == 12 and solved >= 6
