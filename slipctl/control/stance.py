"""Single-stance torso controller: input–output feedback linearization on the Pinocchio control
model ([Millard2011] Sec. 3.1, eqns 38–46).

The control model (:mod:`slipctl.control.control_model`) is the gait model with the stance
midfoot locked and the stance foot pinned at its measured COP. Its equations of motion (eqn 38,
``M a + h = Sᵀτ + J_cᵀλ``) with the COP pin (``J_c a + J̇_c v = a_pin``) and the torso
targets of eqns 32–34 (``a_torso = (ẍ_S + ν_x, z̈_S + ν_z, ν_θ)``, eqn 39) are one square
linear system in the accelerations ``a``, the pin force ``λ`` and the three stance torques
(eqn 40: three equations linear in the three stance torques once ``a`` and ``λ`` are
eliminated). The swing leg is part of the same model, so its reaction on the hip
(``F_SW, τ_SW`` of eqn 38) is included exactly: it is given either as swing-joint torques
(the swing controller's output; the swing accelerations are then unknowns) or as swing-joint
accelerations (the swing torques are then unknowns, returned in ``tau``).

The state mapping of eqns 41–46 is the identity here: the control model uses the gait model's
own coordinates (the stance midfoot velocity is set to 0 because it is locked).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .._validate import require_array, require_choice, require_finite, require_positive
from ..errors import ParameterError
from ._stance_kernel import StanceKernel, load_kernel
from .control_model import _LWA, SIDES, ControlModel, ControlModelTerms, FeedbackLinearization
from .targets import TorsoGains, TorsoTargets, torso_targets_from_floats

PassiveTorque = Callable[[np.ndarray, np.ndarray], np.ndarray]
_ABSENT = object()
FOOT_MODELS = ("pin", "flat")


@dataclass(frozen=True)
class SwingCommand:
    """What the swing controller asks of the swing leg's hip, knee and ankle.

    Exactly one of ``tau`` and ``acc`` is given.

    Attributes:
        tau: Swing hip, knee, ankle torques ``(3,)`` [N·m].
        acc: Swing hip, knee, ankle accelerations ``(3,)`` [rad/s²]; the torques that realise
            them (computed torque in the coupled control model) are returned by the stance
            controller.
    """

    tau: np.ndarray | None = None
    acc: np.ndarray | None = None

    def __post_init__(self) -> None:
        if (self.tau is None) == (self.acc is None):
            raise ParameterError("swing_command", self, "exactly one of tau or acc")
        if self.tau is not None:
            object.__setattr__(self, "tau", fast_vector("swing_command.tau", self.tau, 3, "N·m"))
        if self.acc is not None:
            object.__setattr__(
                self, "acc", fast_vector("swing_command.acc", self.acc, 3, "rad/s^2")
            )


class StanceCommand(NamedTuple):
    """Result of one single-stance controller tick.

    Attributes:
        tau: Joint torques ``(nv,)`` [N·m]: stance hip/knee/ankle from eqn 40, swing
            hip/knee/ankle as commanded (or computed), zero on the base and midfoot joints.
        torso_acc_cmd: Commanded torso accelerations (eqns 32–34) ``(3,)`` [m/s², rad/s²].
        torso_acc_pred: Torso accelerations the control model predicts for ``tau`` ``(3,)``.
        acc_pred: All control-model accelerations ``(nv,)`` (0 on the locked midfoot).
        contact_force_pred: Ground force on the stance foot expected by the control model,
            world ``(x, z)`` [N].
        cop: The centre of pressure the control model expects, world ``(x, z)`` [m]: the pin
            (the measured COP, or a support edge), or for ``foot_model="flat"`` the point
            where the predicted ground force has no moment.
        stance_side: ``"left"`` or ``"right"``.
        status: ``"ok"``, or ``"cop_fallback"`` (no measured COP: the last one or the heel was
            used), ``"torque_clipped"`` (a torque exceeded its limit and was clipped).
        targets: The :class:`~slipctl.control.targets.TorsoTargets` (errors, PD terms).
    """

    tau: np.ndarray
    torso_acc_cmd: np.ndarray
    torso_acc_pred: np.ndarray
    acc_pred: np.ndarray
    contact_force_pred: np.ndarray
    cop: np.ndarray
    stance_side: str
    status: str
    targets: TorsoTargets


def reference_arrays(reference: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(pos, vel, acc)`` of a reference sample (a ``SlipSample`` or anything with ``pos``,
    ``vel``, ``acc`` attributes or keys), each ``(2,)`` [m, m/s, m/s²]."""
    try:
        if hasattr(reference, "acc"):  # a sample object (the common case: no ABC check)
            p, v, a = reference.pos, reference.vel, reference.acc
        elif isinstance(reference, Mapping):
            p, v, a = reference["pos"], reference["vel"], reference["acc"]
        else:
            p, v, a = reference.pos, reference.vel, reference.acc
    except (AttributeError, KeyError):
        raise ParameterError(
            "reference", type(reference).__name__, "an object with pos, vel, acc"
        ) from None
    return (
        fast_vector("reference.pos", p, 2, "m"),
        fast_vector("reference.vel", v, 2, "m/s"),
        fast_vector("reference.acc", a, 2, "m/s^2"),
    )


def reference_floats(reference: Any) -> list[float]:
    """``[x, z, ẋ, ż, ẍ, z̈]`` of a reference sample as Python floats [m, m/s, m/s²]
    (:func:`reference_arrays`, validated the same way; quicker for float arrays)."""
    try:
        p, v, a = reference.pos, reference.vel, reference.acc
    except AttributeError:
        p = v = a = None
    if (
        type(p) is np.ndarray
        and type(v) is np.ndarray
        and type(a) is np.ndarray
        and p.shape == v.shape == a.shape == (2,)
        and p.dtype == v.dtype == a.dtype == np.float64
    ):
        out = p.tolist() + v.tolist() + a.tolist()
        total = out[0] + out[1] + out[2] + out[3] + out[4] + out[5]
        if math.isfinite(total):  # (a finite sum may overflow: then the full check decides)
            return out
    pos, vel, acc = reference_arrays(reference)
    return pos.tolist() + vel.tolist() + acc.tolist()


def fast_vector(name: str, value: Any, n: int, unit: str = "") -> np.ndarray:
    """``value`` as a finite float vector of length ``n`` (cheap check for controller ticks).

    Raises:
        ParameterError: naming ``name`` if the shape is wrong or a value is not finite.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return require_array(name, value, (n,), unit)  # raises with the standard message
    # x·x is finite iff every entry is (or, above ~1e154, it overflowed: then the full check
    # decides); one BLAS call
    if arr.shape != (n,) or not math.isfinite(arr.dot(arr)):
        return require_array(name, value, (n,), unit)  # raises with the standard message
    return arr


def contact_of(contacts: Any, side: str) -> Any:
    """The measured contact of ``side`` from ``contacts`` (a mapping or an object with one
    attribute per side); ``None`` if absent."""
    if contacts is None:
        return None
    if isinstance(contacts, dict):
        return contacts.get(side)
    found = getattr(contacts, side, _ABSENT)  # the simulator's FootContacts: an attribute
    if found is not _ABSENT:
        return found
    if isinstance(contacts, Mapping):
        return contacts.get(side)
    return None


def measured_cop(contact: Any) -> np.ndarray | None:
    """The COP ``(x, z)`` [m] of a measured contact, or ``None`` if it is not in contact or not
    finite."""
    if contact is None:
        return None
    in_contact = getattr(contact, "in_contact", None)
    if in_contact is None and isinstance(contact, Mapping):
        in_contact = contact.get("in_contact", True)
    if in_contact is False:
        return None
    cop = getattr(contact, "cop", None)
    if cop is None and isinstance(contact, Mapping):
        cop = contact["cop"]
    if cop is None:
        return None
    cop = np.asarray(cop, dtype=float)
    if cop.shape != (2,) or not math.isfinite(cop[0] + cop[1]):
        return None
    return cop


def cop_or_last(
    last: dict[str, np.ndarray], contacts: Any, side: str, q: np.ndarray, model, data, fid: int
) -> tuple[np.ndarray, bool]:
    """``(cop (x, z) [m], estimated)``: the measured COP of ``side`` (remembered in ``last``),
    else the last measured one, else the ground point under frame ``fid`` at ``q``
    (``estimated`` True for both fallbacks)."""
    cop = measured_cop(contact_of(contacts, side))
    if cop is not None:
        last[side] = cop
        return cop, False
    if side in last:
        return last[side], True
    import pinocchio as pin

    pin.framesForwardKinematics(model, data, q)
    p = data.oMf[fid].translation
    return np.array([p[0], 0.0]), True


def measured_normal_force(contact: Any) -> float:
    """Measured vertical (normal) contact force [N] of a contact, 0 when absent."""
    if contact is None:
        return 0.0
    if isinstance(contact, dict):
        f = contact.get("normal_force", 0.0)
    else:
        f = getattr(contact, "normal_force", _ABSENT)  # the simulator's FootContact
        if f is _ABSENT:
            f = contact.get("normal_force", 0.0) if isinstance(contact, Mapping) else 0.0
    f = float(f)
    return f if math.isfinite(f) else 0.0


def default_passive_torque(robot: Any) -> PassiveTorque | None:
    """The robot's passive joint torque model ``f(q, v) -> (nv,)`` [N·m], if it has one.

    Uses ``robot.passive_torque(q, v)`` (full ``nv``) if present, otherwise the midfoot
    spring-dampers ``robot.midfoot_torque(q, v)`` placed at ``robot.midfoot_v``.
    """
    fn = getattr(robot, "passive_torque", None)
    if callable(fn):
        return fn
    idx_of = getattr(robot, "midfoot_v", None)
    k = getattr(robot, "midfoot_stiffness", None)
    if idx_of is not None and k is not None:
        # The gait model's midfoot spring-damper τ = −k (q − q0) − c q̇ (HumanModel), with the
        # indices and parameters read once (this runs every tick).
        idx = np.asarray(idx_of, dtype=int)
        c = float(getattr(robot, "midfoot_damping", 0.0))
        q0 = float(getattr(robot, "midfoot_rest_angle", 0.0))
        k = float(k)
        nv = int(robot.model.nv)

        idx_list = idx.tolist()

        def passive(q: np.ndarray, v: np.ndarray) -> np.ndarray:
            out = np.zeros(nv)
            for i in idx_list:  # plain floats: the same IEEE operations as array maths
                out[i] = -k * (float(q[i]) - q0) - c * float(v[i])
            return out

        return passive
    mid_fn = getattr(robot, "midfoot_torque", None)
    if callable(mid_fn):
        idx = np.asarray(robot.midfoot_v, dtype=int)
        nv = int(robot.model.nv)

        def passive_fn(q: np.ndarray, v: np.ndarray) -> np.ndarray:
            out = np.zeros(nv)
            out[idx] = mid_fn(q, v)
            return out

        return passive_fn
    return None


def pad_frame_ids(model: Any, foot_model: str) -> dict[str, tuple[int, int]]:
    """Frame ids of the heel and metatarsal pads per side ``{side: (heel, metatarsal)}``.

    Sides without both ``{side}_heel`` and ``{side}_metatarsal`` frames are left out; the
    ``"flat"`` foot model needs both sides and raises :class:`ParameterError` otherwise.
    """
    frames = {}
    for side in SIDES:
        names = (f"{side}_heel", f"{side}_metatarsal")
        if all(model.existFrame(n) for n in names):
            frames[side] = tuple(int(model.getFrameId(n)) for n in names)
    if foot_model == "flat" and set(frames) != set(SIDES):
        raise ParameterError("foot_model", foot_model, "'pin' (no {side}_heel/_metatarsal frames)")
    return frames


def effort_limits(robot: Any, nv: int) -> np.ndarray:
    """Per-coordinate torque limits ``(nv,)`` [N·m] (``inf`` where unknown or zero)."""
    lim = getattr(robot, "effort_limit", None)
    if lim is None:
        model = getattr(robot, "model", robot)
        lim = np.asarray(getattr(model, "effortLimit", np.full(nv, np.inf)), dtype=float)
    lim = np.asarray(lim, dtype=float).ravel()
    if lim.shape != (nv,):
        return np.full(nv, np.inf)
    return np.where(lim > 0, lim, np.inf)


class StanceController:
    """Single-stance torso controller (eqns 32–46) on the Pinocchio control model.

    Args:
        robot: A :class:`~slipctl.multibody.HumanModel` or a ``pin.Model`` with the naming
            contract of ARCHITECTURE.md (works on any planar biped that has it).
        stance_side: Default stance side, ``"left"`` or ``"right"``.
        gains: Torso PD gains (eqns 35–37); the paper's when ``None``.
        passive_torque: ``f(q, v) -> (nv,)`` passive joint torques of the gait model (midfoot
            spring-dampers) [N·m]; taken from ``robot.passive_torque`` when ``None``.
        clip_torques: Clip torques to the robot's effort limits (status ``"torque_clipped"``).
        pitch_reference: ``θ_0`` of eqn 37 as a pitch [rad].
        foot_model: ``"pin"``: the paper's control model, the foot pinned at the measured COP
            and free to roll about it; ``"flat"``: the foot also kept from rolling (a third
            constraint row whose multiplier is a couple, i.e. the COP is predicted rather than
            imposed); when that COP would leave the support (heel-pad to metatarsal-pad
            contact points, less ``support_margin``) the foot is pinned at that edge and rolls
            about it (status ``"rolling"``). See docs/controllers.md for why ``"flat"``
            exists.
        support_margin: Margin inside the pad contact points for ``"flat"`` [m].
    """

    def __init__(
        self,
        robot: Any,
        stance_side: str = "left",
        gains: TorsoGains | None = None,
        passive_torque: PassiveTorque | None = None,
        clip_torques: bool = True,
        pitch_reference: float = 0.0,
        foot_model: str = "pin",
        support_margin: float = 0.005,
    ):
        self.robot = robot
        self.control_model = ControlModel(robot)
        self.layout = self.control_model.layout
        self.nv = self.control_model.nv
        self.stance_side = require_choice("stance_side", stance_side, SIDES)
        self.gains = TorsoGains.paper() if gains is None else gains
        self.passive_torque = (
            passive_torque if passive_torque is not None else default_passive_torque(robot)
        )
        self.clip_torques = bool(clip_torques)
        self.limits = effort_limits(robot, self.nv)
        self.pitch_reference = require_finite("pitch_reference", pitch_reference, "rad")
        self.foot_model = require_choice("foot_model", foot_model, FOOT_MODELS)
        self.support_margin = require_positive(
            "support_margin", support_margin, "m", allow_zero=True
        )
        model = self.control_model.model
        self._pad_frames = pad_frame_ids(model, self.foot_model)
        self._last_cop: dict[str, np.ndarray] = {}
        # frame whose ground point stands in for a COP never measured: the heel, else the foot
        self._cop_fid = {
            s: model.getFrameId(f"{s}_heel")
            if model.existFrame(f"{s}_heel")
            else self.layout.legs[s].foot_frame
            for s in SIDES
        }
        self._last_terms: ControlModelTerms | None = None
        self._zero_nv = np.zeros(self.nv)
        self._zero2 = np.zeros(2)
        self._systems: dict = {}
        self._nq = int(model.nq)
        self._limits_list = self.limits.tolist()
        self._swing_act = {
            s: np.asarray(self.layout.legs["right" if s == "left" else "left"].actuated_v)
            for s in SIDES
        }
        self._swing_act_list = {s: a.tolist() for s, a in self._swing_act.items()}
        #: Use the compiled tick (:mod:`slipctl.control._stance_kernel`) when it can be loaded;
        #: set False to force the Python path (the same numbers to rounding).
        self.use_kernel = True
        self._kernel: StanceKernel | None = None
        self._kernel_systems: dict = {}
        self._last_state: tuple | None = None  # (q, v, side, cop, flat) of a kernel tick

    def __getstate__(self) -> dict:
        """Copies and pickles leave the compiled tick's buffers behind (raw pointers into this
        controller's Pinocchio data); the copy builds its own at its first tick."""
        state = self.__dict__.copy()
        state["_kernel"] = None
        state["_kernel_systems"] = {}
        return state

    @property
    def last_terms(self) -> ControlModelTerms | None:
        """The control model of the last tick (:class:`ControlModelTerms`, with the contact
        the solve used), evaluated on demand after a compiled tick."""
        if self._last_terms is None and self._last_state is not None:
            q, v, side, cop, flat = self._last_state
            cm = self.control_model
            terms = cm.evaluate_stance(q, v, side, cop, flat)
            self._last_terms = terms
        return self._last_terms

    def _cop(self, contacts: Any, side: str, q: np.ndarray) -> tuple[np.ndarray, bool]:
        cm, fid = self.control_model, self._cop_fid[side]
        return cop_or_last(self._last_cop, contacts, side, q, cm.model, cm.data, fid)

    def compute(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        reference: Any,
        contacts: Any,
        swing_command: SwingCommand | np.ndarray | None = None,
        stance_side: str | None = None,
        cop_acceleration: np.ndarray | None = None,
    ) -> StanceCommand:
        """One controller tick.

        Args:
            t: Time [s] (not used by the law; kept for logs and a uniform controller API).
            q: Multibody configuration ``(nq,)`` [m, rad].
            v: Multibody velocity ``(nv,)`` [m/s, rad/s].
            reference: SLIP sample with ``pos``, ``vel``, ``acc`` ``(2,)`` [m, m/s, m/s²].
            contacts: Measured contacts (``sim.contacts(q, v)``): per side ``cop`` (x, z) [m],
                ``normal_force`` [N], ``in_contact``.
            swing_command: :class:`SwingCommand`, or swing hip/knee/ankle torques ``(3,)``
                [N·m]; ``None`` = zero swing torques.
            stance_side: Overrides the default stance side.
            cop_acceleration: Acceleration of the COP path ``(2,)`` [m/s²] (default 0:
                the pin translates at a constant ``ẋ_COP``).

        Returns:
            :class:`StanceCommand`.

        Raises:
            ParameterError: on malformed inputs.
        """
        side = (
            self.stance_side
            if stance_side is None
            else require_choice("stance_side", stance_side, SIDES)
        )
        q = fast_vector("q", q, self._nq, "m, rad")
        v = fast_vector("v", v, self.nv, "m/s, rad/s")
        swing_tau = swing_acc = None
        if isinstance(swing_command, SwingCommand):
            swing_tau, swing_acc = swing_command.tau, swing_command.acc
        elif swing_command is not None:
            swing_tau = fast_vector("swing_command.tau", swing_command, 3, "N·m")
        ref = reference_floats(reference)
        cop, fallback = self._cop(contacts, side, q)
        a_pin = (
            self._zero2
            if cop_acceleration is None
            else fast_vector("cop_acceleration", cop_acceleration, 2, "m/s^2")
        )
        passive = self._zero_nv
        if self.passive_torque is not None:
            passive = np.asarray(self.passive_torque(q, v), dtype=float)
        args = (q, v, ref, side, cop, fallback, a_pin, passive, swing_tau, swing_acc)
        if self.use_kernel:
            cmd = self._compute_kernel(*args)
            if cmd is not None:
                return cmd
        return self._compute_python(*args)

    def _compute_python(
        self, q, v, ref, side, cop, fallback, a_pin, passive, swing_tau, swing_acc
    ) -> StanceCommand:
        """The tick in numpy/LAPACK (what the compiled tick computes; also its fallback)."""
        targets = torso_targets_from_floats(
            q[:3].tolist(),
            v[:3].tolist(),
            ref[0:2],
            ref[2:4],
            ref[4:6],
            self.gains,
            self.pitch_reference,
        )
        cm = self.control_model
        tau_known = passive.copy()
        mode = "acc" if swing_acc is not None else "tau"
        swing_act = self._swing_act[side]
        if mode == "acc":
            prescribed_val = np.concatenate((targets.acc, swing_acc))
        else:
            prescribed_val = targets.acc
            if swing_tau is not None:
                for i, t_sw in zip(self._swing_act_list[side], swing_tau.tolist(), strict=True):
                    tau_known[i] += t_sw
        status = "cop_fallback" if fallback else "ok"
        flat = self.foot_model == "flat"
        terms = cm.evaluate_stance(q, v, side, cop, flat)
        a, tau, lam = self._solve(terms, side, mode, a_pin, tau_known, prescribed_val)
        cop_pred = cop
        if flat:
            fz = lam[1]
            heel, meta = self._support(side)
            lo, hi = heel + self.support_margin, meta - self.support_margin
            x_pred = cop[0] - lam[2] / fz if fz > 0 else -np.inf
            if not lo <= x_pred <= hi:
                edge = np.array([lo if x_pred < lo else hi, cop[1]])
                # same kinematics, the pin moved to the support edge (no new Pinocchio pass)
                terms = terms._replace(contacts=(cm.contact_at(edge),))
                a, tau, lam = self._solve(terms, side, mode, a_pin, tau_known, prescribed_val)
                cop_pred = edge
                status = "rolling" if status == "ok" else status
            else:
                cop_pred = np.array([x_pred, cop[1]])
        self._last_terms, self._last_state = terms, None
        if mode == "tau" and swing_tau is not None:
            tau[swing_act] = swing_tau
        if self.clip_torques and any(
            t > lim or t < -lim for t, lim in zip(tau.tolist(), self._limits_list, strict=True)
        ):
            status = "torque_clipped"
            tau = np.clip(tau, -self.limits, self.limits)
            a, lam = cm.forward(terms, tau + passive, {side: a_pin})
        return StanceCommand(
            tau, targets.acc, a[:3].copy(), a, lam[:2].copy(), cop_pred, side, status, targets
        )

    def _compute_kernel(
        self, q, v, ref, side, cop, fallback, a_pin, passive, swing_tau, swing_acc
    ) -> StanceCommand | None:
        """The tick through the compiled kernel; ``None`` when the Python path must run (no
        compiler, a singular system, a torque beyond its limit)."""
        import pinocchio as pin

        cm = self.control_model
        model, data = cm.model, cm.data
        kern = self._kernel
        if kern is None:
            fn = load_kernel()
            if fn is None:
                self.use_kernel = False
                return None
            try:
                kern = StanceKernel(fn, self.nv, self._nq, data.M, data.nle, self.limits)
            except ValueError:  # Pinocchio's data not exposed as views: the numpy path
                self.use_kernel = False
                return None
            self._kernel = kern
        old = kern.settings  # (attributes a caller may have replaced since the last tick)
        if (
            old is None
            or old[0] is not self.gains
            or old[1] is not self.pitch_reference
            or old[2] is not self.clip_torques
            or old[3] is not self.limits
        ):
            kern.set_settings(self.gains, self.pitch_reference, self.clip_torques, self.limits)
        mode_acc = swing_acc is not None
        flat = self.foot_model == "flat"
        key = (side, mode_acc, swing_tau is not None)
        hit = self._kernel_systems.get(key)
        if hit is None:
            locked, _, mid = cm._stance_index[side]
            mode = "acc" if mode_acc else "tau"
            fl, unknown, swing_act = self._system(side, mode, locked, 3 if flat else 2)
            edge = self._system(side, mode, locked, 2)[0]._template if flat else None
            info = (
                fl.nu,
                fl.nl,
                3 if flat else 2,
                -1 if mid is None else mid,
                int(mode_acc),
                swing_act,
                unknown,
            )
            hit = self._kernel_systems[key] = (fl._template, edge, info, mid)
        K_main, K_edge, info, mid = hit
        kern.set_system(key, K_main, K_edge, info)
        kern.itab[6] = int(swing_tau is not None)
        vc = kern.v
        vc[:] = v  # the control model's velocity: the stance midfoot locked
        if mid is not None:
            vc[mid] = 0.0
        kern.q[:] = q
        kern.tk[:] = passive
        fid = cm._foot_frame[side]
        pin.computeAllTerms(model, data, q, vc)
        kern.J6[...] = pin.getFrameJacobian(model, data, fid, _LWA)  # updates data.oMf[fid]
        kern.origin[:] = data.oMf[fid].translation
        kern.acc[:] = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector
        d = kern.dtab
        d[7:13] = ref
        d[13:15] = cop
        d[15:17] = a_pin
        if flat:
            heel, meta = self._support(side)
            d[17], d[18] = heel + self.support_margin, meta - self.support_margin
        if swing_acc is not None:
            d[19:22] = swing_acc
        elif swing_tau is not None:
            d[19:22] = swing_tau
        code = kern.fn(kern.ctx_addr)
        if code < 0 or code == 2:
            return None  # singular (the Python path raises) or a torque to clip
        nv = self.nv
        x = kern.x
        a = x[:nv].copy()
        lam0 = nv + info[0] + info[1]
        tg = kern.targets.copy()
        targets = TorsoTargets(tg[0], tg[1], tg[2], tg[3], tg[4])
        status = "cop_fallback" if fallback else ("rolling" if code == 1 else "ok")
        cop_pred = kern.misc.copy() if flat else cop
        self._last_terms = None
        self._last_state = (q, v, side, cop_pred if code == 1 else cop, flat and code != 1)
        return StanceCommand(
            kern.tau.copy(),
            targets.acc,
            a[:3].copy(),
            a,
            x[lam0 : lam0 + 2].copy(),
            cop_pred,
            side,
            status,
            targets,
        )

    def _support(self, side: str) -> tuple[float, float]:
        """World ``x`` of the heel-pad and metatarsal-pad contact points [m] (kinematics of
        the last :meth:`ControlModel.evaluate`)."""
        import pinocchio as pin

        model, data = self.control_model.model, self.control_model.data
        h, m = self._pad_frames[side]
        xh = pin.updateFramePlacement(model, data, h).translation[0]
        xm = pin.updateFramePlacement(model, data, m).translation[0]
        return (xh, xm) if xh <= xm else (xm, xh)

    def _solve(
        self,
        terms: ControlModelTerms,
        side: str,
        mode: str,
        a_pin: np.ndarray,
        tau_known: np.ndarray,
        prescribed_val: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = terms.contacts[0]
        fl, unknown_tau, _ = self._system(side, mode, terms.locked, c.jacobian.shape[0])
        rhs = -c.drift
        if a_pin is not self._zero2:
            rhs[:2] += a_pin
        a, tau_u, lam = fl.solve(terms.M, terms.h, c.jacobian, rhs, tau_known, prescribed_val)
        tau = np.zeros(self.nv)
        for i, t in zip(unknown_tau, tau_u.tolist(), strict=True):
            tau[i] = t
        return a, tau, lam

    def _system(
        self, side: str, mode: str, locked: tuple[int, ...], n_rows: int
    ) -> tuple[FeedbackLinearization, list[int], list[int]]:
        key = (side, mode, locked, n_rows)
        hit = self._systems.get(key)
        if hit is None:
            swing = "right" if side == "left" else "left"
            stance_act = list(self.layout.legs[side].actuated_v)
            swing_act = list(self.layout.legs[swing].actuated_v)
            unknown = stance_act + (swing_act if mode == "acc" else [])
            prescribed = list(self.layout.base_v) + (swing_act if mode == "acc" else [])
            fl = FeedbackLinearization(self.nv, locked, unknown, prescribed, n_rows)
            hit = self._systems[key] = (fl, unknown, swing_act)
        return hit
