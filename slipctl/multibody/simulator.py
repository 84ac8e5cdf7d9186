"""Forward simulation of the planar human with volumetric foot contact ([Millard2011] Sec. 3).

One dynamics evaluation at ``(q, v, τ)``:

1. ``pin.computeJointJacobians`` (world-frame joint Jacobian ``J``, 6 × nv, read through a
   live view of ``data.J``);
2. the four contact spheres' centres, velocities and penetrations from ``J`` and ``q`` (each
   revolute column of ``J`` holds its axis point: ``J[0,k] = -s_k a_z``, ``J[2,k] = s_k a_x``);
3. the contact wrenches (:mod:`~slipctl.multibody.contact`; bristle friction by default, its
   per-sphere deflections carried by the simulator, committed once per step) mapped to
   generalised forces
   ``τ_c = Σ_i J_iᵀ w_i`` (world wrench about the origin, only the support joints of sphere i);
4. the midfoot spring-dampers ``τ_mf = −k (q_mf − q_0) − c q̇_mf``;
5. ``a = pin.aba(q, v, τ + τ_c + τ_mf + τ_ext)``.

This Jacobian path is checked against ``pin.aba`` with one ``pin.Force`` per joint in the
LOCAL frame in ``tests/test_simulator.py``; it is the cheaper of the two in Python.

Steps 2-4 (and the semi-implicit Euler update) run in a small C kernel
(:mod:`~slipctl.multibody._ckernel`, ctypes, compiled lazily with the system ``cc``) when a
compiler is found and the ground is flat; it then forms the ``J`` rows it needs from
``data.oMi`` after ``pin.forwardKinematics`` (the same doubles as ``data.J``, checked at
set-up). Otherwise, or with ``SLIPCTL_NO_CKERNEL=1``, the plain-float Python path
(:meth:`Simulator._contact_tau_py`, the same operation order) runs; both give the same
doubles (``tests/test_simulator_speed_paths.py``). Rigid-body dynamics is ``pin.aba``'s.

Integrators: ``"semi_implicit"`` Euler (``v⁺ = v + dt a``, ``q⁺ = q + dt v⁺``; ``nq == nv``
and every joint is a 1-dof revolute/prismatic, so ``pin.integrate`` is ``q + dt v``), ``"rk4"``,
and ``"adaptive"`` (Dormand-Prince 5(4) with error control; ``dt`` is then the initial and
the largest step). The controller torque is held over each (accepted) step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .._validate import require_choice, require_int, require_positive, require_range
from ..errors import ParameterError, RunInterrupted, SlipctlError
from ..log import GaitLog, LogRecorder
from . import _ckernel
from .contact import (
    ContactParameters,
    FootContact,
    FootContacts,
    SphereBuffer,
    foot_contacts_from_snapshot,
)
from .model import SIDES, HumanModel

INTEGRATORS = ("semi_implicit", "rk4", "adaptive")
_ND = np.ndarray
_F64 = np.dtype(np.float64)
_PI3 = math.pi / 3.0
_ZERO3 = (0.0, 0.0, 0.0)

#: Default fixed step [s] (semi-implicit Euler): the largest of {1e-4, 2e-4, 5e-4, 1e-3} for
#: which PD standing and a 3 cm drop onto the feet stay stable with the default contact
#: (tests/test_simulator.py). With the regularised Coulomb law 5e-4 diverges through the heel
#: friction (a damper μ F_n / v_s ≈ 2400 N·s/m, 0.07 m lever, on a rear foot of ≈ 0.002 kg·m²:
#: explicit damping needs dt < 2 I / (c r²) ≈ 3.5e-4 s). With the bristle law (default) the
#: contact alone is stable at 5e-4; the test PD's ankle sway damping (300 N·m·s/rad) is what
#: still diverges at 3e-4 and 5e-4. The passive model alone does not allow more either: against
#: a dt = 1e-5 reference, a 3 cm flat drop (8 BW forefoot impact) is within 1 % of the peak
#: GRF at 2e-4 but 5.7 % off at 2.5e-4 and 10 % at 3e-4 (test_default_dt_is_accurate_for_
#: passive_drops, docs/multibody.md "Default step"), so the default stays 2e-4 for both.
DEFAULT_DT = 2e-4

Controller = Callable[[float, np.ndarray, np.ndarray, FootContacts], np.ndarray]


@dataclass(frozen=True)
class FallCriteria:
    """Thresholds of :meth:`Simulator.run`'s fall detection.

    Attributes:
        min_torso_height: Torso COM height above the ground below which the model fell [m].
        max_pitch: Largest ``|pitch|`` [rad].
    """

    min_torso_height: float = 0.6
    max_pitch: float = 1.2


@dataclass(frozen=True)
class SimulationResult:
    """What :meth:`Simulator.run` returns.

    Attributes:
        log: The :class:`~slipctl.log.GaitLog` recorded so far (channels in the module doc).
        fell: True if the run stopped on a fall or a non-finite state.
        fall_time: Time of the fall [s] (NaN if none).
        fall_reason: ``""`` or a one-line reason.
        last_q, last_v: The final state.
        steps: Number of (accepted) steps taken.
    """

    log: GaitLog
    fell: bool
    fall_time: float
    fall_reason: str
    last_q: np.ndarray
    last_v: np.ndarray
    steps: int


def _first_large(q: np.ndarray, v: np.ndarray) -> int:
    """Index of the first row of ``(q, v)`` with a non-finite entry or one of magnitude >=
    1e150 (whose square may overflow); the row count if none."""
    big = (~(np.abs(np.hstack((q, v))) < 1e150)).any(axis=1)
    return int(np.argmax(big)) if big.any() else q.shape[0]


class StepBlock:
    """What :meth:`Simulator.step_many` returns: ``steps`` steps with the torque held.

    Attributes:
        steps: Steps taken (the ``n`` asked for, fewer if the block ended early).
        q, v: (steps, nv) states after each step ([m], [rad]; [m/s], [rad/s]); row ``j`` is
            what the ``j``-th :meth:`Simulator.step` returned.
        normal_forces: (steps, 2) left and right foot normal forces [N] of each step's
            contact snapshot (``contacts(j).left.normal_force``, the same doubles).
        normal_force_pairs: The same as a list of ``[left, right]`` Python floats [N].
        error: None, or the exception raised by step ``steps`` (a
            :class:`~slipctl.errors.SlipctlError` or ``KeyboardInterrupt``), which was not
            taken.
        check_from: Index of the first state that may be non-finite or hold an entry of
            magnitude >= 1e150 (``steps`` if none): the states before it are finite and so
            are their squared norms.
    """

    __slots__ = ("steps", "q", "v", "normal_forces", "error", "check_from", "_rows", "_feet",
                 "_names", "_left", "_right", "_sums", "_nf",
                 "normal_force_pairs")

    def __init__(self, steps: int, q: np.ndarray, v: np.ndarray, sums: np.ndarray,
                 error: BaseException | None, check_from: int, rows: np.ndarray | None,
                 feet: tuple[FootContacts, ...] | None, names: tuple[str, ...],
                 left: tuple[int, ...], right: tuple[int, ...]) -> None:
        self.steps = steps
        self.q, self.v, self._sums = q, v, sums
        self.normal_forces = sums if sums.shape[1] == 2 else sums[:, 1::4]
        self.normal_force_pairs = self._nf = self.normal_forces.tolist()
        self.error, self.check_from = error, check_from
        self._rows, self._feet = rows, feet
        self._names, self._left, self._right = names, left, right

    def contacts(self, j: int) -> FootContacts:
        """The contact state at the start of step ``j`` (what that :meth:`Simulator.step`
        returned), built on demand."""
        if self._feet is not None:
            return self._feet[j]
        if not -self.steps <= j < self.steps:
            raise IndexError(f"step {j} of a block of {self.steps}")
        snap = SphereBuffer(self._names, self._rows[j])  # type: ignore[index]
        s = self._sums[j]  # type: ignore[index]
        n_l, n_r = self._nf[j]
        return FootContacts(
            FootContact._from_summary("left", snap, self._left, s[:4], n_l),
            FootContact._from_summary("right", snap, self._right, s[4:], n_r),
        )


class Simulator:
    """Forward dynamics of a :class:`HumanModel` with volumetric foot contact.

    Args:
        human: The model (its ``data`` is used as workspace).
        contact: Contact parameters (default :class:`ContactParameters`).
        dt: Time step [s] (fixed; initial/maximum step for ``"adaptive"``), in [1e-6, 1e-2].
        integrator: ``"semi_implicit"``, ``"rk4"`` or ``"adaptive"``.
        ground_height: None (flat ``z = 0``) or a callable ``x [m] -> z [m]`` (step-ups/downs).
        external_wrench: None or a callable ``t [s] -> (f_x [N], f_z [N], m_y [N·m])`` applied
            to the torso at its COM (pushes).
        rtol, atol: Tolerances of the adaptive integrator (mixed units of ``(q, v)``).
        fall: Fall thresholds.
    """

    def __init__(
        self,
        human: HumanModel,
        contact: ContactParameters | None = None,
        dt: float = DEFAULT_DT,
        integrator: str = "semi_implicit",
        ground_height: Callable[[float], float] | None = None,
        external_wrench: Callable[[float], tuple[float, float, float]] | None = None,
        rtol: float = 1e-6,
        atol: float = 1e-8,
        fall: FallCriteria | None = None,
    ) -> None:
        if not isinstance(human, HumanModel):
            raise ParameterError("human", type(human).__name__, "a HumanModel (load_human())")
        self.human = human
        self.contact_params = contact if contact is not None else ContactParameters()
        if not isinstance(self.contact_params, ContactParameters):
            raise ParameterError("contact", contact, "a ContactParameters")
        self.dt = require_range("dt", dt, 1e-6, 1e-2, "s")
        self.integrator = require_choice("integrator", integrator, INTEGRATORS)
        for nm, fn in (("ground_height", ground_height), ("external_wrench", external_wrench)):
            if fn is not None and not callable(fn):
                raise ParameterError(nm, fn, "None or a callable")
        self.ground_height = ground_height
        self.external_wrench = external_wrench
        self.rtol = require_positive("rtol", rtol)
        self.atol = require_positive("atol", atol)
        self.fall = fall if fall is not None else FallCriteria()
        if not isinstance(self.fall, FallCriteria):
            raise ParameterError("fall", fall, "None or a FallCriteria")
        self._setup()

    # ------------------------------------------------------------------ set-up
    def _setup(self) -> None:
        h = self.human
        m = h.model
        self.model = m
        self.data = m.createData()
        nv = m.nv
        q0 = pin.neutral(m)
        pin.computeJointJacobians(m, self.data, q0)
        J0 = np.array(self.data.J)
        # sign of every joint's rotation about +y (0 for prismatic)
        self._rot_sign = J0[4].copy()
        spheres = h.contact_spheres
        n = len(spheres)
        self._names = tuple(c.name for c in spheres)
        self._sides = tuple(c.side for c in spheres)
        self._left_idx = tuple(i for i, c in enumerate(spheres) if c.side == "left")
        self._right_idx = tuple(i for i, c in enumerate(spheres) if c.side == "right")
        self._radius = [c.radius for c in spheres]
        mask = np.zeros((n, nv))
        rot = np.zeros((n, nv))
        self._axis_col: list[int] = []
        self._axis_sign: list[float] = []
        self._offset: list[tuple[float, float]] = []
        pin.framesForwardKinematics(m, self.data, q0)
        for i, c in enumerate(spheres):
            jid = c.joint_id
            k = jid
            while k > 0:
                jm = m.joints[k]
                mask[i, jm.idx_v : jm.idx_v + jm.nv] = 1.0
                k = m.parents[k]
            rot[i] = mask[i] * self._rot_sign
            col = m.joints[jid].idx_v
            s = self._rot_sign[col]
            if s == 0.0:
                raise ParameterError(
                    "contact sphere parent joint", m.names[jid], "a revolute joint"
                )
            self._axis_col.append(col)
            self._axis_sign.append(float(s))
            p = self.data.oMf[c.frame_id].translation
            a = self.data.oMi[jid].translation
            self._offset.append((float(p[0] - a[0]), float(p[2] - a[2])))
        # revolute joints in id order (parents first): (joint id, parent id, v index, sign);
        # phi_j = absolute pitch of joint frame j, 0 at neutral (offsets are in world axes)
        tree = (
            (j, int(m.parents[j]), int(m.joints[j].idx_v), float(self._rot_sign[m.joints[j].idx_v]))
            for j in range(1, m.njoints)
        )
        tree = tuple(tree)
        self._tree = tuple(t for t in tree if t[3] != 0.0)
        self._tree_v = tuple(t[:3] for t in tree)
        self._phi = [0.0] * m.njoints
        self._bvx = [0.0] * m.njoints
        self._bvz = [0.0] * m.njoints
        self._bwy = [0.0] * m.njoints
        self._geom = tuple(
            (self._radius[i], spheres[i].joint_id, self._axis_col[i], self._axis_sign[i])
            + self._offset[i]
            for i in range(n)
        )
        # joints grouped by the set of spheres they carry: one wrench sum per distinct set
        by_set: dict[tuple[int, ...], list[int]] = {}
        for k in range(nv):
            members = tuple(i for i in range(n) if mask[i, k] > 0.0)
            if members:
                by_set.setdefault(members, []).append(k)
        self._joint_groups = tuple((mem, tuple(ks)) for mem, ks in by_set.items())
        self._tau_c = [0.0] * nv
        self._wrench = [_ZERO3] * n
        prm = self.contact_params
        self._kv, self._av = float(prm.stiffness), float(prm.damping)
        self._mu, self._vs2 = float(prm.friction), float(prm.slip_velocity) ** 2
        self._bristle = prm.friction_model == "bristle"
        self._kb, self._cb = float(prm.bristle_stiffness), float(prm.bristle_damping)
        self._zmax = self._mu / self._kb
        # bristle deflections [m]: committed at the end of the last step (_zc) and the ones
        # the last evaluation used (sphere_row("bristle")); _hb = time since the committed
        # state [s] of the
        # evaluation (dt for semi-implicit Euler: the deflection follows the slip velocity
        # of the state the force acts at; the stage time for rk4 / Dormand-Prince)
        # per-sphere buffers of the last evaluation, rows: depth [m], volume [m³], f_x [N],
        # f_z [N], p_x [m], p_z [m], slip [m/s], z_eval [m], z_committed [m]
        self._sph = np.zeros((9, n))
        # the same rows as Python lists for the pure-Python path (no array conversions there)
        self._pyrows: tuple[list[float], ...] = tuple([0.0] * n for _ in range(8))
        self._zc_py = [0.0] * n
        self._hb0 = self.dt if self.integrator == "semi_implicit" else 0.0
        self._hb = self._hb0
        self._J = self.data.J  # live view, updated by computeJointJacobians
        if self._J.flags["OWNDATA"]:  # pragma: no cover - binding behaviour changed
            raise RuntimeError("pin data.J is not a view")
        self._mf = [int(i) for i in h.midfoot_v]
        self._kmf = float(h.midfoot_stiffness)
        self._cmf = float(h.midfoot_damping)
        self._rmf = float(h.midfoot_rest_angle)
        self._tau_buf = np.zeros(nv)
        self._shape = (nv,)
        self._t = 0.0
        self._ix = h.idx_v("base_x")
        self._iz = h.idx_v("base_z")
        self._ip = h.idx_v("base_pitch")
        self._knee_hip = [h.frame_id(f"{s}_{j}") for s in SIDES for j in ("hip", "knee")]
        self._ankle = [h.frame_id(f"{s}_ankle") for s in SIDES]
        self._setup_kernel()

    #: Attributes that hold raw buffer addresses or ctypes functions: rebuilt, not copied.
    _KERNEL_ATTRS = ("_kern", "_keval", "_keuler", "_kfinish", "_kcheck", "_ctx", "_ctx_p",
                     "_org", "_kin", "_itab", "_dtab", "_ddq", "_x", "_xq", "_xv", "_xt",
                     "_out", "_tcb", "_J", "_keulerrec", "_rect", "_chunk", "_crow",
                     "_chunk_buf")

    def __getstate__(self) -> dict:
        """Copy/pickle support: the kernel's address table would point into the original's
        buffers, so it is rebuilt on the copy (:meth:`__setstate__`)."""
        st = self.__dict__.copy()
        for k in self._KERNEL_ATTRS:
            st.pop(k, None)
        return st

    def __setstate__(self, st: dict) -> None:
        self.__dict__.update(st)
        self._J = self.data.J
        self._setup_kernel()

    def _setup_kernel(self) -> None:
        """Tables of the compiled evaluation (:mod:`._ckernel`); ``_kern`` None = pure Python.

        The kernel runs on flat ground only (a ``ground_height`` callable is Python) and with
        ``SLIPCTL_NO_CKERNEL`` unset.
        """
        m, nv, n = self.model, self.model.nv, len(self._geom)
        self._kin = pin.computeJointJacobians
        self._x = np.zeros(3 * nv)  # q, v, tau the kernel reads (and Euler updates)
        self._xq, self._xv, self._xt = self._x[:nv], self._x[nv : 2 * nv], self._x[2 * nv :]
        self._out = np.zeros(nv)  # generalised force passed to pin.aba
        self._tcb = np.zeros(nv + 1)  # contact torques + any-contact flag
        self._chunk: tuple | None = None  # step_many's record rows (kernel path)
        self._crow = 0
        kern = _ckernel.load() if self.ground_height is None else None
        if kern is None or max(m.njoints, n) > _ckernel.MAX_JOINTS:
            self._kern = None
            return
        groups = []
        for members, cols in self._joint_groups:
            groups += [len(members), *members, len(cols), *cols]
        itab = [nv, m.njoints, n, len(self._tree), len(self._tree_v), len(self._joint_groups),
                len(self._mf), self._iz, self._ip, 0, 0]
        for jid, par, k, _ in self._tree:
            itab += [jid, par, k]
        for jid, par, k in self._tree_v:
            itab += [jid, par, k]
        for _, jid, col, _, _, _ in self._geom:
            itab += [jid, col]
        itab += groups
        itab[9] = len(itab)  # offset of the midfoot indices
        itab += self._mf
        # hips/knees checked against the flat ground in the kernel (frames at their joints)
        body = []
        for fid in self._knee_hip:
            fr = m.frames[fid]
            col = m.joints[fr.parentJoint].idx_v
            if not fr.placement.isIdentity() or self._rot_sign[col] == 0.0:
                body = None
                break
            body += [col, int(self._rot_sign[col])]
        self._kbody = body is not None
        body = body or []
        itab += [len(body) // 2, *body]
        # joint types for the kernel's own Jacobian rows (from data.oMi, after forwardKinematics)
        types = []
        for j in range(1, m.njoints):
            name, par = m.joints[j].shortname(), int(m.parents[j])
            if name == "JointModelRY":
                types.append((m.joints[j].idx_v, 2, int(self._rot_sign[m.joints[j].idx_v])))
            elif name in ("JointModelPX", "JointModelPZ") and (
                par == 0 or m.joints[par].shortname() in ("JointModelPX", "JointModelPZ")
            ):
                types.append((m.joints[j].idx_v, 0 if name == "JointModelPX" else 1, 1))
            else:
                types = None
                break
        if types is not None and len(types) == nv:
            itab[10] = len(itab)
            for _, typ, sgn in sorted(types):
                itab += [typ, sgn]
        dtab = [self._kv, self._av, self._mu, self._vs2, self._kb, self._cb, self._zmax,
                self._hb, 1.0 if self._bristle else 0.0, self._kmf, self._cmf, self._rmf,
                _PI3, self.dt, self.fall.min_torso_height, self.fall.max_pitch]
        dtab += [t[3] for t in self._tree]
        for R, _, _, sgn, rx, rz in self._geom:
            dtab += [R, sgn, rx, rz]
        self._itab = np.array(itab, dtype=np.int32)
        self._dtab = np.array(dtab, dtype=float)
        ddq = self.data.ddq  # live view, written by pin.aba
        if ddq.flags["OWNDATA"]:  # pragma: no cover - binding behaviour changed
            raise RuntimeError("pin data.ddq is not a view")
        self._ddq = ddq
        # step_many's record table (slip_euler_rec): row buffer, next row, row length, feet
        self._rect = np.array(
            [0, 0, 2 * nv + 8 * n + 8, len(self._left_idx), len(self._right_idx),
             *self._left_idx, *self._right_idx], dtype=np.uint64)
        bufs = (self._J, self._x, self._out, self._sph, self._dtab, self._itab, ddq, self._tcb)
        self._ctx = np.array([b.ctypes.data for b in bufs] + [0, self._rect.ctypes.data],
                             dtype=np.uint64)
        self._ctx_p = self._ctx.ctypes.data
        self._kern = kern
        self._keval, self._keuler, self._kfinish, self._kcheck, self._keulerrec = kern[:5]
        self._kin = pin.computeJointJacobians  # what the kernel needs before slip_eval
        if types is not None and len(types) == nv:
            self._setup_kernel_origins(types)

    def _setup_kernel_origins(self, types: list[tuple[int, int, int]]) -> None:
        """Let the kernel form the Jacobian rows from ``data.oMi`` (``pin.forwardKinematics``
        instead of ``pin.computeJointJacobians``), if that gives data.J's doubles exactly
        (checked here on seeded random states; otherwise data.J stays)."""
        m, d = self.model, self.data
        jid_of_v = {m.joints[j].idx_v: j for j in range(1, m.njoints)}
        addr = [d.oMi[jid_of_v[k]].translation.ctypes.data for k, _, _ in sorted(types)]
        for j in jid_of_v.values():  # views into data.oMi (stable storage)
            if d.oMi[j].translation.flags["OWNDATA"]:  # pragma: no cover - binding changed
                return
        self._org = np.array(addr, dtype=np.uint64)
        rng = np.random.default_rng(0)
        lo, hi = m.lowerPositionLimit, m.upperPositionLimit
        for _ in range(3):
            q = pin.neutral(m) + rng.uniform(-0.5, 0.5, m.nq)
            q = np.where(np.isfinite(lo) & np.isfinite(hi), np.clip(q, lo, hi), q)
            pin.computeJointJacobians(m, d, q)
            pin.forwardKinematics(m, d, q)
            J = np.asarray(d.J)[::2]
            mine = np.empty_like(J)
            for k, typ, sgn in sorted(types):
                a = d.oMi[jid_of_v[k]].translation
                mine[:, k] = (1.0, 0.0, 0.0) if typ == 0 else (
                    (0.0, 1.0, 0.0) if typ == 1 else (0.0 - a[2] * sgn, a[0] * sgn, float(sgn)))
            if not np.array_equal(mine, J):  # pragma: no cover - other joint conventions
                return
        self._ctx[8] = self._org.ctypes.data
        self._kin = pin.forwardKinematics

    def _rows(self) -> list[list[float]]:
        """Per-sphere rows of the last evaluation: depth [m], volume [m³], f_x [N], f_z [N],
        p_x [m], p_z [m], slip [m/s], bristle z [m] (lists)."""
        if self._kern is not None:
            return self._sph[:8].tolist()
        return [list(r) for r in self._pyrows]

    #: Row of each per-sphere quantity in :meth:`_rows`.
    _ROW = {"depth": 0, "volume": 1, "fx": 2, "fz": 3, "px": 4, "pz": 5, "slip": 6, "bristle": 7}

    def sphere_row(self, quantity: str) -> list[float]:
        """One per-sphere quantity of the last evaluation (``human.contact_spheres`` order):
        ``depth`` [m], ``volume`` [m³], ``fx``, ``fz`` [N], ``px``, ``pz`` [m] (point of
        application), ``slip`` [m/s], ``bristle`` [m] (deflection)."""
        return self._rows()[self._ROW[quantity]]

    # ------------------------------------------------------------------ physics
    def _contact_tau(self, q: np.ndarray, v: np.ndarray) -> None:
        """Evaluate the contacts at ``(q, v)`` into the per-sphere buffers (compiled kernel or
        :meth:`_contact_tau_py`). Needs ``data.J`` up to date."""
        if self._kern is None:
            self._contact_tau_py(q, v)
            return
        self._xq[:] = q
        self._xv[:] = v
        self._dtab[7] = self._hb
        self._keval(self._ctx_p)

    def _contact_tau_py(self, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        """Contact generalised forces at ``(q, v)`` [N or N·m] (None if no sphere touches).

        The pure-Python reference of the compiled kernel (:mod:`._ckernel`, same operation
        order). Fills the per-sphere buffers read by :meth:`contacts`. Needs ``data.J`` up to
        date. Plain floats on purpose: for 4 spheres and 11 joints they are cheaper than numpy.
        """
        j0, j2, j4 = self._J[::2].tolist()  # world rows v_x, v_z, w_y at the origin
        ql = q.tolist()
        # absolute pitch of every joint frame: phi_j = phi_parent + s_j q_j
        phi = self._phi
        for jid, par, k, sgn in self._tree:
            phi[jid] = phi[par] + sgn * ql[k]
        ground = self.ground_height
        n = len(self._geom)
        depth, px_l, pz_l = [0.0] * n, [0.0] * n, [0.0] * n
        vol, fx_l, fz_l, slip_l = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n
        ze = [0.0] * n
        any_contact = False
        for i, (R, jid, col, sgn, rx, rz) in enumerate(self._geom):
            ph = phi[jid]
            c, sn = math.cos(ph), math.sin(ph)
            # revolute column: j0 = -s a_z, j2 = s a_x (a = axis point)
            px = j2[col] * sgn + c * rx + sn * rz
            pz = -j0[col] * sgn - sn * rx + c * rz
            zg = 0.0 if ground is None else self._ground_at(px)
            d = zg - pz + R
            depth[i] = d
            px_l[i] = px
            pz_l[i] = zg
            if d > 0.0:
                any_contact = True
        if not any_contact:
            self._pyrows = (depth, vol, fx_l, fz_l, px_l, pz_l, slip_l, ze)
            return None
        vl = v.tolist()
        # world spatial velocity (at the origin) of every joint: V_j = V_parent + J_j v_j
        bx, bz, bw = self._bvx, self._bvz, self._bwy
        for jid, par, k in self._tree_v:
            vk = vl[k]
            bx[jid] = bx[par] + j0[k] * vk
            bz[jid] = bz[par] + j2[k] * vk
            bw[jid] = bw[par] + j4[k] * vk
        kv, av, mu, vs2 = self._kv, self._av, self._mu, self._vs2
        bristle, zc, hb = self._bristle, self._zc_py, self._hb
        kb, cb, zmax = self._kb, self._cb, self._zmax
        wrench = self._wrench
        for i, (R, jid, _, _, _, _) in enumerate(self._geom):
            d = depth[i]
            if d <= 0.0:
                wrench[i] = _ZERO3
                continue
            px = px_l[i]
            zg = pz_l[i]
            wy = bw[jid]
            dd = d if d < 2.0 * R else 2.0 * R
            V = _PI3 * dd * dd * (3.0 * R - dd)
            fn = kv * V * (1.0 - av * (bz[jid] - wy * px))  # 1 + a_v ḋ, ḋ = -v_z below centre
            slip = bx[jid] + wy * zg
            if fn <= 0.0:
                fn = ft = 0.0
            elif bristle:  # contact.bristle_friction, inlined
                z = zc[i] + hb * slip
                z = zmax if z > zmax else (-zmax if z < -zmax else z)
                r = kb * z + cb * slip
                ft = -fn * (mu if r > mu else (-mu if r < -mu else r))
                ze[i] = z
            else:
                ft = -mu * fn * slip / math.sqrt(slip * slip + vs2)
            vol[i] = V
            fx_l[i] = ft
            fz_l[i] = fn
            slip_l[i] = slip
            wrench[i] = (ft, fn, zg * ft - px * fn)  # world force, moment about the origin
        # tau_k = J_k . (sum of the wrenches of the spheres supported by joint k)
        tau = self._tau_c
        for members, cols_k in self._joint_groups:
            fx = fz = my = 0.0
            for i in members:
                w = wrench[i]
                fx += w[0]
                fz += w[1]
                my += w[2]
            for k in cols_k:
                tau[k] = j0[k] * fx + j2[k] * fz + j4[k] * my
        self._pyrows = (depth, vol, fx_l, fz_l, px_l, pz_l, slip_l, ze)
        return np.array(tau)

    def _ground_at(self, x: float) -> float:
        z = self.ground_height(x)  # type: ignore[misc]
        try:
            z = float(z)
        except (TypeError, ValueError):
            z = math.nan
        if not math.isfinite(z):
            raise ParameterError("ground_height(x)", f"{z!r} at x={x:.4g} m", "a finite height [m]")
        return z

    def _wrench_at(self, t: float) -> tuple[float, float, float]:
        w = self.external_wrench(t)  # type: ignore[misc]
        try:
            fx, fz, my = (float(c) for c in w)
        except (TypeError, ValueError):
            raise ParameterError("external_wrench(t)", w, "(f_x [N], f_z [N], m_y [N·m])") from None
        if not (math.isfinite(fx) and math.isfinite(fz) and math.isfinite(my)):
            raise ParameterError("external_wrench(t)", w, "finite (f_x, f_z, m_y)")
        return fx, fz, my

    def _accel(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float) -> np.ndarray:
        if self._kern is None:
            pin.computeJointJacobians(self.model, self.data, q)
            return self._finish_accel(q, v, tau, self._contact_tau_py(q, v), t)
        self._kin(self.model, self.data, q)
        self._xq[:] = q
        self._xv[:] = v
        self._xt[:] = tau
        self._dtab[7] = self._hb
        self._keval(self._ctx_p)
        out = self._out
        if self.external_wrench is not None:
            self._add_wrench(out, t)
        return pin.aba(self.model, self.data, q, v, out)

    def acceleration(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float = 0.0
    ) -> np.ndarray:
        """Joint accelerations ``a`` at ``(q, v)`` with joint torques ``tau`` [rad/s², m/s²]."""
        q, v, tau = self._check_state(q, v, tau)
        return self._accel(q, v, tau, t).copy()

    def _check_state(self, q: Any, v: Any, tau: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nv = self.model.nv
        shape = (nv,)
        if (
            type(q) is np.ndarray
            and type(v) is np.ndarray
            and type(tau) is np.ndarray
            and q.shape == shape
            and v.shape == shape
            and tau.shape == shape
            and q.dtype == np.float64
            and v.dtype == np.float64
            and tau.dtype == np.float64
        ):
            # fast path: one finiteness test on plain floats (an overflowing sum falls
            # through to the careful path below)
            tl = tau.tolist()
            if math.isfinite(sum(q.tolist()) + sum(v.tolist()) + sum(tl)):
                if tl[0] != 0.0 or tl[1] != 0.0 or tl[2] != 0.0:
                    raise ParameterError("tau[0:3]", tl[:3], "zeros (the base is unactuated)")
                return q, v, tau
        out = []
        for name, x in (("q", q), ("v", v), ("tau", tau)):
            a = np.asarray(x, dtype=float)
            if a.shape != shape:
                raise ParameterError(name, f"<shape {a.shape}>", f"shape ({nv},)")
            if not np.isfinite(a).all():
                raise ParameterError(name, "<non-finite>", "finite values")
            out.append(a)
        if out[2][:3].any():
            raise ParameterError("tau[0:3]", out[2][:3].tolist(), "zeros (the base is unactuated)")
        return out[0], out[1], out[2]

    def contacts(self, q: np.ndarray, v: np.ndarray) -> FootContacts:
        """Per-foot contact state at ``(q, v)`` (normal force [N], force, COP [m], ...)."""
        q, v, _ = self._check_state(q, v, np.zeros(self.model.nv))
        pin.computeJointJacobians(self.model, self.data, q)
        self._contact_tau(q, v)
        return self._last_contacts()

    def _last_contacts(self) -> FootContacts:
        if self._kern is None:  # fresh lists per evaluation, never changed afterwards
            snap: tuple | SphereBuffer = (self._names, *self._pyrows)
        else:
            snap = SphereBuffer(self._names, self._sph[:8].copy())
        return foot_contacts_from_snapshot(snap, self._left_idx, self._right_idx)

    # ------------------------------------------------------------------ bristle state
    @property
    def bristle_deflection(self) -> tuple[float, ...]:
        """Committed bristle deflections [m], one per contact sphere (``human.contact_spheres``
        order); zeros with ``friction_model="coulomb"``."""
        return tuple(self._sph[8].tolist() if self._kern is not None else self._zc_py)

    def reset_contact_state(self, deflection: Any = None) -> None:
        """Set the bristle deflections [m] (None: relaxed, zeros). :meth:`run` starts relaxed.

        Raises:
            ParameterError: wrong length, non-finite, or beyond ``μ / k_b``.
        """
        zc = self._sph[8]
        n = zc.shape[0]
        if deflection is None:
            zc[:] = 0.0
            self._zc_py = [0.0] * n
            return
        z = np.asarray(deflection, dtype=float)
        if z.shape != (n,) or not np.isfinite(z).all() or np.abs(z).max() > self._zmax:
            raise ParameterError(
                "deflection", deflection, f"{n} finite values in ±{self._zmax:g} m"
            )
        zc[:] = z
        self._zc_py = z.tolist()

    def _commit(self) -> None:
        if self._kern is not None:
            self._sph[8] = self._sph[7]
        else:
            self._zc_py = list(self._pyrows[7])

    # ------------------------------------------------------------------ integration
    def _step_raw(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.integrator == "semi_implicit":
            self._hb = dt
            a = self._accel(q, v, tau, t)
            self._commit()
            v1 = v + dt * a
            return q + dt * v1, v1
        # rk4; the bristle deflection of each stage follows the slip from the committed one
        # over the stage time, the last stage's is committed (first order in the bristle)
        h2 = 0.5 * dt
        self._hb = 0.0
        a1 = self._accel(q, v, tau, t).copy()
        self._hb = h2
        q2 = q + h2 * v
        v2 = v + h2 * a1
        a2 = self._accel(q2, v2, tau, t + h2).copy()
        q3 = q + h2 * v2
        v3 = v + h2 * a2
        a3 = self._accel(q3, v3, tau, t + h2).copy()
        q4 = q + dt * v3
        v4 = v + dt * a3
        self._hb = dt
        a4 = self._accel(q4, v4, tau, t + dt)
        self._commit()
        self._hb = self._hb0
        q1 = q + (dt / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v1 = v + (dt / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        # leave the buffers holding the contact state at (q, v)
        return q1, v1

    def _plain_state(self, q, v, tau) -> bool:
        """True if ``q, v, tau`` are float64 numpy arrays of the model's shape (the compiled
        paths take them as they are; finiteness is checked in the kernel)."""
        shape = self._shape
        return (
            type(q) is _ND
            and type(v) is _ND
            and type(tau) is _ND
            and q.shape == shape
            and v.shape == shape
            and tau.shape == shape
            and q.dtype is _F64
            and v.dtype is _F64
            and tau.dtype is _F64
        )

    def step(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, FootContacts]:
        """Advance one step of ``dt`` [s] (fixed-step integrators; one adaptive step otherwise).

        Args:
            q, v: State (nq,), (nv,).
            tau: Joint torques (nv,) [N·m], zeros on the base; the midfoot spring-damper
                torques are added here.
            t: Time [s] (for ``external_wrench``).

        Returns:
            ``(q1, v1, contacts)``; ``contacts`` is the contact state at ``(q, v)``, i.e. the
            forces applied at the start of the step.
        """
        if (
            self._kern is not None
            and self.integrator == "semi_implicit"
            and self._plain_state(q, v, tau)
        ):
            # compiled path: the kernel checks finiteness and the zero base torque, evaluates,
            # and does the Euler update (the arithmetic of _step_raw)
            self._xq[:] = q
            self._xv[:] = v
            self._xt[:] = tau
            self._kin(self.model, self.data, q)
            self._dtab[7] = self._hb = self.dt
            if self._kcheck(self._ctx_p) < 0:
                self._check_state(q, v, tau)  # raises the precise error
            out = self._out
            if self.external_wrench is not None:
                self._add_wrench(out, t)
            pin.aba(self.model, self.data, q, v, out)
            self._dtab[13] = self.dt
            self._keuler(self._ctx_p)
            return self._xq.copy(), self._xv.copy(), self._last_contacts()
        q, v, tau = self._check_state(q, v, tau)
        if self.integrator == "semi_implicit":
            q1, v1 = self._step_raw(q, v, tau, t, self.dt)
            return q1, v1, self._last_contacts()
        pin.computeJointJacobians(self.model, self.data, q)
        self._contact_tau(q, v)
        contacts = self._last_contacts()
        if self.integrator == "adaptive":
            q1, v1, _, _ = self._dopri_step(q, v, tau, t, self.dt)
        else:
            q1, v1 = self._step_raw(q, v, tau, t, self.dt)
        return q1, v1, contacts

    #: Rows of one record buffer of :meth:`step_many` (blocks are views into it; a new buffer
    #: is allocated when it is full, so a returned block is never overwritten).
    _CHUNK_ROWS = 2048

    def step_many(
        self,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        n: int,
        t0: float = 0.0,
        k0: int | None = None,
    ) -> StepBlock:
        """Advance ``n`` steps of ``dt`` [s] with the torque ``tau`` held (a zero-order hold).

        The same doubles as ``n`` calls of :meth:`step` (``tests/test_step_many.py``). With the
        compiled kernel, semi-implicit Euler and no ``external_wrench`` the steps run in one
        tight loop (per step: ``pin.forwardKinematics``, the kernel's contact evaluation,
        ``pin.aba``, the kernel's Euler update, which also records the step); otherwise it is a
        loop over :meth:`step`.

        Args:
            q, v: State at the start (nq,), (nv,).
            tau: Joint torques (nv,) [N·m], zeros on the base, held over the ``n`` steps.
            n: Number of steps, >= 1.
            t0: Time of the first step [s]; step ``j`` is at ``t0 + j dt`` (for
                ``external_wrench``).
            k0: If given, step ``j`` is at ``(k0 + j) dt`` instead (the time grid ``t_k = k dt``
                of a fixed-step loop, the same doubles; ``t0`` is then ignored).

        Returns:
            :class:`StepBlock`: the state after each step, each step's contact snapshot
            (what :meth:`step` returns: the contacts at the step's start) and its feet's
            normal forces [N]. The block ends early after a step that leaves a non-finite
            state, or when a later step raises a :class:`~slipctl.errors.SlipctlError` or is
            interrupted (Ctrl-C): ``error`` then holds the exception of that step (not taken).

        Raises:
            ParameterError: bad ``n``, state or torque (as :meth:`step`); an exception of the
                first step propagates.
        """
        if type(n) is not int or n < 1:
            n = require_int("n", n, 1)
        if self._kern is None or self.integrator != "semi_implicit" or (
            self.external_wrench is not None
        ):
            return self._step_many_loop(q, v, tau, n, t0, k0)
        if not self._plain_state(q, v, tau):
            q, v, tau = self._check_state(q, v, tau)
        chunk = self._chunk
        if chunk is None or self._crow + n > chunk[0].shape[0]:
            chunk = self._new_chunk(max(n, self._CHUNK_ROWS))
        r0 = self._crow  # == _rect[1], the kernel's next row
        m, d, ctx = self.model, self.data, self._ctx_p
        kin, keval, keuler, aba = self._kin, self._keval, self._keulerrec, pin.aba
        xq, xv, out = self._xq, self._xv, self._out
        np.concatenate((q, v, tau), out=self._x)
        dtab = self._dtab
        dtab[7] = self._hb = self.dt
        dtab[13] = self.dt
        # first step: the kernel checks finiteness and the zero base torque (as step())
        kin(m, d, xq)
        if self._kcheck(ctx) < 0:
            self._check_state(q, v, tau)  # raises the precise error
        error = None
        rt = self._rect
        try:
            aba(m, d, xq, xv, out)
            code = flags = keuler(ctx)
            j = 1
            while j < n and not code & 1:  # stops after a step leaving a non-finite state
                kin(m, d, xq)
                keval(ctx)
                aba(m, d, xq, xv, out)
                code = keuler(ctx)
                flags |= code
                j += 1
        except KeyboardInterrupt as exc:  # Ctrl-C between two steps: the block so far
            if int(rt[1]) == r0:
                raise
            error, flags = exc, 4
        finally:
            steps = int(rt[1]) - r0  # the rows the kernel wrote
            r1 = self._crow = r0 + steps
        cq, cv, cs, cf = chunk
        # a large or non-finite entry somewhere (the kernel's flag): say from which step
        check_from = _first_large(cq[r0:r1], cv[r0:r1]) if flags & 4 else steps
        return StepBlock(steps, cq[r0:r1], cv[r0:r1], cf[r0:r1], error, check_from,
                         cs[r0:r1], None, self._names, self._left_idx, self._right_idx)

    @property
    def step_many_path(self) -> str:
        """Which path :meth:`step_many` takes: ``"kernel"`` (the compiled evaluation and Euler
        update, the torque held) or ``"loop over step()"`` (no compiler, push, terrain,
        rk4 / adaptive)."""
        if self._kern is None or self.integrator != "semi_implicit" or (
            self.external_wrench is not None
        ):
            return "loop over step()"
        return "kernel"

    def _new_chunk(self, rows: int) -> tuple:
        nv, n = self.model.nv, len(self._geom)
        buf = np.empty((rows, int(self._rect[2])))
        s = buf[:, 2 * nv : 2 * nv + 8 * n].reshape(rows, 8, n)
        if not np.shares_memory(s, buf):  # pragma: no cover - numpy copied the slice
            raise RuntimeError("record rows are not a view")
        chunk = (buf[:, :nv], buf[:, nv : 2 * nv], s, buf[:, 2 * nv + 8 * n :])
        for a in chunk[2:]:  # contact snapshots are read-only (the kernel writes them)
            a.flags.writeable = False
        self._rect[0] = buf.ctypes.data
        self._rect[1] = 0
        self._chunk, self._crow = chunk, 0
        self._chunk_buf = buf  # keeps the address valid
        return chunk

    def _step_many_loop(
        self, q: Any, v: Any, tau: Any, n: int, t0: float, k0: int | None
    ) -> StepBlock:
        """:meth:`step_many` as a loop over :meth:`step` (any integrator, push, terrain)."""
        qs, vs, feet, forces = [], [], [], []
        error = None
        dt = self.dt
        for j in range(n):
            tj = t0 + j * dt if k0 is None else (k0 + j) * dt
            try:
                q, v, c = self.step(q, v, tau, tj)
            except (SlipctlError, KeyboardInterrupt) as exc:
                if j == 0:
                    raise
                error = exc
                break
            qs.append(q)
            vs.append(v)
            feet.append(c)
            forces.append((c.left.normal_force, c.right.normal_force))
            if not (np.isfinite(q).all() and np.isfinite(v).all()):
                break
        nv = self.model.nv
        qa = np.array(qs).reshape(len(qs), nv)
        va = np.array(vs).reshape(len(vs), nv)
        fa = np.array(forces, dtype=float).reshape(len(forces), 2)
        return StepBlock(len(qs), qa, va, fa, error, _first_large(qa, va), None, tuple(feet),
                         self._names, self._left_idx, self._right_idx)

    # Dormand-Prince 5(4) coefficients
    _C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
    _A = (
        (),
        (1 / 5,),
        (3 / 40, 9 / 40),
        (44 / 45, -56 / 15, 32 / 9),
        (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
        (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
        (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
    )
    _E = (71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)

    def _dopri_step(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t: float, h: float
    ) -> tuple[np.ndarray, np.ndarray, float, float]:
        """One accepted Dormand-Prince step from ``h`` [s]; returns (q1, v1, h_taken, h_next)."""
        x = np.concatenate([q, v])
        nq = q.shape[0]
        h_max = self.dt
        for _ in range(60):
            ks = []
            for s in range(7):
                xs = x.copy()
                for j, a in enumerate(self._A[s]):
                    if a != 0.0:
                        xs += (h * a) * ks[j]
                self._hb = self._C[s] * h
                acc = self._accel(xs[:nq], xs[nq:], tau, t + self._C[s] * h)
                ks.append(np.concatenate([xs[nq:], acc]))
            x1 = x.copy()
            for j, a in enumerate(self._A[6]):
                if a != 0.0:
                    x1 += (h * a) * ks[j]
            err = np.zeros_like(x)
            for j, e in enumerate(self._E):
                if e != 0.0:
                    err += (h * e) * ks[j]
            scale = self.atol + self.rtol * np.maximum(np.abs(x), np.abs(x1))
            en = float(np.sqrt(np.mean((err / scale) ** 2)))
            if not math.isfinite(en):
                en = 1e10
            if en <= 1.0:
                self._commit()  # stage 7 is at the step's end (c = 1)
                self._hb = self._hb0
                fac = 0.9 * en ** (-0.2) if en > 0 else 5.0
                return x1[:nq], x1[nq:], h, min(h_max, h * min(5.0, max(0.2, fac)))
            h *= max(0.1, 0.9 * en ** (-0.25))
            if h < 1e-10:
                break
        self._commit()
        self._hb = self._hb0
        return x1[:nq], x1[nq:], h, h

    # ------------------------------------------------------------------ energy
    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic + gravitational potential + midfoot spring energy [J] (contact excluded)."""
        m, d = self.model, self.data
        e = pin.computeKineticEnergy(m, d, q, v) + pin.computePotentialEnergy(m, d, q)
        for i in self._mf:
            e += 0.5 * self._kmf * (q[i] - self._rmf) ** 2
        return float(e)

    # ------------------------------------------------------------------ run loop
    def _declare(self, rec: LogRecorder) -> None:
        m = self.model
        jn = tuple(m.names[j] for j in range(1, m.njoints))
        rec.declare("q", "mixed", jn, "joint positions ([m] base_x/base_z, [rad] others)")
        rec.declare("v", "mixed", jn, "joint velocities ([m/s] base_x/base_z, [rad/s] others)")
        rec.declare("tau", "N·m", jn, "controller joint torques (midfoot springs excluded)")
        for s in SIDES:
            rec.declare(f"grf_{s}", "N", ("x", "z"), f"{s} foot ground reaction force (world)")
        for s in SIDES:
            rec.declare(f"cop_{s}", "m", ("x", "z"), f"{s} foot centre of pressure (NaN unloaded)")
        for s in SIDES:
            rec.declare(f"normal_force_{s}", "N", None, f"{s} foot normal force")
        rec.declare("energy", "J", None, "kinetic + potential + midfoot spring energy")
        rec.declare("torso_com", "m", ("x", "z"), "torso (HAT) COM position")

    def _record(
        self, rec: LogRecorder, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray
    ) -> None:
        vals: dict[str, Any] = {"q": q, "v": v, "tau": tau}
        _, _, fx_l, fz_l, px_l, pz_l = self._sph[:6].tolist() if self._kern else self._pyrows[:6]
        for side in SIDES:
            fx = fz = mx = mz = 0.0
            for i, sd in enumerate(self._sides):
                if sd == side and fz_l[i] > 0.0:
                    fx += fx_l[i]
                    fz += fz_l[i]
                    mx += fz_l[i] * px_l[i]
                    mz += fz_l[i] * pz_l[i]
            vals[f"grf_{side}"] = (fx, fz)
            vals[f"cop_{side}"] = (mx / fz, mz / fz) if fz > 0.0 else (math.nan, math.nan)
            vals[f"normal_force_{side}"] = fz
        with np.errstate(all="ignore"):  # a diverged state is logged, then reported
            vals["energy"] = self.energy(q, v)
        vals["torso_com"] = (q[self._ix], q[self._iz])
        rec.record(t, **vals)

    def _fall_reason(self, q: np.ndarray) -> str:
        zg_t = 0.0 if self.ground_height is None else self._ground_at(float(q[self._ix]))
        if q[self._iz] - zg_t < self.fall.min_torso_height:
            return f"torso COM height {q[self._iz] - zg_t:.3f} m < {self.fall.min_torso_height:g} m"
        if abs(q[self._ip]) > self.fall.max_pitch:
            return f"|pitch| {abs(q[self._ip]):.3f} rad > {self.fall.max_pitch:g} rad"
        return ""

    def _body_below_ground(self, q: np.ndarray) -> str:
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, q)
        for fid in self._knee_hip:
            p = d.oMf[fid].translation
            zg = 0.0 if self.ground_height is None else self._ground_at(float(p[0]))
            if p[2] < zg:
                return f"{m.frames[fid].name} below the ground (z = {p[2]:.3f} m)"
        return ""

    def run(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        duration: float,
        controller: Controller | None = None,
        log_every: int = 1,
        progress: bool = False,
        stop_on_fall: bool = True,
        t0: float = 0.0,
        body_check_every: int = 10,
    ) -> SimulationResult:
        """Simulate for ``duration`` [s] from ``(q0, v0)``.

        Args:
            q0, v0: Initial state.
            duration: [s], in (0, 1e4].
            controller: ``tau = controller(t, q, v, contacts)`` (nv,) [N·m], zeros on the base;
                None = passive (zero torques).
            log_every: Record one sample every ``log_every`` steps (and the last state).
            progress: Show a tqdm bar (silent when stderr is not a tty).
            stop_on_fall: Stop at the first fall (the log so far is kept).
            t0: Initial time [s].
            body_check_every: Check hips/knees against the ground every this many steps.

        Returns:
            :class:`SimulationResult`. A non-finite state always stops the run (``fell`` True,
            ``fall_reason`` says so).

        Raises:
            RunInterrupted: Ctrl-C during the run; ``partial`` is the
                :class:`SimulationResult` so far (its log ends with an ``interrupted`` event).
        """
        q, v, _ = self._check_state(q0, v0, np.zeros(self.model.nv))
        q, v = q.copy(), v.copy()
        dur = require_range("duration", duration, 0.0, 1e4, "s", lo_open=True)
        log_every = require_int("log_every", log_every, 1)
        body_every = require_int("body_check_every", body_check_every, 1)
        if controller is not None and not callable(controller):
            raise ParameterError("controller", controller, "None or a callable")
        self.reset_contact_state()
        rec = LogRecorder()
        self._declare(rec)
        nv = self.model.nv
        zero = np.zeros(nv)
        t = float(t0)
        t_end = t0 + dur
        adaptive = self.integrator == "adaptive"
        n_steps = None if adaptive else int(round(dur / self.dt))
        bar = None
        if progress:
            import sys

            from tqdm import tqdm

            bar = tqdm(
                total=n_steps if n_steps is not None else dur,
                disable=not sys.stderr.isatty(),
                desc="simulate",
                unit="step" if n_steps else "s",
                leave=False,
            )
        fell, fall_time, reason = False, math.nan, ""
        steps = 0
        h = self.dt
        semi = self.integrator == "semi_implicit"
        m, d = self.model, self.data
        tau = zero
        interrupted = False
        fast = semi and self._kern is not None
        xq, xv, xt = self._xq, self._xv, self._xt
        try:
            if fast:
                # compiled path: the state lives in the kernel's buffer (q, v, tau), the
                # kernel evaluates the contacts + midfoot into _out, pin.aba writes data.ddq,
                # the kernel's Euler update reads it and checks finiteness and the torso
                # height/pitch (flat ground). Same arithmetic as the Python loop below.
                xq[:] = q
                xv[:] = v
                xt[:] = 0.0
                dtab = self._dtab
                dtab[7] = self._hb = self.dt
                dtab[13] = self.dt
                lo, hi = (self.fall.min_torso_height, self.fall.max_pitch) if stop_on_fall else (
                    -math.inf, math.inf)
                dtab[14], dtab[15] = lo, hi
                ctx, keval, keuler, kfinish = self._ctx_p, self._keval, self._keuler, self._kfinish
                jac, aba, out, wrench = self._kin, pin.aba, self._out, (
                    self.external_wrench is not None)
                dt = self.dt
                body_in_kernel = stop_on_fall and self._kbody
                tight = controller is None and not wrench
                while True:
                    jac(m, d, xq)
                    flags = keval(ctx)
                    if steps and stop_on_fall and steps % body_every == 0 and (
                        flags & 2 or not body_in_kernel
                    ):
                        # hips/knees below the ground (the kernel's flag; checked here, at
                        # the start of the next step, on the state the step produced)
                        reason = self._body_below_ground(xq)
                        if reason:
                            fell, fall_time = True, t
                            jac(m, d, xq)
                            keval(ctx)
                            self._record(rec, t, xq, xv, tau)
                            break
                    done = steps >= n_steps
                    if controller is not None:
                        tau = np.asarray(
                            controller(t, xq.copy(), xv.copy(), self._last_contacts()), dtype=float
                        )
                        if tau.shape != (nv,) or not np.isfinite(tau).all() or tau[:3].any():
                            raise ParameterError(
                                "controller output",
                                f"<shape {tau.shape}>",
                                f"a finite ({nv},) torque vector, zeros on the base",
                            )
                        xt[:] = tau
                        kfinish(ctx)
                    if done or steps % log_every == 0:
                        self._record(rec, t, xq, xv, tau)
                        if done:
                            break
                    if wrench:
                        self._add_wrench(out, t)
                    aba(m, d, xq, xv, out)
                    code = keuler(ctx)
                    steps += 1
                    s0 = steps
                    if tight and not code and steps % log_every and steps < n_steps and not (
                        stop_on_fall and steps % body_every == 0
                    ):
                        # passive, no push: plain steps up to the next one that logs, checks
                        # the body or ends (the same calls as above, nothing else to do)
                        nxt = min(n_steps, (steps // log_every + 1) * log_every)
                        if stop_on_fall:
                            nxt = min(nxt, (steps // body_every + 1) * body_every)
                        while steps < nxt:
                            jac(m, d, xq)
                            keval(ctx)
                            aba(m, d, xq, xv, out)
                            code = keuler(ctx)
                            steps += 1
                            if code:
                                break
                    t = t0 + steps * dt
                    if bar is not None:
                        bar.update(1 + steps - s0)
                    if code:
                        fell, fall_time = True, t
                        if code == 1:
                            reason = "non-finite state"
                            break
                        reason = self._fall_reason(xq)
                        jac(m, d, xq)
                        keval(ctx)
                        self._record(rec, t, xq, xv, tau)
                        break
            else:
                while True:
                    done = (steps >= n_steps) if n_steps is not None else (t >= t_end - 1e-12)
                    # contact state at (q, v), for the controller and the log
                    pin.computeJointJacobians(m, d, q)
                    if self._kern is None:
                        tc = self._contact_tau_py(q, v)
                    else:
                        self._contact_tau(q, v)
                    if controller is not None:
                        tau = np.asarray(controller(t, q, v, self._last_contacts()), dtype=float)
                        if tau.shape != (nv,) or not np.isfinite(tau).all() or tau[:3].any():
                            raise ParameterError(
                                "controller output",
                                f"<shape {tau.shape}>",
                                f"a finite ({nv},) torque vector, zeros on the base",
                            )
                    if steps % log_every == 0 or done:
                        self._record(rec, t, q, v, tau)
                    if done:
                        break
                    if semi:
                        # reuse the contact evaluation just done: only the aba is left
                        a = self._finish_accel(q, v, tau, tc, t)
                        self._commit()
                        v = v + self.dt * a
                        q = q + self.dt * v
                        t = t0 + (steps + 1) * self.dt
                    elif adaptive:
                        hh = min(h, t_end - t)
                        q, v, taken, h = self._dopri_step(q, v, tau, t, hh)
                        t += taken
                    else:
                        q, v = self._step_raw(q, v, tau, t, self.dt)
                        t = t0 + (steps + 1) * self.dt
                    steps += 1
                    if bar is not None:
                        bar.update(1 if n_steps is not None else taken)
                    if not (math.isfinite(float(q.sum())) and math.isfinite(float(v.sum()))):
                        fell, fall_time, reason = True, t, "non-finite state"
                        break
                    if stop_on_fall:
                        reason = self._fall_reason(q)
                        if not reason and steps % body_every == 0:
                            reason = self._body_below_ground(q)
                        if reason:
                            fell, fall_time = True, t
                            pin.computeJointJacobians(m, d, q)
                            self._contact_tau(q, v)
                            self._record(rec, t, q, v, tau)
                            break
        except KeyboardInterrupt:  # Ctrl-C: keep what was simulated (RunInterrupted below)
            interrupted = True
        finally:
            if fast:
                q, v = xq.copy(), xv.copy()
            if bar is not None:
                bar.close()
        if fell:
            rec.event(fall_time, "fall", reason=reason)
        if interrupted:
            rec.event(t, "interrupted")
        log = rec.finish(
            {
                "integrator": self.integrator,
                "dt": self.dt,
                "contact": {
                    "stiffness": self.contact_params.stiffness,
                    "damping": self.contact_params.damping,
                    "friction": self.contact_params.friction,
                    "slip_velocity": self.contact_params.slip_velocity,
                    "friction_model": self.contact_params.friction_model,
                    "bristle_stiffness": self.contact_params.bristle_stiffness,
                    "bristle_damping": self.contact_params.bristle_damping,
                },
                "mass": self.human.mass,
                "urdf": self.human.urdf_path,
            }
        )
        result = SimulationResult(log, fell, fall_time, reason, q, v, steps)
        if interrupted:
            raise RunInterrupted(result, t)
        return result

    def _finish_accel(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, tc: np.ndarray | None, t: float
    ) -> np.ndarray:
        if tc is None:
            buf = self._tau_buf
            buf[:] = tau
        else:
            buf = tc  # a fresh array from _contact_tau
            buf += tau
        k, c, r0 = self._kmf, self._cmf, self._rmf
        for i in self._mf:
            buf[i] -= k * (q.item(i) - r0) + c * v.item(i)
        if self.external_wrench is not None:
            self._add_wrench(buf, t)
        return pin.aba(self.model, self.data, q, v, buf)

    def _add_wrench(self, buf: np.ndarray, t: float) -> None:
        """Add the push at ``t`` [s] (torso COM: f_x, f_z [N], m_y [N·m]) to ``buf``."""
        fx, fz, my = self._wrench_at(t)
        buf[self._ix] += fx
        buf[self._iz] += fz
        buf[self._ip] += my * self._rot_sign[self._ip]
