"""The walking runner: the multibody human walks by tracking a SLIP ([Millard2011] Sec. 3–4).

``walk(...)`` wires the bricks together:

1. the human model (``load_human``, regenerated from ``height``/``mass``), the SLIP gait
   (``millard2011_walk`` scaled to the person, its limit cycle at ``speed``) and the SLIP
   reference trajectory for the requested number of steps;
2. the initial multibody state from the SLIP's single-stance apex by inverse kinematics
   (:func:`slipctl.multibody.ik.state_from_slip`): torso at the SLIP COM, upright, with the
   SLIP velocity; stance foot flat on the ground under the SLIP contact point, loaded by the
   body weight; swing leg in a mid-swing posture;
3. one :class:`~slipctl.gait.schedule.GaitSchedule` driven by the simulated foot contacts;
4. the controller — ``"smooth"`` (:class:`~slipctl.gait.smooth.SmoothWalkController`, the
   product's) or ``"paper"`` (:class:`~slipctl.gait.paper.PaperWalkController`, the paper's
   control as documented behaviour, which falls like its Fig. 9);
5. the simulator loop (contact forces measured one simulator step late, like a sensor; the
   controller runs every ``control_dt`` with a zero-order hold), stopping at the requested
   number of steps, at a fall, or when the torso leaves the SLIP (divergence), always with a
   structured result and the log so far.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .._validate import require_choice, require_int, require_range
from ..errors import NoSolutionFound, RunInterrupted, SlipctlError
from ..log import GaitLog, LogRecorder
from .schedule import SIDES, GaitSchedule, ScheduleParameters

CONTROLLERS = ("smooth", "paper")

#: Simulator step for walking with the ``smooth`` controller [s]. With the bristle friction
#: (the simulator's default) 2e-4 s gives the same 20-step figures as 1e-4 s to within
#: 0.1 mm RMS (docs/walking.md, "Simulator step"); the first, regularised friction rang at 2e-4 s.
WALK_SIM_DT = 2e-4
#: Simulator step per controller [s]: the paper's controller runs at every simulator step of
#: 1e-4 s (``CONTROL_DT["paper"]``), so its walks keep that step.
SIM_DT = {"smooth": WALK_SIM_DT, "paper": 1e-4}
#: Controller period per controller [s]: the whole-body QP runs at 1 kHz (zero-order hold);
#: the paper's feedback-linearizing stance controller, with the paper's stiff gains, needs
#: every simulator step (at 1 kHz it chatters between the torque limits).
CONTROL_DT = {"smooth": 1e-3, "paper": 1e-4}

#: Speeds [m/s] whose SLIP limit cycle is searched near :data:`LOW_BAND_SWING_ANGLE` [rad]
#: (:func:`slip_gait_for`).
LOW_BAND_SPEEDS = (1.05, 1.15)
LOW_BAND_SWING_ANGLE = 0.536

#: The torso is declared diverged when it is farther than this from the SLIP [m].
DIVERGENCE_DISTANCE = 0.15
#: ... or pitched more than this [rad].
DIVERGENCE_PITCH = 0.6


@dataclass
class WalkResult:
    """Outcome of :func:`walk`.

    Attributes:
        log: The :class:`~slipctl.log.GaitLog` (simulator channels plus ``slip_com``,
            ``slip_contact_x``, ``phase``, ``torso_acc_cmd``, ``torso_acc_pred``; events
            ``touchdown`` / ``liftoff`` / ``fall`` with ``side``).
        steps_completed: Touchdowns detected by the schedule.
        fell: True if the run stopped on a fall / divergence / solver failure.
        fall_time: [s] (NaN if none). fall_reason: one line ("" if none).
        controller: ``"smooth"`` or ``"paper"``.
        speed: Requested walking speed [m/s].
        human: The :class:`~slipctl.multibody.HumanModel` used.
        slip: The SLIP reference trajectory.
        limit_cycle: The SLIP limit cycle.
        side_of_leg: SLIP leg index -> side.
        timing: Wall times [s]: ``simulation``, ``control``, ``planning`` (swing plans),
            ``setup`` (model, limit cycle, IK) and ``loop`` (everything in the loop).
        sim_time: Simulated time [s].
        meta: Run settings.
    """

    log: GaitLog
    steps_completed: int
    fell: bool
    fall_time: float
    fall_reason: str
    controller: str
    speed: float
    human: Any
    slip: Any
    limit_cycle: Any
    side_of_leg: dict[int, str]
    timing: dict[str, float]
    sim_time: float
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def real_time_factor(self) -> float:
        """Simulated time / wall time of the closed loop (simulation + control + planning)."""
        wall = self.timing.get("loop", float("nan"))
        return self.sim_time / wall if wall > 0 else float("nan")


def slip_gait_for(speed: float = 1.2, height: float = 1.80, mass: float = 80.0):
    """The ``millard2011_walk`` SLIP scaled to a person and its limit cycle at ``speed``.

    The SLIP mass is the person's HAT mass (Winter), the rest length the HAT COM height
    (:func:`slipctl.anthropometry.hat_com_height`), and the stiffness keeps the paper's
    dimensionless stiffness ``k r0 / (m g)`` (13 kN/m for 54.2 kg and 1.2785 m).

    Returns:
        :class:`planners.limit_cycle.LimitCycle`.
    """
    from planners.limit_cycle import find_limit_cycle

    from ..anthropometry import hat_com_height, segments
    from ..templates.presets import slip_preset
    from ..templates.slip import SlipParameters

    base, targets = slip_preset("millard2011_walk")
    m = segments(height, mass)["hat"].mass
    r0 = hat_com_height(height)
    k = base.stiffness * (m / base.mass) * (base.rest_length / r0)
    params = SlipParameters(
        mass=m,
        stiffness=k,
        rest_length=r0,
        gravity=base.gravity,
        touchdown=base.touchdown,
        swing_angle=base.swing_angle,
        cop_velocity=base.cop_velocity,
    )
    if LOW_BAND_SPEEDS[0] <= speed < LOW_BAND_SPEEDS[1]:
        # The family search (7 swing angles within 0.15 rad of the preset's) picks, at these
        # speeds, a gait with 0.89-0.97 m steps (GRF trough 0.60 BW), beyond the human leg's
        # reach; a narrower search from the 1.2 m/s gait's angle finds the human-like one
        # (1.1 m/s: 0.79 m steps, trough 0.72 BW; docs/walking.md "Low speeds").
        params = replace(params, swing_angle=LOW_BAND_SWING_ANGLE)
        return find_limit_cycle(params, speed=speed, free=targets["free"], angle_window=0.05)
    return find_limit_cycle(params, speed=speed, free=targets["free"])


def _load_model(height: float, mass: float):
    from ..multibody import load_human

    if abs(height - 1.80) < 1e-12 and abs(mass - 80.0) < 1e-12:
        return load_human()
    from ..multibody.urdf_gen import generate_urdf

    return load_human(urdf_string=generate_urdf(height, mass))


def initial_state(
    human,
    lc,
    stance_side: str,
    sim_contact_stiffness: float = 2.0e8,
    heel_behind_contact: float = 0.08,
    swing_ahead: float = -0.02,
    swing_height: float = 0.05,
    swing_speed_factor: float = 2.3,
):
    """Multibody state at the SLIP limit cycle's single-stance apex (``lc.state0``).

    The stance foot is flat with its heel pad's lowest point ``heel_behind_contact`` [m]
    behind the SLIP contact point, pressed in by the static penetration of one body weight;
    the swing heel is ``swing_height`` [m] above the ground, ``swing_ahead`` [m] ahead of the
    torso, moving forward at ``swing_speed_factor`` times the torso speed, foot level.

    Returns:
        :class:`slipctl.multibody.ik.IkResult`.
    """
    from ..multibody.ik import FootPlacement, flat_foot_penetration, state_from_slip

    s0 = lc.state0
    c0 = float(s0.contact_x[0])
    pen = flat_foot_penetration(human.weight, human, stiffness=sim_contact_stiffness)
    swing_side = "right" if stance_side == "left" else "left"
    # Mid-swing: the swing heel passes under the hip, ahead of the stance foot, moving forward
    # at about twice the walking speed (Winter 1991: peak foot speed ~ 2-3x).
    swing = FootPlacement(
        swing_side,
        x=s0.x + swing_ahead,
        height=swing_height,
        pad="heel",
        pitch=0.0,
        velocity=(swing_speed_factor * s0.vx, 0.0),
    )
    return state_from_slip(
        human,
        (s0.x, s0.y),
        (s0.vx, s0.vy),
        [FootPlacement(stance_side, x=c0 - heel_behind_contact, height=-pen, pad="heel"), swing],
    )


def walk(
    speed: float = 1.2,
    steps: int = 20,
    controller: str = "smooth",
    height: float = 1.80,
    mass: float = 80.0,
    sim_dt: float | None = None,
    control_dt: float | None = None,
    params: Any = None,
    schedule_params: ScheduleParameters | None = None,
    progress: bool = False,
    limit_cycle: Any = None,
    max_time: float | None = None,
    scenario: Any = None,
) -> WalkResult:
    """Make the multibody human walk ``steps`` steps by tracking the SLIP (module docstring).

    Args:
        speed: Walking speed of the SLIP gait [m/s], in [0.8, 1.8].
        steps: Number of steps (touchdowns) to walk, in [1, 200].
        controller: ``"smooth"`` (default) or ``"paper"``.
        height: Body height [m] (regenerates the model and scales the SLIP).
        mass: Body mass [kg].
        sim_dt: Simulator step [s] (default :data:`SIM_DT` of the controller).
        control_dt: Controller period [s] (zero-order hold), a multiple of ``sim_dt``
            (default :data:`CONTROL_DT` of the controller).
        params: Controller settings (:class:`~slipctl.gait.smooth.SmoothParameters` or
            :class:`~slipctl.gait.paper.PaperParameters`); default settings if None.
        schedule_params: Gait schedule thresholds.
        progress: Show a tqdm bar (silent when stderr is not a tty).
        limit_cycle: A precomputed SLIP limit cycle (skips the search).
        max_time: Stop after this simulated time [s] (default: the SLIP's time for ``steps``
            steps plus one double stance).
        scenario: A :class:`~slipctl.gait.scenario.Scenario` (push, simulator-only model
            mismatch, terrain, sensor noise); the controller keeps the nominal model.

    Returns:
        :class:`WalkResult` (also on a fall: ``fell`` True, the log so far kept).

    Raises:
        ParameterError: bad arguments (named, with the valid range).
        RunInterrupted: Ctrl-C during the loop; ``partial`` holds the :class:`WalkResult`
            up to that point (``meta["interrupted"]`` True).
    """
    from ..multibody import Simulator
    from ..templates.slip import simulate_slip

    speed = require_range("speed", speed, 0.8, 1.8, "m/s")
    steps = require_int("steps", steps, 1, 200)
    controller = require_choice("controller", controller, CONTROLLERS)
    height = require_range("height", height, 1.4, 2.1, "m")
    mass = require_range("mass", mass, 40.0, 130.0, "kg")
    if sim_dt is None:
        sim_dt = SIM_DT[controller]
    sim_dt = require_range("sim_dt", sim_dt, 1e-5, 2e-3, "s")
    if control_dt is None:
        control_dt = CONTROL_DT[controller]
    control_dt = require_range("control_dt", control_dt, sim_dt, 0.01, "s")
    decim = int(round(control_dt / sim_dt))
    if abs(decim * sim_dt - control_dt) > 1e-9:
        from ..errors import ParameterError

        raise ParameterError("control_dt", control_dt, f"a multiple of sim_dt = {sim_dt:g} s")

    t_setup = time.perf_counter()
    human = _load_model(height, mass)
    lc = limit_cycle if limit_cycle is not None else slip_gait_for(speed, height, mass)
    slip = simulate_slip(lc.params, lc.state0, n_steps=steps + 2)
    side_of_leg = {0: "left", 1: "right"}
    stance_side = side_of_leg[0]
    sim = Simulator(human, dt=sim_dt)
    sensor = None
    if scenario is not None:  # only the simulated world changes (issue 9)
        from ..errors import ParameterError
        from .scenario import Scenario

        if not isinstance(scenario, Scenario):
            raise ParameterError("scenario", scenario, "None or a Scenario")
        sim = scenario.build_simulator(human, height, mass, sim_dt, slip)
        sensor = scenario.sensor(human.nq)
    ik = initial_state(human, lc, stance_side, sim.contact_params.stiffness)
    q, v = ik.q.copy(), ik.v.copy()
    # Time the current swing has been going at the apex: since the SLIP's previous lift-off.
    step_time, ds_time = lc.step_time, lc.double_support_fraction * lc.step_time
    swing_time = step_time - ds_time
    touchdowns = [e.t for e in slip.events if e.kind == "touchdown"]
    # (counted as less, so contact is ignored for the first ~ third of the remaining swing)
    elapsed = max(swing_time - touchdowns[0], 0.0) if touchdowns else 0.0
    elapsed *= 0.6
    schedule = GaitSchedule(stance_side, 0.0, swing_time, schedule_params, swing_elapsed=elapsed)
    if controller == "smooth":
        from .smooth import SmoothParameters, SmoothWalkController

        if params is None:  # the speed schedule: the defaults from 1.15 m/s on
            params = SmoothParameters.for_speed(speed)
        ctrl = SmoothWalkController(human, slip, side_of_leg, schedule, params, posture=q)
    else:
        from .paper import PaperWalkController

        ctrl = PaperWalkController(human, slip, side_of_leg, schedule, params, q0=q, v0=v)
    if max_time is None:
        max_time = (
            (touchdowns[steps - 1] if len(touchdowns) >= steps else float(slip.t[-1]))
            + ds_time
            + 0.05
        )
    max_time = min(max_time, float(slip.t[-1]))
    n_max = int(math.ceil(max_time / sim_dt))
    if hasattr(ctrl, "precompute_reference"):  # the SLIP on the control grid, in one pass
        ctrl.precompute_reference([k * sim_dt for k in range(0, n_max + 1, decim)])
    t_setup = time.perf_counter() - t_setup
    planning_setup = getattr(ctrl, "planning_time", 0.0)

    rec = LogRecorder()
    jn = tuple(human.model.names[j] for j in range(1, human.model.njoints))
    rec.declare("q", "mixed", jn, "joint positions ([m] base_x/base_z, [rad] others)")
    rec.declare("v", "mixed", jn, "joint velocities ([m/s] base_x/base_z, [rad/s] others)")
    rec.declare("tau", "N·m", jn, "controller joint torques (midfoot springs excluded)")
    for s in SIDES:
        rec.declare(f"grf_{s}", "N", ("x", "z"), f"{s} foot ground reaction force (world)")
        rec.declare(f"cop_{s}", "m", ("x", "z"), f"{s} foot centre of pressure (NaN unloaded)")
        rec.declare(f"normal_force_{s}", "N", None, f"{s} foot normal force")
    rec.declare("torso_com", "m", ("x", "z"), "torso (HAT) COM position")
    rec.declare("slip_com", "m", ("x", "z"), "SLIP reference COM position")
    rec.declare("slip_contact_x", "m", ("leg0", "leg1"), "SLIP contact points (NaN in swing)")
    rec.declare("slip_grf", "N", ("leg0_x", "leg0_z", "leg1_x", "leg1_z"), "SLIP leg forces")
    rec.declare("phase", "-", None, "schedule phase: 1 single stance, 2 double stance")
    rec.declare("torso_acc_cmd", "mixed", ("x", "z", "pitch"), "commanded torso acceleration")
    rec.declare(
        "torso_acc_pred", "mixed", ("x", "z", "pitch"), "control model's torso acceleration"
    )
    rec.declare("qp_iterations", "-", None, "controller solver iterations (0 if none)")

    tau = np.zeros(human.nv)
    t_sim = t_ctrl = 0.0
    relaxed_ticks, was_relaxed = 0, False
    # q, v, contacts: the state after the last step and its FootContacts (None: not read
    # from the simulator's block yet, see below); f_left/f_right the normal forces [N]
    contacts = sim.contacts(q, v)
    f_left, f_right = contacts.left.normal_force, contacts.right.normal_force
    fell, fall_time, reason = False, math.nan, ""
    bar = None
    if progress:
        import sys

        from tqdm import tqdm

        bar = tqdm(
            total=n_max,
            disable=not sys.stderr.isatty(),
            desc=f"walk ({controller})",
            unit="step",
            leave=False,
            mininterval=0.5,
        )
    t = 0.0
    k = 0
    done_at = math.inf
    t_loop = time.perf_counter()
    interrupted = False
    cmd_acc = np.zeros(3)
    pred_acc = np.zeros(3)
    iters = 0
    # the simulator steps of one control period run in one Simulator.step_many call (the
    # torque is held); the loop below then walks through them one step at a time exactly as
    # if each had been a Simulator.step call (schedule, events, stop rules at the same step)
    blk = None
    blk_q = blk_v = blk_f = ()
    blk_n = blk_check = j = 0
    perf = time.perf_counter
    try:
        for k in range(n_max + 1):
            t = k * sim_dt
            ev = schedule.update(t, f_left, f_right)
            if ev is not None:
                if contacts is None:  # the last step's state and contacts, read now
                    q, v, contacts = blk_q[j - 1], blk_v[j - 1], blk.contacts(j - 1)
                rec.event(ev.t, ev.kind, side=ev.side)
                why = ctrl.on_event(ev, t, q, v, contacts)
                if why:
                    fell, fall_time, reason = True, t, why
                    break
                if ev.kind == "touchdown" and schedule.steps >= steps and done_at == math.inf:
                    done_at = t + ds_time + 0.05
            tick = k % decim == 0
            if tick:
                if contacts is None:
                    q, v, contacts = blk_q[j - 1], blk_v[j - 1], blk.contacts(j - 1)
                t0 = perf()
                try:
                    qm, vm = (q, v) if sensor is None else sensor(q, v)
                    cmd = ctrl.compute(t, qm, vm, contacts)
                except NoSolutionFound as exc:
                    fell, fall_time, reason = True, t, f"controller failed: {exc}"
                    break
                t_ctrl += perf() - t0
                # The whole-body QP's documented relaxation (joint-limit rows, then torque rows
                # dropped and the torques clipped) is recorded: an event when it starts.
                relaxed = str(getattr(cmd, "status", "")).endswith("_RELAXED")
                if relaxed:
                    relaxed_ticks += 1
                    if not was_relaxed:
                        rec.event(t, "qp_relaxed", status=str(cmd.status))
                was_relaxed = relaxed
                tau = cmd.tau
                cmd_acc = ctrl.last_torso_acc
                pred_acc = cmd.torso_acc_pred
                iters = cmd.iterations
                cached = getattr(ctrl, "last_slip_sample", None)
                s = (
                    cached[1]
                    if cached is not None and cached[0] == t
                    else slip.sample(min(t, float(slip.t[-1])))
                )
                rec.record(
                    t,
                    q=q,
                    v=v,
                    tau=tau,
                    grf_left=contacts.left.force,
                    grf_right=contacts.right.force,
                    cop_left=contacts.left.cop,
                    cop_right=contacts.right.cop,
                    normal_force_left=contacts.left.normal_force,
                    normal_force_right=contacts.right.normal_force,
                    torso_com=q[:2],
                    slip_com=s.pos,
                    slip_contact_x=s.contact_x,
                    slip_grf=np.asarray(s.leg_forces).ravel(),
                    phase=2.0 if schedule.in_double_stance else 1.0,
                    torso_acc_cmd=cmd_acc,
                    torso_acc_pred=pred_acc,
                    qp_iterations=iters,
                )
                dist = math.hypot(q[0] - s.pos[0], q[1] - s.pos[1])
                if dist > DIVERGENCE_DISTANCE or abs(q[2]) > DIVERGENCE_PITCH:
                    fell, fall_time = True, t
                    reason = (
                        f"torso left the SLIP: distance {dist:.3f} m, pitch "
                        f"{math.degrees(q[2]):.1f} deg"
                    )
                    break
                if q[1] < 0.6:
                    fell, fall_time, reason = True, t, f"torso COM height {q[1]:.3f} m < 0.6 m"
                    break
            if t >= done_at or k == n_max:
                break
            if tick:  # the torque is held until the next tick: its steps in one call
                t0 = perf()
                try:
                    blk = sim.step_many(q, v, tau, min(decim, n_max - k), k0=k)
                except SlipctlError as exc:
                    fell, fall_time, reason = True, t, f"simulation failed: {exc}"
                    break
                t_sim += perf() - t0
                blk_q, blk_v, blk_f = blk.q, blk.v, blk.normal_force_pairs
                blk_n, blk_check, j = blk.steps, blk.check_from, 0
            if j == blk_n:  # this step raised in the block (Ctrl-C or a simulator error)
                exc = blk.error
                if not isinstance(exc, SlipctlError):
                    raise exc  # KeyboardInterrupt
                fell, fall_time, reason = True, t, f"simulation failed: {exc}"
                break
            # this step's state, contacts: read from the block when needed (contacts None)
            f_left, f_right = blk_f[j]
            contacts = None
            j += 1
            if j > blk_check:  # the block's flag: this state may be non-finite
                q, v = blk_q[j - 1], blk_v[j - 1]
                if not math.isfinite(q.dot(q) + v.dot(v)):  # a NaN/inf anywhere
                    fell, fall_time, reason = True, t, "non-finite state"
                    break
            if bar is not None and k % 200 == 0:
                bar.update(200)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    t_loop = time.perf_counter() - t_loop
    if fell:
        rec.event(fall_time, "fall", reason=reason)
    if interrupted:
        rec.event(t, "interrupted")
    planning_loop = getattr(ctrl, "planning_time", 0.0) - planning_setup
    timing = {
        "setup": t_setup,
        "simulation": t_sim,
        "control": t_ctrl - planning_loop,
        "planning": planning_loop,
        "planning_before_walk": planning_setup,
        "loop": t_loop,
    }
    meta = {
        "controller": controller,
        "speed": speed,
        "steps_requested": steps,
        "height": height,
        "mass": mass,
        "sim_dt": sim_dt,
        "control_dt": control_dt,
        "urdf": human.urdf_path,
        "slip": {
            "mass": lc.params.mass,
            "stiffness": lc.params.stiffness,
            "rest_length": lc.params.rest_length,
            "swing_angle": lc.params.swing_angle,
            "cop_velocity": lc.params.cop_velocity,
            "step_time": lc.step_time,
            "step_length": lc.step_length,
            "double_support_fraction": lc.double_support_fraction,
        },
        "side_of_leg": {str(a): b for a, b in side_of_leg.items()},
        "scenario": None if scenario is None else scenario.as_dict(),
        "interrupted": interrupted,
        "qp_relaxed_ticks": relaxed_ticks,
    }
    log = rec.finish(meta)
    result = WalkResult(
        log,
        schedule.steps,
        fell,
        fall_time,
        reason,
        controller,
        speed,
        human,
        slip,
        lc,
        side_of_leg,
        timing,
        t,
        meta,
    )
    if interrupted:
        raise RunInterrupted(result, t)
    return result
