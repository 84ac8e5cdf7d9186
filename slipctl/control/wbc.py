"""Whole-body inverse-dynamics QP (task-space inverse dynamics, after TSID) for the planar human.

This is the ``"smooth"`` walking controller's core. Each tick solves one proxsuite QP in

.. math::

    x = (a, f), \\quad a \\in \\mathbb{R}^{n_v},\\; f = (f_{x,1}, f_{z,1}, \\dots)

(``m`` active contact points among the heel and metatarsal spheres of the two feet):

* equalities: the unactuated rows of the dynamics ``M a + h = Sᵀτ + J_cᵀ f`` — the floating
  base (3 rows, no torque) and the two passive midfoot joints (torque = their known
  spring-damper torque) — and, per active contact point, the rolling-contact acceleration
  ``J_c a + J̇_c v = −K_d J_c v − K_p (z − z_ref)`` (small stabilising gains);
* inequalities: unilateral ``0 ≤ f_z ≤ f_z,max`` (the upper bound ramps the weight transfer),
  the friction cone ``|f_x| ≤ μ f_z`` (two rows), the actuated torques
  ``τ = M_S a + h_S − J_{c,S}ᵀ f`` within the URDF efforts, and optionally a torque-rate bound
  ``|τ − τ_prev| ≤ τ̇_max Δt``;
* cost: weighted squared task residuals — torso ``(x, z, pitch)`` acceleration = the SLIP
  target (eqns 32–37, highest weight), foot tasks (heel point and rear-foot pitch of the swing
  foot), a posture regulariser, small force and torque regularisers.

Because the torques are affine in ``x`` they are not unknowns: ``τ`` is recovered from the
actuated dynamics rows after the solve, so the result satisfies the full-model dynamics with
the QP's contact forces exactly (to the QP tolerance).

The contact force of a sphere acts at its lowest point (on the ground when touching); the
Jacobian of that body point is ``J_x − R J_ωy`` (x row) and ``J_z`` (z row), and holding it
still is rolling without slipping, so a landing heel can roll onto the fore foot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .._validate import require_array, require_positive
from ..errors import NoSolutionFound, ParameterError
from ._wbc_kernel import WbcKernel as _WbcKernel
from ._wbc_kernel import load_kernel as _load_wbc_kernel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Stand-in for an absent bound (forces [N] / torques [N·m] never come near it).
_BIG = 1e6


@dataclass(frozen=True)
class WbcWeights:
    """Cost weights (dimensionless multipliers of squared accelerations / forces / torques).

    Attributes:
        torso: Torso (x, z, pitch) acceleration task.
        foot: Foot tasks (swing heel point, foot pitch).
        posture: Actuated-joint posture regulariser.
        force: Contact-force regulariser [per N²].
        force_tracking: Pull of each point's force towards its measured force [per N²]: with
            compliant contact the forces are a function of the state, so the QP should pick,
            among the forces that meet its tasks, those nearest to what the ground gives
            (this fixes the otherwise arbitrary heel/metatarsal split and internal force).
        torque: Actuated-torque regulariser [per (N·m)²].
        accel: Tiny regulariser on every acceleration (keeps the Hessian definite).
    """

    torso: float = 1e5
    foot: float = 1e2
    posture: float = 1e-1
    force: float = 1e-6
    torque: float = 1e-5
    accel: float = 1e-6
    force_tracking: float = 0.0
    share: float = 1e-3
    limit: float = 1e2

    def __post_init__(self) -> None:
        for k in (
            "torso",
            "foot",
            "posture",
            "force",
            "torque",
            "accel",
            "force_tracking",
            "share",
        ):
            require_positive(k, getattr(self, k), allow_zero=k != "accel")


@dataclass(frozen=True)
class WbcParameters:
    """Whole-body controller settings.

    Attributes:
        weights: Cost weights.
        friction: Coulomb friction coefficient assumed by the QP [-] (below the simulator's,
            for margin).
        contact_kd: Damping of the contact-point acceleration constraint [1/s].
        contact_kp: Stiffness of the contact-point position feedback to its anchor [1/s²].
        torque_limit_scale: Fraction of the URDF effort limits allowed [-], in (0, 1].
        torque_rate_limit: ``|τ̇|`` bound [N·m/s] per actuated joint; ``None`` for none.
        eps_abs: proxsuite absolute tolerance.
        max_iter: proxsuite iteration bound (outer and inner).
        limit_kp, limit_kd: Joint position limits as acceleration bounds
            ``a >= K_p (q_min + margin − q) − K_d v`` (and the mirror image) [1/s², 1/s].
        limit_margin: Margin inside the URDF position limits [rad].
        lock_midfoot: Control model with the midfoot joints locked (rigid two-part foot,
            like the paper's control model) instead of passive spring-dampers. The rigid
            model does not let the QP tie the heel/metatarsal load split to the current
            midfoot spring torque, a coupling that drifts on compliant ground.
    """

    weights: WbcWeights = field(default_factory=WbcWeights)
    friction: float = 0.7
    contact_kd: float = 20.0
    contact_kp: float = 0.0
    torque_limit_scale: float = 1.0
    torque_rate_limit: float | None = None
    eps_abs: float = 1e-7
    max_iter: int = 60
    lock_midfoot: bool = True
    limit_kp: float = 400.0
    limit_kd: float = 40.0
    limit_margin: float = 0.02

    def __post_init__(self) -> None:
        require_positive("friction", self.friction)
        require_positive("contact_kd", self.contact_kd, "1/s", allow_zero=True)
        require_positive("contact_kp", self.contact_kp, "1/s^2", allow_zero=True)
        s = require_positive("torque_limit_scale", self.torque_limit_scale)
        if s > 1.0:
            raise ParameterError("torque_limit_scale", s, "in (0, 1]")
        if self.torque_rate_limit is not None:
            require_positive("torque_rate_limit", self.torque_rate_limit, "N·m/s")


class ContactPoint(NamedTuple):
    """An active (loaded or loading) contact point for this tick.

    Attributes:
        name: Sphere frame name, e.g. ``"left_heel"``.
        fz_max: Upper bound of its normal force [N] (``inf``: none; ramps to 0 to unload).
        anchor: Sphere-centre position ``(x, z)`` the ``contact_kp`` term holds [m] (None:
            no position feedback; a component may be NaN to skip it).
        f_meas: Measured (simulated) force on the sphere ``(f_x, f_z)`` [N] (None: unknown).
        tangential: True: a 2-D force and the rolling x row; False: normal force and the
            height row only (the second pad of a flat foot whose first pad already fixes
            the foot's horizontal motion — the foot's wrench is then (Σf_x, Σf_z, moment)).
    """

    name: str
    fz_max: float = float("inf")
    anchor: np.ndarray | None = None
    f_meas: np.ndarray | None = None
    tangential: bool = True


class PointTask(NamedTuple):
    """World (x, z) trajectory of a frame point: acceleration command
    ``acc + kp (pos − p) + kd (vel − ṗ)``.

    Attributes:
        frame: Frame name. pos, vel, acc: (2,) reference [m, m/s, m/s²].
        kp: [1/s²]. kd: [1/s]. weight: multiplies ``WbcWeights.foot``.
    """

    frame: str
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    kp: float
    kd: float
    weight: float = 1.0


class AngleTask(NamedTuple):
    """Absolute angle of a segment (pitch + the sum of the joint angles above it).

    Attributes:
        joints: ``v`` indices whose sum (with the base pitch) is the segment angle.
        pos, vel, acc: Reference [rad, rad/s, rad/s²]. kp [1/s²], kd [1/s], weight.
    """

    joints: tuple[int, ...]
    pos: float
    vel: float
    acc: float
    kp: float
    kd: float
    weight: float = 1.0


class JointTask(NamedTuple):
    """Joint-space trajectory of some joints: acceleration ``acc + kp (pos − q) + kd (vel − v)``.

    Attributes:
        joints: ``v`` indices. pos, vel, acc: (k,) reference [rad, rad/s, rad/s²].
        kp [1/s²], kd [1/s], weight (multiplies ``WbcWeights.foot``).
    """

    joints: tuple[int, ...]
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    kp: float
    kd: float
    weight: float = 1.0


class WbcReference(NamedTuple):
    """What the controller is asked this tick.

    Attributes:
        torso_acc: Commanded torso (x, z, pitch) acceleration (eqns 32–34, the SLIP target
            with its PD terms) [m/s², m/s², rad/s²].
        contacts: Active contact points (their constraints and force bounds).
        point_tasks: Foot point tasks (e.g. the swing heel).
        angle_tasks: Segment angle tasks (e.g. the swing foot pitch, a landing foot rolling
            flat).
        posture: (nv,) posture reference [rad] (only actuated entries used).
        posture_kp: [1/s²]. posture_kd: [1/s].
        load_share: ``(side_a, side_b, w_a, w_b)`` entries: cost
            ``weights.share · (w_b Σf_z,a − w_a Σf_z,b)² / (w_a + w_b)²`` — share the vertical
            load between two feet in proportion to ``w`` (e.g. the SLIP's leg forces; the
            linear form of the paper's proportional sharing, eqns 31 / 53–55).
        joint_tasks: Joint-space tasks (e.g. the swing leg).
    """

    torso_acc: np.ndarray
    contacts: tuple[ContactPoint, ...]
    point_tasks: tuple[PointTask, ...] = ()
    angle_tasks: tuple[AngleTask, ...] = ()
    posture: np.ndarray | None = None
    posture_kp: float = 25.0
    posture_kd: float = 10.0
    load_share: tuple[tuple[str, str, float, float], ...] = ()
    joint_tasks: tuple[JointTask, ...] = ()


class WbcCommand(NamedTuple):
    """The QP's answer.

    Attributes:
        tau: (nv,) joint torques [N·m] (0 on the base and the passive midfoot joints).
        accel: (nv,) joint accelerations the control model predicts [m/s², rad/s²].
        torso_acc_pred: (3,) predicted torso acceleration [m/s², m/s², rad/s²].
        contact_forces: point name -> (fx, fz) [N] the model expects.
        status: proxsuite status name. iterations: proxsuite iterations.
        torso_residual: ``|a_torso − torso_acc|`` [m/s², mixed] (how far the torso task is
            from being met).
    """

    tau: np.ndarray
    accel: np.ndarray
    torso_acc_pred: np.ndarray
    contact_forces: dict[str, np.ndarray]
    status: str
    iterations: int
    torso_residual: float


class WholeBodyController:
    """Task-space inverse-dynamics QP on the full planar human (module docstring).

    Args:
        human: A :class:`slipctl.multibody.HumanModel` (model, frames, efforts, midfoot
            spring-damper, contact spheres).
        params: Settings.
    """

    def __init__(self, human, params: WbcParameters | None = None):
        self.human = human
        self.params = params or WbcParameters()
        self.model = human.model
        self.data = self.model.createData()
        nv = self.model.nv
        self.nv = nv
        self._act = np.asarray(human.actuated_v, dtype=int)
        self._mf = np.asarray(human.midfoot_v, dtype=int)
        self._unact = np.r_[0, 1, 2, self._mf].astype(int)
        self._tau_max = (
            np.asarray(human.effort_limit, dtype=float)[self._act] * self.params.torque_limit_scale
        )
        self._radius = {c.name: float(c.radius) for c in human.contact_spheres}
        self._fid = {c.name: int(c.frame_id) for c in human.contact_spheres}
        self._qp_cache: dict[tuple, object] = {}
        self._qp_ready: set[tuple] = set()
        self._layouts: dict[tuple, _QpLayout] = {}
        self._tau_prev: np.ndarray | None = None
        # Lower triangle of the (nv, nv) inertia matrix, as flat indices into M and into Mᵀ
        # (crba / computeAllTerms fill the upper triangle only).
        lo_i, lo_j = np.tril_indices(nv, -1)
        self._tril_flat = lo_i * nv + lo_j
        self._triu_flat = lo_j * nv + lo_i
        self._mf_k = float(human.midfoot_stiffness)
        self._mf_d = float(human.midfoot_damping)
        self._mf_q0 = float(human.midfoot_rest_angle)
        margin = self.params.limit_margin
        self._q_lo = np.asarray(human.q_min, dtype=float)[self._act] + margin
        self._q_hi = np.asarray(human.q_max, dtype=float)[self._act] - margin
        # Unactuated rows of the dynamics kept as equalities (module docstring).
        self._un = self._unact if not self.params.lock_midfoot else self._unact[:3]
        self._neg_tau_max = -self._tau_max
        self._neg_tau_max_list = self._neg_tau_max.tolist()
        self._tau_max_list = self._tau_max.tolist()
        self._act_list = self._act.tolist()
        self._q_lo_list = self._q_lo.tolist()
        self._q_hi_list = self._q_hi.tolist()
        self._task_idx: dict[tuple[int, ...], tuple[np.ndarray, tuple]] = {}
        self._diag_cache: dict[tuple, np.ndarray] = {}
        self._proxqp = None
        #: Use the compiled QP assembly (:mod:`slipctl.control._wbc_kernel`) when it can be
        #: loaded; set False to force the numpy path.
        self.use_kernel = True
        self._kern: _WbcKernel | None = None

    def __getstate__(self) -> dict:
        """Copies and pickles leave the compiled assembly behind (raw pointers into this
        controller's buffers and Pinocchio data); the copy builds its own."""
        state = self.__dict__.copy()
        state["_kern"] = None
        state["_layouts"] = {}
        return state

    def reset(self) -> None:
        """Forget the previous torque (rate limit) and warm starts."""
        self._tau_prev = None
        self._qp_cache.clear()
        self._qp_ready.clear()

    def frame_id(self, name: str) -> int:
        fid = self._fid.get(name)
        if fid is None:
            fid = self.human.frame_id(name)
            self._fid[name] = fid
        return fid

    def _proxqp_module(self):
        if self._proxqp is None:
            from .._proxsuite import proxqp as _proxqp

            self._proxqp = _proxqp()
            out = self._proxqp.QPSolverOutput
            self._status_ok = (out.PROXQP_SOLVED, out.PROXQP_MAX_ITER_REACHED)
        return self._proxqp

    def _qp(self, key: tuple, n: int, n_eq: int, n_in: int):
        proxqp = self._proxqp_module()
        qp = self._qp_cache.get(key)
        if qp is None:
            qp = proxqp.dense.QP(n, n_eq, n_in)
            qp.settings.eps_abs = self.params.eps_abs
            qp.settings.eps_rel = getattr(self, "_eps_rel", 0.0)
            qp.settings.max_iter = self.params.max_iter
            qp.settings.max_iter_in = self.params.max_iter
            qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.settings.verbose = False
            self._qp_cache[key] = qp
        return qp

    def _layout(self, key: tuple, contacts: tuple[ContactPoint, ...]) -> _QpLayout:
        lay = self._layouts.get(key)
        if lay is None:
            lay = self._layouts[key] = _QpLayout(self, contacts)
        return lay

    def _joint_index(self, joints: tuple[int, ...]) -> tuple[np.ndarray, tuple]:
        """``(idx, np.ix_(idx, idx))`` of a task's joint tuple (cached)."""
        hit = self._task_idx.get(joints)
        if hit is None:
            idx = np.asarray(joints, dtype=int)
            hit = self._task_idx[joints] = (idx, np.ix_(idx, idx))
        return hit

    def compute(
        self, q: np.ndarray, v: np.ndarray, ref: WbcReference, dt: float = 1e-3
    ) -> WbcCommand:
        """Solve the QP at state ``(q, v)``.

        One Pinocchio pass (``computeAllTerms``: ``M``, ``h``, joint Jacobians and the
        kinematics with ``a = 0``, whose frame accelerations are the drifts ``J̇ v``), then the
        QP of this contact set is filled into buffers built once per contact set and solved
        by its proxsuite object (warm-started from its previous result).

        Args:
            q: (nq,) configuration [m, rad]. v: (nv,) velocity [m/s, rad/s].
            ref: Tasks, contacts and bounds.
            dt: Control period [s] (for the torque-rate bound).

        Returns:
            :class:`WbcCommand`.

        Raises:
            NoSolutionFound: The QP failed (status not solved) or returned non-finite values.
        """
        model, data, nv = self.model, self.data, self.nv
        # M (upper triangle), nle, joint Jacobians, placements, and the joint accelerations
        # with a = 0 (so the classical frame accelerations below are the drifts J̇v).
        pin.computeAllTerms(model, data, q, v)
        contacts = ref.contacts
        key = tuple([(c.name, c.tangential) for c in contacts])
        lay = self._layout(key, contacts)
        n = lay.n
        act = self._act
        torso_acc = np.asarray(ref.torso_acc, dtype=float)
        simple = not (
            ref.point_tasks or ref.angle_tasks or not _simple_joint_tasks(ref.joint_tasks)
        )
        kern = self._kernel() if simple and self.use_kernel else None
        if kern is not None:
            T, t0 = self._assemble_kernel(kern, q, v, ref, key, lay, torso_acc, dt)
        else:
            T, t0 = self._assemble_numpy(q, v, ref, key, lay, torso_acc, dt)
        self._force_terms(ref, lay)
        C, lo, hi = lay.C, lay.lo, lay.hi
        H, g, A, b = lay.H, lay.g, lay.A, lay.b
        na = len(act)
        # (one slack per limit row, a_j + s_j within the bounds, w_limit s_j² in the cost,
        # so a limit never makes the QP infeasible against the contacts: fixed entries)
        # --- solve --------------------------------------------------------------------------
        n_in, n_lim = lay.n_in, na
        x, status, iters = self._solve(key, H, g, A, b, C, lo, hi)
        relaxed = False
        if x is None:  # drop the joint-limit rows, once
            keep = slice(0, n_in - n_lim)
            x, status, iters = self._solve(
                key + ("nolim",), H, g, A, b, C[keep], lo[keep], hi[keep]
            )
            relaxed = True
        if x is None:
            # The torque limits can be infeasible against the contacts: solve without the
            # torque rows too, then clip the torques to the limits (status "..._RELAXED").
            keep = slice(na, n_in - n_lim)
            x, status, iters = self._solve(
                key + ("relaxed",), H, g, A, b, C[keep], lo[keep], hi[keep]
            )
        if x is None:
            raise NoSolutionFound(
                "whole-body QP failed",
                problem=dict(
                    H=H.copy(),
                    g=g.copy(),
                    A=A.copy(),
                    b=b.copy(),
                    C=C.copy(),
                    l=lo.copy(),
                    u=hi.copy(),
                ),
                status=str(status),
            )
        x = x[:n]
        a = x[:nv]
        tau_act = T @ x + t0
        if relaxed:
            tau_act = np.clip(tau_act, -self._tau_max, self._tau_max)
        tau = np.zeros(nv)
        tau[act] = tau_act
        self._tau_prev = tau_act
        xl = x.tolist()
        forces = {}
        for k, c in enumerate(contacts):
            ix = lay.ix_of[k]
            forces[c.name] = np.array((xl[nv + ix] if ix >= 0 else 0.0, xl[nv + lay.iz_of[k]]))
        name = _status_name(status) + ("_RELAXED" if relaxed else "")
        da = a[:3] - torso_acc
        return WbcCommand(
            tau,
            a.copy(),
            a[:3].copy(),
            forces,
            name,
            iters,
            math.sqrt(da.dot(da)),
        )

    def _kernel(self) -> _WbcKernel | None:
        """The compiled assembly (``None`` without a compiler: the numpy path runs)."""
        kern = self._kern
        if kern is None or kern.params is not self.params:  # (params replaced: rebuild)
            fn = _load_wbc_kernel()
            if fn is None:
                self.use_kernel = False
                return None
            try:
                kern = _WbcKernel(fn, self)
            except ValueError:  # Pinocchio's data not exposed as views: the numpy path
                self.use_kernel = False
                return None
            self._kern = kern
            for lay in self._layouts.values():
                lay.k_ctx = None  # their address tables point at the old kernel's inputs
        return kern

    def _assemble_kernel(self, kern, q, v, ref, key, lay, torso_acc, dt):
        """:meth:`_assemble_numpy` through the compiled kernel (diagonal task costs only)."""
        model, data, p = self.model, self.data, self.params
        w = p.weights
        contacts = ref.contacts
        if len(contacts) > kern.max_contacts:
            return self._assemble_numpy(q, v, ref, key, lay, torso_acc, dt)
        ctx = lay.k_ctx
        if ctx is None:
            ctx = lay.k_ctx = kern.layout_ctx(lay)
        kern.q[:] = q
        kern.v[:] = v
        kern.tacc[:] = torso_acc[:3]
        kp_c = p.contact_kp
        J6b, cacc, cpos, cinfo = kern.J6, kern.cacc, kern.cpos, kern.cinfo
        for k, c in enumerate(contacts):
            fid = lay.fids[k]
            J6b[k] = pin.getFrameJacobian(model, data, fid, _LWA)
            a_lin = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).linear
            cacc[k] = a_lin[0], a_lin[2]
            anchor = c.anchor
            if kp_c > 0 and anchor is not None:
                pos = data.oMf[fid].translation
                cpos[k] = pos[0], pos[2]
                cinfo[k] = anchor[0], anchor[1], c.fz_max, 1.0
            else:
                cinfo[k, 2:] = c.fz_max, 0.0
        posture = ref.posture is not None
        dkey = (key, posture, tuple([(tuple(t.joints), t.weight) for t in ref.joint_tasks]))
        diag = self._diag_cache.get(dkey)
        if diag is None:
            diag = self._diag_cache[dkey] = self._cost_diagonal(lay, ref.joint_tasks, posture)
        kern.diag[: lay.n] = diag
        rows = _joint_task_entries(ref.joint_tasks, w.foot)
        if len(rows) > len(kern.jt):
            return self._assemble_numpy(q, v, ref, key, lay, torso_acc, dt)
        if rows:
            kern.jt[: len(rows)] = rows
        it = kern.itab
        it[5], it[6] = int(posture), len(rows)
        if posture:
            kern.posture[:] = ref.posture
            kern.dtab[5], kern.dtab[6] = ref.posture_kp, ref.posture_kd
        rate = p.torque_rate_limit is not None and self._tau_prev is not None
        it[7] = int(rate)
        if rate:
            kern.tprev[:] = self._tau_prev
            kern.dtab[13] = p.torque_rate_limit * dt
        kern.fn(ctx[1])
        return lay.T, lay.k_t0

    def _assemble_numpy(self, q, v, ref, key, lay, torso_acc, dt) -> tuple[np.ndarray, np.ndarray]:
        """The QP's state-dependent entries in numpy (after ``computeAllTerms``), except the
        force-tracking and load-sharing cost terms (:meth:`_force_terms`); ``(T, t0)`` of
        ``τ = T x + t0`` on the actuated joints."""
        model, data, nv, p = self.model, self.data, self.nv, self.params
        w = p.weights
        M = data.M.copy()
        Mf = M.reshape(-1)
        Mf[self._tril_flat] = Mf[self._triu_flat]
        h = data.nle.copy()

        contacts = ref.contacts
        n = lay.n
        act = self._act
        # --- contact rows (written straight into the equality block A[r_contact:, :nv]) --------
        Jc = lay.Jc
        neg_kd, kp_c = -p.contact_kd, p.contact_kp
        drift_c: list[float] = []
        rhs_c: list[float] = []
        r = 0
        for k, c in enumerate(contacts):
            fid = lay.fids[k]
            J6 = pin.getFrameJacobian(model, data, fid, _LWA)
            dx, _, dz = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).linear.tolist()
            vel6 = J6 @ v
            anchored = kp_c > 0 and c.anchor is not None
            pos = data.oMf[fid].translation if anchored else None
            if c.tangential:
                Jx = Jc[r]  # body point at the sphere bottom: rolling, J_x − R J_ωy
                np.subtract(J6[0], lay.radii[k] * J6[4], out=Jx)
                drift_c.append(dx)
                rhs = neg_kd * float(Jx @ v)
                if anchored and c.anchor[0] == c.anchor[0]:
                    rhs -= kp_c * (pos[0] - c.anchor[0])
                rhs_c.append(rhs)
                r += 1
            Jc[r] = J6[2]
            drift_c.append(dz)
            rhs = neg_kd * float(vel6[2])
            if anchored and c.anchor[1] == c.anchor[1]:
                rhs -= kp_c * (pos[2] - c.anchor[1])
            rhs_c.append(rhs)
            r += 1
        # torque rows: tau = T x + t0 on the actuated joints
        T = lay.T
        np.take(M, act, axis=0, out=T[:, :nv])
        np.negative(Jc[:, act].T, out=T[:, nv:])
        t0 = h[act]
        # --- cost (each entry receives its terms in the same order on both paths) ----------
        ql, vl = q.tolist(), v.tolist()
        H, g = lay.H, lay.g
        TT = T.T @ T
        Tt0 = T.T @ t0
        if ref.point_tasks or ref.angle_tasks or not _simple_joint_tasks(ref.joint_tasks):
            self._cost_general(q, v, ref, lay, torso_acc, TT, Tt0)
        else:
            # Only diagonal terms before the torque regulariser: summed per entry in order
            # (they depend on the weights and the task layout only: cached), then one
            # addition each (x + y = y + x exactly).
            posture = ref.posture is not None
            dkey = (key, posture, tuple([(tuple(t.joints), t.weight) for t in ref.joint_tasks]))
            diag = self._diag_cache.get(dkey)
            if diag is None:
                diag = self._diag_cache[dkey] = self._cost_diagonal(lay, ref.joint_tasks, posture)
            wt = w.torso
            gl = [0.0] * n
            for i, a_t in enumerate(torso_acc[:3].tolist()):
                gl[i] -= wt * a_t
            for j, ww, kp, kd, a_r, p_r, v_r in _joint_task_entries(ref.joint_tasks, w.foot):
                gl[j] -= ww * (a_r + kp * (p_r - ql[j]) + kd * (v_r - vl[j]))
            if posture:
                pl = np.asarray(ref.posture).tolist()
                kp, kd, wp = ref.posture_kp, ref.posture_kd, w.posture
                for j in self._act_list:
                    gl[j] -= wp * (kp * (pl[j] - ql[j]) - kd * vl[j])
            np.multiply(TT, w.torque, out=H[:n, :n])
            lay.H_flat[lay.diag_flat[:n]] += diag
            g[:n] = gl
            g[:n] += w.torque * Tt0
        # --- equalities ---------------------------------------------------------------------
        # Floating-base rows of M a + h = Sᵀτ + J_cᵀ f (no torque there); the midfoot either
        # locked (a = 0: the rigid-foot control model) or passive (its spring-damper torque).
        nun = lay.n_un
        A, b = lay.A, lay.b
        if p.lock_midfoot:  # the rows are the base's, 0..2
            A[:nun, :nv] = M[:nun]
            np.negative(Jc[:, :nun].T, out=A[:nun, nv:n])
            np.subtract(0.0, h[:nun], out=b[:nun])
        else:
            un, mf = self._un, self._mf
            A[:nun, :nv] = M[un]
            np.negative(Jc[:, un].T, out=A[:nun, nv:n])
            tau_pass = np.zeros(nun)
            tau_pass[3:] = -self._mf_k * (q[mf] - self._mf_q0) - self._mf_d * v[mf]
            b[:nun] = tau_pass - h[un]
        b[lay.r_contact :] = [rc - dc for rc, dc in zip(rhs_c, drift_c, strict=True)]
        # --- inequalities -------------------------------------------------------------------
        C, lo, hi = lay.C, lay.lo, lay.hi
        na = len(act)
        C[:na, :n] = T
        if p.torque_rate_limit is not None and self._tau_prev is not None:
            d = p.torque_rate_limit * dt
            tlo = np.maximum(self._neg_tau_max, self._tau_prev - d)
            thi = np.minimum(self._tau_max, self._tau_prev + d)
            bad = tlo > thi
            tlo[bad] = thi[bad] = np.clip(
                self._tau_prev[bad], -self._tau_max[bad], self._tau_max[bad]
            )
            tlo, thi = tlo.tolist(), thi.tolist()
        else:
            tlo, thi = self._neg_tau_max_list, self._tau_max_list
        t0l = t0.tolist()
        big = _BIG
        lo_l = [max(a - b0, -big) for a, b0 in zip(tlo, t0l, strict=True)]
        hi_l = [min(a - b0, big) for a, b0 in zip(thi, t0l, strict=True)]
        for c in contacts:  # 0 <= f_z <= f_z,max (the rows' C entries are fixed)
            lo_l.append(0.0)
            hi_l.append(min(max(float(c.fz_max), 0.0), big))
        lo_l += lay.lo_friction
        hi_l += lay.hi_friction
        # joint position limits as acceleration bounds on the actuated joints
        kp_l, kd_l = p.limit_kp, p.limit_kd
        for j, qlo, qhi in zip(self._act_list, self._q_lo_list, self._q_hi_list, strict=True):
            a_lo = kp_l * (qlo - ql[j]) - kd_l * vl[j]
            a_hi = kp_l * (qhi - ql[j]) - kd_l * vl[j]
            if a_lo > a_hi:
                a_lo = a_hi = 0.5 * (a_lo + a_hi)
            lo_l.append(max(a_lo, -big))
            hi_l.append(min(a_hi, big))
        lo[:] = lo_l
        hi[:] = hi_l
        return T, t0

    def _force_terms(self, ref, lay) -> None:
        """Force-tracking and load-sharing terms of the cost (added to ``lay.H``, ``lay.g``
        after the rest of the cost)."""
        nv, w = self.nv, self.params.weights
        H, g = lay.H, lay.g
        contacts = ref.contacts
        nf = lay.nf
        if nf:
            if w.force_tracking > 0:
                for k, c in enumerate(contacts):
                    if c.f_meas is None:
                        continue
                    for j, comp in ((lay.ix_of[k], 0), (lay.iz_of[k], 1)):
                        if j >= 0:
                            H[nv + j, nv + j] += w.force_tracking
                            g[nv + j] -= w.force_tracking * float(c.f_meas[comp])
        for side_a, side_b, wa, wb in ref.load_share:
            tot = wa + wb
            if tot <= 0:
                continue
            cols, vals = [], []
            for k, c in enumerate(contacts):
                if c.name.startswith(side_a + "_"):
                    cols.append(nv + lay.iz_of[k])
                    vals.append(wb / tot)
                elif c.name.startswith(side_b + "_"):
                    cols.append(nv + lay.iz_of[k])
                    vals.append(-wa / tot)
            if cols:
                vals_a = np.array(vals)
                H[np.ix_(cols, cols)] += w.share * np.outer(vals_a, vals_a)

    def _cost_diagonal(self, lay: _QpLayout, joint_tasks, posture: bool) -> np.ndarray:
        """Diagonal cost terms before the torque regulariser, each entry summed in the order
        of :meth:`_cost_general` (torso, joint tasks, posture, accelerations; forces)."""
        nv, n, w = self.nv, lay.n, self.params.weights
        diag = [0.0] * n
        for i in range(3):
            diag[i] += w.torso
        for t in joint_tasks:
            ww = w.foot * t.weight
            for j in t.joints:
                diag[j] += ww
        if posture:
            for j in self._act_list:
                diag[j] += w.posture
        for j in range(nv):
            diag[j] += w.accel
        for j in range(nv, n):
            diag[j] = w.force
        return np.array(diag)

    def _cost_general(self, q, v, ref, lay, torso_acc, TT, Tt0) -> None:
        """Cost with point or angle tasks (off-diagonal terms before the torque regulariser):
        accumulate every term into ``lay.H`` / ``lay.g`` in order."""
        model, data, nv, w = self.model, self.data, self.nv, self.params.weights
        n = lay.n
        H, g = lay.H, lay.g
        H[:n, :n] = 0.0
        g[:n] = 0.0
        Haa = H[:nv, :nv]
        Hf = lay.H_flat
        # torso: a[0:3]
        wt = w.torso
        Hf[lay.diag_flat[:3]] = wt
        g[:3] -= wt * torso_acc[:3]
        for t in ref.point_tasks:
            fid = self.frame_id(t.frame)
            J6 = pin.getFrameJacobian(model, data, fid, _LWA)
            dr = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).linear
            pos = data.oMf[fid].translation
            vel6 = J6 @ v
            J2 = J6[[0, 2]]
            d2 = dr[[0, 2]]
            acc = (
                np.asarray(t.acc)
                + t.kp * (np.asarray(t.pos) - pos[[0, 2]])
                + t.kd * (np.asarray(t.vel) - vel6[[0, 2]])
            )
            ww = w.foot * t.weight
            Haa += ww * (J2.T @ J2)
            g[:nv] -= ww * (J2.T @ (acc - d2))
        for t in ref.angle_tasks:
            idx, block = self._joint_index((2,) + tuple(t.joints))
            ang = float(np.sum(q[idx]))
            rate = float(np.sum(v[idx]))
            acc = t.acc + t.kp * (t.pos - ang) + t.kd * (t.vel - rate)
            ww = w.foot * t.weight
            Haa[block] += ww
            g[idx] -= ww * acc
        for t in ref.joint_tasks:
            idx, _ = self._joint_index(tuple(t.joints))
            acc = (
                np.asarray(t.acc)
                + t.kp * (np.asarray(t.pos) - q[idx])
                + t.kd * (np.asarray(t.vel) - v[idx])
            )
            ww = w.foot * t.weight
            Haa[idx, idx] += ww
            g[idx] -= ww * acc
        act = self._act
        if ref.posture is not None:
            post = np.asarray(ref.posture)
            acc = ref.posture_kp * (post[act] - q[act]) - ref.posture_kd * v[act]
            Hf[lay.diag_flat_act] += w.posture
            g[act] -= w.posture * acc
        Hf[lay.diag_flat[:nv]] += w.accel
        H[:n, :n] += w.torque * TT
        g[:n] += w.torque * Tt0
        if lay.nf:
            Hf[lay.diag_flat[nv:n]] += w.force

    def _solve(self, key, H, g, A, b, C, lo, hi):
        """Solve one QP (warm-started per contact set); ``(x | None, status, iterations)``."""
        self._proxqp_module()  # (loads proxsuite and its status members)
        qp = self._qp(key, H.shape[0], A.shape[0], C.shape[0])
        if key not in self._qp_ready:
            qp.init(H, g, A, b, C, lo, hi)
            self._qp_ready.add(key)
        else:
            qp.update(H=H, g=g, A=A, b=b, C=C, l=lo, u=hi)
        qp.solve()
        res = qp.results
        info = res.info
        status = info.status
        x = np.array(res.x, dtype=float)
        solved, max_iter = self._status_ok
        ok = status == solved or (status == max_iter and info.pri_res < 1e-4)
        if not ok or not math.isfinite(x.sum()):
            self._qp_ready.discard(key)
            return None, status, int(info.iter)
        return x, status, int(info.iter)


_STATUS_NAMES: dict = {}


def _status_name(status) -> str:
    """``"PROXQP_SOLVED"`` etc. of a proxsuite status (cached: ``str`` of it is slow)."""
    name = _STATUS_NAMES.get(status)
    if name is None:
        name = _STATUS_NAMES[status] = str(status).split(".")[-1]
    return name


class _QpLayout:
    """Index structure and buffers of the whole-body QP for one contact set.

    Built once per contact set (the tuple of ``(name, tangential)``); every tick only the
    entries that depend on the state are written. Variables ``x = (a (nv), f (nf), s (n_a))``
    (``s``: the joint-limit slacks).
    """

    def __init__(self, ctrl: WholeBodyController, contacts: tuple[ContactPoint, ...]):
        nv, p, w = ctrl.nv, ctrl.params, ctrl.params.weights
        act = ctrl._act
        na = len(act)
        self.fids = [ctrl.frame_id(c.name) for c in contacts]
        self.radii = [ctrl._radius.get(c.name, 0.0) for c in contacts]
        # Force variables: (f_x, f_z) for a tangential point, f_z only otherwise.
        self.ix_of: list[int] = []  # index (in the force block) of each point's f_x, or -1
        self.iz_of: list[int] = []  # index of its f_z
        r = 0
        for c in contacts:
            if c.tangential:
                self.ix_of.append(r)
                r += 1
            else:
                self.ix_of.append(-1)
            self.iz_of.append(r)
            r += 1
        self.nf = nf = r
        self.n = n = nv + nf
        self.N = N = n + na
        self.T = np.zeros((na, n))
        # cost: the slack block w_limit·I is fixed
        self.H = np.zeros((N, N))
        self.H_flat = self.H.reshape(-1)
        self.diag_flat = np.arange(N) * (N + 1)
        self.diag_flat_act = self.diag_flat[act]
        self.H[n:, n:] = w.limit * np.eye(na)
        self.g = np.zeros(N)
        # equalities: unactuated dynamics rows, locked midfeet (a = 0), contact rows
        self.n_un = len(ctrl._un)
        mf = ctrl._mf
        n_lock = len(mf) if p.lock_midfoot else 0
        n_eq = self.n_un + n_lock + nf
        self.A = np.zeros((n_eq, N))
        self.b = np.zeros(n_eq)
        for i in range(n_lock):
            self.A[self.n_un + i, mf[i]] = 1.0
        self.r_contact = self.n_un + n_lock
        self.Jc = self.A[self.r_contact :, :nv]  # the contact rows, written in place
        # inequalities: torques, 0 <= f_z <= f_z,max, friction cones, joint-limit rows
        sides = sorted({c.name.split("_", 1)[0] for c in contacts})
        self.n_in = n_in = 2 * na + len(contacts) + 2 * len(sides)
        C = self.C = np.zeros((n_in, N))
        self.lo = np.zeros(n_in)
        self.hi = np.zeros(n_in)
        r = na
        for k in range(len(contacts)):
            C[r, nv + self.iz_of[k]] = 1.0
            r += 1
        mu = p.friction
        for side in sides:  # friction cone on each foot's net force: |Σ f_x| <= μ Σ f_z
            for sign in (1.0, -1.0):
                for k, c in enumerate(contacts):
                    if c.name.startswith(side + "_"):
                        C[r, nv + self.iz_of[k]] = mu
                        if self.ix_of[k] >= 0:
                            C[r, nv + self.ix_of[k]] = -sign
                self.lo[r], self.hi[r] = 0.0, _BIG
                r += 1
        self.r_lim = r
        n_fric = 2 * len(sides)
        self.lo_friction, self.hi_friction = [0.0] * n_fric, [_BIG] * n_fric
        C[r : r + na, act] = np.eye(na)
        C[r : r + na, n:] = np.eye(na)
        self.k_ctx: tuple | None = None  # the compiled assembly's address table (lazily)


def check_reference(ref: WbcReference) -> WbcReference:
    """Validate a reference's arrays (raises :class:`ParameterError`)."""
    require_array("torso_acc", ref.torso_acc, (3,))
    return ref


def _joint_task_entries(joint_tasks, w_foot: float) -> list[tuple]:
    """``(v index, weight, kp, kd, acc, pos, vel)`` per joint of the joint tasks, as Python
    floats (``weight = w_foot · task weight``), in task and joint order."""
    rows = []
    for t in joint_tasks:
        ww = w_foot * t.weight
        kp, kd = t.kp, t.kd
        for j, a_r, p_r, v_r in zip(
            t.joints,
            np.asarray(t.acc).tolist(),
            np.asarray(t.pos).tolist(),
            np.asarray(t.vel).tolist(),
            strict=True,
        ):
            rows.append((j, ww, kp, kd, a_r, p_r, v_r))
    return rows


def _simple_joint_tasks(joint_tasks) -> bool:
    """True if no joint task repeats a joint (the per-entry cost path sums in order)."""
    if not joint_tasks:
        return True
    if len(joint_tasks) == 1 and type(joint_tasks[0].joints) is tuple:
        j = joint_tasks[0].joints
        hit = _SIMPLE_JOINTS.get(j)
        if hit is None:
            hit = _SIMPLE_JOINTS[j] = len(set(j)) == len(j)
        return hit
    return all(len(set(t.joints)) == len(t.joints) for t in joint_tasks)


#: Joint tuple -> no repeated joint (the common single joint task, cached).
_SIMPLE_JOINTS: dict = {}
