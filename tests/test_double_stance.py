"""Double-stance controller (eqns 47-58) on the Pinocchio control model.

Oracles: ``pin.constraintDynamics`` on ``pin.buildReducedModel`` (both midfeet locked) with the
feet pinned (CONTACT_3D) or welded (CONTACT_6D); the torso's own Newton-Euler equations for
the net wrench (eqns 47-52); ``pin.rnea`` joint forces for the hip forces.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from slipctl.control.double_stance import DoubleStanceController
from slipctl.control.targets import TorsoGains
from slipctl.control.torque_sharing import build_torque_sharing
from slipctl.errors import ParameterError, SlipctlError
from slipctl.multibody import load_human
from slipctl.multibody.ik import FootPlacement, state_from_slip

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
GAINS = TorsoGains.critically_damped(10.0)
SIDES = ("left", "right")


@pytest.fixture(scope="module")
def human():
    return load_human()


def ds_states(human, rng, n, flat):
    """Reachable double-stance states on the IK: trailing (left) and leading (right) foot."""
    out = []
    while len(out) < n:
        com = np.array([rng.uniform(-0.05, 0.05), rng.uniform(1.15, 1.22)])
        vel = np.array([rng.uniform(0.8, 1.3), rng.uniform(-0.2, 0.2)])
        if flat:
            feet = [
                FootPlacement("left", com[0] - rng.uniform(0.25, 0.35)),
                FootPlacement("right", com[0] + rng.uniform(0.0, 0.1)),
            ]
        else:
            feet = [
                FootPlacement(
                    "left",
                    com[0] - rng.uniform(0.2, 0.3),
                    pad="metatarsal",
                    pitch=rng.uniform(0.2, 0.7),
                ),
                FootPlacement(
                    "right", com[0] + rng.uniform(0.15, 0.25), pitch=rng.uniform(-0.2, 0.0)
                ),
            ]
        try:
            out.append(
                state_from_slip(
                    human,
                    com,
                    vel,
                    feet,
                    pitch=rng.uniform(-0.01, 0.01),
                    pitch_rate=rng.uniform(-0.01, 0.01),
                )
            )
        except SlipctlError:
            continue
    return out


def oracle(human, q, v, tau, cops=None, weld=False):
    model = human.model
    ids = [model.getJointId(f"{s}_midfoot") for s in SIDES]
    red = pin.buildReducedModel(model, ids, q)
    rd = red.createData()
    keep = [i for i in range(model.nv) if i not in list(human.midfoot_v)]
    vq = v.copy()
    vq[human.midfoot_v] = 0.0
    qr, vr = q[keep], vq[keep]
    tau_full = tau.copy()
    tau_full[human.midfoot_v] += human.midfoot_torque(q, v)
    pin.framesForwardKinematics(red, rd, qr)
    cms = []
    for s in SIDES:
        jid = red.frames[red.getFrameId(f"{s}_ankle")].parentJoint
        if weld:
            c = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D, red, jid, pin.SE3.Identity(), LWA
            )
            c.joint2_placement = rd.oMi[jid].copy()
        else:
            p = np.array([cops[s][0], 0.0, cops[s][1]])
            c = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_3D, red, jid, pin.SE3(np.eye(3), rd.oMi[jid].actInv(p)), LWA
            )
            c.joint2_placement = pin.SE3(np.eye(3), p)
        cms.append(c)
    cds = [c.createData() for c in cms]
    pin.initConstraintDynamics(red, rd, cms, cds)
    a = pin.constraintDynamics(
        red, rd, qr, vr, tau_full[keep], cms, cds, pin.ProximalSettings(1e-14, 1e-8, 300)
    )
    full = np.zeros(model.nv)
    full[keep] = a
    return full


def check_net_wrench(human, q, cmd):
    """Eqns 47-52: the hip wrenches sum to what the torso needs for the commanded motion."""
    model = human.model
    inertia = model.inertias[model.getJointId("base_pitch")]
    m_t, I_t = inertia.mass, inertia.inertia[1, 1]
    g = model.gravity.linear[[0, 2]]
    F = cmd.hip_wrench["left"][:2] + cmd.hip_wrench["right"][:2]
    np.testing.assert_allclose(F, m_t * (cmd.torso_acc_cmd[:2] - g), atol=1e-7)  # eqns 47-48
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    r = data.oMf[model.getFrameId("left_hip")].translation - q[[0, 1, 1]] * [1, 0, 1]
    r = np.array([r[0], r[2]])
    torque = -(cmd.hip_wrench["left"][2] + cmd.hip_wrench["right"][2]) + r[1] * F[0] - r[0] * F[1]
    assert torque == pytest.approx(I_t * cmd.torso_acc_cmd[2], abs=1e-7)  # eqns 49, 52


def rnea_hip_forces(human, q, v, a, cmd):
    """Force each leg applies to the torso, from pin.rnea with the predicted ground forces."""
    model = human.model
    data = model.createData()
    vq = v.copy()
    vq[human.midfoot_v] = 0.0
    pin.framesForwardKinematics(model, data, q)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for s in SIDES:
        jid = model.getJointId(f"{s}_ankle")
        f = cmd.contact_force_pred[s]
        p = np.array([cmd.cop[s][0], 0.0, cmd.cop[s][1]])
        fw = pin.Force(np.array([f[0], 0.0, f[1]]), np.zeros(3))
        fext[jid] = data.oMi[jid].actInv(pin.SE3(np.eye(3), p).act(fw))
    pin.rnea(model, data, q, vq, a, fext)
    out = {}
    for s in SIDES:
        j = model.getJointId(f"{s}_hip")
        out[s] = -(data.oMi[j].rotation @ data.f[j].linear)[[0, 2]]
    return out


@pytest.mark.parametrize("foot_model", ["pin", "flat"])
@pytest.mark.parametrize("sharing", ["proportional", "min_effort"])
def test_targets_achieved_and_wrenches_sum(human, sharing, foot_model):
    rng = np.random.default_rng(20 + (sharing == "min_effort") + 2 * (foot_model == "flat"))
    ctrl = DoubleStanceController(human, sharing, gains=GAINS, foot_model=foot_model)
    n_ok = 0
    for res in ds_states(human, rng, 12, flat=foot_model == "flat"):
        q, v = res.q, res.v
        cops = {
            "left": res.pad_points[("left", "heel" if foot_model == "flat" else "metatarsal")],
            "right": res.pad_points[("right", "heel")],
        }
        ref = {"pos": q[:2] + rng.normal(0, 0.002, 2), "vel": v[:2], "acc": rng.normal(0, 1.0, 2)}
        fl, fr = rng.uniform(100.0, 700.0, 2)
        contacts = {
            "left": {"cop": cops["left"], "normal_force": fl},
            "right": {"cop": cops["right"], "normal_force": fr},
        }
        try:
            cmd = ctrl.compute(0.0, q, v, ref, contacts)
        except SlipctlError:
            continue  # infeasible with friction/limits at this random state
        n_ok += 1
        a = oracle(
            human,
            q,
            v,
            cmd.tau,
            cops=cmd.cop if foot_model == "pin" else None,
            weld=foot_model == "flat",
        )
        np.testing.assert_allclose(a[:3], cmd.torso_acc_cmd, atol=1e-8)
        np.testing.assert_allclose(cmd.torso_acc_pred, cmd.torso_acc_cmd, atol=1e-8)
        check_net_wrench(human, q, cmd)
        if foot_model == "pin":
            hip = rnea_hip_forces(human, q, v, cmd.acc_pred, cmd)
            for s in SIDES:
                np.testing.assert_allclose(cmd.hip_wrench[s][:2], hip[s], atol=1e-6)
        # inequalities of the QP hold
        for s in SIDES:
            assert cmd.contact_force_pred[s][1] >= -1e-6
            assert (
                abs(cmd.contact_force_pred[s][0])
                <= ctrl.friction * cmd.contact_force_pred[s][1] + 1e-6
            )
        assert np.all(np.abs(cmd.tau) <= human.effort_limit + 1e-6)
    assert n_ok >= 6


@pytest.mark.parametrize("foot_model", ["pin"])
def test_proportional_satisfies_eqns_53_55(human, foot_model):
    """With no inequality active (KKT path), eqns 53-55 with the '−' sign hold to 1e-9.

    (With flat feet the proportional rule's hip torques put a COP off its foot at most
    states, so a pad's unilateral row is active and the rows are relaxed; status says so.)
    """
    rng = np.random.default_rng(30 + (foot_model == "flat"))
    ctrl = DoubleStanceController(human, "proportional", gains=GAINS, foot_model=foot_model)
    checked = 0
    for res in ds_states(human, rng, 15, flat=foot_model == "flat"):
        q, v = res.q, res.v
        cops = {
            "left": res.pad_points[("left", "heel" if foot_model == "flat" else "metatarsal")],
            "right": res.pad_points[("right", "heel")],
        }
        ref = {"pos": q[:2], "vel": v[:2], "acc": rng.normal(0, 0.5, 2)}
        fl, fr = rng.uniform(150.0, 600.0, 2)
        contacts = {
            "left": {"cop": cops["left"], "normal_force": fl},
            "right": {"cop": cops["right"], "normal_force": fr},
        }
        try:
            cmd = ctrl.compute(0.0, q, v, ref, contacts)
        except SlipctlError:
            continue
        if cmd.qp.solver != "kkt" or cmd.status != "ok":
            continue
        checked += 1
        wl, wr = cmd.hip_wrench["left"], cmd.hip_wrench["right"]
        for k in range(3):  # eqn 53 (x), 54 (z), 55 (hip torque): u_l / f_l − u_r / f_r = 0
            assert wl[k] / fl - wr[k] / fr == pytest.approx(0.0, abs=1e-9)
        np.testing.assert_allclose(cmd.sharing_weights, [fl, fr])
    assert checked >= 3


def test_weight_transfer_bound_and_bad_input(human):
    rng = np.random.default_rng(40)
    ctrl = DoubleStanceController(human, "min_effort", gains=GAINS, foot_model="flat")
    res = ds_states(human, rng, 1, flat=True)[0]
    q, v = res.q, res.v
    ref = {"pos": q[:2], "vel": v[:2], "acc": np.zeros(2)}
    contacts = {"left": {"normal_force": 400.0}, "right": {"normal_force": 400.0}}
    free = ctrl.compute(0.0, q, v, ref, contacts)
    cap = 0.5 * free.contact_force_pred["left"][1]
    capped = ctrl.compute(0.0, q, v, ref, contacts, normal_force_max={"left": cap})
    assert capped.contact_force_pred["left"][1] <= cap + 1e-6
    np.testing.assert_allclose(capped.torso_acc_pred, capped.torso_acc_cmd, atol=1e-8)
    with pytest.raises(ParameterError, match="normal_force_max"):
        ctrl.compute(0.0, q, v, ref, contacts, normal_force_max={"left": -1.0})
    with pytest.raises(ParameterError, match="sharing"):
        DoubleStanceController(human, "equal")
    with pytest.raises(ParameterError, match="sharing_weights"):
        DoubleStanceController(human, "proportional").compute(
            0.0, q, v, ref, contacts, sharing_weights=[1.0]
        )


def test_subtree_com_drift_convention(human):
    """Pinocchio's subtree COM acceleration (data.acom[j], j > 0) is in joint j's LOCAL frame;
    the controller rotates it to the world. Checked against finite differences."""
    model = human.model
    data = model.createData()
    rng = np.random.default_rng(41)
    q = rng.uniform(-0.5, 0.5, model.nq)
    v = rng.normal(size=model.nv)
    j = model.getJointId("left_hip")

    def com(qq):
        pin.centerOfMass(model, data, qq, True)
        return data.oMi[j].act(data.com[j]).copy()

    h = 1e-4
    acc_fd = (com(q + h * v) - 2 * com(q) + com(q - h * v)) / h**2
    pin.centerOfMass(model, data, q, v, np.zeros(model.nv), True)
    np.testing.assert_allclose(data.oMi[j].rotation @ data.acom[j], acc_fd, atol=1e-5)


def test_second_biped_erd_human():
    from slipctl.multibody import load_erd_human

    erd = load_erd_human()
    rng = np.random.default_rng(42)
    ctrl = DoubleStanceController(erd, "min_effort", gains=GAINS, foot_model="pin")
    n = 0
    for res in ds_states(erd, rng, 8, flat=False):
        q, v = res.q, res.v
        cops = {
            "left": res.pad_points[("left", "metatarsal")],
            "right": res.pad_points[("right", "heel")],
        }
        ref = {"pos": q[:2], "vel": v[:2], "acc": rng.normal(0, 0.5, 2)}
        contacts = {s: {"cop": cops[s], "normal_force": 300.0} for s in SIDES}
        try:
            cmd = ctrl.compute(0.0, q, v, ref, contacts)
        except SlipctlError:
            continue
        n += 1
        a = oracle(erd, q, v, cmd.tau, cops=cmd.cop)
        np.testing.assert_allclose(a[:3], cmd.torso_acc_cmd, atol=1e-8)
        check_net_wrench(erd, q, cmd)
    assert n >= 4


@pytest.mark.parametrize("sharing", ["proportional", "min_effort"])
def test_flat_tick_paths_agree(human, sharing):
    """The flat-foot tick (one pass of Pinocchio calls, compiled QP kernel when available)
    equals the tick built from ControlModel.evaluate + build_equalities_flat + the numpy QP:
    torques and forces to 1e-9 relative, the same status; ``last_terms`` is evaluate's."""
    from slipctl.control.double_stance import SIDES as sides
    from slipctl.control.double_stance import _loaded_pads
    from slipctl.control.stance import contact_of

    rng = np.random.default_rng(50 + (sharing == "min_effort"))
    fast = DoubleStanceController(human, sharing, gains=GAINS, foot_model="flat")
    ref_ctrl = DoubleStanceController(human, sharing, gains=GAINS, foot_model="flat")
    n_ok = 0
    for res in ds_states(human, rng, 8, flat=True):
        q, v = res.q, res.v
        ref = {"pos": q[:2] + rng.normal(0, 0.002, 2), "vel": v[:2], "acc": rng.normal(0, 1, 2)}
        fl, fr = rng.uniform(100.0, 700.0, 2)
        contacts = {
            "left": {"cop": res.pad_points[("left", "heel")], "normal_force": fl},
            "right": {"cop": res.pad_points[("right", "heel")], "normal_force": fr},
        }
        try:
            cmd = fast.compute(0.0, q, v, ref, contacts)
        except SlipctlError:
            continue
        if cmd.status not in ("ok", "min_effort_fallback"):
            continue
        # the reference: the public building blocks, the numpy QP path
        pads = ref_ctrl.pad_points(q)
        cops, pinned, flat_sides = {}, {}, []
        for s in sides:
            lp = _loaded_pads(contact_of(contacts, s))
            lp = (True, True) if lp is None or not any(lp) else lp
            if all(lp):
                cops[s] = 0.5 * (pads[s][0] + pads[s][1])
                flat_sides.append(s)
            else:
                pinned[s] = 0 if lp[0] else 1
                cops[s] = pads[s][pinned[s]]
        terms = ref_ctrl.control_model.evaluate(q, v, cops, flat=tuple(flat_sides))
        A, b, B, a0 = ref_ctrl.build_equalities_flat(
            terms, pads, pinned, cmd.torso_acc_cmd, ref_ctrl.passive_torque(q, v)
        )
        qp = fast._qps(A.shape[0])[0 if cmd.status == "ok" else 2]
        slow = build_torque_sharing(
            fast.n_u,
            A.shape[0],
            sharing=qp.sharing,
            sharing_pairs=qp.pairs or ((0, 1),),
            n_contacts=4,
            bounded=qp.bounded,
            effort_weights=qp._W,
        )
        slow.use_kernel = False
        if qp._warm_set is not None:  # start where the kernel ended (the optimum's set)
            slow._warm_set = (qp._warm_set[0].copy(), qp._warm_set[1].copy())
        w = cmd.sharing_weights.tolist()
        lower, upper = fast._bounds_last[1]
        u = slow.solve(
            A,
            b,
            sharing_weights=[w] * 3,
            contact_map=fast._contact_map,
            mu=fast.friction,
            lower=lower,
            upper=upper,
        ).u
        scale = max(1.0, float(np.abs(u).max()))
        assert np.max(np.abs(cmd.qp.u - u)) <= 1e-9 * scale
        np.testing.assert_allclose(cmd.acc_pred, a0 + B @ u[:14], rtol=0, atol=1e-8)
        lt = fast.last_terms
        assert np.array_equal(lt.M, terms.M)
        for c1, c2 in zip(lt.contacts, terms.contacts, strict=True):
            np.testing.assert_array_equal(c1.jacobian, c2.jacobian)
        n_ok += 1
    assert n_ok >= 3


def test_flat_row_assembly_kernel_equals_numpy(human):
    """The compiled flat-foot tick's equality rows (``ds_tick``) equal the numpy tick's
    (``_tick_flat``): A, b and [B | a0] to 1e-12 relative, flat and one-pad (pinned) feet, with
    a passive torque on the kept coordinates; without a compiler only the numpy path exists
    and this test is skipped."""
    from slipctl.control import _double_stance_kernel as dsk
    from slipctl.control.stance import reference_floats

    if dsk.load("ds_tick") is None:
        pytest.skip("no C compiler")
    rng = np.random.default_rng(60)
    tau_known = np.zeros(human.model.nv)

    def passive(q, v):
        return tau_known

    kw = dict(gains=GAINS, foot_model="flat", passive_torque=passive)
    ck = DoubleStanceController(human, "proportional", **kw)
    cn = DoubleStanceController(human, "proportional", **kw)
    cn.use_kernel = False
    layouts = [
        {"left": (True, True), "right": (True, True)},
        {"left": (False, True), "right": (True, False)},
        {"left": (True, False), "right": (True, True)},
    ]
    n = 0
    for res in ds_states(human, rng, 4, flat=True):
        for loaded in layouts:
            ref = {
                "pos": res.q[:2] + rng.normal(0, 0.01, 2),
                "vel": res.v[:2],
                "acc": rng.normal(0, 1, 2),
            }
            tau_known[:] = rng.normal(0, 5, human.model.nv)
            fused = ck._fused_tick()
            out_k = ck._tick_fused(fused, res.q, res.v, reference_floats(ref), loaded)
            Ak, bk, Bk = (x.copy() for x in out_k[:3])
            acc = out_k[3].acc
            An, bn, Bn, _, _ = cn._tick_flat(res.q, res.v, loaded, acc, tau_known)
            for x, y in ((Ak, An), (bk, bn), (Bk, Bn)):
                assert x.shape == y.shape
                assert np.max(np.abs(x - y)) <= 1e-12 * max(1.0, float(np.abs(y).max()))
            n += 1
    assert n == 12


class _PadContact:
    """A measured foot contact with per-pad normal forces (the simulator's attributes)."""

    def __init__(self, heel: float, meta: float, cop):
        from types import SimpleNamespace

        self.spheres = (
            SimpleNamespace(name="x_heel", normal_force=heel),
            SimpleNamespace(name="x_metatarsal", normal_force=meta),
        )
        self.normal_force = heel + meta
        self.cop = np.asarray(cop, dtype=float)
        self.in_contact = self.normal_force > 0


def test_pads_loaded_matches_the_sphere_detail(human):
    """FootContact.pads_loaded (from the simulator's buffers) equals the answer read from
    the per-sphere detail, on feet loaded flat, on the heel only and on the toes only."""
    from slipctl.control.double_stance import _loaded_pads
    from slipctl.multibody import Simulator

    sim = Simulator(human)
    rng = np.random.default_rng(80)
    seen, n_threshold = set(), 0
    for res in ds_states(human, rng, 3, flat=False) + ds_states(human, rng, 3, flat=True):
        for dz in (0.0, -0.004, 0.004):
            q = res.q.copy()
            q[1] += dz
            c = sim.contacts(q, res.v)
            for side in ("left", "right"):
                foot = getattr(c, side)
                got = foot.pads_loaded()
                assert got == _loaded_pads(foot)
                seen.add(got)
                # the rule, written out from the spheres' forces [N]
                f_heel = [sp.normal_force for sp in foot.spheres if sp.name.endswith("heel")]
                f_meta = [sp.normal_force for sp in foot.spheres if sp.name.endswith("metatarsal")]
                want = (any(f > 0 for f in f_heel), any(f > 0 for f in f_meta))
                assert got == want
                if all(want):  # the lighter pad unloaded by a threshold just above its load
                    light = min(sum(f_heel), sum(f_meta))
                    assert foot.pads_loaded(0.5 * light) == want
                    heavier = (sum(f_heel) >= sum(f_meta), sum(f_meta) > sum(f_heel))
                    assert foot.pads_loaded(light + 1.0) == heavier
                    n_threshold += 1
    assert len(seen) >= 3 and n_threshold >= 3


#: The double-stance experiment's settings (slipctl.commands.stance): roll tasks for feet on
#: one pad, contact damping, a pad-load threshold.
EXPERIMENT = dict(
    roll_gains=(100.0, 20.0), roll_weight=1e-4, contact_damping=20.0, pad_load_threshold=100.0
)


@pytest.mark.parametrize(
    "sharing, options",
    [
        ("proportional", {}),
        ("min_effort", {}),
        ("min_effort", EXPERIMENT),
        ("proportional", EXPERIMENT),
    ],
)
def test_compiled_flat_tick_equals_numpy_tick(human, sharing, options):
    """The compiled flat-foot tick (ds_tick + ds_result, Pinocchio's data read in place)
    against the numpy/LAPACK tick of the same controller class: both feet flat, one foot
    rolling on its heel or metatarsal pad; the same status and QP path, torques, predicted
    accelerations, forces, COPs, hip wrenches and targets to 1e-9 relative, and the same
    ``last_terms``."""
    import copy

    from slipctl.control import _double_stance_kernel as dsk

    if dsk.load("ds_tick") is None:
        pytest.skip("no C compiler")
    rng = np.random.default_rng(70 + (sharing == "min_effort"))
    fast = DoubleStanceController(human, sharing, gains=GAINS, foot_model="flat", **options)
    slow = DoubleStanceController(human, sharing, gains=GAINS, foot_model="flat", **options)
    slow.use_kernel = False
    pads = [(300.0, 200.0), (0.0, 350.0), (420.0, 0.0), (60.0, 400.0)]
    n, statuses = 0, set()
    for res in ds_states(human, rng, 6, flat=True):
        q, v = res.q, res.v
        for lp, rp in ((0, 0), (1, 2), (2, 0), (0, 1), (3, 0)):
            ref = {
                "pos": q[:2] + rng.normal(0, 0.002, 2),
                "vel": v[:2] + rng.normal(0, 0.01, 2),
                "acc": rng.normal(0, 1, 2),
            }
            contacts = {
                "left": _PadContact(*pads[lp], res.pad_points[("left", "heel")]),
                "right": _PadContact(*pads[rp], res.pad_points[("right", "heel")]),
            }
            try:
                b = slow.compute(0.0, q, v, ref, contacts)
            except SlipctlError:
                with pytest.raises(SlipctlError):
                    fast.compute(0.0, q, v, ref, contacts)
                continue
            a = fast.compute(0.0, q, v, ref, contacts)
            good = (q, v, ref, contacts)
            assert a.status == b.status and a.qp.solver == b.qp.solver
            statuses.add(a.status)
            for name in ("tau", "torso_acc_cmd", "torso_acc_pred", "acc_pred"):
                x, y = getattr(a, name), getattr(b, name)
                assert np.abs(x - y).max() <= 1e-9 * (1.0 + np.abs(y).max()), name
            for name in ("contact_force_pred", "hip_wrench", "cop"):
                for s in ("left", "right"):
                    x, y = getattr(a, name)[s], getattr(b, name)[s]
                    assert np.abs(x - y).max() <= 1e-9 * (1.0 + np.abs(y).max()), (name, s)
            np.testing.assert_array_equal(a.sharing_weights, b.sharing_weights)
            for name in TorsoTargetsFields:
                np.testing.assert_allclose(
                    getattr(a.targets, name), getattr(b.targets, name), rtol=0, atol=1e-12
                )
            ta, tb = fast.last_terms, slow.last_terms
            assert [c.flat for c in ta.contacts] == [c.flat for c in tb.contacts]
            for c1, c2 in zip(ta.contacts, tb.contacts, strict=True):
                np.testing.assert_allclose(c1.cop, c2.cop, rtol=0, atol=1e-12)
                np.testing.assert_allclose(c1.jacobian, c2.jacobian, rtol=0, atol=1e-12)
            n += 1
    assert n >= 12 and ("ok" in statuses or (options and "min_effort_fallback" in statuses))
    # the rolling (one-pad) layouts ran through the kernel too
    assert sum(not all(lp) for key in fast._fused_layouts for lp in key) >= 2
    twin = copy.deepcopy(fast)  # builds its own kernel buffers on its own Pinocchio data
    x = twin.compute(0.0, *good).tau
    np.testing.assert_array_equal(x, fast.compute(0.0, *good).tau)


TorsoTargetsFields = ("acc", "feedforward", "feedback", "error", "error_rate")


def test_compiled_flat_tick_follows_replaced_gains(human):
    """Gains replaced after the first compiled tick take effect as on the numpy path."""
    rng = np.random.default_rng(90)
    res = ds_states(human, rng, 1, flat=True)[0]
    q, v = res.q, res.v
    ref = {"pos": q[:2] + 0.002, "vel": v[:2], "acc": np.zeros(2)}
    contacts = {
        "left": {"cop": res.pad_points[("left", "heel")], "normal_force": 400.0},
        "right": {"cop": res.pad_points[("right", "heel")], "normal_force": 400.0},
    }
    fast, slow = (
        DoubleStanceController(human, "min_effort", gains=GAINS, foot_model="flat")
        for _ in range(2)
    )
    slow.use_kernel = False
    fast.compute(0.0, q, v, ref, contacts)
    for ctrl in (fast, slow):
        ctrl.gains = TorsoGains.critically_damped(25.0)
        ctrl.pitch_reference = -0.03
    a, b = fast.compute(0.0, q, v, ref, contacts), slow.compute(0.0, q, v, ref, contacts)
    np.testing.assert_allclose(a.torso_acc_cmd, b.torso_acc_cmd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-9, atol=1e-9)
