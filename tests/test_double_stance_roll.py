"""Double stance with feet rolling on one pad: the soft roll tasks of
:class:`~slipctl.control.double_stance.DoubleStanceController` and the experiment set-up of
:mod:`slipctl.commands.stance` (rolling initial rates, per-pad penetration, roll reference).

Expected values come from Pinocchio (frame accelerations / velocities at the controller's
predicted accelerations), from the contact law, or from finite differences, not from the code
under test.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from slipctl.commands import stance as st
from slipctl.control.double_stance import DoubleStanceController, _loaded_pads
from slipctl.errors import ParameterError
from slipctl.multibody import Simulator, load_human
from slipctl.multibody.ik import _flat_rear_foot_angle, pad_radii

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: A reachable start of the stored 1.2 m/s gait's double stance (45 % of the phase, trailing
#: foot on its metatarsal pad at 0.35 rad, leading foot on its heel at -0.2 rad).
POSTURE = (0.45, 0.35, -0.2)


@pytest.fixture(scope="module")
def setup():
    human = load_human()
    tr = st.slip_trajectory("millard2011_walk", use_planner=False, robot=human)
    win = st.phase_window(tr, "double")
    q, v, t0 = st.initial_state(human, tr, "double", win, posture=POSTURE)
    contacts = Simulator(human).contacts(q, v)
    return human, tr, win, q, v, t0, contacts


def _foot_pitch_acc(human, q, v, a, side):
    """Rear-foot pitch acceleration [rad/s²] at ``(q, v, a)`` (midfoot rates as the control
    model has them: locked)."""
    model = human.model
    data = model.createData()
    vc = v.copy()
    for s in ("left", "right"):
        vc[model.idx_vs[model.getJointId(f"{s}_midfoot")]] = 0.0
    pin.forwardKinematics(model, data, q, vc, a)
    fid = model.getFrameId(f"{side}_ankle")
    return float(pin.getFrameClassicalAcceleration(model, data, fid, LWA).angular[1])


def test_start_rolls_on_one_pad_per_foot(setup):
    human, _, _, q, _, _, contacts = setup
    assert _loaded_pads(contacts.left) == (False, True)  # trailing foot: heel off
    assert _loaded_pads(contacts.right) == (True, False)  # leading foot: toes up
    assert st._loaded_pad(human, q, "left") == "metatarsal"
    assert st._loaded_pad(human, q, "right") == "heel"


def test_initial_rates_roll_without_slip(setup):
    """Each loaded pad's bottom point is still (v_centre + ω × (0, 0, −R) = 0) and the torso
    moves with the SLIP."""
    human, tr, _, q, v, t0, _ = setup
    model = human.model
    data = model.createData()
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    radii = pad_radii(human)
    for side, pad in (("left", "metatarsal"), ("right", "heel")):
        vel = pin.getFrameVelocity(model, data, model.getFrameId(f"{side}_{pad}"), LWA)
        vx = vel.linear[0] - radii[pad] * vel.angular[1]
        assert abs(vx) < 1e-12 and abs(vel.linear[2]) < 1e-12
        assert abs(vel.angular[1]) > 1.0  # it rolls (the IK's rates held it at 0)
    s = tr.sample(t0)
    np.testing.assert_allclose(v[:3], [s.vel[0], s.vel[1], 0.0], atol=1e-12)


def test_penetration_carries_the_given_loads(setup):
    """A foot on one pad is pressed in so that pad alone carries the asked load (contact law
    at zero depth rate: the pad bottom points do not move vertically)."""
    human, tr, win, _, _, _, _ = setup
    loads = {"left": 300.0, "right": 500.0}
    q, v, _ = st.initial_state(human, tr, "double", win, loads=loads, posture=POSTURE)
    c = Simulator(human).contacts(q, v)
    assert c.left.normal_force == pytest.approx(300.0, rel=1e-6)
    assert c.right.normal_force == pytest.approx(500.0, rel=1e-6)


def test_roll_task_rows(setup):
    """The slack of each roll task is the control model's roll-acceleration error; the torso
    targets are met exactly with the roll tasks on; a heavier task weight trades torque for a
    smaller error."""
    human, tr, _, q, v, t0, contacts = setup
    gains = st.gains_preset("critical_20")
    free = DoubleStanceController(human, "min_effort", gains=gains)
    cmd0 = free.compute(t0, q, v, tr.sample(t0), contacts)
    alpha_free = {s: _foot_pitch_acc(human, q, v, cmd0.acc_pred, s) for s in ("left", "right")}
    # a feasible target near the unregulated solution (the feasible band is narrow)
    target = {s: alpha_free[s] + 10.0 for s in alpha_free}
    ref = {s: (0.0, 0.0, target[s]) for s in target}
    err = {}
    for weight in (1e-6, 1e-2):
        ctrl = DoubleStanceController(
            human, "min_effort", gains=gains, roll_gains=(0.0, 0.0), roll_weight=weight
        )
        cmd = ctrl.compute(t0, q, v, tr.sample(t0), contacts, foot_pitch_reference=ref)
        assert cmd.status == "ok" and cmd.qp.u.shape == (22,)
        np.testing.assert_allclose(cmd.torso_acc_pred, cmd.torso_acc_cmd, atol=1e-8)
        tau_act = cmd.tau[ctrl._act]
        assert np.all(np.abs(tau_act) <= ctrl.limits[ctrl._act] + 1e-9)
        err[weight] = []
        for i, side in enumerate(("left", "right")):
            alpha = _foot_pitch_acc(human, q, v, cmd.acc_pred, side)
            assert cmd.qp.u[20 + i] == pytest.approx(alpha - target[side], abs=1e-6)
            err[weight].append(abs(alpha - target[side]))
    assert max(err[1e-2]) < 0.01 * max(err[1e-6])
    assert max(err[1e-2]) < 0.05  # [rad/s²]


def test_roll_pd_and_hold(setup):
    """θ̈_des = θ̈_ref + k_p (θ_ref − θ) + k_d (θ̇_ref − θ̇); without a reference the pitch at
    the first rolling tick is held (θ̇_ref = θ̈_ref = 0)."""
    human, tr, _, q, v, t0, contacts = setup
    model = human.model
    data = model.createData()
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    theta, omega = {}, {}
    for side in ("left", "right"):
        fid = model.getFrameId(f"{side}_ankle")
        R = data.oMf[fid].rotation
        theta[side] = float(np.arctan2(R[0, 2], R[0, 0]))
        omega[side] = float(pin.getFrameVelocity(model, data, fid, LWA).angular[1])
    kp, kd = 100.0, 20.0
    gains = st.gains_preset("critical_20")
    ctrl = DoubleStanceController(human, "min_effort", gains=gains, roll_gains=(kp, kd))
    ref = {"left": (theta["left"] + 0.01, omega["left"] - 0.5, 3.0), "right": (0.0, 0.0, 0.0)}
    cmd = ctrl.compute(t0, q, v, tr.sample(t0), contacts, foot_pitch_reference=ref)
    des = {s: ref[s][2] + kp * (ref[s][0] - theta[s]) + kd * (ref[s][1] - omega[s]) for s in ref}
    for i, side in enumerate(("left", "right")):
        alpha = _foot_pitch_acc(human, q, v, cmd.acc_pred, side)
        assert cmd.qp.u[20 + i] == pytest.approx(alpha - des[side], abs=1e-6)
    hold = DoubleStanceController(human, "min_effort", gains=gains, roll_gains=(kp, kd))
    cmd = hold.compute(t0, q, v, tr.sample(t0), contacts)
    for i, side in enumerate(("left", "right")):
        alpha = _foot_pitch_acc(human, q, v, cmd.acc_pred, side)
        assert cmd.qp.u[20 + i] == pytest.approx(alpha + kd * omega[side], abs=1e-6)


def test_proportional_with_rolling_feet_uses_min_effort(setup):
    """3 torso + 2 roll + 3 sharing rows over-determine 6 torques: the min-effort QP runs."""
    human, tr, _, q, v, t0, contacts = setup
    gains = st.gains_preset("critical_20")
    kw = dict(gains=gains, roll_gains=(100.0, 20.0))
    prop = DoubleStanceController(human, "proportional", **kw).compute(
        t0, q, v, tr.sample(t0), contacts
    )
    eff = DoubleStanceController(human, "min_effort", **kw).compute(
        t0, q, v, tr.sample(t0), contacts
    )
    assert prop.status == "min_effort_fallback" and eff.status == "ok"
    np.testing.assert_allclose(prop.tau, eff.tau, rtol=0, atol=1e-9)


def test_without_roll_gains_the_reference_is_ignored(setup):
    human, tr, _, q, v, t0, contacts = setup
    gains = st.gains_preset("critical_20")
    a = DoubleStanceController(human, "min_effort", gains=gains)
    b = DoubleStanceController(human, "min_effort", gains=gains)
    ref = {"left": (0.3, 1.0, 50.0), "right": (0.0, 0.0, -50.0)}
    ta = a.compute(t0, q, v, tr.sample(t0), contacts).tau
    tb = b.compute(t0, q, v, tr.sample(t0), contacts, foot_pitch_reference=ref).tau
    assert np.array_equal(ta, tb)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(roll_gains=(-1.0, 20.0)), "roll_gains"),
        (dict(roll_gains=(1.0, float("nan"))), "roll_gains"),
        (dict(roll_gains=(1.0,)), "roll_gains"),
        (dict(roll_weight=0.0), "roll_weight"),
        (dict(contact_damping=-1.0), "contact_damping"),
        (dict(pad_load_threshold=-5.0), "pad_load_threshold"),
    ],
)
def test_bad_roll_options(setup, kwargs, name):
    human = setup[0]
    with pytest.raises(ParameterError, match=name):
        DoubleStanceController(human, "min_effort", **kwargs)


class _Sphere:
    def __init__(self, name, f):
        self.name, self.normal_force = name, f


class _Contact:
    def __init__(self, heel, meta):
        self.spheres = (_Sphere("left_heel", heel), _Sphere("left_metatarsal", meta))


@pytest.mark.parametrize(
    "heel, meta, threshold, expected",
    [
        (300.0, 20.0, 0.0, (True, True)),
        (300.0, 20.0, 100.0, (True, False)),  # the landing fore foot: not yet support
        (20.0, 300.0, 100.0, (False, True)),
        (300.0, 150.0, 100.0, (True, True)),
        (300.0, 0.0, 100.0, (True, False)),
        (0.0, 0.0, 100.0, (False, False)),
    ],
)
def test_pad_load_threshold(heel, meta, threshold, expected):
    assert _loaded_pads(_Contact(heel, meta), threshold) == expected


def test_quintic_landing_profile():
    T, x0, v0, x1 = 0.06, -0.2, 9.0, -0.01
    x, v, a = st._quintic_rest(x0, v0, x1, T, np.array([0.0, T, 2 * T]))
    np.testing.assert_allclose(x, [x0, x1, x1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, [v0, 0.0, 0.0], rtol=0, atol=1e-9)
    assert abs(a[0]) < 1e-9 and abs(a[1]) < 1e-6 and a[2] == 0.0
    s = np.linspace(0.0, T, 6001)
    x, v, a = st._quintic_rest(x0, v0, x1, T, s)
    h = s[1] - s[0]  # rate and acceleration are the derivatives (central differences)
    np.testing.assert_allclose(np.gradient(x, h)[1:-1], v[1:-1], atol=1e-5 * abs(v0))
    np.testing.assert_allclose(np.gradient(v, h)[1:-1], a[1:-1], atol=1e-3 * np.abs(a).max())
    # the landing duration factor is the longest without overshoot: monotone at 2.5, not at 3
    s = np.linspace(0.0, 1.0, 20001)
    assert np.all(st._quintic_rest(0.0, st.LANDING_TIME_FACTOR, 1.0, 1.0, s)[1] >= -1e-12)
    assert st._quintic_rest(0.0, 3.0, 1.0, 1.0, s)[0].max() > 1.01


def test_roll_reference(setup):
    """The trailing foot's reference is integrated kinematics (rate = d pitch / dt), its heel
    rises; the leading foot starts at its state and lands at rest before its fore foot would
    pass the flat sole."""
    human, tr, win, q, v, t0, _ = setup
    ref = st.roll_reference(human, tr, q, t0, win["t_end"])
    dt = ref.t[1] - ref.t[0]
    fd = np.diff(ref.pitch[:, 0]) / dt
    np.testing.assert_allclose(fd, ref.rate[:-1, 0], rtol=0, atol=2e-3 * np.abs(fd).max())
    assert ref.pitch[-1, 0] > ref.pitch[0, 0] + 0.1  # heel rises
    model = human.model
    data = model.createData()
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    fid = model.getFrameId("right_ankle")
    R = data.oMf[fid].rotation
    assert ref.pitch[0, 1] == pytest.approx(np.arctan2(R[0, 2], R[0, 0]), abs=1e-12)
    assert ref.rate[0, 1] == pytest.approx(
        pin.getFrameVelocity(model, data, fid, LWA).angular[1], abs=1e-12
    )
    assert np.all(np.diff(ref.pitch[:, 1]) >= -1e-12)  # toes come down monotonically
    flat = _flat_rear_foot_angle(model, data, q, "right", pad_radii(human))
    assert flat - 0.05 < ref.pitch[-1, 1] <= flat  # lands just before the flat sole
    assert ref.at(t0)["left"] == pytest.approx(
        (ref.pitch[0, 0], ref.rate[0, 0], ref.acc[0, 0]), abs=1e-15
    )
