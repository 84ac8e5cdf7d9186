"""Single-stance controller (eqns 38-46) and its Pinocchio control model.

Oracles are independent of the code under test: finite differences of frame placements for
the COP-pin Jacobian and drift, ``pin.buildReducedModel`` for the locked midfoot, and
``pin.constraintDynamics`` (a CONTACT_3D at the COP on the reduced model) for the
constrained forward dynamics that the computed torques must produce.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from slipctl.control.control_model import ControlModel
from slipctl.control.stance import StanceController, SwingCommand
from slipctl.control.targets import TorsoGains
from slipctl.errors import ModelError, ParameterError
from slipctl.multibody import load_human

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module")
def human():
    return load_human()


def random_state(model, rng, stance="left"):
    """A walking-like random state: upright-ish torso, legs bent, stance foot under the hip."""
    q = pin.neutral(model)
    q[0], q[1], q[2] = rng.uniform(-0.2, 0.2), rng.uniform(1.1, 1.25), rng.uniform(-0.2, 0.2)
    for side in ("left", "right"):
        base = 3 if side == "left" else 7
        q[base : base + 4] = rng.uniform([-0.6, 0.05, -0.3, -0.2], [0.4, 1.2, 0.4, 0.2])
    v = rng.normal(0.0, 1.0, model.nv)
    v[:2] = rng.normal([1.2, 0.0], [0.2, 0.2])
    return q, v


def cop_under_foot(model, q, side, rng):
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    heel = data.oMf[model.getFrameId(f"{side}_heel")].translation
    meta = data.oMf[model.getFrameId(f"{side}_metatarsal")].translation
    s = rng.uniform(0, 1)
    p = (1 - s) * heel + s * meta
    return np.array([p[0], p[2] - rng.uniform(0.0, 0.03)])


def oracle_forward(model, q, v, tau_full, locked_names, cops):
    """Reduced model (locked joints) + one CONTACT_3D per COP, pin.constraintDynamics."""
    locked_ids = [model.getJointId(n) for n in locked_names]
    red = pin.buildReducedModel(model, locked_ids, q)
    rd = red.createData()
    keep = [i for i in range(model.nv) if i not in [model.idx_vs[j] for j in locked_ids]]
    qr, vr, taur = q[keep], v[keep], tau_full[keep]
    pin.framesForwardKinematics(red, rd, qr)
    cms, cds = [], []
    for side, cop in cops.items():
        jid = red.frames[red.getFrameId(f"{side}_ankle")].parentJoint
        p_world = np.array([cop[0], 0.0, cop[1]])
        placement = pin.SE3(np.eye(3), rd.oMi[jid].actInv(p_world))
        c = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, red, jid, placement, LWA)
        c.joint2_placement = pin.SE3(np.eye(3), p_world)
        cms.append(c)
        cds.append(c.createData())
    pin.initConstraintDynamics(red, rd, cms, cds)
    a = pin.constraintDynamics(
        red, rd, qr, vr, taur, cms, cds, pin.ProximalSettings(1e-14, 1e-8, 200)
    )
    full = np.zeros(model.nv)
    full[keep] = a
    return full, rd.lambda_c.copy()


def test_pin_jacobian_and_drift_match_finite_differences(human):
    model = human.model
    rng = np.random.default_rng(3)
    cm = ControlModel(human)
    data = model.createData()
    fid = cm.layout.legs["left"].foot_frame
    for _ in range(5):
        q, v = random_state(model, rng)
        cop = cop_under_foot(model, q, "left", rng)
        terms = cm.evaluate(q, v, {"left": cop})
        c = terms.contacts[0]
        pin.framesForwardKinematics(model, data, q)
        p_local = data.oMf[fid].actInv(np.array([cop[0], 0.0, cop[1]]))

        def point(qq, p_local=p_local):
            pin.framesForwardKinematics(model, data, qq)
            return data.oMf[fid].act(p_local)[[0, 2]]

        vc = terms.v
        eps = 1e-6
        vel_fd = (
            point(pin.integrate(model, q, eps * vc)) - point(pin.integrate(model, q, -eps * vc))
        ) / (2 * eps)
        np.testing.assert_allclose(c.jacobian @ vc, vel_fd, atol=1e-8)
        np.testing.assert_allclose(c.velocity, vel_fd, atol=1e-8)
        # For 1-dof joints q(t) = q + t v exactly, so the second difference is J̇ v (error ~ h²).
        h = 1e-4
        acc_fd = (point(q + h * vc) - 2 * point(q) + point(q - h * vc)) / h**2
        np.testing.assert_allclose(c.drift, acc_fd, atol=2e-5 * (1 + np.abs(acc_fd).max()))
        assert terms.v[human.idx_v("left_midfoot")] == 0.0  # locked in the control model


def test_locked_midfoot_equals_build_reduced_model(human):
    model = human.model
    rng = np.random.default_rng(4)
    cm = ControlModel(human)
    for _ in range(5):
        q, v = random_state(model, rng)
        terms = cm.evaluate(q, v, {"left": np.zeros(2), "right": np.zeros(2)})
        red = pin.buildReducedModel(
            model, [model.getJointId("left_midfoot"), model.getJointId("right_midfoot")], q
        )
        rd = red.createData()
        k = terms.keep
        np.testing.assert_allclose(pin.crba(red, rd, q[k]), terms.M[np.ix_(k, k)], atol=1e-12)
        np.testing.assert_allclose(
            pin.nonLinearEffects(red, rd, q[k], v[k]), terms.h[k], atol=1e-10
        )


@pytest.mark.parametrize("stance", ["left", "right"])
def test_commanded_torso_accelerations_are_achieved_in_the_control_model(human, stance):
    """Acceptance: rigid foot, no mismatch -> torso accelerations == targets to 1e-8."""
    model = human.model
    rng = np.random.default_rng(5 if stance == "left" else 6)
    ctrl = StanceController(human, stance, clip_torques=False)
    swing = "right" if stance == "left" else "left"
    worst = 0.0
    for _ in range(20):
        q, v = random_state(model, rng)
        cop = cop_under_foot(model, q, stance, rng)
        ref = {
            "pos": q[:2] + rng.normal(0, 0.01, 2),
            "vel": v[:2] + rng.normal(0, 0.05, 2),
            "acc": rng.normal(0, 3.0, 2),
        }
        swing_tau = rng.normal(0, 20.0, 3)
        contacts = {stance: {"cop": cop, "in_contact": True, "normal_force": 600.0}}
        cmd = ctrl.compute(0.0, q, v, ref, contacts, SwingCommand(tau=swing_tau))
        assert cmd.status == "ok"
        # The oracle applies the command plus the gait model's passive midfoot torque on the
        # swing foot (the stance midfoot is locked in the control model).
        tau_full = cmd.tau.copy()
        mid = human.midfoot_v
        tau_full[mid] += human.midfoot_torque(q, v)
        vq = v.copy()
        vq[human.idx_v(f"{stance}_midfoot")] = 0.0
        a, lam = oracle_forward(model, q, vq, tau_full, [f"{stance}_midfoot"], {stance: cop})
        worst = max(worst, np.abs(a[:3] - cmd.torso_acc_cmd).max())
        np.testing.assert_allclose(a[:3], cmd.torso_acc_cmd, atol=1e-8)
        np.testing.assert_allclose(cmd.torso_acc_pred, cmd.torso_acc_cmd, atol=1e-8)
        np.testing.assert_allclose(lam[[0, 2]], cmd.contact_force_pred, atol=1e-6)
        np.testing.assert_allclose(cmd.tau[list(ctrl.layout.legs[swing].actuated_v)], swing_tau)
        assert np.all(cmd.tau[:3] == 0) and np.all(cmd.tau[mid] == 0)
    assert worst < 1e-8


def test_swing_accelerations_mode_matches_torque_mode(human):
    """Prescribing the swing accelerations that the torque mode produced gives back the same
    torques (the swing leg's reaction on the hip is the same in both)."""
    model = human.model
    rng = np.random.default_rng(7)
    ctrl = StanceController(human, "right", clip_torques=False)
    for _ in range(5):
        q, v = random_state(model, rng)
        cop = cop_under_foot(model, q, "right", rng)
        ref = {"pos": q[:2], "vel": v[:2], "acc": rng.normal(0, 2.0, 2)}
        contacts = {"right": {"cop": cop, "in_contact": True}}
        c1 = ctrl.compute(0.0, q, v, ref, contacts, rng.normal(0, 30.0, 3))
        swing_acc = c1.acc_pred[list(ctrl.layout.legs["left"].actuated_v)]
        c2 = ctrl.compute(0.0, q, v, ref, contacts, SwingCommand(acc=swing_acc))
        np.testing.assert_allclose(c2.tau, c1.tau, atol=1e-7)


def test_swing_leg_reaction_changes_stance_torques(human):
    """The swing leg's effect on the hip is included: different swing torques need different
    stance torques for the same torso targets."""
    rng = np.random.default_rng(8)
    q, v = random_state(human.model, rng)
    cop = cop_under_foot(human.model, q, "left", rng)
    ctrl = StanceController(human, "left", clip_torques=False)
    ref = {"pos": q[:2], "vel": v[:2], "acc": np.zeros(2)}
    c0 = ctrl.compute(0.0, q, v, ref, {"left": {"cop": cop}}, np.zeros(3))
    c1 = ctrl.compute(0.0, q, v, ref, {"left": {"cop": cop}}, np.array([50.0, 0.0, 0.0]))
    assert abs(c1.tau[3] - c0.tau[3]) > 1.0


def test_torque_clipping_is_flagged_and_predicted(human):
    rng = np.random.default_rng(9)
    q, v = random_state(human.model, rng)
    cop = cop_under_foot(human.model, q, "left", rng)
    ctrl = StanceController(human, "left", gains=TorsoGains(1e6, 1e5, 1e6, 1e5, 1e6, 1e5))
    ref = {"pos": q[:2] + 0.1, "vel": v[:2], "acc": np.zeros(2)}
    cmd = ctrl.compute(0.0, q, v, ref, {"left": {"cop": cop}}, np.zeros(3))
    assert cmd.status == "torque_clipped"
    assert np.all(np.abs(cmd.tau) <= human.effort_limit + 1e-12)
    assert np.abs(cmd.torso_acc_pred - cmd.torso_acc_cmd).max() > 1.0


def test_cop_fallback_when_foot_unloaded(human):
    rng = np.random.default_rng(10)
    q, v = random_state(human.model, rng)
    ctrl = StanceController(human, "left")
    ref = {"pos": q[:2], "vel": v[:2], "acc": np.zeros(2)}
    cmd = ctrl.compute(0.0, q, v, ref, {"left": {"cop": [np.nan, np.nan], "in_contact": False}})
    assert cmd.status in ("cop_fallback", "torque_clipped")
    assert np.all(np.isfinite(cmd.tau))


def test_bad_input(human):
    ctrl = StanceController(human)
    q = pin.neutral(human.model)
    v = np.zeros(human.nv)
    ref = {"pos": [0.0, 1.2], "vel": [1.2, 0.0], "acc": [0.0, 0.0]}
    with pytest.raises(ParameterError, match="stance_side"):
        StanceController(human, "middle")
    with pytest.raises(ParameterError, match="q"):
        ctrl.compute(0.0, q[:5], v, ref, None)
    with pytest.raises(ParameterError, match="v"):
        ctrl.compute(0.0, q, np.full(human.nv, np.nan), ref, None)
    with pytest.raises(ParameterError, match="reference"):
        ctrl.compute(0.0, q, v, {"pos": [0.0]}, None)
    with pytest.raises(ParameterError, match="swing_command"):
        SwingCommand()
    with pytest.raises(ParameterError, match="swing_command.tau"):
        SwingCommand(tau=[1.0, 2.0])
    with pytest.raises(ModelError):
        StanceController(pin.Model())


def oracle_forward_flat(model, q, v, tau_full, locked_names, side):
    """Reduced model + a CONTACT_6D weld of the rear foot (rank-deficient in the plane; the
    proximal solver handles it), pin.constraintDynamics."""
    locked_ids = [model.getJointId(n) for n in locked_names]
    red = pin.buildReducedModel(model, locked_ids, q)
    rd = red.createData()
    keep = [i for i in range(model.nv) if i not in [model.idx_vs[j] for j in locked_ids]]
    qr, vr, taur = q[keep], v[keep], tau_full[keep]
    pin.framesForwardKinematics(red, rd, qr)
    jid = red.frames[red.getFrameId(f"{side}_ankle")].parentJoint
    c = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, red, jid, pin.SE3.Identity(), LWA)
    c.joint2_placement = rd.oMi[jid].copy()
    cms, cds = [c], [c.createData()]
    pin.initConstraintDynamics(red, rd, cms, cds)
    prox = pin.ProximalSettings(1e-14, 1e-8, 200)
    a = pin.constraintDynamics(red, rd, qr, vr, taur, cms, cds, prox)
    full = np.zeros(model.nv)
    full[keep] = a
    return full


def test_flat_foot_model_achieves_targets_and_predicts_cop(human):
    """foot_model='flat': the foot may not roll; where the predicted COP lies inside the
    support the torso targets hold in a welded-foot oracle (CONTACT_6D)."""
    model = human.model
    rng = np.random.default_rng(11)
    ctrl = StanceController(
        human,
        "left",
        gains=TorsoGains.critically_damped(20.0),
        clip_torques=False,
        foot_model="flat",
    )
    from slipctl.multibody.ik import FootPlacement, state_from_slip

    n_flat = n_roll = 0
    for _ in range(20):
        res = state_from_slip(
            human,
            [0.0, rng.uniform(1.21, 1.24)],
            [1.2, rng.normal(0, 0.1)],
            [FootPlacement("left", rng.uniform(-0.05, 0.12))],
            {"right": (0.3, 0.8, 0.2)},
        )
        q, v = res.q, res.v
        cop = np.array([res.pad_points[("left", "heel")][0] + rng.uniform(0.02, 0.14), 0.0])
        ref = {"pos": q[:2] + rng.normal(0, 0.002, 2), "vel": v[:2], "acc": rng.normal(0, 1.0, 2)}
        cmd = ctrl.compute(0.0, q, v, ref, {"left": {"cop": cop}}, rng.normal(0, 10.0, 3))
        tau_full = cmd.tau.copy()
        tau_full[human.midfoot_v] += human.midfoot_torque(q, v)
        if cmd.status == "ok":
            n_flat += 1
            a = oracle_forward_flat(model, q, v, tau_full, ["left_midfoot"], "left")
            np.testing.assert_allclose(a[:3], cmd.torso_acc_cmd, atol=1e-8)
            # The force and its moment: the predicted COP has no moment about it, so it lies
            # on the support and on the line of action.
            heel_x = res.pad_points[("left", "heel")][0]
            meta_x = res.pad_points[("left", "metatarsal")][0]
            assert heel_x <= cmd.cop[0] <= meta_x
        else:
            assert cmd.status == "rolling"
            n_roll += 1
            vq = v.copy()
            vq[human.idx_v("left_midfoot")] = 0.0
            a, _ = oracle_forward(model, q, vq, tau_full, ["left_midfoot"], {"left": cmd.cop})
            np.testing.assert_allclose(a[:3], cmd.torso_acc_cmd, atol=1e-8)
    assert n_flat >= 3 and n_roll >= 3  # both branches exercised


def test_second_biped_erd_human():
    """Works unchanged on the reduced example-robot-data human (another URDF, same names)."""
    from slipctl.multibody import load_erd_human

    erd = load_erd_human()
    rng = np.random.default_rng(12)
    ctrl = StanceController(erd, "right", clip_torques=False)
    for _ in range(5):
        q, v = random_state(erd.model, rng)
        cop = cop_under_foot(erd.model, q, "right", rng)
        ref = {"pos": q[:2], "vel": v[:2], "acc": rng.normal(0, 2.0, 2)}
        cmd = ctrl.compute(0.0, q, v, ref, {"right": {"cop": cop}}, rng.normal(0, 10.0, 3))
        tau_full = cmd.tau.copy()
        tau_full[erd.midfoot_v] += erd.midfoot_torque(q, v)
        vq = v.copy()
        vq[erd.idx_v("right_midfoot")] = 0.0
        a, _ = oracle_forward(erd.model, q, vq, tau_full, ["right_midfoot"], {"right": cop})
        np.testing.assert_allclose(a[:3], cmd.torso_acc_cmd, atol=1e-8)


@pytest.mark.parametrize("flat", [False, True])
def test_one_pass_stance_evaluation_equals_the_general_one(human, flat):
    """``evaluate_stance`` (one computeAllTerms pass, ω_y from the joint rates) and
    ``contact_at`` (the pin moved, no new pass) against ``evaluate`` (crba, rnea, FK, frame
    velocity; an independent sequence of Pinocchio calls)."""
    model = human.model
    rng = np.random.default_rng(11)
    cm, ref = ControlModel(human), ControlModel(human)
    for side in ("left", "right"):
        for _ in range(5):
            q, v = random_state(model, rng)
            cop = cop_under_foot(model, q, side, rng)
            fast = cm.evaluate_stance(q, v, side, cop, flat)
            slow = ref.evaluate(q, v, {side: cop}, flat=(side,) if flat else ())
            scale = 1.0 + np.abs(slow.M).max()
            assert np.abs(fast.M - slow.M).max() < 1e-12 * scale
            assert np.abs(fast.h - slow.h).max() < 1e-12 * (1.0 + np.abs(slow.h).max())
            assert fast.locked == slow.locked and np.array_equal(fast.keep, slow.keep)
            assert np.array_equal(fast.v, slow.v)
            for a, b in ((fast.contacts[0], slow.contacts[0]),):
                for name in ("jacobian", "drift", "velocity"):
                    x, y = getattr(a, name), getattr(b, name)
                    assert x.shape == y.shape
                    assert np.abs(x - y).max() < 1e-12 * (1.0 + np.abs(y).max()), name
            other = cop + np.array([0.03, -0.01])
            moved = cm.contact_at(other, flat)
            want = ref.evaluate(q, v, {side: other}, flat=(side,) if flat else ()).contacts[0]
            for name in ("jacobian", "drift", "velocity"):
                x, y = getattr(moved, name), getattr(want, name)
                assert np.abs(x - y).max() < 1e-12 * (1.0 + np.abs(y).max()), name


def test_reference_floats_validates_like_reference_arrays():
    from slipctl.control.stance import reference_floats

    good = {"pos": np.array([0.1, 1.0]), "vel": np.array([1.2, 0.0]), "acc": [0.5, -9.0]}
    assert reference_floats(good) == [0.1, 1.0, 1.2, 0.0, 0.5, -9.0]

    class Sample:
        pos = np.array([0.1, 1.0])
        vel = np.array([1.2, np.nan])
        acc = np.array([0.5, -9.0])

    with pytest.raises(ParameterError, match="reference.vel"):
        reference_floats(Sample())
    Sample.vel = np.array([1.2, 0.0, 0.0])
    with pytest.raises(ParameterError, match="reference.vel"):
        reference_floats(Sample())
    Sample.vel = np.array([1e308, 1e308])  # finite: the overflow of a quick sum must not raise
    with np.errstate(over="ignore"):
        assert reference_floats(Sample())[2:4] == [1e308, 1e308]


@pytest.mark.parametrize("foot_model", ["pin", "flat"])
def test_compiled_tick_equals_the_python_tick(human, foot_model):
    """The compiled tick (slipctl.control._stance_kernel) against the numpy/LAPACK tick at
    random states: both sides, swing torques / accelerations / none, both clip settings; the
    same status and every result field to 1e-9 relative, ``last_terms`` the same."""
    import copy

    from slipctl.control import _stance_kernel

    if _stance_kernel.load_kernel() is None:
        pytest.skip("no C compiler")
    rng = np.random.default_rng(12)
    seen = set()
    for side in ("left", "right"):
        for clip in (False, True):
            kw = dict(gains=TorsoGains.critically_damped(20.0), foot_model=foot_model)
            fast = StanceController(human, side, clip_torques=clip, **kw)
            slow = StanceController(human, side, clip_torques=clip, **kw)
            slow.use_kernel = False
            for i in range(18):
                q, v = random_state(human.model, rng)
                cop = cop_under_foot(human.model, q, side, rng)
                ref = {
                    "pos": q[:2] + rng.normal(0, 0.01, 2),
                    "vel": v[:2] + rng.normal(0, 0.05, 2),
                    "acc": rng.normal(0, 3.0, 2),
                }
                contacts = {side: {"cop": cop, "in_contact": True}}
                swing = (None, rng.normal(0, 20.0, 3), SwingCommand(acc=rng.normal(0, 5.0, 3)))[
                    i % 3
                ]
                a = fast.compute(0.0, q, v, ref, contacts, swing)
                b = slow.compute(0.0, q, v, ref, contacts, swing)
                assert a.status == b.status
                seen.add(a.status)
                for name in ("tau", "torso_acc_cmd", "torso_acc_pred", "acc_pred", "cop"):
                    x, y = getattr(a, name), getattr(b, name)
                    assert np.abs(x - y).max() <= 1e-9 * (1.0 + np.abs(y).max()), name
                y = b.contact_force_pred
                assert np.abs(a.contact_force_pred - y).max() <= 1e-9 * (1.0 + np.abs(y).max())
                for name in ("error", "feedback", "feedforward", "error_rate"):
                    np.testing.assert_allclose(
                        getattr(a.targets, name), getattr(b.targets, name), atol=1e-12
                    )
                ca, cb = fast.last_terms.contacts[0], slow.last_terms.contacts[0]
                assert ca.flat == cb.flat
                np.testing.assert_allclose(ca.cop, cb.cop, atol=1e-12)
                np.testing.assert_allclose(ca.jacobian, cb.jacobian, atol=1e-12)
                np.testing.assert_allclose(ca.drift, cb.drift, rtol=1e-9, atol=1e-9)
    assert {"ok", "torque_clipped"} <= seen
    if foot_model == "flat":
        assert "rolling" in seen
    # a copy builds its own kernel buffers (the original's point into the original's data)
    twin = copy.deepcopy(fast)
    q, v = random_state(human.model, rng)
    cop = cop_under_foot(human.model, q, "right", rng)
    ref = {"pos": q[:2], "vel": v[:2], "acc": np.zeros(2)}
    c = {"right": {"cop": cop}}
    np.testing.assert_array_equal(
        twin.compute(0, q, v, ref, c).tau, fast.compute(0, q, v, ref, c).tau
    )


def test_compiled_tick_follows_replaced_gains(human):
    """Gains and pitch reference replaced on a controller after its first (compiled) tick
    take effect as on the numpy path (the kernel copies them in: it must notice)."""
    rng = np.random.default_rng(13)
    q, v = random_state(human.model, rng)
    cop = cop_under_foot(human.model, q, "left", rng)
    ref = {"pos": q[:2] + 0.01, "vel": v[:2], "acc": np.zeros(2)}
    c = {"left": {"cop": cop}}
    fast, slow = (StanceController(human, "left", clip_torques=False) for _ in range(2))
    slow.use_kernel = False
    fast.compute(0.0, q, v, ref, c)
    for ctrl in (fast, slow):
        ctrl.gains = TorsoGains.critically_damped(15.0)
        ctrl.pitch_reference = 0.05
    a, b = fast.compute(0.0, q, v, ref, c), slow.compute(0.0, q, v, ref, c)
    np.testing.assert_allclose(a.torso_acc_cmd, b.torso_acc_cmd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-9, atol=1e-9)
