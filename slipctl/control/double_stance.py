"""Double-stance torso controller ([Millard2011] Sec. 3.2, eqns 47–58) on the Pinocchio control
model, with the load shared by the torque-sharing QP.

Control model (Fig. 6C): the gait model with both midfeet locked and each foot pinned at its
measured COP (two point contacts close the kinematic loop). Unknowns

.. math::

    u = (\\tau_{l,hip}, \\tau_{l,knee}, \\tau_{l,ankle}, \\tau_{r,hip}, \\tau_{r,knee},
         \\tau_{r,ankle},\\; \\lambda_{l,x}, \\lambda_{l,z}, \\lambda_{r,x}, \\lambda_{r,z},\\;
         F_{l,x}, F_{l,z}, F_{r,x}, F_{r,z})

— the six joint torques [N·m], the ground forces on the feet at the pins [N] and the force
each leg applies to the torso at its hip [N]. The accelerations are eliminated with the
control model's dynamics (eqn 56: ``M_r a_r + h_r = S_rᵀ τ + J_rᵀ λ``, solved by Cholesky),
so every relation below is linear in ``u``:

* torso targets (eqns 32–34), 3 rows: ``a_torso(u) = (ẍ_S + ν_x, z̈_S + ν_z, ν_θ)``. The
  torso's own Newton–Euler equations make these the net-wrench rows of eqns 47–52
  (``F_l + F_r = m (a − g)``, hip torques + ``r × F`` = ``J θ̈``), checked in the tests;
* pins, 4 rows: ``J_c a(u) + J̇_c v = a_pin``;
* hip forces (eqn 57), 4 rows: ``F_i = λ_i + m_i g − m_i \\ddot c_i(u)`` with ``c_i`` the COM of
  leg ``i`` (Pinocchio subtree COM, its Jacobian and drift): the leg's linear momentum
  balance, i.e. the Lagrange multipliers of a hip constraint.

That is 11 equalities in 14 unknowns; the remaining 3 degrees of freedom are fixed by the
QP (:mod:`slipctl.control.torque_sharing`):

* ``"proportional"`` — eqns 53–55, with the **minus sign in all three rows**:
  ``F_{l,x} f_r − F_{r,x} f_l = 0``, ``F_{l,z} f_r − F_{r,z} f_l = 0``,
  ``τ_{l,hip} f_r − τ_{r,hip} f_l = 0`` with ``f_i`` the measured vertical force under foot
  ``i``. Eqn 53 is printed with a '+', which with eqn 50 gives
  ``F_{l,x} = f_{Mx} f_l / (f_l − f_r)``: unbounded when the two feet carry the same load, which
  happens in every double stance as the weight moves from one foot to the other; the '−'
  gives ``F_{i,x} = f_{Mx} f_i / (f_l + f_r)``, the sharing the text describes and eqns 54–55
  use (derivation in docs/controllers.md). If the inequalities make the hard rows
  infeasible, a second QP with the proportional rows as a penalty (``relaxation="slack"``)
  is solved and the status says ``"relaxed"``.
* ``"min_effort"`` — minimise ``Σ (τ_k / τ_max,k)²``.

Inequalities in both: unilateral contact and friction cone on each pin force, joint torque
limits, and optional per-foot bounds on the normal force (a weight-transfer schedule: ramp a
foot's upper bound to 0 before lift-off, the lower bound of the landing foot up).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from .._validate import require_array, require_choice, require_finite, require_positive
from ..errors import ConfigurationError, NoSolutionFound, ParameterError
from ..multibody.contact import pad_kind, pads_loaded_from
from . import _double_stance_kernel as _dsk
from .control_model import SIDES, ControlModel, ControlModelTerms
from .stance import (
    PassiveTorque,
    contact_of,
    cop_or_last,
    default_passive_torque,
    effort_limits,
    fast_vector,
    measured_normal_force,
    pad_frame_ids,
    reference_arrays,
    reference_floats,
)
from .targets import TorsoGains, TorsoTargets, compute_torso_targets
from .torque_sharing import TorqueSharingResult, build_torque_sharing

SHARING = ("proportional", "min_effort")
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
FOOT_MODELS = ("flat", "pin")

#: Layout of the unknown vector ``u``.
TAU = slice(0, 6)
LAM = slice(6, 10)
HIP_FORCE = slice(10, 14)
N_U = 14
#: ``u`` indices of (hip torque, λ_x, λ_z, F_x, F_z) per side.
U_INDEX = {
    "left": {"tau": (0, 1, 2), "lam": (6, 7), "force": (10, 11)},
    "right": {"tau": (3, 4, 5), "lam": (8, 9), "force": (12, 13)},
}
#: Proportional pairs of eqns 53–55: (F_l,x, F_r,x), (F_l,z, F_r,z), (τ_l,hip, τ_r,hip).
SHARING_PAIRS = ((10, 12), (11, 13), (0, 3))

#: ``foot_model="flat"`` unknowns: 6 torques, the ground force on each pad (x, z)
#: (left heel, left metatarsal, right heel, right metatarsal), the hip forces, and each foot's
#: total normal force (a copy kept as an unknown so a weight-transfer bound is a box bound).
FLAT_INDEX = {
    "left": {"tau": (0, 1, 2), "pads": ((6, 7), (8, 9)), "force": (14, 15), "normal": 18},
    "right": {"tau": (3, 4, 5), "pads": ((10, 11), (12, 13)), "force": (16, 17), "normal": 19},
}
N_U_FLAT = 20
#: Predicted normal force [N] below which a foot's predicted COP is its reference point (the
#: QP's "unloaded" is a force at rounding level, whose pad-weighted COP is meaningless).
COP_MIN_FORCE = _dsk.COP_MIN_FORCE
#: Scale of the QP's effort weights (see :class:`DoubleStanceController`).
EFFORT_SCALE = 1e4
N_EQ_FLAT = 15
SHARING_PAIRS_FLAT = ((14, 16), (15, 17), (0, 3))


def _flat_force_rows_template(n_eq: int, r0: int) -> np.ndarray:
    """The constant entries of the flat-foot equality rows (``n_eq``, 20): from row ``r0``,
    per leg ``F_i − λ_i`` with ``λ_i = f_heel + f_meta`` (the eqn-57 rows; their ``m_i J_c``
    and right-hand side are filled per tick), then per foot the normal-force copy
    ``N_i − f_h,z − f_m,z = 0``."""
    A = np.zeros((n_eq, N_U_FLAT))
    for i, side in enumerate(SIDES):
        idx = FLAT_INDEX[side]
        for pad in idx["pads"]:
            A[r0 + 2 * i, pad[0]] -= 1.0
            A[r0 + 2 * i + 1, pad[1]] -= 1.0
        A[r0 + 2 * i, idx["force"][0]] += 1.0
        A[r0 + 2 * i + 1, idx["force"][1]] += 1.0
        A[r0 + 4 + i, idx["normal"]] = 1.0
        A[r0 + 4 + i, [idx["pads"][0][1], idx["pads"][1][1]]] = -1.0
    return A


def _fill_pad_force_map(G: np.ndarray, layout: tuple, row0: int, col0: int) -> None:
    """Write the constant part of the map from the 8 pad-force unknowns to each contact's
    multipliers into ``G`` at ``(row0, col0)``: a flat foot's (F_x, F_z) is the sum of its
    two pads' forces (its moment row is filled per tick), a pinned foot's is its pad's."""
    row = row0
    for side, nrow, kp in layout:
        cols = col0 + 4 * SIDES.index(side)
        if nrow == 3:
            G[row : row + 2, cols : cols + 4] = ((1.0, 0.0, 1.0, 0.0), (0.0, 1.0, 0.0, 1.0))
        else:
            G[row : row + 2, cols + 2 * kp : cols + 2 * kp + 2] = np.eye(2)
        row += nrow


class _FlatStructure(NamedTuple):
    """Cached index structure of the flat-foot equality rows for one contact layout."""

    keep: np.ndarray
    ix: tuple
    n_rows: int
    n_eq: int
    rhs_template: np.ndarray
    G_template: np.ndarray
    A_template: np.ndarray
    base: np.ndarray


class DoubleStanceCommand(NamedTuple):
    """Result of one double-stance controller tick.

    Attributes:
        tau: Joint torques ``(nv,)`` [N·m] (zero on base and midfeet).
        torso_acc_cmd: Commanded torso accelerations (eqns 32–34) [m/s², rad/s²].
        torso_acc_pred: Torso accelerations of the control model under ``tau`` [m/s², rad/s²].
        acc_pred: All control-model accelerations ``(nv,)``.
        contact_force_pred: Side -> ground force on the foot at its COP pin ``(x, z)`` [N].
        hip_wrench: Side -> ``(F_x, F_z, τ_hip)``: force the leg applies to the torso at the
            hip [N] and the hip joint torque [N·m] (eqns 50–52).
        cop: Side -> pin position ``(x, z)`` [m] (measured COP).
        sharing_weights: ``(f_l, f_r)`` weights of eqns 53–55 [N] (measured vertical forces
            unless overridden).
        status: ``"ok"``, ``"relaxed"`` (proportional rows softened to satisfy the
            inequalities), ``"min_effort_fallback"`` (even the softened problem failed; the
            ``min_effort`` QP was used), ``"cop_fallback"`` (a COP was not measured).
        qp: The :class:`~slipctl.control.torque_sharing.TorqueSharingResult`.
        targets: The torso targets.
    """

    tau: np.ndarray
    torso_acc_cmd: np.ndarray
    torso_acc_pred: np.ndarray
    acc_pred: np.ndarray
    contact_force_pred: dict[str, np.ndarray]
    hip_wrench: dict[str, np.ndarray]
    cop: dict[str, np.ndarray]
    sharing_weights: np.ndarray
    status: str
    qp: TorqueSharingResult
    targets: TorsoTargets


class DoubleStanceController:
    """Double-stance torso controller (eqns 47–58) on the Pinocchio control model.

    Args:
        robot: A :class:`~slipctl.multibody.HumanModel` or a ``pin.Model`` with the naming
            contract of ARCHITECTURE.md.
        sharing: ``"proportional"`` (eqns 53–55) or ``"min_effort"``.
        gains: Torso PD gains (eqns 35–37); the paper's when ``None``.
        friction: Friction coefficient of the cone constraint [-] (keep it below the
            simulator's: its regularised friction slips in proportion to ``|f_x| / (μ f_z)``).
        min_normal_force: Lower bound of each foot's normal force [N] (0: unilateral).
        passive_torque: ``f(q, v) -> (nv,)`` passive torques [N·m]; from the robot if
            ``None`` (only acts on locked midfeet here, so it does not change the result).
        pitch_reference: ``θ_0`` of eqn 37 as a pitch [rad].
        foot_model: ``"pin"``: each foot pinned at its measured COP (the paper's Fig. 6C;
            the unknowns of the module doc); ``"flat"`` (default): each foot kept from rolling
            and loaded through its two pads, each pad force unilateral and inside the friction
            cone (so the COP stays on the support), a pad that is not in contact carries no
            force — see :data:`FLAT_INDEX` for the unknowns.
        relaxation: When the hard ``proportional`` rows are infeasible with the inequalities:
            ``"none"`` (default) goes straight to the ``min_effort`` QP
            (``status="min_effort_fallback"``); ``"slack"`` first tries the rows as a penalty
            (``status="relaxed"``). In the compliant simulator the slack solutions (proxsuite
            at its iteration limit) drove the double stance to an infeasible state within
            ~10 ms, the direct fallback did not.
        roll_gains: ``(k_p [1/s²], k_d [1/s])``: with ``foot_model="flat"``, each foot that
            rests on one pad only (it rolls about it: a degree of freedom the torso rows and
            eqns 53–55 leave free) gets a soft roll task
            ``θ̈ = θ̈_ref + k_p (θ_ref − θ) + k_d (θ̇_ref − θ̇)`` on its rear-foot pitch ``θ``
            [rad] (reference from ``compute(foot_pitch_reference=...)``, else the pitch at
            which it started rolling, held), solved by the ``min_effort`` QP with one slack
            unknown per rolling foot (``status="min_effort_fallback"`` for
            ``"proportional"``: 3 torso + 2 roll + 3 sharing rows over-determine 6 torques).
            ``None`` (default): no roll task (the rolls are whatever the sharing gives).
        roll_weight: QP weight of a roll-acceleration error, per (rad/s²)², on the scale of
            the torques' ``1/τ_max²`` [1/(rad/s²)²].
        contact_damping: ``K_d`` [1/s] of the contact rows: ``J a + J̇ v = −K_d J v`` (0:
            the paper's ``J a + J̇ v = 0``), so a foot that lands with some roll rate or a
            pad that drifts in the compliant ground is brought to rest (``"flat"`` only).
        pad_load_threshold: A pad of a foot on the ground counts as support only once it
            carries this normal force [N] when the other pad is loaded too (0: any contact),
            so a landing fore foot joins the support when it has some load, not at its
            first touch (``"flat"`` only).
    """

    def __init__(
        self,
        robot: Any,
        sharing: str = "proportional",
        gains: TorsoGains | None = None,
        friction: float = 0.6,
        min_normal_force: float = 0.0,
        passive_torque: PassiveTorque | None = None,
        pitch_reference: float = 0.0,
        foot_model: str = "flat",
        relaxation: str = "none",
        roll_gains: tuple[float, float] | None = None,
        roll_weight: float = 1e-7,
        contact_damping: float = 0.0,
        pad_load_threshold: float = 0.0,
    ):
        self.robot = robot
        self.pad_load_threshold = require_positive(
            "pad_load_threshold", pad_load_threshold, "N", allow_zero=True
        )
        self.contact_damping = require_positive(
            "contact_damping", contact_damping, "1/s", allow_zero=True
        )
        if roll_gains is None:
            self.roll_gains = None
        else:
            rg = require_array("roll_gains", roll_gains, (2,), "1/s², 1/s")
            if np.any(rg < 0):
                raise ParameterError("roll_gains", rg.tolist(), "(k_p, k_d) >= 0 [1/s², 1/s]")
            self.roll_gains = (float(rg[0]), float(rg[1]))
        self.roll_weight = require_positive("roll_weight", roll_weight, "1/(rad/s²)²")
        self._roll_hold: dict = {}  # side -> (pad, pitch [rad]) held without a reference
        self._rolling: list = []  # this tick's feet on one pad (with roll_gains)
        self._roll_qp_cache: dict = {}  # (n_eq, n_roll) -> (QP with slacks, contact map)
        self.relaxation = require_choice("relaxation", relaxation, ("none", "slack"))
        self.foot_model = require_choice("foot_model", foot_model, FOOT_MODELS)
        self.control_model = ControlModel(robot)
        self.layout = self.control_model.layout
        self.nv = self.control_model.nv
        self.sharing = require_choice("sharing", sharing, SHARING)
        self.gains = TorsoGains.paper() if gains is None else gains
        self.friction = require_positive("friction", friction)
        self.min_normal_force = require_positive(
            "min_normal_force", min_normal_force, "N", allow_zero=True
        )
        self.passive_torque = (
            passive_torque if passive_torque is not None else default_passive_torque(robot)
        )
        self.pitch_reference = require_finite("pitch_reference", pitch_reference, "rad")
        self.limits = effort_limits(robot, self.nv)
        model = self.control_model.model
        self.gravity = np.asarray(model.gravity.linear, dtype=float)[[0, 2]].copy()
        self._act = [v for s in SIDES for v in self.layout.legs[s].actuated_v]
        tau_lim = self.limits[self._act]
        tau_lim = np.where(np.isfinite(tau_lim), tau_lim, 1e3)
        if self.foot_model == "flat":
            n_u, n_eq, pairs, n_c = N_U_FLAT, N_EQ_FLAT, SHARING_PAIRS_FLAT, 4
            bounded = list(range(6)) + [7, 9, 11, 13, 18, 19]
            self._contact_map = np.zeros((8, n_u))
            self._contact_map[np.arange(8), np.arange(6, 14)] = 1.0
        else:
            n_u, n_eq, pairs, n_c = N_U, 11, SHARING_PAIRS, 2
            bounded = list(range(6)) + [7, 9]
            self._contact_map = np.zeros((4, n_u))
            self._contact_map[np.arange(4), np.arange(6, 10)] = 1.0
        self._contact_map.setflags(write=False)  # constant: the QP keeps its normalised rows
        self.n_u = n_u
        # Effort weights: torques by their limits, forces by (1 kN)²; the overall scale does not
        # change the optimum but keeps the Hessian O(1) for proxsuite (with O(1e-6) entries it
        # reported feasible problems as PRIMAL_INFEASIBLE).
        effort = np.full(n_u, 1e-6 * EFFORT_SCALE)
        effort[TAU] = EFFORT_SCALE / tau_lim**2
        self._qp_spec = (
            n_u,
            pairs,
            dict(n_contacts=n_c, friction=True, bounded=bounded, effort_weights=effort),
        )
        self._qp_cache: dict[int, tuple] = {}
        self._act_cache: dict[bytes, np.ndarray] = {}
        self._qps(n_eq)
        self._pad_frames = pad_frame_ids(model, self.foot_model)
        from ..multibody.ik import pad_radii

        radii = pad_radii(robot)
        self._pad_radius = (radii["heel"], radii["metatarsal"])
        self._last_cop: dict[str, np.ndarray] = {}
        self._last_terms: ControlModelTerms | None = None
        self._flat_cache: dict = {}
        self._zero_nv = np.zeros(self.nv)
        self._hip_joints = tuple(self.layout.legs[side].hip_joint for side in SIDES)
        self._limits_key: dict[int, tuple] = {}
        self._bounds_last: tuple | None = None  # (key, (lower, upper)) of the last tick
        # Flat-foot tick (:meth:`_tick_flat`): constants read once, buffers filled in place.
        self._model, self._data = model, self.control_model.data
        self._locked_v = list(self.control_model.locked_for(SIDES))
        self._keep = np.array([i for i in range(self.nv) if i not in self._locked_v], dtype=int)
        self._foot_frames = tuple(self.layout.legs[s].foot_frame for s in SIDES)
        d0 = model.createData()
        pin.computeSubtreeMasses(model, d0)
        self._leg_mass = tuple(float(d0.mass[j]) for j in self._hip_joints)  # [kg]
        # A passive torque acts on the result only through the unlocked coordinates: the
        # default one (midfoot spring-dampers) acts on the midfeet alone, locked here.
        self._passive_matters = passive_torque is not None or callable(
            getattr(robot, "passive_torque", None)
        )
        self._tick_cache: dict = {}
        #: Use the compiled flat-foot tick when it can be loaded
        #: (:mod:`slipctl.control._double_stance_kernel`); set False to force the numpy path.
        self.use_kernel = True
        self._fused: _dsk.FlatTick | None = None
        self._qp_kw = {"contact_map": self._contact_map}
        self._fused_layouts: dict = {}
        self._nq = int(model.nq)
        self._last_eval: tuple | None = None  # (q, v, cops, flat sides) of the last tick

    def __getstate__(self) -> dict:
        """Copies and pickles leave the compiled assembler's buffers behind (raw pointers);
        the copy builds its own at its first tick."""
        state = self.__dict__.copy()
        state["_fused"] = None
        return state

    def _cop(self, contacts: Any, side: str, q: np.ndarray) -> tuple[np.ndarray, bool]:
        cm = self.control_model
        fid = self.layout.legs[side].foot_frame
        return cop_or_last(self._last_cop, contacts, side, q, cm.model, cm.data, fid)

    def build_equalities(
        self,
        terms: ControlModelTerms,
        torso_acc: np.ndarray,
        tau_known: np.ndarray,
        pin_acceleration: Mapping[str, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The 11 equality rows ``A u = b`` (torso targets, pins, hip forces), and the affine
        map ``a = a0 + B u[:10]`` of the control-model accelerations.

        Args:
            terms: Control model at this state (both feet pinned).
            torso_acc: Commanded torso accelerations (3,) [m/s², rad/s²].
            tau_known: Known generalised forces (nv,) [N, N·m] (passive torques).
            pin_acceleration: Side -> COP-path acceleration (2,) [m/s²] (default 0).

        Returns:
            ``(A (11, 14), b (11,), B (nv, 10), a0 (nv,))``.
        """
        k = terms.keep
        nr = len(k)
        M_r = terms.M[np.ix_(k, k)]
        J = np.vstack([c.jacobian for c in terms.contacts])  # (4, nv), order left, right
        rhs = np.zeros((nr, 11))
        act_r = self._act_in(k)
        rhs[act_r, np.arange(6)] = 1.0  # S_rᵀ
        rhs[:, 6:10] = J[:, k].T  # J_rᵀ
        rhs[:, 10] = (tau_known - terms.h)[k]
        _, X, info = dposv(M_r, rhs)
        if info != 0:
            raise NoSolutionFound(
                "control-model mass matrix not positive definite", status=str(info)
            )
        B = np.zeros((self.nv, 10))
        a0 = np.zeros(self.nv)
        B[k] = X[:, :10]
        a0[k] = X[:, 10]
        A = np.zeros((11, N_U))
        b = np.zeros(11)
        base = list(self.layout.base_v)
        A[0:3, :10] = B[base]
        b[0:3] = torso_acc - a0[base]
        A[3:7, :10] = J @ B
        drift = np.concatenate([c.drift for c in terms.contacts])
        a_pin = np.zeros(4)
        if pin_acceleration:
            for i, c in enumerate(terms.contacts):
                if c.side in pin_acceleration:
                    a_pin[2 * i : 2 * i + 2] = pin_acceleration[c.side]
        b[3:7] = a_pin - drift - J @ a0
        model, data = self.control_model.model, self.control_model.data
        pin.centerOfMass(model, data, terms.q, terms.v, np.zeros(self.nv), True)
        for i, side in enumerate(SIDES):
            j = self.layout.legs[side].hip_joint
            m_leg = float(data.mass[j])
            # Subtree quantities of joint j > 0 are in the joint's LOCAL frame (checked against
            # finite differences in tests/test_double_stance.py): rotate to the world.
            drift_c = (data.oMi[j].rotation @ data.acom[j])[[0, 2]]
            Jc = pin.jacobianSubtreeCenterOfMass(model, data, j)[[0, 2]]
            rows = slice(7 + 2 * i, 9 + 2 * i)
            lam = U_INDEX[side]["lam"]
            force = U_INDEX[side]["force"]
            # eqn 57: F_i − λ_i + m_i c̈_i = m_i g with c̈_i = Jc (a0 + B u) + drift.
            A[rows, :10] = m_leg * (Jc @ B)
            A[rows, list(lam)] -= np.eye(2)
            A[rows, list(force)] += np.eye(2)
            b[rows] = m_leg * (self.gravity - Jc @ a0 - drift_c)
        return A, b, B, a0

    def _act_in(self, keep: np.ndarray) -> np.ndarray:
        """Positions of the actuated coordinates among the retained ones (cached)."""
        key = keep.tobytes()
        hit = self._act_cache.get(key)
        if hit is None:
            hit = self._act_cache[key] = np.searchsorted(keep, self._act)
        return hit

    def _qps(self, n_eq: int) -> tuple:
        """The (main, relaxed, min-effort fallback) QPs for ``n_eq`` equality rows (built
        once per size: a foot on one pad has one constraint row less)."""
        hit = self._qp_cache.get(n_eq)
        if hit is not None:
            return hit
        n_u, pairs, common = self._qp_spec
        if self.sharing == "proportional":
            hit = (
                build_torque_sharing(
                    n_u, n_eq, sharing="proportional", sharing_pairs=pairs, **common
                ),
                build_torque_sharing(
                    n_u,
                    n_eq,
                    sharing="proportional",
                    sharing_pairs=pairs,
                    relaxation="slack",
                    relaxation_weight=1e3,
                    **common,
                ),
                build_torque_sharing(n_u, n_eq, sharing="min_effort", **common),
            )
        else:
            hit = (build_torque_sharing(n_u, n_eq, sharing="min_effort", **common), None, None)
        self._qp_cache[n_eq] = hit
        return hit

    def _flat_structure(self, terms: ControlModelTerms, pinned_pad: Mapping[str, int]):
        """Index arrays and constant entries of the flat-foot rows for this contact layout
        (cached: the layout changes only when a foot starts or stops rolling on a pad)."""
        layout = tuple(
            (c.side, c.jacobian.shape[0], pinned_pad.get(c.side)) for c in terms.contacts
        )
        key = (terms.keep.tobytes(), layout)
        hit = self._flat_cache.get(key)
        if hit is not None:
            return hit
        k = terms.keep
        n_rows = sum(nrow for _, nrow, _ in layout)
        n_eq = 9 + n_rows
        rhs = np.zeros((len(k), 7 + n_rows), order="F")
        rhs[self._act_in(k), np.arange(6)] = 1.0  # S_rᵀ
        G = np.zeros((n_rows, 8))  # contact multipliers from the 8 pad-force unknowns
        _fill_pad_force_map(G, layout, 0, 0)
        A = _flat_force_rows_template(n_eq, 3 + n_rows)
        hit = _FlatStructure(
            k, np.ix_(k, k), n_rows, n_eq, rhs, G, A, np.asarray(self.layout.base_v, dtype=int)
        )
        self._flat_cache[key] = hit
        return hit

    def _leg_com_rows(self, terms: ControlModelTerms) -> tuple[np.ndarray, np.ndarray]:
        """``(m_i J_c,i (4, nv), m_i (g − ċ_i drift) (4,))`` of both legs' COMs (eqn 57), world
        ``x, z`` rows [kg·m, N]."""
        model, data = self.control_model.model, self.control_model.data
        pin.centerOfMass(model, data, terms.q, terms.v, self._zero_nv, True)
        mJc = np.empty((4, self.nv))
        rhs = np.empty(4)
        for i, j in enumerate(self._hip_joints):
            m_leg = float(data.mass[j])
            # Subtree quantities of joint j > 0 are in the joint's LOCAL frame (checked against
            # finite differences in tests/test_double_stance.py): rotate to the world.
            drift_c = data.oMi[j].rotation @ data.acom[j]
            Jc = pin.jacobianSubtreeCenterOfMass(model, data, j)
            mJc[2 * i] = m_leg * Jc[0]
            mJc[2 * i + 1] = m_leg * Jc[2]
            rhs[2 * i] = m_leg * (self.gravity[0] - drift_c[0])
            rhs[2 * i + 1] = m_leg * (self.gravity[1] - drift_c[2])
        return mJc, rhs

    @property
    def last_terms(self) -> ControlModelTerms | None:
        """Control-model terms of the last tick (:meth:`ControlModel.evaluate` at its state,
        evaluated on first access after a flat-foot tick)."""
        if self._last_eval is not None:
            q, v, cops, flat_sides = self._last_eval
            if isinstance(cops, np.ndarray):  # a compiled tick's reference points
                cops = {"left": cops[0:2].copy(), "right": cops[2:4].copy()}
                v = v.copy()
            self._last_terms = self.control_model.evaluate(q, v, cops, flat=flat_sides)
            self._last_eval = None
        return self._last_terms

    def _tick_structure(self, layout: tuple) -> tuple:
        """Constant index arrays and templates of :meth:`_tick_flat` for one contact layout
        (``((side, n_rows, pinned pad), ...)``), built once."""
        hit = self._tick_cache.get(layout)
        if hit is not None:
            return hit
        k = self._keep
        nk = len(k)
        n_rows = sum(nrow for _, nrow, _ in layout)
        n_eq = 9 + n_rows
        r0 = 3 + n_rows
        rhs = np.zeros((nk, 7 + n_rows), order="F")
        rhs[self._act_in(k), np.arange(6)] = 1.0  # S_rᵀ
        # X (nk, 7 + n_rows) -> [B_k | a0_k] (nk, 15): torques as they are, contact
        # multipliers from the 8 pad-force unknowns (G), the drift column last.
        G = np.zeros((7 + n_rows, 15))
        G[np.arange(6), np.arange(6)] = 1.0
        G[6 + n_rows, 14] = 1.0
        _fill_pad_force_map(G, layout, 6, 6)
        A = _flat_force_rows_template(n_eq, r0)
        # Rows acting on the accelerations: the torso's (unit rows), the contacts' J, the leg
        # COMs' m J_c; filled per tick, all columns (the kept ones are taken at once).
        E = np.zeros((r0 + 4, self.nv))
        E[np.arange(3), list(self.layout.base_v)] = 1.0
        kk = (k[:, None] * self.nv + k[None, :]).ravel()  # M_r as one take of M's entries
        hit = (n_rows, n_eq, r0, rhs, G, A, E, kk, np.zeros(r0 + 4))
        self._tick_cache[layout] = hit
        return hit

    def _tick_flat(self, q, v, loaded, torso_acc, tau_known):
        """Equality rows of ``foot_model="flat"`` in one pass over the model (the arithmetic of
        :meth:`pad_points`, :meth:`ControlModel.evaluate` and :meth:`build_equalities_flat`,
        with one set of Pinocchio calls and the templates of :meth:`_tick_structure`).

        Returns:
            ``(A (n_eq, 20), b (n_eq,), [B | a0] on the unlocked coordinates (nk, 15), pads,
            reference points)``: ``a[keep] = a0 + B u[:14]``.
        """
        model, data = self._model, self._data
        vc = np.array(v, dtype=float)
        for i in self._locked_v:
            vc[i] = 0.0
        M = pin.crba(model, data, q)
        h = pin.nonLinearEffects(model, data, q, vc)
        pin.forwardKinematics(model, data, q, vc, self._zero_nv)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        oMf = data.oMf
        pads, cops, layout = {}, {}, []
        for side, fids in self._pad_frames.items():
            pts = np.empty((2, 2))
            for kp, (fid, r) in enumerate(zip(fids, self._pad_radius, strict=True)):
                p = oMf[fid].translation
                pts[kp] = (p[0], p[2] - r)
            pads[side] = pts
            if all(loaded[side]):
                cops[side] = 0.5 * (pts[0] + pts[1])
                layout.append((side, 3, None))
            else:
                kp = 0 if loaded[side][0] else 1
                cops[side] = pts[kp]
                layout.append((side, 2, kp))
        layout = tuple(layout)
        n_rows, n_eq, r0, rhs0, G0, A0, E, kk, c0 = self._tick_structure(layout)
        feet, rolling = [], []
        for (side, nrow, kp_), fid in zip(layout, self._foot_frames, strict=True):
            # ControlModel.evaluate's point-contact terms at the reference point.
            J6 = pin.getFrameJacobian(model, data, fid, _LWA)
            p = oMf[fid].translation
            lx, _, lz, _, alpha, _ = pin.getFrameClassicalAcceleration(
                model, data, fid, _LWA
            ).vector.tolist()
            w = float(pin.getFrameVelocity(model, data, fid, _LWA).angular[1])
            cx, cz = cops[side].tolist()
            rx, rz = cx - float(p[0]), cz - float(p[2])
            rhs_c = [-(lx + alpha * rz - w * w * rx), -(lz - alpha * rx - w * w * rz), -alpha]
            if self.contact_damping > 0.0:  # J a + J̇ v = −K_d J v: a moving contact comes to rest
                vx, _, vz = pin.getFrameVelocity(model, data, fid, _LWA).linear.tolist()
                kd = self.contact_damping
                rhs_c = [
                    rhs_c[0] - kd * (vx + w * rz),
                    rhs_c[1] - kd * (vz - w * rx),
                    rhs_c[2] - kd * w,
                ]
            moment = (0.0, 0.0, 0.0, 0.0)
            if nrow == 3:  # M_y = r_z f_x − r_x f_z of each pad about the reference point
                r = (pads[side] - cops[side]).tolist()
                moment = (r[0][1], -r[0][0], r[1][1], -r[1][0])
            feet.append((J6, rx, rz, rhs_c, moment))
            if nrow == 2 and self.roll_gains is not None:  # rolling foot: its pitch task
                R = oMf[fid].rotation
                rolling.append((side, kp_, J6, alpha, w, math.atan2(R[0, 2], R[0, 0])))
        # eqn 57 rows (as _leg_com_rows): m_i J_c,i and m_i (g − c̈_i drift).
        pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, True)
        gx, gz = self.gravity.tolist()
        legs = []
        for j, m_leg in zip(self._hip_joints, self._leg_mass, strict=True):
            drift_c = (data.oMi[j].rotation @ data.acom[j]).tolist()
            Jc = pin.jacobianSubtreeCenterOfMass(model, data, j)
            legs.append((Jc, m_leg, m_leg * (gx - drift_c[0]), m_leg * (gz - drift_c[2])))
        A, b, Bk = self._assemble_flat_numpy(
            M, h, tau_known, torso_acc, feet, legs, layout, (n_rows, r0, rhs0, G0, A0, E, kk, c0)
        )
        self._last_eval = (q, vc, dict(cops), tuple(s for s, nrow, _ in layout if nrow == 3))
        self._rolling = rolling
        return A, b, Bk, pads, cops

    def _roll_rows(self, A, b, Bk, reference):
        """``A``, ``b`` extended by the roll tasks of the feet that roll on one pad.

        Each such foot's pitch acceleration (a linear function of ``u`` on the control model)
        should be ``θ̈_des = θ̈_ref + k_p (θ_ref − θ) + k_d (θ̇_ref − θ̇)`` [rad/s²]
        (``roll_gains``); the reference is ``reference[side] = (θ_ref, θ̇_ref, θ̈_ref)``
        [rad, rad/s, rad/s²], else the pitch the foot had when it started rolling on that
        pad, held. The task is soft: one slack unknown ``s_i`` per rolling foot is appended to
        ``u`` with the row ``θ̈_i(u) − s_i = θ̈_des,i``, so ``s_i`` is that foot's
        roll-acceleration error, weighted in the QP cost by ``roll_weight``.

        Returns:
            ``(A (n_eq + n_r, 20 + n_r), b (n_eq + n_r,))``.
        """
        kp, kd = self.roll_gains
        hold = self._roll_hold
        rolling_sides = {r[0] for r in self._rolling}
        for side in [side for side in hold if side not in rolling_sides]:
            del hold[side]
        n, n_u, n_r = A.shape[0], A.shape[1], len(self._rolling)
        out = np.zeros((n + n_r, n_u + n_r))
        out[:n, :n_u] = A
        rhs = np.zeros(n + n_r)
        rhs[:n] = b
        for i, (side, pad, J6, alpha_drift, w, theta) in enumerate(self._rolling):
            if reference is not None and side in reference:
                th_ref, w_ref, a_ref = (float(x) for x in reference[side])
            else:
                if hold.get(side, (None,))[0] != pad:
                    hold[side] = (pad, theta)
                th_ref, w_ref, a_ref = hold[side][1], 0.0, 0.0
            a_des = a_ref + kp * (th_ref - theta) + kd * (w_ref - w)
            jk = J6[4].take(self._keep)
            out[n + i, :14] = jk @ Bk[:, :14]
            out[n + i, n_u + i] = -1.0
            rhs[n + i] = a_des - alpha_drift - jk @ Bk[:, 14]
        return out, rhs

    def _roll_qp(self, n_eq: int, n_r: int):
        """The min-effort QP with ``n_r`` roll-task slack unknowns (built once per size)."""
        key = (n_eq, n_r)
        hit = self._roll_qp_cache.get(key)
        if hit is None:
            n_u, _, common = self._qp_spec
            opts = dict(common)
            opts["effort_weights"] = np.r_[
                common["effort_weights"], np.full(n_r, EFFORT_SCALE * self.roll_weight)
            ]
            cmap = np.zeros((self._contact_map.shape[0], n_u + n_r))
            cmap[:, :n_u] = self._contact_map
            cmap.setflags(write=False)
            hit = self._roll_qp_cache[key] = (
                build_torque_sharing(n_u + n_r, n_eq, sharing="min_effort", **opts),
                cmap,
            )
        return hit

    def _assemble_flat_numpy(self, M, h, tau_known, torso_acc, feet, legs, layout, st):
        """numpy path of the rows (what the compiled ``ds_tick`` computes after its geometry)."""
        n_rows, r0, rhs0, G0, A0, E, kk, c0 = st
        G = G0.copy()
        row = 3
        for (side, nrow, _), (J6, rx, rz, rhs_c, moment) in zip(layout, feet, strict=True):
            wy = J6[4]
            np.add(J6[0], rz * wy, out=E[row])
            np.subtract(J6[2], rx * wy, out=E[row + 1])
            c0[row : row + nrow] = rhs_c[:nrow]
            if nrow == 3:
                E[row + 2] = wy
                cols = 6 + 4 * SIDES.index(side)
                G[row + 5, cols : cols + 4] = moment
            row += nrow
        for i, (Jc, m_leg, cx, cz) in enumerate(legs):
            np.multiply(Jc[0], m_leg, out=E[r0 + 2 * i])
            np.multiply(Jc[2], m_leg, out=E[r0 + 2 * i + 1])
            c0[r0 + 2 * i] = cx
            c0[r0 + 2 * i + 1] = cz
        c0[:3] = torso_acc
        Ek = E.take(self._keep, axis=1)
        rhs = rhs0.copy(order="F")
        rhs[:, 6 : 6 + n_rows] = Ek[3 : 3 + n_rows].T  # J_rᵀ (S_rᵀ columns in the template)
        rhs[:, 6 + n_rows] = (tau_known - h).take(self._keep)
        _, X, info = dposv(M.take(kk).reshape(len(self._keep), -1), rhs, overwrite_b=1)
        if info != 0:
            raise NoSolutionFound(
                "control-model mass matrix not positive definite", status=str(info)
            )
        Bk = X @ G  # [B | a0] on the kept coordinates
        R = Ek @ Bk
        A = A0.copy()
        A[: r0 + 4, :14] += R[:, :14]
        b = np.zeros(A0.shape[0])
        np.subtract(c0, R[:, 14], out=b[: r0 + 4])
        return A, b, Bk

    def _share(
        self,
        A,
        b,
        contacts,
        sharing_weights,
        normal_force_min,
        normal_force_max,
        loaded,
        fallback,
        Bk=None,
        foot_pitch_reference=None,
    ) -> tuple[TorqueSharingResult, str, np.ndarray]:
        """The torque-sharing QP of one tick (with its relaxed and min-effort fallbacks, and
        the roll-task QP while a foot rolls on one pad, :meth:`_roll_rows`):
        ``(result, status, sharing weights (f_l, f_r) [N])``; ``result.u`` may carry the roll
        tasks' slacks after the first ``n_u`` entries."""
        flat = loaded is not None
        if sharing_weights is None:
            wl = measured_normal_force(contact_of(contacts, "left"))
            wr = measured_normal_force(contact_of(contacts, "right"))
        else:
            w = fast_vector("sharing_weights", sharing_weights, 2, "N")
            if np.any(w < 0):
                raise ParameterError("sharing_weights", w.tolist(), ">= 0 [N]")
            wl, wr = w.tolist()
        if wl + wr <= 0.0:
            wl = wr = 1.0  # no load information: share equally
        w = np.array((wl, wr))
        nf_min = nf_max = ()
        if normal_force_min:
            nf_min = tuple(
                (side, float(normal_force_min[side])) for side in SIDES if side in normal_force_min
            )
        if normal_force_max:
            nf_max = tuple(
                (side, float(normal_force_max[side])) for side in SIDES if side in normal_force_max
            )
        bounds_key = (
            self.min_normal_force,
            (loaded["left"], loaded["right"]) if flat else None,
            nf_min,
            nf_max,
        )
        if self._bounds_last is not None and self._bounds_last[0] == bounds_key:
            lower, upper = self._bounds_last[1]
        else:
            lower, upper = self._bounds(flat, loaded if flat else None, nf_min, nf_max)
            self._bounds_last = (bounds_key, (lower, upper))
        # Slowly-changing QP data (friction, limits) are handed to a QP only when they differ
        # from what that QP holds: set_limits/set_friction validate and copy.
        limits_key = (self.friction, bounds_key)

        def qp_kwargs(qp) -> dict:
            if self._limits_key.get(id(qp)) != limits_key:
                self._limits_key.pop(id(qp), None)
                qp.set_friction(self.friction)
                qp.set_min_normal_force(0.0)  # unilateral; larger bounds are box rows on λ_z
                qp.set_limits(lower, upper)
                self._limits_key[id(qp)] = limits_key  # recorded once accepted
            return self._qp_kw

        weights = [[wl, wr], [wl, wr], [wl, wr]]
        status = "cop_fallback" if fallback else "ok"
        qp, qp_relaxed, qp_fallback = self._qps(A.shape[0])
        if flat and self._rolling:
            # Feet rolling on one pad: their roll tasks (soft, min-effort QP with slacks). With
            # "proportional" eqns 53-55 and the roll tasks over-determine the torques (3 torso
            # + 2 roll + 3 sharing rows for 6 torques), so the min-effort QP is used.
            if self.sharing == "proportional":
                status = "min_effort_fallback"
            n_r = len(self._rolling)
            A, b = self._roll_rows(A, b, Bk, foot_pitch_reference)
            qp, cmap = self._roll_qp(A.shape[0], n_r)
            if self._limits_key.get(id(qp)) != limits_key:
                self._limits_key.pop(id(qp), None)
                qp.set_friction(self.friction)
                qp.set_min_normal_force(0.0)
                qp.set_limits(
                    np.r_[lower, np.full(n_r, -np.inf)], np.r_[upper, np.full(n_r, np.inf)]
                )
                self._limits_key[id(qp)] = limits_key
            return qp.solve(A, b, contact_map=cmap), status, w
        res = None
        rows = qp.kernel_rows()
        if rows is not None and A is rows[0] and b is rows[1]:  # written by the compiled tick
            res = qp.solve_prepared(weights, **qp_kwargs(qp))
        try:
            if res is None:
                res = qp.solve(A, b, sharing_weights=weights, **qp_kwargs(qp))
        except NoSolutionFound:
            if qp_fallback is None:
                raise
            res = None
            if self.relaxation == "slack":
                try:
                    res = qp_relaxed.solve(A, b, sharing_weights=weights, **qp_kwargs(qp_relaxed))
                    status = "relaxed"
                except NoSolutionFound:
                    res = None
            if res is None:
                res = qp_fallback.solve(A, b, **qp_kwargs(qp_fallback))
                status = "min_effort_fallback"
        return res, status, w

    def _compute_fused(
        self,
        fused,
        q,
        v,
        reference,
        contacts,
        sharing_weights,
        normal_force_min,
        normal_force_max,
        foot_pitch_reference=None,
    ) -> DoubleStanceCommand:
        """:meth:`compute` for ``foot_model="flat"`` through the compiled tick (same numbers
        as the numpy path to rounding; ``tests/test_double_stance.py``)."""
        thr = self.pad_load_threshold
        loaded = {"left": loaded_pads(contact_of(contacts, "left"), thr)}
        loaded["right"] = loaded_pads(contact_of(contacts, "right"), thr)
        A, b, Bk, targets = self._tick_fused(fused, q, v, reference_floats(reference), loaded)
        res, status, w = self._share(
            A,
            b,
            contacts,
            sharing_weights,
            normal_force_min,
            normal_force_max,
            loaded,
            False,
            Bk,
            foot_pitch_reference,
        )
        n_eq = A.shape[0]
        if n_eq not in fused._rows:  # later ticks write their rows into the QP's own inputs
            rows = self._qps(n_eq)[0].kernel_rows()
            if rows is not None and rows[0].shape == A.shape:
                fused.use_rows(n_eq, *rows)
        u = res.u
        fused.result(u if u.shape[0] == N_U_FLAT else u[:N_U_FLAT])
        a = fused.a.copy()
        out = fused.out.copy()
        return DoubleStanceCommand(
            fused.tau.copy(),
            targets.acc,
            a[:3].copy(),
            a,
            {"left": out[0:2], "right": out[2:4]},
            {"left": out[8:11], "right": out[11:14]},
            {"left": out[4:6], "right": out[6:8]},
            w,
            status,
            res,
            targets,
        )

    def _fused_tick(self) -> _dsk.FlatTick | None:
        """The compiled flat-foot tick (``None`` without a compiler: the numpy path runs)."""
        fused = self._fused
        if fused is None:
            tick_fn, result_fn = _dsk.load("ds_tick"), _dsk.load("ds_result")
            if tick_fn is None or result_fn is None:
                self.use_kernel = False
                return None
            try:
                fused = _dsk.FlatTick(self, tick_fn, result_fn)
            except ConfigurationError:  # Pinocchio's data not exposed as views: numpy path
                self.use_kernel = False
                return None
            self._fused = fused
        return fused

    def _tick_fused(self, fused, q, v, ref, loaded):
        """:meth:`_tick_flat` and the torso targets through ``ds_tick``: one
        ``computeAllTerms`` pass plus the frame, subtree-COM and Jacobian calls, the rest in C.

        Returns:
            ``(A, b, [B | a0], targets)`` (the arrays are the kernel's buffers).
        """
        model, data = self._model, self._data
        key = (loaded["left"], loaded["right"])
        hit = self._fused_layouts.get(key)
        if hit is None:
            layout = tuple(
                (side, 3, None) if lp[0] and lp[1] else (side, 2, 0 if lp[0] else 1)
                for side, lp in zip(SIDES, key, strict=True)
            )
            st = self._tick_structure(layout)
            flat_sides = tuple(s for s, nrow, _ in layout if nrow == 3)
            hit = self._fused_layouts[key] = (layout, st[1], st[5], flat_sides)
        layout, n_eq, A0, flat_sides = hit
        fused.set_layout(layout, A0)
        vc = fused.vc
        vc[:] = v
        for i in self._locked_v:
            vc[i] = 0.0
        fused.q[:] = q
        if self.passive_torque is not None and self._passive_matters:
            fused.tk[:] = self.passive_torque(q, v)
        fused.ptab[7:13] = ref
        fused.ptab[19] = self.contact_damping
        if fused.gains is not self.gains or fused.pitch_reference is not self.pitch_reference:
            fused.set_gains(self.gains, self.pitch_reference)  # (replaced by a caller)
        pin.computeAllTerms(model, data, q, vc)
        pin.updateFramePlacements(model, data)
        for J6, facc, fid in zip(fused.J6, fused.facc, self._foot_frames, strict=True):
            J6[...] = pin.getFrameJacobian(model, data, fid, _LWA)
            facc[:] = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector
        pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, True)
        for Jc, j in zip(fused.Jc, self._hip_joints, strict=True):
            Jc[...] = pin.jacobianSubtreeCenterOfMass(model, data, j)
        A, b, Bk = fused.tick()
        rolling = []
        if self.roll_gains is not None:  # feet on one pad: their pitch tasks (_roll_rows)
            geo = fused.geo
            for f, ((side, nrow, kp_), fid) in enumerate(
                zip(layout, self._foot_frames, strict=True)
            ):
                if nrow == 2:
                    R = data.oMf[fid].rotation
                    theta = math.atan2(R[0, 2], R[0, 0])
                    rolling.append((side, kp_, fused.J6[f], fused.facc[f][4], geo[12 + f], theta))
        self._rolling = rolling
        # (the kernel's buffers: last_terms reads them before the next tick overwrites both)
        self._last_eval = (q, vc, fused.geo[8:12], flat_sides)
        return A, b, Bk, TorsoTargets._make(fused.targets.copy())  # (its five rows)

    def pad_points(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Side -> ``(2, 2)`` world ``(x, z)`` of the heel and metatarsal pads' lowest points
        (their contact points on the ground) [m]."""
        model, data = self.control_model.model, self.control_model.data
        pin.framesForwardKinematics(model, data, q)
        out = {}
        for side, fids in self._pad_frames.items():
            pts = np.empty((2, 2))
            for k, (fid, r) in enumerate(zip(fids, self._pad_radius, strict=True)):
                p = data.oMf[fid].translation
                pts[k] = (p[0], p[2] - r)
            out[side] = pts
        return out

    def build_equalities_flat(
        self,
        terms: ControlModelTerms,
        pads: Mapping[str, np.ndarray],
        pinned_pad: Mapping[str, int],
        torso_acc: np.ndarray,
        tau_known: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The equality rows of ``foot_model="flat"`` and ``a = a0 + B u[:14]``.

        A foot with both pads on the ground is kept from rolling (3 rows; its wrench
        ``w = (F_x, F_z, M_y)`` about its reference point is ``G f`` of its two pad forces); a
        foot on one pad only (``pinned_pad[side]`` = 0 heel, 1 metatarsal) is pinned there and
        rolls about it (2 rows, ``w`` = that pad's force). ``terms`` must come from
        ``evaluate(q, v, refs, flat=<the flat sides>)`` with ``refs`` the reference points
        (the pinned pad's point for a pinned foot).

        Returns:
            ``(A (n_eq, 20), b (n_eq,), B (nv, 14), a0 (nv,))`` with ``n_eq`` = 9 + contact
            rows (13 to 15).
        """
        st = self._flat_structure(terms, pinned_pad)
        k, n_rows, n_eq = st.keep, st.n_rows, st.n_eq
        J = np.concatenate([c.jacobian for c in terms.contacts])  # (n_rows, nv)
        rhs = st.rhs_template.copy()
        rhs[:, 6 : 6 + n_rows] = J[:, k].T  # J_rᵀ (S_rᵀ columns are in the template)
        rhs[:, 6 + n_rows] = (tau_known - terms.h)[k]
        _, X, info = dposv(terms.M[st.ix], rhs, overwrite_b=1)
        if info != 0:
            raise NoSolutionFound(
                "control-model mass matrix not positive definite", status=str(info)
            )
        # Pad forces -> each contact's multipliers: a flat foot's wrench about its reference
        # point is G f (M_y = r_z f_x − r_x f_z), a pinned foot's is the pinned pad's force.
        G = st.G_template.copy()
        row = 0
        for c in terms.contacts:
            if c.jacobian.shape[0] == 3:
                r = pads[c.side] - c.cop  # (2 pads, (x, z)) from the reference point
                cols = 4 * SIDES.index(c.side)
                G[row + 2, cols : cols + 4] = (r[0, 1], -r[0, 0], r[1, 1], -r[1, 0])
                row += 3
            else:
                row += 2
        B = np.zeros((self.nv, 14))
        a0 = np.zeros(self.nv)
        B[k, :6] = X[:, :6]
        B[k, 6:] = X[:, 6 : 6 + n_rows] @ G
        a0[k] = X[:, 6 + n_rows]
        A = st.A_template.copy()
        b = np.empty(n_eq)
        base = st.base
        A[0:3, :14] = B[base]
        b[0:3] = torso_acc - a0[base]
        A[3 : 3 + n_rows, :14] = J @ B
        b[3 : 3 + n_rows] = -np.concatenate([c.drift for c in terms.contacts]) - J @ a0
        # eqn 57 per leg, with λ_i = f_heel + f_meta: F_i − λ_i + m_i c̈_i = m_i g
        # (the ∓1 entries of λ_i and F_i are in the template).
        mJc, rhs_c = self._leg_com_rows(terms)
        r0 = 3 + n_rows
        A[r0 : r0 + 4, :14] += mJc @ B
        b[r0 : r0 + 4] = rhs_c - mJc @ a0
        b[r0 + 4 :] = 0.0  # total normal force copies: N_i − f_h,z − f_m,z = 0
        return A, b, B, a0

    def _bounds(self, flat: bool, loaded, nf_min, nf_max) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of ``u`` (torque limits [N·m], unilateral pad and foot normal
        forces [N], weight-transfer bounds ``nf_min``/``nf_max`` as ``((side, N), ...)``)."""
        normal_force_min, normal_force_max = dict(nf_min), dict(nf_max)
        n_u = self.n_u
        lower = np.full(n_u, -np.inf)
        upper = np.full(n_u, np.inf)
        lower[TAU] = -self.limits[self._act]
        upper[TAU] = self.limits[self._act]
        if flat:
            normal_idx = (("left", 18), ("right", 19))
            for side in SIDES:
                for kp, pad in enumerate(FLAT_INDEX[side]["pads"]):
                    lower[pad[1]] = 0.0
                    if not loaded[side][kp]:
                        upper[pad[1]] = 0.0  # pad off the ground: no force
        else:
            normal_idx = (("left", 7), ("right", 9))
        for side, idx in normal_idx:
            lower[idx] = self.min_normal_force
            if side in normal_force_min:
                lower[idx] = normal_force_min[side]
            if side in normal_force_max:
                upper[idx] = normal_force_max[side]
            if not lower[idx] <= upper[idx]:
                raise ParameterError(
                    f"normal_force_max[{side!r}]",
                    upper[idx],
                    f">= the lower bound {lower[idx]:g} N",
                )
        return lower, upper

    def compute(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        reference: Any,
        contacts: Any,
        sharing_weights: np.ndarray | None = None,
        normal_force_max: Mapping[str, float] | None = None,
        normal_force_min: Mapping[str, float] | None = None,
        cop_acceleration: Mapping[str, np.ndarray] | None = None,
        foot_pitch_reference: Mapping[str, tuple[float, float, float]] | None = None,
    ) -> DoubleStanceCommand:
        """One controller tick.

        Args:
            t: Time [s] (kept for logs and a uniform controller API).
            q: Configuration ``(nq,)`` [m, rad].
            v: Velocity ``(nv,)`` [m/s, rad/s].
            reference: SLIP sample with ``pos``, ``vel``, ``acc`` ``(2,)``.
            contacts: Measured contacts (``sim.contacts``): per side ``cop``,
                ``normal_force`` [N].
            sharing_weights: ``(f_l, f_r)`` [N] for eqns 53–55 instead of the measured
                vertical forces (e.g. a scheduled weight transfer).
            normal_force_max: Side -> upper bound of that foot's normal force [N] (a
                weight-transfer schedule ramps it to 0 before lift-off).
            normal_force_min: Side -> lower bound [N] (default ``min_normal_force``).
            cop_acceleration: Side -> COP-path acceleration ``(2,)`` [m/s²] (default 0).
            foot_pitch_reference: Side -> ``(θ_ref, θ̇_ref, θ̈_ref)`` rear-foot pitch reference
                [rad, rad/s, rad/s²] of the roll tasks (used with ``roll_gains`` while that
                foot rests on one pad).

        Returns:
            :class:`DoubleStanceCommand`.

        Raises:
            ParameterError: malformed inputs.
            NoSolutionFound: no torques satisfy the constraints (even relaxed).
        """
        q = fast_vector("q", q, self._nq, "m, rad")
        v = fast_vector("v", v, self.nv, "m/s, rad/s")
        flat = self.foot_model == "flat"
        if flat and self.use_kernel:
            fused = self._fused if self._fused is not None else self._fused_tick()
            if fused is not None:
                return self._compute_fused(
                    fused,
                    q,
                    v,
                    reference,
                    contacts,
                    sharing_weights,
                    normal_force_min,
                    normal_force_max,
                    foot_pitch_reference,
                )
        fallback = False
        pos, vel, acc = reference_arrays(reference)
        targets = compute_torso_targets(
            q[:3], v[:3], pos, vel, acc, self.gains, self.pitch_reference, check=False
        )
        if self.passive_torque is not None and (self._passive_matters or not flat):
            tau_known = np.asarray(self.passive_torque(q, v), dtype=float)
        else:
            tau_known = self._zero_nv  # acts on the locked midfeet only: no effect
        loaded = None
        if flat:
            thr = self.pad_load_threshold
            loaded = {s: loaded_pads(contact_of(contacts, s), thr) for s in SIDES}
            A, b, Bk, pads, cops = self._tick_flat(q, v, loaded, targets.acc, tau_known)
        else:
            cops = {}
            for side in SIDES:
                cops[side], fb = self._cop(contacts, side, q)
                fallback = fallback or fb
            terms = self.control_model.evaluate(q, v, cops)
            A, b, B, a0 = self.build_equalities(terms, targets.acc, tau_known, cop_acceleration)
            self._last_terms, self._last_eval = terms, None

        res, status, w = self._share(
            A,
            b,
            contacts,
            sharing_weights,
            normal_force_min,
            normal_force_max,
            loaded,
            fallback,
            Bk if flat else None,
            foot_pitch_reference,
        )
        u = res.u[: self.n_u]
        tau = np.zeros(self.nv)
        tau[self._act] = u[TAU]
        if flat:
            a = np.zeros(self.nv)
            a[self._keep] = Bk[:, 14] + Bk[:, :14] @ u[:14]
            contact_force, hip = {}, {}
            ul = u.tolist()
            for s in SIDES:
                idx = FLAT_INDEX[s]
                (hx, hz), (mx, mz) = idx["pads"]
                fz_h, fz_m = ul[hz], ul[mz]
                fz = fz_h + fz_m
                contact_force[s] = np.array((ul[hx] + ul[mx], fz))
                if fz > COP_MIN_FORCE:  # predicted COP: normal-force-weighted pad points
                    (hx_, hz_), (mx_, mz_) = pads[s].tolist()
                    cops[s] = np.array(
                        ((fz_h * hx_ + fz_m * mx_) / fz, (fz_h * hz_ + fz_m * mz_) / fz)
                    )
                hip[s] = np.array((ul[idx["force"][0]], ul[idx["force"][1]], ul[idx["tau"][0]]))
        else:
            a = a0 + B @ u[:10]
            contact_force = {s: u[list(U_INDEX[s]["lam"])].copy() for s in SIDES}
            hip = {
                s: np.array(
                    [u[U_INDEX[s]["force"][0]], u[U_INDEX[s]["force"][1]], u[U_INDEX[s]["tau"][0]]]
                )
                for s in SIDES
            }
        return DoubleStanceCommand(
            tau, targets.acc, a[:3].copy(), a, contact_force, hip, cops, w, status, res, targets
        )


def loaded_pads(contact: Any, threshold: float = 0.0) -> tuple[bool, bool]:
    """``(heel loaded, metatarsal loaded)`` of a measured foot contact, ``(True, True)`` when
    it does not say (no sphere detail, or neither pad loaded: the foot is taken as flat);
    ``threshold`` [N] as :func:`_loaded_pads`."""
    pads = getattr(contact, "pads_loaded", None)  # the simulator's FootContact
    lp = pads(threshold) if pads is not None else _loaded_pads(contact, threshold)
    return (True, True) if lp is None or not any(lp) else lp


def _loaded_pads(contact: Any, threshold: float = 0.0) -> tuple[bool, bool] | None:
    """``(heel loaded, metatarsal loaded)`` from a measured foot contact's spheres, or
    ``None`` when the contact does not report its spheres. With both pads on the ground, one
    whose normal force is below ``threshold`` [N] counts as unloaded (the foot rolls on the
    other)."""
    spheres = getattr(contact, "spheres", None)
    if not spheres:
        return None
    return pads_loaded_from(((pad_kind(s.name), s.normal_force) for s in spheres), threshold)
