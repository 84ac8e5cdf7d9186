"""``slipctl stance``: the torso-tracking experiment of [Millard2011] Sec. 3.1–3.2.

The multibody model starts on a SLIP trajectory (the SLIP planner's periodic gait for the
preset) at the start of a single stance (or a double stance), made by inverse kinematics
(:mod:`slipctl.multibody.ik`), and is simulated in the compliant-contact simulator for that
whole phase with the stance controller (:mod:`slipctl.control.stance` or
:mod:`slipctl.control.double_stance`) making the torso follow the SLIP; in single stance the
swing leg is held by a joint PD at its initial angles. Reports the largest torso-vs-SLIP
distance and pitch error, the largest difference between commanded and control-model torso
accelerations, the peak joint torque, and writes plots and data to ``--out``.

Double stance (the first reachable start is at 50 % of the phase, each foot on one pad: the
trailing foot on its metatarsal pad, the leading one on its heel): each foot that rolls on
one pad gets a soft roll task in the controller (``roll_gains``) following
:func:`roll_reference` (the trailing heel rises with the leg's minimum-norm kinematics, the
leading foot rolls down to flat with a quintic that lands at rest); the start rolls at those
rates, with each pad pressed in for the load the control model gives it at the first tick.
Before (commit 9519402) the IK start held both rolling feet's pitch still, which near the
straight knees took joint rates up to 38 rad/s: the control model asked for 1455 + 812 N of
vertical GRF (the flat-foot penetrations gave 175 + 316 N) and, the rolls being free,
accelerated the trailing foot's roll at 2160 rad/s² (7800 rad/s² 6.6 ms later); the torques
reached the URDF limits and the QP became infeasible after 34 ticks. With the rolling start
alone and no roll tasks it stopped after 247 of 325 ticks.

Ctrl-C during the simulation (issue 9, "nothing is lost"): :func:`run_tracking` raises
:class:`~slipctl.errors.RunInterrupted` carrying the :class:`TrackingResult` of the ticks run
so far; the command writes the outputs for them (atomically), reports ``"interrupted": true``,
the last tick (``t_stop_s``) and the simulated time reached (``t_interrupted_s``) [s] in its
JSON, and exits 130 like ``slipctl walk``.

Orchestration lives here (it wires the SLIP planner to the controllers; the controllers never
import planners).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .._validate import require_choice, require_range
from ..errors import ConfigurationError, ParameterError, RunInterrupted, SlipctlError

HELP = "torso-tracking experiment: the multibody torso follows a SLIP over one stance phase"

PRESETS = ("millard2011_walk", "millard2011")
GAINS = ("paper", "critical_20", "critical_15", "critical_10")
#: Swing hip, knee, ankle angles held by the swing PD in single stance [rad] (foot clear of
#: the ground by > 5 cm over the whole single stance of both presets).
SWING_POSTURE = (0.35, 1.0, 0.3)
#: Natural frequency of the swing-leg joint PD [rad/s]: ``τ = M_ss (−ω² e − 2ω ė)`` with
#: ``M_ss`` the swing leg's block of the joint-space inertia (critically damped per joint
#: inertia, so a light foot does not make the explicit step unstable).
SWING_OMEGA = 15.0
#: Double stance: PD gains ``(k_p [1/s²], k_d [1/s])`` of the roll task of each foot that rolls
#: on one pad (critically damped, 10 rad/s), and the QP weight of its roll-acceleration error
#: (per (rad/s²)², against the torques' ``1/τ_max²``; see
#: :class:`~slipctl.control.double_stance.DoubleStanceController`).
ROLL_GAINS = (100.0, 20.0)
ROLL_WEIGHT = 1e-4
#: Double stance: damping ``K_d`` [1/s] of the contact rows (``J a + J̇ v = −K_d J v``): a
#: foot that lands flat with some roll rate, or a pad that drifts, is brought to rest.
CONTACT_DAMPING = 20.0
#: Double stance: passes of "initial state -> control-model loads at the first tick -> foot
#: penetrations for those loads" (:func:`run_tracking`).
LOAD_ITERATIONS = 2
#: Double stance: a pad that touches the ground while its foot rolls on the other pad joins
#: the support (the foot becomes flat in the control model) once it carries this load [N].
PAD_LOAD_THRESHOLD = 100.0
#: Duration of the leading foot's roll from its heel down to flat, in units of
#: ``|θ_flat − θ_0| / |θ̇_0|`` (the time it would take at its initial roll rate) [-]: 2.5 is
#: the longest for which the quintic from ``(θ_0, θ̇_0, 0)`` to ``(θ_flat, 0, 0)`` does not
#: overshoot (at 3 it passes the target by 1.3 % and comes back).
LANDING_TIME_FACTOR = 2.5
#: Apex ``(d, y, ẋ)`` [m, m, m/s] and swing angle [rad] of each preset's periodic gait, as
#: found by ``planners.limit_cycle.find_limit_cycle(params, speed, free="swing_angle")`` at
#: commit 3b292a8; used by ``--quick`` to skip the (slow) search.
STORED_GAITS = {
    "millard2011_walk": ((0.0, 1.2450329569170513, 1.0863931795088266), 0.5111278195416576),
    "millard2011": ((0.0, 1.266773132505411, 1.675500368606035), 0.5419392877801276),
}


def gains_preset(name: str) -> Any:
    """Torso gains by CLI name (``paper``: [Millard2011]; ``critical_W``: kd = 2√kp with
    natural frequency W rad/s)."""
    from ..control.targets import TorsoGains

    require_choice("gains", name, GAINS)
    if name == "paper":
        return TorsoGains.paper()
    return TorsoGains.critically_damped(float(name.split("_")[1]))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--preset",
        default="millard2011_walk",
        choices=PRESETS,
        help="SLIP gait [default: millard2011_walk, the paper's 1.2 m/s Sec. 3 gait]",
    )
    p.add_argument("--phase", default="single", choices=("single", "double"))
    p.add_argument(
        "--sharing",
        default="proportional",
        choices=("proportional", "min_effort"),
        help="double-stance torque sharing [default: proportional, eqns 53-55]",
    )
    p.add_argument(
        "--gains",
        default="critical_20",
        choices=GAINS,
        help="torso PD gains [default: critical_20; 'paper' = 1e3/1e4, unstable here]",
    )
    p.add_argument(
        "--foot-model",
        default="flat",
        choices=("flat", "pin"),
        help="control-model foot [default: flat; pin = the paper's]",
    )
    p.add_argument("--dt", type=float, default=2e-4, help="simulator step [s] [default: 2e-4]")
    p.add_argument(
        "--robot",
        default="human",
        choices=("human", "erd"),
        help="planar biped: the Winter human or the reduced example-robot-data human",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="stored gait (no limit-cycle search) and the first 30%% of the phase",
    )


@dataclass
class TrackingResult:
    """What one tracking experiment measured (arrays are per controller tick).

    Attributes:
        summary: The JSON figures (``phase``, ``max_distance_m``, ...).
        t: Tick times [s].
        torso: Torso ``(x, z, pitch)`` [m, m, rad].
        slip: SLIP ``(x, y)`` [m].
        acc_cmd, acc_pred: Commanded / control-model torso accelerations [m/s², rad/s²].
        tau: Joint torques ``(n, nv)`` [N·m].
        grf: Measured ground force per side ``(n, 2, 2)`` [N].
        status: Controller status per tick.
        joint_names: Names of the ``tau`` columns.
    """

    summary: dict[str, Any]
    t: np.ndarray
    torso: np.ndarray
    slip: np.ndarray
    acc_cmd: np.ndarray
    acc_pred: np.ndarray
    tau: np.ndarray
    grf: np.ndarray
    status: list[str] = field(default_factory=list)
    joint_names: tuple[str, ...] = ()


def load_robot(name: str) -> Any:
    """The planar biped: ``"human"`` (:func:`~slipctl.multibody.load_human`) or ``"erd"``
    (the reduced example-robot-data human)."""
    from .. import multibody

    if name == "human":
        return multibody.load_human()
    loader = getattr(multibody, "load_erd_human", None)
    if loader is None:
        raise ConfigurationError(["robot"], "the example-robot-data human is not available")
    return loader()


def slip_trajectory(preset: str, use_planner: bool = True, robot: Any = None) -> Any:
    """Three steps of the preset's periodic SLIP gait (the planner's, or the stored apex).

    With a ``robot`` whose straight-leg HAT COM height differs from the preset's rest length
    by more than 1 mm (another biped), the SLIP is re-fitted to it the way the presets are
    derived (SPEC §2.1): rest length = that height, mass = the robot's torso mass, stiffness
    scaled to keep ``√(k/m)``; the planner then finds its gait (no stored apex).
    """
    from dataclasses import replace

    from ..templates.presets import slip_preset
    from ..templates.slip import simulate_slip

    params, targets = slip_preset(preset)
    if robot is not None and hasattr(robot, "standing_configuration"):
        from ..control.control_model import BipedLayout

        r0 = float(robot.standing_configuration()[1])
        if abs(r0 - params.rest_length) > 1e-3:
            m = BipedLayout.from_model(robot.model).torso_mass
            params = replace(
                params, rest_length=r0, mass=m, stiffness=params.stiffness * m / params.mass
            )
            use_planner = True
    if use_planner:
        from planners.limit_cycle import find_limit_cycle

        lc = find_limit_cycle(params, speed=targets["speed"], free=targets["free"])
        return simulate_slip(lc.params, lc.state0, n_steps=3)
    from planners.limit_cycle import apex_state

    apex, angle = STORED_GAITS[preset]
    return simulate_slip(params.with_touchdown_angle(angle), apex_state(*apex), n_steps=3)


def phase_window(tr: Any, phase: str) -> dict[str, Any]:
    """Times and legs of the first complete single (or double) stance of ``tr``.

    Single: touchdown of leg L, lift-off of the other, touchdown of the other (the single
    stance on L runs between the last two). Double: touchdown of L, lift-off of the other.
    """
    ev = [(e.t, e.kind, e.leg) for e in tr.events if e.kind in ("touchdown", "liftoff")]
    for i, (t, kind, leg) in enumerate(ev):
        if kind != "touchdown" or i + 1 >= len(ev) or ev[i + 1][1] != "liftoff":
            continue
        if phase == "double":
            if i == 0:
                continue  # the trailing foot's own touchdown must be known
            prev_td = next(
                (e for e in reversed(ev[:i]) if e[1] == "touchdown" and e[2] != leg), None
            )
            if prev_td is None:
                continue
            return {
                "t_start": t,
                "t_end": ev[i + 1][0],
                "lead": leg,
                "trail": 1 - leg,
                "t_td_lead": t,
                "t_td_trail": prev_td[0],
            }
        if i + 2 < len(ev) and ev[i + 2][1] == "touchdown":
            return {"t_start": ev[i + 1][0], "t_end": ev[i + 2][0], "stance": leg, "t_td": t}
    raise ConfigurationError(["phase"], f"no complete {phase} stance in the SLIP trajectory")


def _contact_at_touchdown(tr: Any, t_td: float, leg: int) -> float:
    return float(tr.sample(t_td + 1e-9).contact_x[leg])


def initial_state(
    robot: Any,
    tr: Any,
    phase: str,
    win: dict[str, Any],
    loads: dict[str, float] | None = None,
    posture: tuple[float, float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """``(q0, v0, t0)``: IK state on the SLIP at (or just after) the start of the phase.

    Single stance: the stance foot flat with its heel pad at the SLIP touchdown point,
    pressed to carry the body weight scaled by the SLIP's vertical acceleration; the swing leg
    at :data:`SWING_POSTURE`. Double stance: the trailing foot flat at its touchdown point
    (or pitched onto its metatarsal pad if out of reach), the leading foot on its heel at
    its touchdown point, toes up; if no posture is reachable at the touchdown instant the
    start moves later in 5 % steps of the phase (:func:`double_stance_posture`, unless
    ``posture`` is given; on the Winter human, 50 %: the SLIP's step is long for legs whose
    hip is 0.32 m below the HAT COM). A foot on one pad is pressed into
    the ground by the depth at which that pad alone carries its load, and rolls on it at the
    minimum-norm joint rates (:func:`_rolling_leg_rates`). ``loads`` (side -> vertical load
    [N]) replaces the SLIP's leg-force shares in the double stance (e.g. the control model's
    prediction, see :func:`run_tracking`).
    """
    import pinocchio as pin

    from ..multibody.ik import FootPlacement, flat_foot_penetration, pad_radii, state_from_slip

    radii = pad_radii(robot)
    weight = float(getattr(robot, "weight", 9.81 * 80.0))
    t_s, t_e = win["t_start"], win["t_end"]
    if phase == "single":
        s = tr.sample(t_s + 1e-9)
        x_heel = _contact_at_touchdown(tr, win["t_td"], win["stance"])
        pen = flat_foot_penetration(weight * max(0.1, 1.0 + s.acc[1] / 9.81), robot)
        res = state_from_slip(
            robot,
            s.pos,
            s.vel,
            [FootPlacement("left", x_heel, height=-pen)],
            {"right": SWING_POSTURE},
        )
        return res.q, res.v, t_s
    if posture is None:
        posture = double_stance_posture(robot, tr, win)
    frac, trail_pitch, lead_pitch = posture
    x_lead = _contact_at_touchdown(tr, win["t_td_lead"], win["lead"])
    x_trail = _contact_at_touchdown(tr, win["t_td_trail"], win["trail"])
    t0 = t_s + frac * (t_e - t_s) + 1e-9
    s = tr.sample(t0)
    if loads is not None:
        load_l, load_r = loads["left"], loads["right"]
    else:
        fy = np.maximum(s.leg_forces[:, 1], 0.0)
        share = fy / fy.sum() if fy.sum() > 0 else np.array([0.5, 0.5])
        total = weight * max(0.1, 1.0 + s.acc[1] / 9.81)
        load_l, load_r = total * share[win["trail"]], total * share[win["lead"]]
    if trail_pitch == 0.0:
        trail = FootPlacement("left", x_trail, height=-flat_foot_penetration(load_l, robot))
    else:  # on the metatarsal pad alone: that pad carries the load
        pen = _pad_penetration(load_l, radii["metatarsal"])
        trail = FootPlacement(
            "left", x_trail + 0.16, height=-pen, pad="metatarsal", pitch=trail_pitch
        )
    if lead_pitch == 0.0:
        pen = flat_foot_penetration(load_r, robot)
    else:  # on the heel pad alone
        pen = _pad_penetration(load_r, radii["heel"])
    lead = FootPlacement("right", x_lead, height=-pen, pitch=lead_pitch)
    res = state_from_slip(robot, s.pos, s.vel, [trail, lead])
    # Joint rates: the IK's keep each placed pad centre still and the feet from rolling, which
    # near a straight knee takes up to 18 rad/s; a foot on one pad rolls instead
    # (minimum-norm rates, pad bottom point still).
    v = res.v.copy()
    data = robot.model.createData()
    pin.computeJointJacobians(robot.model, data, res.q)
    pin.framesForwardKinematics(robot.model, data, res.q)
    for side in ("left", "right"):
        _rolling_leg_rates(robot, data, v, side, _loaded_pad(robot, res.q, side))
    return res.q, v, t0


def double_stance_posture(
    robot: Any, tr: Any, win: dict[str, Any], loads: dict[str, float] | None = None
) -> tuple[float, float, float]:
    """``(fraction of the phase, trailing-foot pitch, leading-foot pitch)`` [-, rad, rad] of the
    first reachable double-stance start (:func:`initial_state`): fractions 0, 0.05, ... 0.5,
    the trailing foot flat or on its metatarsal pad at 0.2 / 0.35 / 0.5 rad, the leading foot
    flat or on its heel at −0.1 / −0.2 rad.

    Raises:
        ConfigurationError: no posture reachable up to half of the phase.
    """
    last: SlipctlError | None = None
    for frac in np.arange(0.0, 0.55, 0.05):
        for trail_pitch in (0.0, 0.2, 0.35, 0.5):
            for lead_pitch in (0.0, -0.1, -0.2):
                posture = (float(frac), trail_pitch, lead_pitch)
                try:
                    initial_state(robot, tr, "double", win, loads=loads, posture=posture)
                except SlipctlError as exc:  # out of reach: try another posture / later
                    last = exc
                    continue
                return posture
    raise ConfigurationError(["phase"], f"no reachable double-stance posture on the SLIP ({last})")


def _pad_penetration(load: float, radius: float, stiffness: float = 2.0e8) -> float:
    """Penetration [m] of one pad sphere carrying ``load`` [N] alone (the volumetric law of
    :mod:`slipctl.multibody.contact`, static), by bisection."""
    from ..multibody.contact import cap_volume

    lo, hi = 0.0, 2.0 * radius
    if load <= 0.0:
        return 0.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if stiffness * cap_volume(mid, radius) < load:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _loaded_pad(robot: Any, q: np.ndarray, side: str) -> str | None:
    """The pad a foot rests on alone (``"heel"``/``"metatarsal"``), ``None`` if both (flat) or
    neither touch the ground (pad lowest point at or below ``z = 0``)."""
    import pinocchio as pin

    from ..multibody.ik import pad_radii

    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    radii = pad_radii(robot)
    down = [
        pad
        for pad in ("heel", "metatarsal")
        if data.oMf[model.getFrameId(f"{side}_{pad}")].translation[2] - radii[pad] <= 0.0
    ]
    return down[0] if len(down) == 1 else None


def _rolling_leg_rates(robot: Any, data: Any, v: np.ndarray, side: str, pad: str | None) -> None:
    """Set ``v``'s leg rates of ``side`` [rad/s]: the minimum-norm joint rates that keep the
    body point at the bottom of ``pad`` still (rolling without slip, ``J_x − R J_ωy`` and
    ``J_z`` rows of the pad sphere centre) given the other coordinates' rates, or, with
    ``pad=None``, that keep the whole rear foot still. ``data`` must hold the joint Jacobians
    and frame placements at the configuration."""
    import pinocchio as pin

    from ..multibody.ik import pad_radii

    model = robot.model
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    leg = [int(model.idx_vs[model.getJointId(f"{side}_{j}")]) for j in ("hip", "knee", "ankle")]
    others = [i for i in range(model.nv) if i not in leg]
    if pad is None:
        J = pin.getFrameJacobian(model, data, model.getFrameId(f"{side}_ankle"), lwa)[[0, 2, 4]]
        v[leg] = np.linalg.solve(J[:, leg], -J[:, others] @ v[others])
        return
    J6 = pin.getFrameJacobian(model, data, model.getFrameId(f"{side}_{pad}"), lwa)
    J = np.vstack((J6[0] - pad_radii(robot)[pad] * J6[4], J6[2]))
    Jl = J[:, leg]
    v[leg] = Jl.T @ np.linalg.solve(Jl @ Jl.T, -J[:, others] @ v[others])


class RollReference(NamedTuple):
    """Pitch reference of the rolling feet over a double stance (:func:`roll_reference`).

    Attributes:
        t: Sample times [s].
        pitch: Rear-foot pitch ``(n, 2)`` (columns left, right) [rad] (+ = toes down).
        rate: Its rate [rad/s].
        acc: Its acceleration [rad/s²].
    """

    t: np.ndarray
    pitch: np.ndarray
    rate: np.ndarray
    acc: np.ndarray

    def at(self, t: float) -> dict[str, tuple[float, float, float]]:
        """Side -> ``(θ, θ̇, θ̈)`` [rad, rad/s, rad/s²] at ``t`` [s] (linear interpolation,
        held outside the samples)."""
        return {
            side: tuple(
                float(np.interp(t, self.t, arr[:, i])) for arr in (self.pitch, self.rate, self.acc)
            )
            for i, side in enumerate(("left", "right"))
        }


def roll_reference(
    robot: Any, tr: Any, q0: np.ndarray, t0: float, t_end: float, dt: float = 2e-4
) -> RollReference:
    """The rear-foot pitch the double-stance roll tasks follow, from ``q0`` at ``t0`` [s].

    A foot on its metatarsal pad (the trailing foot, heel off) follows the minimum-norm
    joint-rate kinematics of its leg while the torso follows the SLIP upright and the pad
    rolls without slip (:func:`_rolling_leg_rates`, integrated with step ``dt`` [s]): the heel
    rises as the torso moves ahead. A foot on its heel (the leading foot, toes up) rolls down to
    flat with a quintic (minimum-jerk) profile from its initial pitch and rate to flat at rest,
    over :data:`LANDING_TIME_FACTOR` ``· |θ_flat − θ_0| / |θ̇_0|``, so the fore foot lands
    without a slap. A flat foot keeps its pitch. The initial rates are those of ``q0`` with
    :func:`_rolling_leg_rates`, as in :func:`initial_state`.
    """
    import pinocchio as pin

    from ..multibody.ik import _flat_rear_foot_angle, pad_radii

    model = robot.model
    data = model.createData()
    n = int(math.ceil((t_end - t0) / dt)) + 1
    ts = t0 + dt * np.arange(n)
    pitch, rate = np.zeros((n, 2)), np.zeros((n, 2))
    pads = {side: _loaded_pad(robot, q0, side) for side in ("left", "right")}
    feet = [model.getFrameId(f"{side}_ankle") for side in ("left", "right")]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    q = q0.copy()
    for k, t in enumerate(ts):
        s = tr.sample(min(t, t_end - 1e-9))
        v = np.zeros(model.nv)
        v[:3] = (s.vel[0], s.vel[1], 0.0)
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        for i, side in enumerate(("left", "right")):
            _rolling_leg_rates(robot, data, v, side, pads[side])
            R = data.oMf[feet[i]].rotation
            pitch[k, i] = math.atan2(R[0, 2], R[0, 0])
            rate[k, i] = pin.getFrameJacobian(model, data, feet[i], lwa)[4] @ v
        q = q + dt * v
    acc = np.gradient(rate, ts, axis=0)
    for i, side in enumerate(("left", "right")):
        if pads[side] is None:
            pitch[:, i], rate[:, i], acc[:, i] = pitch[0, i], 0.0, 0.0
        elif pads[side] == "heel":
            # The fore foot touches down when the sole is still tilted toes up by the heel
            # pad's penetration over the pad spacing: land there at rest.
            radii = pad_radii(robot)
            pin.framesForwardKinematics(model, data, q0)
            heel = data.oMf[model.getFrameId(f"{side}_heel")].translation
            meta = data.oMf[model.getFrameId(f"{side}_metatarsal")].translation
            sink = max(0.0, radii["heel"] - float(heel[2]))
            flat = _flat_rear_foot_angle(model, data, q0, side, radii)
            flat -= sink / float(np.hypot(meta[0] - heel[0], meta[2] - heel[2]))
            th0, w0 = pitch[0, i], rate[0, i]
            duration = LANDING_TIME_FACTOR * abs(flat - th0) / max(abs(w0), 1e-3)
            pitch[:, i], rate[:, i], acc[:, i] = _quintic_rest(th0, w0, flat, duration, ts - t0)
    return RollReference(ts, pitch, rate, acc)


def _quintic_rest(
    x0: float, v0: float, x1: float, duration: float, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic from ``(x0, v0, 0)`` to ``(x1, 0, 0)`` over ``duration`` [s], held after:
    position, rate, acceleration at times ``s`` [s] from its start."""
    T = duration
    A = np.array(
        [[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]]
    )
    c3, c4, c5 = np.linalg.solve(A, [x1 - x0 - v0 * T, -v0, 0.0])
    u = np.clip(s, 0.0, T)
    x = x0 + v0 * u + c3 * u**3 + c4 * u**4 + c5 * u**5
    v = v0 + 3 * c3 * u**2 + 4 * c4 * u**3 + 5 * c5 * u**4
    a = 6 * c3 * u + 12 * c4 * u**2 + 20 * c5 * u**3
    return x, np.where(s < T, v, 0.0), np.where(s < T, a, 0.0)


def run_tracking(
    preset: str = "millard2011_walk",
    phase: str = "single",
    sharing: str = "proportional",
    gains: str = "critical_20",
    foot_model: str = "flat",
    dt: float = 2e-4,
    robot: str = "human",
    quick: bool = False,
    progress: bool = False,
) -> TrackingResult:
    """Run the tracking experiment (see the module doc) and return its measurements.

    Args:
        preset: SLIP preset (``millard2011_walk`` 1.2 m/s, ``millard2011`` Fig. 2).
        phase: ``"single"`` or ``"double"``.
        sharing: Double-stance sharing, ``"proportional"`` or ``"min_effort"``.
        gains: Torso gain preset (:data:`GAINS`).
        foot_model: Control-model foot, ``"flat"`` or ``"pin"`` (both phases).
        dt: Simulator step [s].
        robot: ``"human"`` or ``"erd"``.
        quick: Stored gait and the first 30 % of the phase.
        progress: tqdm bar (silent when stderr is not a tty).

    Raises:
        SlipctlError: bad options, an unreachable initial posture, a failed solve.
        RunInterrupted: Ctrl-C during the simulation; ``partial`` is the
            :class:`TrackingResult` of the ticks completed (``summary["interrupted"]`` True,
            ``completed`` False), ``time`` the simulated time reached [s].
    """
    import pinocchio as pin

    from ..control.double_stance import DoubleStanceController
    from ..control.stance import StanceController
    from ..multibody import Simulator

    require_choice("preset", preset, PRESETS)
    require_choice("phase", phase, ("single", "double"))
    dt = require_range("dt", dt, 1e-5, 1e-3, "s")
    g = gains_preset(gains)
    human = load_robot(robot)
    tr = slip_trajectory(preset, use_planner=not quick, robot=human)
    win = phase_window(tr, phase)
    posture = double_stance_posture(human, tr, win) if phase == "double" else None
    q0, v0, t0 = initial_state(human, tr, phase, win, posture=posture)
    t_end = win["t_end"]
    if quick:
        t_end = t0 + 0.3 * (t_end - t0)
    sim = Simulator(human, dt=dt)
    nv = human.model.nv
    if phase == "single":
        ctrl: Any = StanceController(human, "left", gains=g, foot_model=foot_model)
        swing_idx = list(ctrl.layout.legs["right"].actuated_v)
        q_swing = q0[swing_idx].copy()
        swing_data = human.model.createData()
    else:

        def double_stance_controller() -> Any:
            return DoubleStanceController(
                human,
                sharing,
                gains=g,
                foot_model=foot_model,
                roll_gains=ROLL_GAINS,
                roll_weight=ROLL_WEIGHT,
                contact_damping=CONTACT_DAMPING,
                pad_load_threshold=PAD_LOAD_THRESHOLD,
            )

        # Press each foot in by the load the control model gives it at the first tick (not
        # the SLIP's leg-force share): the compliant contact then starts with those forces.
        for _ in range(LOAD_ITERATIONS):
            roll_ref = roll_reference(human, tr, q0, t0, win["t_end"], dt=dt)
            first = double_stance_controller().compute(
                t0,
                q0,
                v0,
                tr.sample(t0),
                sim.contacts(q0, v0),
                foot_pitch_reference=roll_ref.at(t0),
            )
            loads = {side: float(first.contact_force_pred[side][1]) for side in ("left", "right")}
            q0, v0, t0 = initial_state(human, tr, phase, win, loads=loads, posture=posture)
        ctrl = double_stance_controller()
        roll_ref = roll_reference(human, tr, q0, t0, win["t_end"], dt=dt)
    rec: dict[str, list] = {
        k: [] for k in ("t", "torso", "slip", "cmd", "pred", "tau", "grf", "status")
    }

    def controller(t: float, q: np.ndarray, v: np.ndarray, contacts: Any) -> np.ndarray:
        ref = tr.sample(min(t, win["t_end"] - 1e-9))  # stay in this phase at its end
        if phase == "single":
            M = pin.crba(human.model, swing_data, q)[np.ix_(swing_idx, swing_idx)]
            e, de = q[swing_idx] - q_swing, v[swing_idx]
            sw = M @ (-(SWING_OMEGA**2) * e - 2.0 * SWING_OMEGA * de)
            cmd = ctrl.compute(t, q, v, ref, contacts, sw)
        else:
            cmd = ctrl.compute(t, q, v, ref, contacts, foot_pitch_reference=roll_ref.at(t))
        rec["t"].append(t)
        rec["torso"].append(q[:3].copy())
        rec["slip"].append(ref.pos.copy())
        rec["cmd"].append(cmd.torso_acc_cmd)
        rec["pred"].append(cmd.torso_acc_pred)
        rec["tau"].append(cmd.tau)
        rec["grf"].append([contacts.left.force, contacts.right.force])
        rec["status"].append(cmd.status)
        return cmd.tau

    completed, reason = True, ""
    interrupted: RunInterrupted | None = None
    try:
        out = sim.run(q0, v0, t_end - t0, controller, t0=t0, progress=progress, stop_on_fall=True)
        completed, reason = not out.fell, out.fall_reason
    except SlipctlError as exc:  # e.g. no torques satisfy the QP's inequalities any more
        completed, reason = False, f"controller: {exc}"
    except RunInterrupted as exc:  # Ctrl-C: keep the ticks recorded so far
        completed, reason, interrupted = False, "interrupted", exc
    # a Ctrl-C between the appends of one tick leaves it incomplete: keep whole ticks only
    n_ticks = min(len(r) for r in rec.values())
    for r in rec.values():
        del r[n_ticks:]
    if not rec["t"]:
        if interrupted is not None:
            raise interrupted
        raise ConfigurationError(["phase"], f"the controller failed at the first tick ({reason})")
    t = np.asarray(rec["t"])
    torso = np.asarray(rec["torso"])
    slip = np.asarray(rec["slip"])
    dist = np.hypot(torso[:, 0] - slip[:, 0], torso[:, 1] - slip[:, 1])
    acc_err = np.abs(np.asarray(rec["cmd"]) - np.asarray(rec["pred"]))
    tau = np.asarray(rec["tau"])
    statuses = sorted(set(rec["status"]))
    names = tuple(human.model.names[j] for j in range(1, human.model.njoints))
    summary = {
        "phase": phase,
        "preset": preset,
        "robot": robot,
        "sharing": sharing if phase == "double" else None,
        "gains": gains,
        "foot_model": foot_model,
        "dt_s": dt,
        "t_start_s": float(t0),
        "t_end_s": float(t_end),
        "duration_s": float(t_end - t0),
        "completed": completed,
        "interrupted": interrupted is not None,
        "t_interrupted_s": None if interrupted is None else interrupted.time,
        "stop_reason": reason,
        "t_stop_s": float(t[-1]),
        "max_distance_m": float(dist.max()),
        "rms_distance_m": float(np.sqrt(np.mean(dist**2))),
        "max_pitch_error_deg": float(np.degrees(np.abs(torso[:, 2]).max())),
        "control_model_accel_error": float(acc_err.max()),
        "peak_joint_torque_nm": float(np.abs(tau).max()),
        "peak_joint_torque_by_joint_nm": {
            names[i]: float(np.abs(tau[:, i]).max())
            for i in range(nv)
            if np.abs(tau[:, i]).max() > 0
        },
        "status_counts": {s: rec["status"].count(s) for s in statuses},
        "ticks": int(len(t)),
    }
    result = TrackingResult(
        summary,
        t,
        torso,
        slip,
        np.asarray(rec["cmd"]),
        np.asarray(rec["pred"]),
        tau,
        np.asarray(rec["grf"]),
        rec["status"],
        names,
    )
    if interrupted is not None:
        raise RunInterrupted(result, interrupted.time)
    return result


def plot_tracking(res: TrackingResult) -> Any:
    """Figure: torso-vs-SLIP distance, pitch error, accelerations, torques, GRF."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = res.summary
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    t = res.t
    dist_mm = 1e3 * np.hypot(res.torso[:, 0] - res.slip[:, 0], res.torso[:, 1] - res.slip[:, 1])
    ax[0, 0].plot(t, dist_mm, color="C0")
    ax[0, 0].axhline(1.0, color="k", ls=":", lw=1, label="1 mm (paper)")
    ax[0, 0].set_ylabel("torso–SLIP distance [mm]")
    ax[0, 0].legend(loc="upper left")
    ax2 = ax[0, 0].twinx()
    ax2.plot(t, np.degrees(res.torso[:, 2]), color="C3", lw=1)
    ax2.set_ylabel("pitch error [deg]", color="C3")
    for k, (lab, c) in enumerate((("ẍ", "C0"), ("z̈", "C1"), ("θ̈", "C2"))):
        ax[0, 1].plot(t, res.acc_cmd[:, k], color=c, label=f"{lab} cmd")
        ax[0, 1].plot(t, res.acc_pred[:, k], color=c, ls="--", lw=1)
    ax[0, 1].set_ylabel("torso acc. [m/s², rad/s²] (-- model)")
    ax[0, 1].legend(loc="upper right", fontsize=8)
    for i, name in enumerate(res.joint_names):
        if np.abs(res.tau[:, i]).max() > 0:
            ax[1, 0].plot(t, res.tau[:, i], label=name, lw=1)
    ax[1, 0].set_ylabel("joint torque [N·m]")
    ax[1, 0].legend(fontsize=7, ncol=2)
    for j, side in enumerate(("left", "right")):
        ax[1, 1].plot(t, res.grf[:, j, 1], label=f"{side} F_z")
        ax[1, 1].plot(t, res.grf[:, j, 0], ls="--", label=f"{side} F_x")
    ax[1, 1].set_ylabel("measured GRF [N]")
    ax[1, 1].legend(fontsize=8)
    for a in ax[1]:
        a.set_xlabel("time [s]")
    fig.suptitle(
        f"{s['phase']} stance, {s['preset']}, gains {s['gains']}, foot {s['foot_model']}: "
        f"max distance {1e3 * s['max_distance_m']:.3f} mm, pitch {s['max_pitch_error_deg']:.3f}°"
    )
    fig.tight_layout()
    return fig


def summary_line(summary: dict[str, Any]) -> str:
    """One line for people of a tracking run's summary (the examples print it): phase and
    window [s], preset, gains, sharing, foot model, max torso–SLIP distance [mm], max pitch
    error [deg], peak joint torque [N·m], completed, controller statuses."""
    s = summary
    sharing = f", sharing {s['sharing']}" if s.get("sharing") else ""
    return (
        f"{s['phase']} stance {s['t_start_s']:.3f}-{s['t_stop_s']:.3f} s ({s['preset']}, "
        f"gains {s['gains']}{sharing}, foot {s['foot_model']}): max torso-SLIP distance "
        f"{1e3 * s['max_distance_m']:.3f} mm, max pitch error {s['max_pitch_error_deg']:.3f} deg, "
        f"peak torque {s['peak_joint_torque_nm']:.1f} N·m, completed {s['completed']}, "
        f"statuses {s['status_counts']}"
    )


def write_outputs(res: TrackingResult, out: str | Path) -> dict[str, str]:
    """``tracking.png``, ``tracking.npz`` and ``summary.json`` in ``out``."""
    import io

    from ..io.atomic import atomic_path, save_figure, write_json

    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    png = save_figure(plot_tracking(res), d / "tracking.png")
    with atomic_path(d / "tracking.npz") as tmp:
        buf = io.BytesIO()
        np.savez(
            buf,
            t=res.t,
            torso=res.torso,
            slip=res.slip,
            acc_cmd=res.acc_cmd,
            acc_pred=res.acc_pred,
            tau=res.tau,
            grf=res.grf,
        )
        Path(tmp).write_bytes(buf.getvalue())
    js = write_json(d / "summary.json", res.summary)
    return {"plot": str(png), "data": str(d / "tracking.npz"), "summary": str(js)}


def run(args: argparse.Namespace) -> dict[str, Any]:
    if not math.isfinite(args.dt):
        raise ParameterError("dt", args.dt, "a finite step in [1e-5, 1e-3] s")
    interrupted: RunInterrupted | None = None
    try:
        res = run_tracking(
            preset=args.preset,
            phase=args.phase,
            sharing=args.sharing,
            gains=args.gains,
            foot_model=args.foot_model,
            dt=args.dt,
            robot=args.robot,
            quick=args.quick,
            progress=not args.quiet and sys.stderr.isatty(),
        )
    except RunInterrupted as exc:  # Ctrl-C: write what was simulated, then exit 130
        interrupted, res = exc, exc.partial
    out = dict(res.summary)
    if args.out:
        out["files"] = write_outputs(res, args.out)
    if interrupted is not None:
        sys.stderr.write(f"slipctl stance: interrupted at t = {interrupted.time:.4f} s\n")
        out["_exit_code"] = 130
    elif not out["completed"]:
        out["_exit_code"] = 1  # the phase was not completed (fall or infeasible controller)
    return out
