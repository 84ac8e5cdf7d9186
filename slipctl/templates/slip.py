"""The bipedal spring-loaded inverted pendulum (SLIP) and its sliding variant [Millard2011].

A point mass ``m`` at ``(x, y)`` [m] (``x`` forward, ``y`` up) on two massless spring legs of
rest length ``r0`` [m] and stiffness ``k`` [N/m] (no preload). Leg ``i`` runs from the mass to
its contact point ``(c_i, 0)``; ``α_i`` is its angle from the horizontal, negative when it
points down. With ``r_i`` the leg length,

* spring force ``p_i = -k (r_i - r0)`` (eqn 3),
* net force ``f_x = Σ -p_i cos α_i``, ``f_y = Σ -p_i sin α_i`` over the legs in contact
  (eqns 4-5),
* ``ẍ = f_x / m``, ``ÿ = f_y / m - g`` (eqns 1-2, 6-7).

Hybrid events (each a named signed guard, located by ``solve_ivp`` event functions):

* **lift-off** of a stance leg when its length is back to ``r0`` while extending
  (guard ``r_i - r0`` crossing zero upwards);
* **touchdown** of the swing leg when its foot reaches the ground from above
  (guard ``y + r0 sin α_swing`` crossing zero downwards). The swing-leg angle is either a
  fixed world angle (``touchdown="attack_angle"``, α_swing = -α0, [Geyer2006]) or held at
  ``φ`` relative to the stance leg (``touchdown="relative_swing_angle"``,
  α_swing = α_stance + φ, the paper);
* **apex**: ``ẏ`` crossing zero downwards in single stance (recorded, not a mode switch);
* **fall**: ``y`` below ``y_min``, ``ẋ`` no longer positive, a flight phase (no leg on the
  ground: this is a walking model), a touchdown whose leg would extend at once (the spring
  would pull), or chattering (many zero-length phases in a row). A fall ends the simulation.

Sliding SLIP: the contact point of a stance leg translates forward at ``cop_velocity`` [m/s]
(the paper's stand-in for the progression of the centre of pressure); energy is then not
conserved (the moving contact does work on the mass).

The continuous state is ``(x, y, ẋ, ẏ)``; the discrete state is the current contact point of
each leg (NaN in swing). Together (a :class:`SlipState`) they define the whole future.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from .._validate import require_choice, require_finite, require_int, require_positive, require_range
from ..errors import ConfigurationError, ParameterError
from . import _dop853

__all__ = [
    "SlipParameters",
    "SlipState",
    "SlipEvent",
    "SlipSample",
    "SlipSegment",
    "SlipTrajectory",
    "simulate_slip",
    "slip_rhs",
    "leg_forces",
    "slip_energy",
    "touchdown_guard",
    "liftoff_guard",
    "swing_leg_angle",
]

TouchdownPolicy = Literal["attack_angle", "relative_swing_angle"]
_POLICIES = ("attack_angle", "relative_swing_angle")
_NAN = float("nan")

#: Tolerance on a leg-length guard [relative to r0] under which a stance leg counts as being at
#: rest length (to decide on an immediate lift-off at the start of a phase).
_LENGTH_TOL = 1e-9
#: Zero-duration phases in a row that count as chattering.
_MAX_ZERO_PHASES = 4


@dataclass(frozen=True)
class SlipParameters:
    """Parameters of the bipedal SLIP (validated on construction).

    Attributes:
        mass: Point mass ``m`` [kg] (> 0).
        stiffness: Leg stiffness ``k`` [N/m] (> 0).
        rest_length: Leg rest length ``r0`` [m] (> 0).
        gravity: Gravitational acceleration ``g`` [m/s²] (> 0).
        touchdown: Swing-leg policy: ``"attack_angle"`` (fixed world angle, [Geyer2006]) or
            ``"relative_swing_angle"`` (held at ``swing_angle`` relative to the stance leg,
            [Millard2011]).
        attack_angle: ``α0`` [rad] from the horizontal, in (0, π/2), required (only) for the
            ``"attack_angle"`` policy, e.g. ``radians(69)``; the leg touches down at
            ``α = -α0`` in front of the mass.
        swing_angle: ``φ`` [rad] in (0, π) between stance and swing leg at touchdown,
            required (only) for the ``"relative_swing_angle"`` policy.
        cop_velocity: Forward speed of a stance leg's contact point ``v_cop`` [m/s] in [0, 5]
            (0: the plain SLIP; > 0: the paper's sliding SLIP).

    Raises:
        ParameterError: A value out of range (named, with the valid range).
        ConfigurationError: The angle of the chosen policy is missing, or the other is given.
    """

    mass: float
    stiffness: float
    rest_length: float
    gravity: float = 9.81
    touchdown: TouchdownPolicy = "attack_angle"
    attack_angle: float | None = None
    swing_angle: float | None = None
    cop_velocity: float = 0.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mass", require_positive("mass", self.mass, "kg"))
        set_(self, "stiffness", require_positive("stiffness", self.stiffness, "N/m"))
        set_(self, "rest_length", require_positive("rest_length", self.rest_length, "m"))
        set_(self, "gravity", require_positive("gravity", self.gravity, "m/s²"))
        require_choice("touchdown", self.touchdown, _POLICIES)
        set_(
            self, "cop_velocity", require_range("cop_velocity", self.cop_velocity, 0.0, 5.0, "m/s")
        )
        if self.touchdown == "attack_angle":
            if self.attack_angle is None or self.swing_angle is not None:
                raise ConfigurationError(
                    ["touchdown", "attack_angle", "swing_angle"],
                    "touchdown='attack_angle' needs attack_angle [rad] in (0, pi/2) "
                    "and swing_angle=None",
                )
            set_(
                self,
                "attack_angle",
                require_range(
                    "attack_angle",
                    self.attack_angle,
                    0.0,
                    math.pi / 2,
                    "rad",
                    lo_open=True,
                    hi_open=True,
                ),
            )
        else:
            if self.swing_angle is None or self.attack_angle is not None:
                raise ConfigurationError(
                    ["touchdown", "attack_angle", "swing_angle"],
                    "touchdown='relative_swing_angle' needs swing_angle [rad] in (0, pi) and "
                    "attack_angle=None",
                )
            set_(
                self,
                "swing_angle",
                require_range(
                    "swing_angle", self.swing_angle, 0.0, math.pi, "rad", lo_open=True, hi_open=True
                ),
            )

    @property
    def weight(self) -> float:
        """Body weight ``m g`` of the SLIP mass [N]."""
        return self.mass * self.gravity

    @property
    def touchdown_angle(self) -> float:
        """The policy's angle [rad]: ``attack_angle`` or ``swing_angle``."""
        return float(self.attack_angle if self.touchdown == "attack_angle" else self.swing_angle)

    def with_touchdown_angle(self, angle: float) -> SlipParameters:
        """A copy with the policy's angle replaced [rad]."""
        from dataclasses import replace

        if self.touchdown == "attack_angle":
            return replace(self, attack_angle=float(angle))
        return replace(self, swing_angle=float(angle))


def _contact_tuple(contact_x) -> tuple[float, float]:
    if contact_x is None:
        return (_NAN, _NAN)
    try:
        c = tuple(_NAN if v is None else float(v) for v in contact_x)
    except TypeError:
        raise ParameterError(
            "contact_x", contact_x, "a pair (c0, c1) [m], None/NaN for a swing leg"
        ) from None
    if len(c) != 2 or any(math.isinf(v) for v in c):
        raise ParameterError(
            "contact_x", contact_x, "a pair (c0, c1) [m], None/NaN for a swing leg"
        )
    return c  # type: ignore[return-value]


@dataclass(frozen=True)
class SlipState:
    """Full hybrid state of the bipedal SLIP.

    Attributes:
        x: Forward position of the mass [m].
        y: Height of the mass [m] (> 0).
        vx: Forward velocity [m/s].
        vy: Vertical velocity [m/s].
        contact_x: Current contact point ``(c0, c1)`` of legs 0 and 1 on the ground [m];
            NaN (or None on input) for a leg in swing. A sliding stance contact moves at
            ``cop_velocity`` from this value.
    """

    x: float
    y: float
    vx: float
    vy: float
    contact_x: tuple[float, float] = field(default=(_NAN, _NAN))

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "x", require_finite("x", self.x, "m"))
        set_(self, "y", require_positive("y", self.y, "m"))
        set_(self, "vx", require_finite("vx", self.vx, "m/s"))
        set_(self, "vy", require_finite("vy", self.vy, "m/s"))
        set_(self, "contact_x", _contact_tuple(self.contact_x))

    @property
    def stance_legs(self) -> tuple[int, ...]:
        """Indices of the legs in contact."""
        return tuple(i for i in (0, 1) if not math.isnan(self.contact_x[i]))

    @property
    def phase(self) -> int:
        """Number of legs in contact: 1 single stance, 2 double stance (0 flight)."""
        return len(self.stance_legs)

    @property
    def pos(self) -> np.ndarray:
        """``(x, y)`` [m]."""
        return np.array([self.x, self.y])

    @property
    def vel(self) -> np.ndarray:
        """``(ẋ, ẏ)`` [m/s]."""
        return np.array([self.vx, self.vy])

    def leg_length(self, leg: int) -> float:
        """Length of stance leg ``leg`` [m] (NaN in swing)."""
        return math.hypot(self.x - self.contact_x[leg], self.y)

    def leg_angle(self, leg: int) -> float:
        """Angle of stance leg ``leg`` from the horizontal [rad], negative pointing down."""
        return math.atan2(-self.y, self.contact_x[leg] - self.x)


class SlipEvent(NamedTuple):
    """A hybrid event.

    Attributes:
        t: Time [s].
        kind: ``"touchdown"``, ``"liftoff"``, ``"apex"`` or ``"fall"``.
        leg: Leg index (0 or 1), or None (apex, fall).
        state: The state just after the event (discrete part updated).
        reason: For a fall: why (``"y_min"``, ``"vx"``, ``"flight"``, ``"pulling_spring"``,
            ``"chattering"``); empty otherwise.
    """

    t: float
    kind: str
    leg: int | None
    state: SlipState
    reason: str = ""


class SlipSample(NamedTuple):
    """The SLIP at one instant (from dense output).

    Attributes:
        pos: ``(x, y)`` [m].
        vel: ``(ẋ, ẏ)`` [m/s].
        acc: ``(ẍ, ÿ)`` [m/s²], from the right-hand side at that state (eqns 6-7).
        leg_forces: ``(2 legs, [f_x, f_y])`` force of each leg on the mass = GRF [N]
            (zero in swing; eqns 4-5).
        contact_x: Contact points ``(c0, c1)`` [m] (NaN in swing).
        phase: 1 single stance, 2 double stance.
    """

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    leg_forces: np.ndarray
    contact_x: np.ndarray
    phase: int


# --------------------------------------------------------------------------- dynamics
def leg_forces(params: SlipParameters, x: float, y: float, contact_x) -> np.ndarray:
    """Force of each leg on the mass (= the ground reaction force under it) [N], eqns 3-5.

    Args:
        params: SLIP parameters.
        x: Forward position of the mass [m].
        y: Height of the mass [m].
        contact_x: ``(c0, c1)`` contact points [m], NaN for a swing leg.

    Returns:
        ``(2, 2)`` array ``[[f_x0, f_y0], [f_x1, f_y1]]`` [N]; zero rows for swing legs.
    """
    out = np.zeros((2, 2))
    k, r0 = params.stiffness, params.rest_length
    for i in (0, 1):
        c = contact_x[i]
        if math.isnan(c):
            continue
        dx = x - c
        r = math.sqrt(dx * dx + y * y)
        # p = -k (r - r0) (eqn 3); f = -p (cos α, sin α) with (cos α, sin α) = (c - x, -y)/r
        s = k * (r0 - r) / r
        out[i, 0] = s * dx
        out[i, 1] = s * y
    return out


def slip_rhs(params: SlipParameters, state: SlipState) -> tuple[float, float, float, float]:
    """Time derivative ``(ẋ, ẏ, ẍ, ÿ)`` of the continuous state (eqns 1-7) [SI]."""
    f = leg_forces(params, state.x, state.y, state.contact_x)
    m = params.mass
    return (state.vx, state.vy, f[:, 0].sum() / m, f[:, 1].sum() / m - params.gravity)


def slip_energy(params: SlipParameters, state: SlipState) -> float:
    """Kinetic + gravitational + spring energy [J] (ground at y = 0)."""
    m, k, r0 = params.mass, params.stiffness, params.rest_length
    e = 0.5 * m * (state.vx**2 + state.vy**2) + m * params.gravity * state.y
    for i in state.stance_legs:
        e += 0.5 * k * (state.leg_length(i) - r0) ** 2
    return e


def swing_leg_angle(params: SlipParameters, state: SlipState, stance_leg: int) -> float:
    """Angle of the swing leg from the horizontal [rad] (negative pointing down).

    ``-α0`` for the attack-angle policy; ``α_stance + φ`` for the relative policy.
    """
    if params.touchdown == "attack_angle":
        return -float(params.attack_angle)
    return state.leg_angle(stance_leg) + float(params.swing_angle)


def touchdown_guard(params: SlipParameters, state: SlipState, stance_leg: int) -> float:
    """Swing-foot height ``y + r0 sin α_swing`` [m]; touchdown when it reaches 0 from above."""
    return state.y + params.rest_length * math.sin(swing_leg_angle(params, state, stance_leg))


def liftoff_guard(params: SlipParameters, state: SlipState, leg: int) -> float:
    """``r_leg - r0`` [m]; lift-off when it reaches 0 from below (leg extending)."""
    return state.leg_length(leg) - params.rest_length


# ------------------------------------------------------------------ phase functions
def _make_phase_functions(
    params: SlipParameters, t0: float, c_start: tuple[float, float], sqrt=math.sqrt
):
    """RHS and guards of one continuous phase, written with plain floats for speed
    (``sqrt=np.sqrt``: the same functions on arrays of states).

    The contact point of stance leg ``i`` at time ``t`` is ``c_start[i] + v_cop (t - t0)``.
    Functions take ``(t, x, y, vx, vy)``. Returns ``(rhs, guards, legs)`` where ``guards`` maps
    a name to ``(fun, direction, leg)``.
    """
    m, k, r0, g, v = (
        params.mass,
        params.stiffness,
        params.rest_length,
        params.gravity,
        params.cop_velocity,
    )
    km = k / m
    legs = tuple(i for i in (0, 1) if not math.isnan(c_start[i]))

    if len(legs) == 1:
        (s,) = legs
        cs = c_start[s]

        def rhs(t, x, y, vx, vy):
            dx = x - (cs + v * (t - t0))
            r = sqrt(dx * dx + y * y)
            f = km * (r0 - r) / r  # eqns 3-7: p = -k (r - r0), force along the leg
            return (vx, vy, f * dx, f * y - g)

        def g_liftoff(t, x, y, vx, vy):
            dx = x - (cs + v * (t - t0))
            return sqrt(dx * dx + y * y) - r0

        if params.touchdown == "attack_angle":
            sin_a = math.sin(float(params.attack_angle))

            def g_touchdown(t, x, y, vx, vy):
                return y - r0 * sin_a

        else:
            cphi, sphi = math.cos(float(params.swing_angle)), math.sin(float(params.swing_angle))

            def g_touchdown(t, x, y, vx, vy):
                dcx = (cs + v * (t - t0)) - x
                r = sqrt(dcx * dcx + y * y)
                # sin(α_s + φ) with sin α_s = -y/r, cos α_s = (c - x)/r
                return y + r0 * ((-y / r) * cphi + (dcx / r) * sphi)

        guards = {
            "touchdown": (g_touchdown, -1.0, 1 - s),
            "liftoff": (g_liftoff, 1.0, s),
        }
    else:
        ca, cb = c_start

        def rhs(t, x, y, vx, vy):
            sh = v * (t - t0)
            dxa = x - (ca + sh)
            dxb = x - (cb + sh)
            ra = sqrt(dxa * dxa + y * y)
            rb = sqrt(dxb * dxb + y * y)
            fa = km * (r0 - ra) / ra
            fb = km * (r0 - rb) / rb
            return (vx, vy, fa * dxa + fb * dxb, (fa + fb) * y - g)

        def g_lo0(t, x, y, vx, vy):
            dx = x - (ca + v * (t - t0))
            return sqrt(dx * dx + y * y) - r0

        def g_lo1(t, x, y, vx, vy):
            dx = x - (cb + v * (t - t0))
            return sqrt(dx * dx + y * y) - r0

        guards = {"liftoff0": (g_lo0, 1.0, 0), "liftoff1": (g_lo1, 1.0, 1)}
    return rhs, guards, legs


# ------------------------------------------------------------------------ trajectory
@dataclass(frozen=True)
class SlipSegment:
    """One continuous phase of a trajectory.

    Attributes:
        t0: Start time [s].
        t1: End time [s].
        contact_x0: Contact points at ``t0`` [m] (NaN in swing).
        legs: Legs in contact.
        sol: ``solve_ivp`` dense output over ``[t0, t1]`` (None if not requested).
    """

    t0: float
    t1: float
    contact_x0: tuple[float, float]
    legs: tuple[int, ...]
    sol: object | None = None


@dataclass(frozen=True)
class SlipTrajectory:
    """A simulated SLIP motion, at the solver's output points plus dense output.

    Arrays have one entry per output point (event instants appear twice: once at the end of
    a phase, once at the start of the next, with the same state and the new contacts).

    Attributes:
        params: The parameters used.
        t: Time [s], ``(n,)``.
        x, y: Position [m], ``(n,)``.
        vx, vy: Velocity [m/s], ``(n,)``.
        ax, ay: Acceleration [m/s²] from the RHS, ``(n,)``.
        grf: ``(n, 2 legs, 2 [f_x, f_y])`` leg forces on the mass = GRF [N].
        contact_x: ``(n, 2)`` contact points [m], NaN in swing.
        phase: ``(n,)`` 1 single stance, 2 double stance.
        events: The hybrid events, in time order.
        segments: The continuous phases.
        termination: ``"n_steps"``, ``"n_apex"``, ``"t_final"``, ``"fall"`` or ``"max_steps"``.
    """

    params: SlipParameters
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    grf: np.ndarray
    contact_x: np.ndarray
    phase: np.ndarray
    events: list[SlipEvent]
    segments: list[SlipSegment]
    termination: str

    @property
    def final_state(self) -> SlipState:
        """The state at the last time."""
        return SlipState(
            float(self.x[-1]),
            float(self.y[-1]),
            float(self.vx[-1]),
            float(self.vy[-1]),
            (float(self.contact_x[-1, 0]), float(self.contact_x[-1, 1])),
        )

    @property
    def fell(self) -> bool:
        """True if the motion ended with a fall event."""
        return self.termination == "fall"

    def events_of(self, kind: str) -> list[SlipEvent]:
        """The events of one kind."""
        return [e for e in self.events if e.kind == kind]

    def energy(self) -> np.ndarray:
        """Kinetic + gravitational + spring energy at the output points [J], ``(n,)``."""
        p = self.params
        e = 0.5 * p.mass * (self.vx**2 + self.vy**2) + p.mass * p.gravity * self.y
        dx = self.x[:, None] - self.contact_x
        r = np.sqrt(dx**2 + self.y[:, None] ** 2)
        spring = np.where(
            np.isnan(self.contact_x), 0.0, 0.5 * p.stiffness * (r - p.rest_length) ** 2
        )
        return e + spring.sum(axis=1)

    def _segment_at(self, t: float) -> SlipSegment:
        starts = [s.t0 for s in self.segments]
        i = bisect.bisect_right(starts, t) - 1
        i = min(max(i, 0), len(self.segments) - 1)
        seg = self.segments[i]
        if seg.sol is None:
            raise ConfigurationError(
                ["dense"], "this trajectory was simulated without dense output"
            )
        return seg

    def sample(self, t: float) -> SlipSample:
        """State, acceleration and leg forces at time ``t`` [s] from dense output.

        At an event instant the phase after the event is used. Accuracy is that of the
        integrator (≈1e-9 at the default tolerances).

        Raises:
            ParameterError: ``t`` outside the simulated interval.
        """
        t = require_finite("t", t, "s")
        t_lo, t_hi = self.segments[0].t0, self.segments[-1].t1
        if t < t_lo - 1e-12 or t > t_hi + 1e-12:
            raise ParameterError("t", t, f"a time in [{t_lo:g}, {t_hi:g}] s")
        seg = self._segment_at(t)
        z = seg.sol(min(max(t, seg.t0), seg.t1))  # type: ignore[operator]
        v = self.params.cop_velocity
        c = np.array([c0 + v * (t - seg.t0) for c0 in seg.contact_x0])
        f = leg_forces(self.params, float(z[0]), float(z[1]), c)
        m = self.params.mass
        acc = np.array([f[:, 0].sum() / m, f[:, 1].sum() / m - self.params.gravity])
        return SlipSample(np.array(z[:2]), np.array(z[2:4]), acc, f, c, len(seg.legs))

    def sample_many(self, times) -> list[SlipSample]:
        """:meth:`sample` at each of ``times`` [s], bit-identical to calling it per time.

        The DOP853 steps from the dense-output nodes are taken for all times of a phase at
        once (the same generated arithmetic on arrays), so sampling a reference on a whole
        control grid costs a few µs per time instead of one integrator step each (~50 µs).

        Raises:
            ParameterError: a time is non-finite or outside the simulated interval.
        """
        ts = np.asarray(times, dtype=float).ravel()
        if ts.size == 0:
            return []
        t_lo, t_hi = self.segments[0].t0, self.segments[-1].t1
        bad = ~np.isfinite(ts) | (ts < t_lo - 1e-12) | (ts > t_hi + 1e-12)
        if bad.any():
            raise ParameterError(
                "times", float(ts[bad][0]), f"finite times in [{t_lo:g}, {t_hi:g}] s"
            )
        starts = np.array([sg.t0 for sg in self.segments])
        iseg = np.clip(np.searchsorted(starts, ts, side="right") - 1, 0, len(self.segments) - 1)
        out: list[SlipSample | None] = [None] * ts.size
        p = self.params
        m, g, v = p.mass, p.gravity, p.cop_velocity
        for j in np.unique(iseg):
            seg = self.segments[int(j)]
            sel = np.flatnonzero(iseg == j)
            sol = seg.sol
            if not isinstance(sol, _StepDense):
                for i in sel:
                    out[i] = self.sample(float(ts[i]))
                continue
            tc = np.minimum(np.maximum(ts[sel], seg.t0), seg.t1)
            node_t = np.asarray(sol.ts, dtype=float)
            node = np.clip(np.searchsorted(node_t, tc, side="right") - 1, 0, len(node_t) - 1)
            h = tc - node_t[node]
            zs = np.asarray(sol.zs, dtype=float)[node]
            ks = np.asarray(sol.ks, dtype=float)[node]
            f_vec = _make_phase_functions(p, seg.t0, seg.contact_x0, sqrt=np.sqrt)[0]
            with np.errstate(all="ignore"):
                z_new = np.array(
                    _dop853.rk_state_step(
                        f_vec, node_t[node], *zs.T, *ks.T, h
                    )
                ).T
            z_new = np.where((h == 0.0)[:, None], zs, z_new)
            # contact points, leg forces (eqns 3-5) and accelerations (eqns 6-7): the
            # arithmetic of sample() / leg_forces() on arrays
            tt = ts[sel]
            x, y = z_new[:, 0], z_new[:, 1]
            c = np.stack([c0 + v * (tt - seg.t0) for c0 in seg.contact_x0], axis=1)
            f = np.zeros((sel.size, 2, 2))
            for leg in (0, 1):
                if math.isnan(seg.contact_x0[leg]):
                    continue
                dx = x - c[:, leg]
                r = np.sqrt(dx * dx + y * y)
                sk = p.stiffness * (p.rest_length - r) / r
                f[:, leg, 0] = sk * dx
                f[:, leg, 1] = sk * y
            ax = (f[:, 0, 0] + f[:, 1, 0]) / m
            ay = (f[:, 0, 1] + f[:, 1, 1]) / m - g
            n_legs = len(seg.legs)
            for n, i in enumerate(sel):
                out[i] = SlipSample(
                    z_new[n, :2].copy(),
                    z_new[n, 2:4].copy(),
                    np.array((ax[n], ay[n])),
                    f[n],
                    c[n],
                    n_legs,
                )
        return out  # type: ignore[return-value]

    def stride_normalised(self, leg: int = 0) -> tuple[float, float]:
        """``(t_start, t_end)`` [s] of the first full stride of ``leg`` (touchdown to touchdown)."""
        tds = [e.t for e in self.events if e.kind == "touchdown" and e.leg == leg]
        if len(tds) < 2:
            raise ConfigurationError(["trajectory"], f"fewer than two touchdowns of leg {leg}")
        return tds[0], tds[1]


# ------------------------------------------------------------------------ simulation
def _check_state(params: SlipParameters, state: SlipState) -> None:
    legs = state.stance_legs
    if not legs:
        raise ParameterError(
            "contact_x",
            state.contact_x,
            "at least one leg in contact (no flight phase when walking)",
        )
    for i in legs:
        r = state.leg_length(i)
        if r > params.rest_length * (1 + _LENGTH_TOL):
            raise ParameterError(
                "contact_x",
                state.contact_x,
                f"stance legs no longer than rest_length={params.rest_length:g} m",
                f"leg {i} is {r:.6g} m long: its spring would pull",
            )


class _StepDense:
    """Dense output of the lean DOP853: a step of length ``t - t_i`` from the accepted
    point ``t_i`` just before ``t`` (integrator accuracy, no interpolation error)."""

    __slots__ = ("f", "ts", "zs", "ks", "rtol", "atol")

    def __init__(self, f, ts, zs, ks, rtol, atol):
        self.f, self.ts, self.zs, self.ks, self.rtol, self.atol = f, ts, zs, ks, rtol, atol

    def __call__(self, t: float) -> np.ndarray:
        i = bisect.bisect_right(self.ts, t) - 1
        i = min(max(i, 0), len(self.ts) - 1)
        h = t - self.ts[i]
        if h == 0.0:
            return np.array(self.zs[i])
        out = _dop853.rk_step(self.f, self.ts[i], *self.zs[i], *self.ks[i], h, self.rtol, self.atol)
        return np.array(out[:4])


def _phase_dop853(rhs, guard_list, t, z, t_stop, rtol, atol, dense, h0):
    """One phase with the lean DOP853. Returns ``(ts, zs, hit, crossings, sol, h_last)``."""
    pr = _dop853.integrate(rhs, t, tuple(z), t_stop, guard_list, rtol, atol, h0=h0, keep=True)
    sol = _StepDense(rhs, pr.ts, pr.zs, pr.ks, rtol, atol) if dense else None
    return pr.ts, pr.zs, pr.hit, pr.crossings, sol, pr.h_last


def _phase_solve_ivp(rhs, guard_list, t, z, t_stop, rtol, atol, dense, h0):
    """One phase with ``scipy.integrate.solve_ivp`` (DOP853), same contract as above."""

    def fun(tt, zz):
        return rhs(tt, zz[0], zz[1], zz[2], zz[3])

    evs = []
    for g, direction, terminal in guard_list:

        def ev(tt, zz, g=g):
            return g(tt, zz[0], zz[1], zz[2], zz[3])

        ev.direction = direction
        ev.terminal = terminal
        evs.append(ev)
    g_start = [g(t, *z) for g, _d, _term in guard_list]
    sol = solve_ivp(
        fun,
        (t, t_stop),
        list(z),
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=evs,
        dense_output=dense,
    )
    if sol.status == -1:
        raise ConfigurationError(["rtol", "atol"], f"integrator failed: {sol.message}")
    hit = None
    crossings = []
    for i, (_g, _d, terminal) in enumerate(guard_list):
        for te, ze in zip(sol.t_events[i], sol.y_events[i], strict=True):
            if g_start[i] == 0.0 and te - t <= 1e-9:
                continue  # a guard that starts at zero does not trigger at the start
            if terminal:
                hit = i
            else:
                crossings.append((i, float(te), tuple(float(v) for v in ze)))
    ts = [float(v) for v in sol.t]
    zs = [tuple(float(v) for v in col) for col in sol.y.T]
    return ts, zs, hit, crossings, (sol.sol if dense else None), 0.0


def liftoff_reset(contact: tuple[float, float], leg: int) -> tuple[float, float]:
    """Reset map of a lift-off: leg ``leg`` (0 or 1) leaves the ground (its contact point
    [m] becomes NaN); the continuous state is unchanged."""
    return (_NAN, contact[1]) if leg == 0 else (contact[0], _NAN)


def simulate_slip(
    params: SlipParameters,
    state0: SlipState,
    n_steps: int | None = None,
    t_final: float | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    max_steps: int = 10_000,
    n_apex: int | None = None,
    y_min: float | None = None,
    dense: bool = True,
    t0: float = 0.0,
    apex_after_touchdown: bool = False,
    integrator: Literal["dop853", "solve_ivp"] = "dop853",
) -> SlipTrajectory:
    """Simulate the bipedal SLIP (eqns 1-7) through its hybrid events.

    Args:
        params: SLIP parameters.
        state0: Initial hybrid state (at least one leg in contact, stance legs not longer
            than ``rest_length``).
        n_steps: Stop at the ``n_steps``-th touchdown.
        t_final: Stop at this time [s].
        rtol: Relative tolerance of the integrator (DOP853).
        atol: Absolute tolerance of the integrator [SI].
        max_steps: Maximum number of continuous phases (guards against endless loops).
        n_apex: Stop at the ``n_apex``-th single-stance apex (``ẏ`` = 0 downwards) after
            ``t0`` (an apex exactly at the start does not count).
        y_min: Fall when the mass gets below this height [m] (default ``0.5 r0``).
        dense: Keep the dense output (needed by :meth:`SlipTrajectory.sample`).
        t0: Initial time [s].
        apex_after_touchdown: Count only apexes after the first touchdown for ``n_apex``
            (the apex-to-apex step map).
        integrator: ``"dop853"`` (default: a lean plain-float DOP853 with events located by
            regula falsi on actual steps, :mod:`slipctl.templates._dop853`) or
            ``"solve_ivp"`` (``scipy.integrate.solve_ivp``, DOP853, event functions; the
            reference implementation).

    Returns:
        The :class:`SlipTrajectory`.

    Raises:
        ConfigurationError: No stopping criterion given.
        ParameterError: Bad tolerances, counts, or an invalid initial state.
    """
    if n_steps is None and t_final is None and n_apex is None:
        raise ConfigurationError(
            ["n_steps", "t_final", "n_apex"], "give at least one stopping criterion"
        )
    if n_steps is not None:
        n_steps = require_int("n_steps", n_steps, 1)
    if n_apex is not None:
        n_apex = require_int("n_apex", n_apex, 1)
    t0 = require_finite("t0", t0, "s")
    if t_final is not None:
        t_final = require_range("t_final", t_final, t0, t0 + 1e6, "s", lo_open=True)
    rtol = require_range("rtol", rtol, 1e-14, 1e-3, "")
    atol = require_range("atol", atol, 1e-16, 1e-3, "")
    max_steps = require_int("max_steps", max_steps, 1)
    require_choice("integrator", integrator, ("dop853", "solve_ivp"))
    phase_fn = _phase_dop853 if integrator == "dop853" else _phase_solve_ivp
    r0 = params.rest_length
    y_min = 0.5 * r0 if y_min is None else require_range("y_min", y_min, 0.0, r0, "m", lo_open=True)
    _check_state(params, state0)

    v = params.cop_velocity
    t = t0
    z = [state0.x, state0.y, state0.vx, state0.vy]
    contact = state0.contact_x
    t_end = math.inf if t_final is None else t_final
    events: list[SlipEvent] = []
    segments: list[SlipSegment] = []
    chunks: list[tuple[list, list, tuple[float, float], float]] = []
    n_td = 0
    n_ap = 0
    zero_phases = 0
    termination = "max_steps"
    h_prev = None

    def g_ymin(_t, _x, y, _vx, _vy):
        return y - y_min

    def g_vx(_t, _x, _y, vx, _vy):
        return vx

    def g_apex(_t, _x, _y, _vx, vy):
        return vy

    def fall(reason: str) -> None:
        events.append(SlipEvent(t, "fall", None, SlipState(*z, contact), reason))

    for _ in range(max_steps):
        rhs, guards, legs = _make_phase_functions(params, t, contact)
        # --- a stance leg at rest length and extending lifts off at once (no integration)
        imm = None
        for i in legs:
            dx = z[0] - contact[i]
            r = math.hypot(dx, z[1])
            if r - r0 > -_LENGTH_TOL * r0:
                rdot = (dx * (z[2] - v) + z[1] * z[3]) / r
                if rdot > 0:
                    imm = i
                    break
        if imm is not None:
            zero_phases += 1
            if zero_phases > _MAX_ZERO_PHASES:
                fall("chattering")
                termination = "fall"
                break
            contact = liftoff_reset(contact, imm)
            events.append(SlipEvent(t, "liftoff", imm, SlipState(*z, contact)))
            if all(math.isnan(ci) for ci in contact):
                fall("flight")
                termination = "fall"
                break
            continue

        names = list(guards)
        guard_list = [(fun, direction, True) for fun, direction, _leg in guards.values()]
        guard_list += [(g_ymin, -1.0, True), (g_vx, -1.0, True)]
        names += ["y_min", "vx"]
        counting = not (apex_after_touchdown and n_td == 0)
        if len(legs) == 1:
            terminal = n_apex is not None and counting and n_ap + 1 >= n_apex
            guard_list.append((g_apex, -1.0, terminal))
            names.append("apex")
        t_stop = t_end if math.isfinite(t_end) else t + 1e3
        ts, zs, hit_i, crossings, sol, h_last = phase_fn(
            rhs, guard_list, t, z, t_stop, rtol, atol, dense, h_prev
        )
        if h_last > 0:
            h_prev = h_last
        hit = None if hit_i is None else names[hit_i]
        # apexes: non-terminal crossings, plus a terminal apex hit
        apexes = [(tc, zc) for i, tc, zc in crossings if names[i] == "apex"]
        if hit == "apex":
            apexes.append((ts[-1], zs[-1]))
        stop_apex = False
        t_seg_end = ts[-1]
        for ta, za in apexes:
            if ta > t_seg_end:
                break
            if ta - t <= 1e-9 and abs(z[3]) <= 1e-9:
                continue  # the phase started at an apex (rounding put ẏ a hair above 0)
            ca = tuple(ci + v * (ta - t) for ci in contact)
            events.append(SlipEvent(float(ta), "apex", None, SlipState(*za, ca)))
            if not counting:
                continue
            n_ap += 1
            if n_apex is not None and n_ap >= n_apex:
                stop_apex = True
                if ta < t_seg_end:  # cut the phase at the apex (non-terminal detection)
                    keep = [j for j, tt in enumerate(ts) if tt < ta]
                    ts = [ts[j] for j in keep] + [float(ta)]
                    zs = [zs[j] for j in keep] + [tuple(za)]
                t_seg_end = float(ta)
                break
        chunks.append((ts, zs, contact, t))
        segments.append(SlipSegment(t, t_seg_end, contact, legs, sol))
        zero_phases = zero_phases + 1 if t_seg_end - t <= 1e-12 else 0
        contact = tuple(ci + v * (t_seg_end - t) for ci in contact)  # type: ignore[assignment]
        t = t_seg_end
        z = [float(zz) for zz in zs[-1]]
        if stop_apex:
            termination = "n_apex"
            break
        if hit is None:
            termination = "t_final"
            break
        if hit == "apex":  # terminal apex not counted (cannot happen) - continue
            continue
        if zero_phases > _MAX_ZERO_PHASES:
            fall("chattering")
            termination = "fall"
            break
        if hit in ("y_min", "vx"):
            fall(hit)
            termination = "fall"
            break
        if hit == "touchdown":
            st = legs[0]
            w = 1 - st
            alpha = swing_leg_angle(params, SlipState(*z, contact), st)
            # place the foot so that the new leg is exactly at rest length
            dxf = math.sqrt(max(r0 * r0 - z[1] * z[1], 0.0))
            c_new = z[0] + (dxf if math.cos(alpha) >= 0 else -dxf)
            c = list(contact)
            c[w] = c_new
            contact = (c[0], c[1])
            n_td += 1
            events.append(SlipEvent(t, "touchdown", w, SlipState(*z, contact)))
            # a touchdown whose leg extends at once would make its spring pull
            rdot = ((z[0] - c_new) * (z[2] - v) + z[1] * z[3]) / r0
            if rdot > 0:
                fall("pulling_spring")
                termination = "fall"
                break
            if n_steps is not None and n_td >= n_steps:
                termination = "n_steps"
                break
            continue
        # a lift-off
        leg = guards[hit][2]
        contact = liftoff_reset(contact, leg)
        events.append(SlipEvent(t, "liftoff", leg, SlipState(*z, contact)))
        if all(math.isnan(ci) for ci in contact):
            fall("flight")
            termination = "fall"
            break

    return _assemble(params, chunks, events, segments, termination, z, contact, t)


def _assemble(params, chunks, events, segments, termination, z, contact, t) -> SlipTrajectory:
    v, m, g = params.cop_velocity, params.mass, params.gravity
    k, r0 = params.stiffness, params.rest_length
    if not chunks:
        chunks = [([t], [tuple(z)], contact, t)]
        segments = [
            SlipSegment(t, t, contact, tuple(i for i in (0, 1) if not math.isnan(contact[i])), None)
        ]
    ts_l, zs_l, cs_l = [], [], []
    for ts, zs, c0, tseg in chunks:
        ts = np.asarray(ts, dtype=float)
        zs = np.asarray(zs, dtype=float).reshape(-1, 4).T
        ts_l.append(ts)
        zs_l.append(zs)
        c = np.column_stack([np.full(ts.shape, c0[i]) + v * (ts - tseg) for i in (0, 1)])
        cs_l.append(c)
    tt = np.concatenate(ts_l)
    zz = np.concatenate(zs_l, axis=1)
    cc = np.concatenate(cs_l, axis=0)
    dx = zz[0][:, None] - cc
    r = np.sqrt(dx**2 + zz[1][:, None] ** 2)
    s = np.where(np.isnan(cc), 0.0, k * (r0 - r) / r)
    dx = np.where(np.isnan(cc), 0.0, dx)
    grf = np.stack([s * dx, s * zz[1][:, None]], axis=2)
    ax = grf[:, :, 0].sum(axis=1) / m
    ay = grf[:, :, 1].sum(axis=1) / m - g
    phase = (~np.isnan(cc)).sum(axis=1)
    return SlipTrajectory(
        params,
        tt,
        zz[0],
        zz[1],
        zz[2],
        zz[3],
        ax,
        ay,
        grf,
        cc,
        phase,
        events,
        segments,
        termination,
    )
