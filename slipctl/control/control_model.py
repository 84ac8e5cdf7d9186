"""The Pinocchio control models of the stance controllers ([Millard2011] Fig. 6A, 6C, 6E).

The multibody gait model has a compliant two-segment foot (a passive midfoot spring-damper and
volumetric pads). The controllers use an approximation with a **rigid foot pinned at the
centre of pressure** (COP):

* the same Pinocchio model (same URDF), with the midfoot joint of each stance foot **locked**
  at its current angle: its velocity and acceleration are zero. Locking joint ``j`` at
  ``q_j`` leaves the mass matrix and bias forces of the other coordinates equal to the rows and
  columns of ``M(q)`` and ``h(q, v)`` (with ``v_j = 0``) that do not belong to ``j`` — exactly
  what ``pin.buildReducedModel`` builds, without rebuilding a model every tick (checked
  against it in ``tests/test_stance.py``);
* each stance foot pinned at its measured COP by a point constraint in ``x`` and ``z``
  (world): the foot may roll about the pin, and the pin translates at ``ẋ_COP``, so the
  material point of the foot at the COP has the classical acceleration of the COP path
  (``a_pin``, zero for a constant COP speed).

With ``r`` the retained (not locked) coordinates, the control model is

.. math::

    M_r a_r + h_r = S_r^T \\tau + J_{c,r}^T \\lambda, \\qquad
    J_{c,r} a_r + \\dot J_c v = a_{pin}

(eqns 38 and 56 in matrix form). Every term comes from Pinocchio: ``crba``,
``nonLinearEffects``, frame Jacobians (LOCAL_WORLD_ALIGNED) and classical frame accelerations
with ``a = 0`` for the drift ``J̇ v``. No dynamics are written by hand here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv

from ..errors import ModelError, ParameterError

SIDES = ("left", "right")
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Rows of a 6-D frame Jacobian kept for a pin (x, z) and a flat foot (x, z, ω_y).
_ROWS_PIN = np.array([0, 2])
_ROWS_FLAT = np.array([0, 2, 4])


@dataclass(frozen=True)
class LegLayout:
    """Indices of one leg in the Pinocchio model.

    Attributes:
        side: ``"left"`` or ``"right"``.
        actuated_v: Velocity indices of the hip, knee and ankle joints (in that order).
        midfoot_v: Velocity index of the passive midfoot joint, ``None`` if the model has none.
        hip_joint: Pinocchio joint id of the hip.
        foot_frame: Frame id of a frame on the rear foot (the ankle joint's body); the COP pin
            is attached to that body.
        leg_v: All velocity indices of the leg (actuated and midfoot).
    """

    side: str
    actuated_v: tuple[int, int, int]
    midfoot_v: int | None
    hip_joint: int
    foot_frame: int
    leg_v: tuple[int, ...]


@dataclass(frozen=True)
class BipedLayout:
    """Which coordinates of a planar biped are the torso, the legs and the feet.

    Attributes:
        base_v: Velocity indices of ``(x, z, pitch)`` of the torso COM.
        legs: ``{"left": LegLayout, "right": LegLayout}``.
        torso_mass: Mass of the torso body alone [kg] (for the net-wrench bookkeeping of
            eqns 47–49).
        torso_inertia: Torso moment of inertia about its COM, sagittal axis [kg·m²].
    """

    base_v: tuple[int, int, int]
    legs: dict[str, LegLayout]
    torso_mass: float
    torso_inertia: float

    @classmethod
    def from_model(cls, model: pin.Model, foot_frame: str = "{side}_ankle") -> BipedLayout:
        """Build the layout from joint names (ARCHITECTURE.md naming contract).

        Joints ``base_x, base_z, base_pitch, {side}_{hip,knee,ankle}`` are required,
        ``{side}_midfoot`` is optional.

        Args:
            model: A planar Pinocchio model with the chain base.
            foot_frame: Name pattern of a frame attached to the rear foot.

        Raises:
            ModelError: if a required joint or frame is missing.
        """

        def idx_v(name: str) -> int:
            if not model.existJointName(name):
                raise ModelError("<pinocchio model>", f"joint {name!r} not found", missing=[name])
            return int(model.idx_vs[model.getJointId(name)])

        base = tuple(idx_v(n) for n in ("base_x", "base_z", "base_pitch"))
        legs = {}
        for side in SIDES:
            act = tuple(idx_v(f"{side}_{j}") for j in ("hip", "knee", "ankle"))
            mid = idx_v(f"{side}_midfoot") if model.existJointName(f"{side}_midfoot") else None
            fname = foot_frame.format(side=side)
            if not model.existFrame(fname):
                raise ModelError("<pinocchio model>", f"frame {fname!r} not found", missing=[fname])
            fid = int(model.getFrameId(fname))
            ankle_joint = model.getJointId(f"{side}_ankle")
            if model.frames[fid].parentJoint != ankle_joint:
                raise ModelError(
                    "<pinocchio model>",
                    f"frame {fname!r} is not on the rear foot (its joint is "
                    f"{model.names[model.frames[fid].parentJoint]!r}, expected {side}_ankle)",
                )
            leg_v = act + ((mid,) if mid is not None else ())
            legs[side] = LegLayout(side, act, mid, int(model.getJointId(f"{side}_hip")), fid, leg_v)
        torso_joint = model.getJointId("base_pitch")
        inertia = model.inertias[torso_joint]
        return cls(base, legs, float(inertia.mass), float(inertia.inertia[1, 1]))


def layout_of(robot: Any) -> tuple[pin.Model, BipedLayout]:
    """``(model, layout)`` of a :class:`~slipctl.multibody.HumanModel`-like object or a bare
    ``pin.Model``."""
    model = robot if isinstance(robot, pin.Model) else getattr(robot, "model", None)
    if not isinstance(model, pin.Model):
        raise ParameterError("robot", type(robot).__name__, "a pin.Model or an object with .model")
    return model, BipedLayout.from_model(model)


class PointContactTerms(NamedTuple):
    """Kinematics of one stance foot's contact in the control model (world x–z rows).

    A pin (the paper's model) has 2 rows: the foot's material point at the COP. A flat foot
    (``flat=True``) adds a third row, the foot's angular velocity about ``y``: the foot may
    not roll, and the multiplier gains a couple ``M_y`` about the COP.

    Attributes:
        side: Stance side.
        cop: The pin position ``(x, z)`` [m] (the measured COP).
        jacobian: ``(2 or 3, nv)`` Jacobian: point ``(ẋ, ż)`` [m] (and ``ω_y`` [-]).
        drift: ``J̇ v`` ``(2 or 3,)`` [m/s², rad/s²] (classical acceleration at ``a = 0``).
        velocity: Velocity of those rows ``(2 or 3,)`` [m/s, rad/s] in the control-model state.
        flat: Whether the rotation row is present.
    """

    side: str
    cop: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    velocity: np.ndarray
    flat: bool = False


class ControlModelTerms(NamedTuple):
    """The control model evaluated at one state (full coordinates; ``keep`` selects ``r``).

    Attributes:
        q: Configuration [m, rad].
        v: Control-model velocity (locked midfoot velocities set to 0) [m/s, rad/s].
        M: ``(nv, nv)`` joint-space inertia [kg, kg·m, kg·m²].
        h: ``(nv,)`` bias forces ``C v + g`` [N, N·m].
        contacts: One :class:`PointContactTerms` per stance foot.
        locked: Locked velocity indices.
        keep: Retained velocity indices (the coordinates ``r`` of the control model).
    """

    q: np.ndarray
    v: np.ndarray
    M: np.ndarray
    h: np.ndarray
    contacts: tuple[PointContactTerms, ...]
    locked: tuple[int, ...]
    keep: np.ndarray


class ControlModel:
    """A Pinocchio control model: the gait model's URDF with stance midfeet locked and COP pins.

    Owns its own ``pin.Data`` (never the simulator's).

    Args:
        robot: A :class:`~slipctl.multibody.HumanModel` (anything with ``.model``) or a
            ``pin.Model`` following the naming contract of ARCHITECTURE.md.
    """

    def __init__(self, robot: Any):
        self.model, self.layout = layout_of(robot)
        self.data = self.model.createData()
        self.nv = self.model.nv
        self._zero_v = np.zeros(self.nv)
        self._keep_cache: dict[tuple[int, ...], np.ndarray] = {}
        # Lower triangle of M as flat indices into M and into Mᵀ (computeAllTerms fills the
        # upper triangle only).
        lo_i, lo_j = np.tril_indices(self.nv, -1)
        self._tril_flat = lo_i * self.nv + lo_j
        self._triu_flat = lo_j * self.nv + lo_i
        # Per stance side: (locked, keep, midfoot index or None).
        self._stance_index = {}
        for side in SIDES:
            locked = self.locked_for((side,))
            keep = np.array([i for i in range(self.nv) if i not in locked], dtype=int)
            self._keep_cache[locked] = keep
            self._stance_index[side] = (locked, keep, locked[0] if locked else None)
        self._stance_frame: tuple | None = None
        self._foot_frame = {s: self.layout.legs[s].foot_frame for s in SIDES}
        self._omega_y = {s: self._omega_terms(self._foot_frame[s]) for s in SIDES}
        # Row selectors of a 6-D frame Jacobian (entry [:, 4] set per call to the lever).
        self._point_rows_pin = np.zeros((2, 6))
        self._point_rows_pin[0, 0] = self._point_rows_pin[1, 2] = 1.0
        self._point_rows_flat = np.zeros((3, 6))
        self._point_rows_flat[0, 0] = self._point_rows_flat[1, 2] = 1.0
        self._point_rows_flat[2, 4] = 1.0

    def _omega_terms(self, fid: int) -> list[tuple[int, float]] | None:
        """``[(v index, ±1)]`` with ``ω_y = Σ ±v_i`` of a frame's body (planar chain: every
        revolute axis is ±y, so the Jacobian's ω_y row is constant); ``None`` if the row is
        not made of ±1 and 0 (then the Jacobian row is used)."""
        data = self.model.createData()
        row = pin.computeFrameJacobian(self.model, data, pin.neutral(self.model), fid, _LWA)[4]
        terms = []
        for i, s in enumerate(row.tolist()):
            if abs(s) < 1e-12:
                continue
            if abs(abs(s) - 1.0) > 1e-12:
                return None
            terms.append((i, 1.0 if s > 0 else -1.0))
        return terms

    def locked_for(self, stance_sides: Sequence[str]) -> tuple[int, ...]:
        """Midfoot velocity indices locked when ``stance_sides`` are on the ground."""
        out = []
        for s in stance_sides:
            mid = self.layout.legs[s].midfoot_v
            if mid is not None:
                out.append(mid)
        return tuple(sorted(out))

    def evaluate(
        self,
        q: np.ndarray,
        v: np.ndarray,
        cops: Mapping[str, np.ndarray],
        flat: Sequence[str] = (),
    ) -> ControlModelTerms:
        """Evaluate ``M``, ``h``, the COP-pin Jacobians and drifts at ``(q, v)``.

        Args:
            q: Multibody configuration ``(nq,)`` [m, rad].
            v: Multibody velocity ``(nv,)`` [m/s, rad/s]; the velocities of the locked
                (stance) midfeet are replaced by 0.
            cops: Stance side -> measured COP ``(x, z)`` in the world [m]; the foot is pinned
                there.
            flat: Sides whose foot is also kept from rolling (a third, rotation row).

        Returns:
            :class:`ControlModelTerms`.
        """
        model, data = self.model, self.data
        sides = tuple(cops)
        locked = self.locked_for(sides)
        vc = np.array(v, dtype=float)
        if locked:
            vc[list(locked)] = 0.0
        M = pin.crba(model, data, q)
        h = pin.nonLinearEffects(model, data, q, vc)
        pin.forwardKinematics(model, data, q, vc, self._zero_v)
        pin.computeJointJacobians(model, data, q)
        terms = []
        for side in sides:
            fid = self.layout.legs[side].foot_frame
            cop = np.asarray(cops[side], dtype=float)
            is_flat = side in flat
            J6 = pin.getFrameJacobian(model, data, fid, _LWA)
            p = pin.updateFramePlacement(model, data, fid).translation
            lx, _, lz, _, alpha, _ = pin.getFrameClassicalAcceleration(
                model, data, fid, _LWA
            ).vector.tolist()
            vx, _, vz, _, w, _ = pin.getFrameVelocity(model, data, fid, _LWA).vector.tolist()
            cx, cz = cop.tolist()
            rx, rz = cx - float(p[0]), cz - float(p[2])
            # Material point at r from the frame origin: v_p = v_f + ω × r, planar (ω along y).
            J = J6[_ROWS_FLAT if is_flat else _ROWS_PIN]
            wy = J6[4]
            J[0] += rz * wy
            J[1] -= rx * wy
            # Classical acceleration at a = 0: a_p = a_f + α × r + ω × (ω × r).
            dx, dz = lx + alpha * rz - w * w * rx, lz - alpha * rx - w * w * rz
            ux, uz = vx + w * rz, vz - w * rx
            if is_flat:
                drift = np.array((dx, dz, alpha))
                velocity = np.array((ux, uz, w))
            else:
                drift = np.array((dx, dz))
                velocity = np.array((ux, uz))
            terms.append(PointContactTerms(side, cop, J, drift, velocity, is_flat))
        keep = self._keep_cache.get(locked)
        if keep is None:
            keep = np.array([i for i in range(self.nv) if i not in locked], dtype=int)
            self._keep_cache[locked] = keep
        return ControlModelTerms(q, vc, M, h, tuple(terms), locked, keep)

    def evaluate_stance(
        self, q: np.ndarray, v: np.ndarray, side: str, cop: np.ndarray, flat: bool = False
    ) -> ControlModelTerms:
        """:meth:`evaluate` for one stance foot, in one Pinocchio pass (the controller tick).

        ``computeAllTerms`` gives ``M`` (upper triangle, mirrored here), ``h``, the joint
        Jacobians and the joint accelerations at ``a = 0``, so the frame's classical
        acceleration is the drift ``J̇ v``. Equal to ``evaluate(q, v, {side: cop}, (side,) if
        flat else ())`` up to rounding (checked in ``tests/test_stance.py``). The stance
        frame's kinematics are kept, so :meth:`contact_at` can move the pin without another
        Pinocchio pass.

        Args:
            q: Multibody configuration ``(nq,)`` [m, rad] (not validated: a controller tick).
            v: Multibody velocity ``(nv,)`` [m/s, rad/s]; the stance midfoot velocity is
                replaced by 0.
            side: Stance side.
            cop: Pin position ``(x, z)`` in the world [m].
            flat: Add the foot's rotation row.

        Returns:
            :class:`ControlModelTerms` with one contact.
        """
        model, data = self.model, self.data
        locked, keep, mid = self._stance_index[side]
        vc = v.copy()
        if mid is not None:
            vc[mid] = 0.0
        pin.computeAllTerms(model, data, q, vc)
        M = data.M.copy()
        Mf = M.reshape(-1)
        Mf[self._tril_flat] = Mf[self._triu_flat]
        h = data.nle.copy()
        fid = self._foot_frame[side]
        J6 = pin.getFrameJacobian(model, data, fid, _LWA)  # also updates data.oMf[fid]
        px, _, pz = data.oMf[fid].translation.tolist()
        acc = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector.tolist()
        omega = self._omega_y[side]
        if omega is None:
            w = float(J6[4] @ vc)
        else:  # ω_y: the signed sum of the joint rates from the base to the foot
            vl = vc.tolist()
            w = 0.0
            for i, s in omega:
                w += s * vl[i]
        self._stance_frame = (side, J6, px, pz, acc, w, vc)
        contact = self.contact_at(cop, flat)
        return ControlModelTerms(q, vc, M, h, (contact,), locked, keep)

    def contact_at(self, cop: np.ndarray, flat: bool = False) -> PointContactTerms:
        """Contact terms of the last :meth:`evaluate_stance` foot pinned at ``cop`` instead.

        Args:
            cop: Pin position ``(x, z)`` in the world [m].
            flat: Add the foot's rotation row.
        """
        side, J6, px, pz, acc, w, vc = self._stance_frame
        lx, _, lz, _, alpha, _ = acc
        cop = np.asarray(cop, dtype=float)
        cx, cz = cop.tolist()
        rx, rz = cx - px, cz - pz
        # Material point at r from the frame origin: v_p = v_f + ω × r, planar (ω along y):
        # rows (x, z[, ω_y]) of the frame Jacobian, J_x + r_z J_ωy and J_z − r_x J_ωy.
        P = self._point_rows_flat if flat else self._point_rows_pin
        P[0, 4] = rz
        P[1, 4] = -rx
        J = P @ J6
        # Classical acceleration at a = 0: a_p = a_f + α × r + ω × (ω × r).
        dx, dz = lx + alpha * rz - w * w * rx, lz - alpha * rx - w * w * rz
        drift = np.array((dx, dz, alpha) if flat else (dx, dz))
        return PointContactTerms(side, cop, J, drift, J @ vc, flat)

    def forward(
        self,
        terms: ControlModelTerms,
        tau: np.ndarray,
        pin_acceleration: Mapping[str, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Constrained forward dynamics of the control model (used to check the controllers).

        Solves ``M_r a_r + h_r = τ_r + J_rᵀ λ``, ``J_r a_r + J̇v = a_pin`` for ``a`` and ``λ``
        (``r``: the coordinates that are not locked).

        Args:
            terms: From :meth:`evaluate`.
            tau: Generalised forces ``(nv,)`` [N, N·m] (entries of locked coordinates ignored).
            pin_acceleration: Side -> COP-path acceleration ``(2,)`` [m/s²] (default 0).

        Returns:
            ``(a, lam)``: accelerations ``(nv,)`` (0 on locked coordinates) [m/s², rad/s²] and
            the stacked ground forces on the feet at the pins, ``(x, z)`` [N] per contact (and
            the couple ``M_y`` [N·m] of a flat foot).
        """
        k = terms.keep
        nr, nc = len(k), sum(c.jacobian.shape[0] for c in terms.contacts)
        Mr = terms.M[np.ix_(k, k)]
        J = np.vstack([c.jacobian[:, k] for c in terms.contacts]) if nc else np.zeros((0, nr))
        rhs_c = _pin_rhs(terms, pin_acceleration)
        K = np.zeros((nr + nc, nr + nc))
        K[:nr, :nr] = Mr
        K[:nr, nr:] = -J.T
        K[nr:, :nr] = J
        sol = np.linalg.solve(K, np.concatenate((np.asarray(tau)[k] - terms.h[k], rhs_c)))
        a = np.zeros(self.nv)
        a[k] = sol[:nr]
        return a, sol[nr:]


def _pin_rhs(
    terms: ControlModelTerms, pin_acceleration: Mapping[str, np.ndarray] | None
) -> np.ndarray:
    """``a_pin − J̇v`` stacked over the contacts [m/s²]."""
    parts = []
    for c in terms.contacts:
        a_pin = np.zeros(len(c.drift))
        if pin_acceleration and c.side in pin_acceleration:
            a_pin[:2] = pin_acceleration[c.side]
        parts.append(a_pin - c.drift)
    return np.concatenate(parts) if parts else np.zeros(0)


class FeedbackLinearization:
    """The square feedback-linearization system of eqn 40 (eqn 58 when prescribed rows are
    enough), in KKT form with a fixed index structure (built once, filled every tick).

    Unknowns ``x = (a (nv), τ_u (n_u), τ_lock (n_l), λ (n_c))`` and rows

    * dynamics: ``M a − S_uᵀ τ_u − E_lᵀ τ_lock − J_cᵀ λ = τ_known − h`` (eqn 38),
    * pins: ``J_c a = a_pin − J̇_c v``,
    * locks: ``a[locked] = 0`` (the rigid control-model foot; ``τ_lock`` is the joint's
      internal torque),
    * outputs: ``a[prescribed] = values`` (torso targets of eqns 32–34, optionally the swing
      accelerations),

    with ``n_prescribed = n_u`` so the system is square. The solve is one LAPACK ``dgesv``.

    Args:
        nv: Number of velocity coordinates.
        locked: Locked velocity indices.
        unknown_tau: Velocity indices of the unknown joint torques.
        prescribed: Velocity indices whose accelerations are prescribed.
        n_contact_rows: Number of contact rows (2 per pin, 3 per flat foot).

    Raises:
        ParameterError: if the system would not be square.
    """

    def __init__(
        self,
        nv: int,
        locked: Sequence[int],
        unknown_tau: Sequence[int],
        prescribed: Sequence[int],
        n_contact_rows: int,
    ):
        nu, nl, nc = len(unknown_tau), len(locked), int(n_contact_rows)
        if len(prescribed) != nu:
            raise ParameterError(
                "prescribed", list(prescribed), f"{nu} indices (one per unknown torque)"
            )
        self.nv, self.nu, self.nl, self.nc = nv, nu, nl, nc
        self.n = n = nv + nu + nl + nc
        K = np.zeros((n, n))
        for i, j in enumerate(unknown_tau):
            K[j, nv + i] = -1.0
        for i, j in enumerate(locked):
            K[j, nv + nu + i] = -1.0
            K[nv + nc + i, j] = 1.0
        for i, j in enumerate(prescribed):
            K[nv + nc + nl + i, j] = 1.0
        self._template = np.asfortranarray(K)
        # Work matrix in LAPACK's layout: the fixed entries stay, the blocks of M and J are
        # rewritten every tick, and dgesv factors a copy of it.
        self._K = self._template.copy(order="F")
        self._lam = slice(nv + nu + nl, n)
        self._zero_locks = np.zeros(nl)

    def _assemble(self, K, M, h, J, rhs_contact, tau_known, prescribed_values):
        """Write the blocks of ``M`` and ``J`` into ``K`` (its other entries are the fixed
        ones of the template) and build a new right-hand side."""
        nv, nc = self.nv, self.nc
        K[:nv, :nv] = M
        if nc:
            np.negative(J.T, out=K[:nv, self._lam])
            K[nv : nv + nc, :nv] = J
        rhs = np.concatenate((tau_known - h, rhs_contact, self._zero_locks, prescribed_values))
        return K, rhs

    def solve(
        self,
        M: np.ndarray,
        h: np.ndarray,
        J: np.ndarray,
        rhs_contact: np.ndarray,
        tau_known: np.ndarray,
        prescribed_values: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Solve for ``(a (nv), τ_u (n_u), λ (n_c))``.

        Args:
            M: ``(nv, nv)`` inertia matrix [kg, kg·m²].
            h: ``(nv,)`` bias forces [N, N·m] (with the locked velocities at 0).
            J: ``(n_c, nv)`` stacked pin Jacobians.
            rhs_contact: ``(n_c,)`` ``a_pin − J̇v`` [m/s²].
            tau_known: ``(nv,)`` known generalised forces (passive, swing torques) [N, N·m].
            prescribed_values: ``(n_u,)`` prescribed accelerations [m/s², rad/s²].

        Raises:
            SlipctlError: (``NoSolutionFound``) if the system is singular (e.g. a straight
                knee with the pin under the hip).
        """
        K, rhs = self._assemble(self._K, M, h, J, rhs_contact, tau_known, prescribed_values)
        _, _, x, info = dgesv(K, rhs, overwrite_a=0, overwrite_b=1)
        if info != 0 or not math.isfinite(x.dot(x)):
            from ..errors import NoSolutionFound

            K, rhs = (
                K.copy(),
                self._assemble(K, M, h, J, rhs_contact, tau_known, prescribed_values)[1],
            )
            raise NoSolutionFound(
                "feedback-linearization system is singular",
                problem=(K, rhs),
                status=f"dgesv info {info}",
            )
        nv = self.nv
        return x[:nv], x[nv : nv + self.nu], x[self._lam]
