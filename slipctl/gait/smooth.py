"""The ``smooth`` walking controller: SLIP-tracking whole-body QP with contact-driven
transitions (docs/walking.md has the design and why).

Per control tick (zero-order hold between ticks):

1. torso target (eqns 32–37): ``a = a_SLIP + K_p (p_SLIP − p) + K_d (v_SLIP − ṗ)``, pitch
   regulated to 0;
2. the contact points of the stance foot (heel and/or metatarsal pad, from the measured
   forces: heel first at landing, the metatarsal once it loads, the heel released at heel-off)
   become rolling-contact constraints of :class:`~slipctl.control.wbc.WholeBodyController`;
3. in double stance the trailing foot's normal-force bound ramps from its value at the
   touchdown to 0 over the SLIP's double-stance time (weight transfer); when the ramp ends its
   swing starts (the schedule's lift-off follows when it is unloaded);
4. the swing leg tracks a :class:`~slipctl.gait.foot_trajectory.JointSwingTrajectory`
   planned at lift-off from the measured foot state to the SLIP's next touchdown point of
   that leg (reach-limited), which keeps descending until the touchdown is sensed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from .._validate import require_range
from ..control.wbc import (
    AngleTask,
    ContactPoint,
    JointTask,
    PointTask,
    WbcCommand,
    WbcParameters,
    WbcReference,
    WholeBodyController,
)
from .foot_trajectory import JointSwingTrajectory
from .schedule import SIDES, GaitEvent, GaitSchedule, other_side

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class SmoothParameters:
    """Settings of the ``smooth`` controller.

    Attributes:
        torso_kp: Torso (x, z, pitch) stiffness gains [1/s²] (critically damped with
            ``torso_kd``; stiffer x/z gains made tracking worse — 400/40: 14.9 mm RMS,
            100/20: 8.1 mm over 6 steps — because the QP then chases targets the contacts
            cannot deliver).
        torso_kd: Torso damping gains [1/s] (z over-damped at 40: the landing's vertical
            rebound; 20 -> 40 took the 8-step RMS from 7.2 to 6.1 mm at 1.2 m/s).
        torso_ki: Torso integral gains [1/s³] on the (x, z, pitch) error (removes the steady
            offset the PD leaves — +5.5 mm ahead, −4.1 mm low at 1.2 m/s without it; below
            ``kp·kd`` per axis for a stable loop; x above ~100 made the 8-step max exceed
            20 mm). 20-step RMS with (50, 500, 0): 8.5 -> 4.9 mm at 1.2 m/s.
        torso_i_max: Bound on each axis' integral acceleration ``|k_i ∫e dt|`` [m/s², rad/s²].
        swing_kp: Swing joint stiffness [1/s²]. swing_kd: damping [1/s].
        swing_weight: Weight of the swing joint task relative to ``WbcWeights.foot``.
        knee_lift: Peak extra knee flexion of the swing over the straight joint path [rad].
        ankle_lift: Peak extra ankle angle of the swing [rad] (negative: toes up).
        mid_swing: Hip, knee, ankle via posture [rad] the swing passes through at
            ``mid_swing_at`` of its duration (foot under the hip, knee flexed 63°, foot
            level: about 9 cm toe clearance at the SLIP's apex height); None: straight joint
            path with the clearance bumps instead.
        landing_depth: The swing heel is aimed this far below touching [m] (WALKING_NOTES §2).
        descent_speed: Downward heel speed at the end of swing, kept until contact [m/s].
        landing_pitch: Rear-foot pitch at landing [rad] (negative: toes up, heel first).
        reach_fraction: Landing point limited to this fraction of the leg's reach [-].
        heel_off_knee: Heel-off (the stance heel released, the foot rolls on the metatarsal
            pad) once the stance knee is straighter than this [rad] ...
        heel_off_lean: ... and the leg leans back (thigh angle + half the knee) more than
            this [rad]: the leg can only lengthen by rising on the forefoot.
        heel_off_after: Earliest heel-off, as time since the foot's touchdown [s].
        metatarsal_on_force: Measured metatarsal force that adds its contact point [N].
        roll_kp, roll_kd: Gains of the landing foot's roll-down-to-flat task [1/s², 1/s]
            (400/40: the foot is flat ~0.1 s after heel strike; 100/20 left it rolling and the
            landing peak at 1.53 BW, 400/40 took it to 1.22 BW at 1.2 m/s).
        roll_weight: Its weight relative to ``WbcWeights.foot`` (at 0.1 the forefoot slapped
            down ~20 ms after heel strike, a +0.8 BW jump in 3 ms; at 5 the ankle lowers it:
            20-step landing peak 2.01 -> 1.53 BW at 1.2 m/s, 2.19 -> 2.10 at 1.3 m/s).
        posture_kp, posture_kd: Posture regulariser gains [1/s², 1/s].
        min_swing_time: Shortest planned swing [s]. max_swing_time: Longest [s].
        max_start_rate: Bound on the joint rates the swing reference starts with [rad/s].
        load_in_time: A landing foot's normal-force bound rises from its touchdown force by
            one body weight per this time [s] (no impact spike from the rigid model; 0.05 ->
            0.12 s took the 20-step landing peak from 2.36 to 2.01 BW at 1.2 m/s and from
            2.48 to 2.19 BW at 1.3 m/s; 0.15 s: 1.73 BW at 1.2 but a 40 mm excursion at 1.3;
            with the contact damping at 30/s, 0.12 -> 0.10 s took the stride-GRF correlation
            with Winter from 0.898 to 0.904 at 1.2 m/s, 20 steps).
        wbc: Whole-body QP settings. The contact-point damping ``contact_kd`` is 30/s instead
            of the QP's 20/s: at 1.3 m/s, load-in 0.10 s, the 20-step landing peak is 1.79 BW
            at 20/s, 1.42 at 30/s, 1.28 at 40/s; but at 40/s the walk with the simulated
            segment masses ×0.9 (robustness battery) leaves the SLIP after one step, at 30/s
            it completes 12.
    """

    torso_kp: tuple[float, float, float] = (100.0, 100.0, 400.0)
    torso_kd: tuple[float, float, float] = (20.0, 40.0, 40.0)
    torso_ki: tuple[float, float, float] = (50.0, 500.0, 0.0)
    torso_i_max: float = 2.0
    swing_kp: float = 400.0
    swing_weight: float = 30.0
    swing_kd: float = 40.0
    knee_lift: float = 0.9
    mid_swing: tuple[float, float, float] | None = (-0.6, 1.2, -0.6)
    mid_swing_at: float = 0.5
    ankle_lift: float = -0.4
    landing_depth: float = 0.004
    descent_speed: float = 0.05
    landing_pitch: float = -0.15
    reach_fraction: float = 1.0
    heel_off_knee: float = 0.12
    heel_off_lean: float = 0.05
    heel_off_after: float = 0.15
    metatarsal_on_force: float = 10.0
    roll_kp: float = 400.0
    roll_weight: float = 5.0
    roll_kd: float = 40.0
    posture_kp: float = 25.0
    posture_kd: float = 10.0
    min_swing_time: float = 0.2
    max_swing_time: float = 0.7
    max_start_rate: float = 2.0
    load_in_time: float = 0.10
    wbc: WbcParameters = field(default_factory=lambda: WbcParameters(contact_kd=30.0))

    @classmethod
    def for_speed(cls, speed: float) -> SmoothParameters:
        """Settings scheduled on the walking speed (docs/walking.md, "Low speeds").

        At and above :data:`SCHEDULE_FROM_SPEED` (1.15 m/s) the defaults are returned
        unchanged (``SmoothParameters()``: the 1.2 / 1.3 m/s walks stay bit-identical).
        Below it the schedule is piecewise constant in bands (:data:`LOW_SPEED_BANDS`), each
        band carrying the settings measured on 20-step walks at its centre speed:

        * ``[0.8, 1.05)`` m/s (measured at 1.0): ``load_in_time`` 0.18 s. The slower gait's
          SLIP double stance is longer (0.23 of the step against 0.19 at 1.2 m/s), so the
          landing foot takes its load more slowly (RMS 6.9 -> 4.2 mm, correlation with
          Winter 0.830 -> 0.904).
        * ``[1.05, 1.15)`` m/s (measured at 1.1): ``landing_pitch`` −0.20 rad and the torso
          x gains 50 / 25 (stiffness [1/s²] / damping [1/s]) instead of 100 / 20 (RMS 6.6
          -> 4.5 mm, max 18.8 -> 12.6 mm, correlation 0.891 -> 0.921).

        Piecewise constant rather than interpolated: the two low-speed settings do not
        mix (at 1.0 m/s, 1.1's torso gains with 1.0's load-in time: 20.6 mm RMS, and with
        1.1's landing pitch too: a fall after 9 steps; at 1.1 m/s, 1.0's load-in time: a
        fall after 6 steps), so points between them are not known to walk, and at
        1.05 m/s the SLIP planner's gait (0.90 m steps) cannot be walked to check them.

        Args:
            speed: Walking speed [m/s], in [0.8, 1.8] (the runner's range).

        Returns:
            The settings for ``speed``.

        Raises:
            ParameterError: ``speed`` outside [0.8, 1.8] m/s or not a finite number.
        """
        speed = require_range("speed", speed, 0.8, 1.8, "m/s")
        for upper, changes in LOW_SPEED_BANDS:
            if speed < upper:
                return replace(cls(), **changes)
        return cls()


#: Speed from which :meth:`SmoothParameters.for_speed` returns the defaults [m/s].
SCHEDULE_FROM_SPEED = 1.15
#: ``(upper speed bound [m/s], changed settings)`` of the low-speed bands, by increasing
#: bound (the last bound is :data:`SCHEDULE_FROM_SPEED`); each band's settings were measured
#: on 20-step walks at 1.0 and 1.1 m/s (docs/walking.md, "Low speeds").
LOW_SPEED_BANDS: tuple[tuple[float, dict], ...] = (
    (1.05, {"load_in_time": 0.18}),
    (
        SCHEDULE_FROM_SPEED,
        {
            "landing_pitch": -0.20,
            "torso_kp": (50.0, 100.0, 400.0),
            "torso_kd": (25.0, 40.0, 40.0),
        },
    ),
)


@dataclass
class _Foot:
    """Per-foot controller state."""

    side: str
    heel_on: bool = False
    meta_on: bool = False
    touchdown_t: float = -math.inf
    swing: JointSwingTrajectory | None = None
    unload_start: float = math.nan
    unload_force: float = 0.0
    unload_time: float = 0.1
    load_force: float = 0.0


class SmoothWalkController:
    """The ``smooth`` controller (module docstring).

    Args:
        human: :class:`~slipctl.multibody.HumanModel`.
        slip: The SLIP reference (:class:`~slipctl.templates.slip.SlipTrajectory`).
        side_of_leg: SLIP leg index -> side, e.g. ``{0: "left", 1: "right"}``.
        schedule: The gait schedule (the runner updates it; this controller reads it).
        params: Settings.
        posture: (nq,) posture reference for the regulariser [rad].
    """

    def __init__(
        self,
        human,
        slip,
        side_of_leg: dict[int, str],
        schedule: GaitSchedule,
        params: SmoothParameters | None = None,
        posture: np.ndarray | None = None,
    ):
        self.human = human
        self.slip = slip
        self.side_of_leg = dict(side_of_leg)
        self.leg_of_side = {s: k for k, s in self.side_of_leg.items()}
        self.schedule = schedule
        self.p = params or SmoothParameters()
        self.wbc = WholeBodyController(human, self.p.wbc)
        self.model = human.model
        self.data = self.model.createData()
        self.posture = (
            np.zeros(human.nq) if posture is None else np.asarray(posture, dtype=float).copy()
        )
        self.feet = {s: _Foot(s) for s in SIDES}
        self._radius = {c.name: c.radius for c in human.contact_spheres}
        self._pad_of = {c.name: c.name.split("_", 1)[1] for c in human.contact_spheres}
        self._legs = {s: human.leg_v(s) for s in SIDES}
        self._touchdowns = {
            s: [
                (e.t, float(e.state.contact_x[k]))
                for e in slip.events
                if e.kind == "touchdown" and e.leg == k
            ]
            for k, s in self.side_of_leg.items()
        }
        self._slip_ds = self._slip_double_stance_time()
        self._reach = self._leg_reach()
        self._hip_below = float(-self._frame_offset("left_hip")[2])
        hip, knee = self._frame_offset("left_hip"), self._frame_offset("left_knee")
        ankle, heel = self._frame_offset("left_ankle"), self._frame_offset("left_heel")
        self._l1 = float(np.linalg.norm(knee - hip))
        self._l2 = float(np.linalg.norm(ankle - knee))
        self._heel_in_ankle = np.array([heel[0] - ankle[0], heel[2] - ankle[2]])
        # The walk starts at the SLIP apex: the stance foot touched down half a stance ago.
        t_half = 0.5 * (2 * self._slip_ds + schedule.expected_swing_time)
        self.feet[schedule.stance_side].touchdown_t = schedule.phase_start - t_half
        self.planning_time = 0.0
        self.last: WbcCommand | None = None
        self.last_torso_acc = np.zeros(3)
        self.last_slip_sample: tuple[float, object] | None = None
        self._err_int = [0.0, 0.0, 0.0]
        self._t_prev: float | None = None
        self._t_end = float(slip.t[-1])
        self._reference: dict[float, object] = {}
        self._weight = float(human.weight)
        self._kp = tuple(float(k) for k in self.p.torso_kp)
        self._kd = tuple(float(k) for k in self.p.torso_kd)
        self._ki = tuple(float(k) for k in self.p.torso_ki)
        self._ki_on = any(self._ki)
        self._i_lim = tuple(self.p.torso_i_max / max(k, 1e-12) for k in self._ki)

    # ------------------------------------------------------------------ geometry helpers
    def _frame_offset(self, name: str) -> np.ndarray:
        d = self.model.createData()
        pin.framesForwardKinematics(self.model, d, pin.neutral(self.model))
        return d.oMf[self.human.frame_id(name)].translation.copy()

    def _leg_reach(self) -> float:
        """Hip to heel-pad lowest point, straight knee, foot dorsiflexed so the pad is in line
        [m]."""
        hip = self._frame_offset("left_hip")
        ankle = self._frame_offset("left_ankle")
        heel = self._frame_offset("left_heel")
        bottom = heel - np.array([0.0, 0.0, self._radius["left_heel"]])
        return float(np.linalg.norm(ankle - hip) + np.linalg.norm(bottom - ankle))

    def _slip_double_stance_time(self) -> float:
        ev = self.slip.events
        ds = [
            b.t - a.t
            for a, b in zip(ev[:-1], ev[1:], strict=True)
            if a.kind == "touchdown" and b.kind == "liftoff"
        ]
        return float(np.median(ds)) if ds else 0.1

    def _next_touchdown(self, side: str, t: float) -> tuple[float, float] | None:
        for td in self._touchdowns.get(side, []):
            if td[0] > t + 0.05:
                return td
        return None

    # ------------------------------------------------------------------ state estimates
    def _foot_state(self, q, v, side: str) -> tuple[np.ndarray, np.ndarray, float, float]:
        """Heel-sphere centre (x, z) [m], velocity [m/s], rear-foot pitch [rad] and rate."""
        m, d = self.model, self.data
        fid = self.human.frame_id(f"{side}_heel")
        pin.forwardKinematics(m, d, q, v)
        pin.updateFramePlacement(m, d, fid)
        p = d.oMf[fid].translation
        vel = pin.getFrameVelocity(m, d, fid, _LWA).linear
        leg = self._legs[side]
        idx = [2, leg.hip, leg.knee, leg.ankle]
        return (
            np.array([p[0], p[2]]),
            np.array([vel[0], vel[2]]),
            float(np.sum(q[idx])),
            float(np.sum(v[idx])),
        )

    def _leg_extended(self, q, side: str) -> bool:
        """Heel-off test: the stance knee is nearly straight with the hip ahead of the ankle,
        so the leg can only lengthen further by rising onto the forefoot."""
        leg = self._legs[side]
        if q[leg.knee] > self.p.heel_off_knee:
            return False
        # the ankle is behind the hip when the thigh + shank lean backward
        lean = q[2] + q[leg.hip] + 0.5 * q[leg.knee]
        return lean > self.p.heel_off_lean

    # ------------------------------------------------------------------ events
    def on_event(self, ev: GaitEvent, t: float, q, v, contacts) -> None:
        """React to a schedule event (touchdown / lift-off)."""
        foot = self.feet[ev.side]
        if ev.kind == "touchdown":
            foot.swing = None
            foot.touchdown_t = t
            c = contacts[ev.side]
            foot.load_force = c.normal_force
            forces = {s.name.split("_", 1)[1]: s.normal_force for s in c.spheres}
            foot.heel_on = forces.get("heel", 0.0) > 0.0 or forces.get("metatarsal", 0.0) <= 0.0
            foot.meta_on = forces.get("metatarsal", 0.0) > self.p.metatarsal_on_force
            trailing = self.feet[other_side(ev.side)]
            trailing.unload_start = t
            trailing.unload_force = max(contacts[trailing.side].normal_force, 50.0)
            trailing.unload_time = self._slip_ds
        elif ev.kind == "liftoff" and foot.swing is None:
            self._start_swing(ev.side, t, q, v)

    def _heel_rel_hip(self, angles: np.ndarray) -> np.ndarray:
        """Heel-sphere centre relative to the hip (x, z) [m] and rear-foot pitch [rad] for
        hip, knee, ankle ``angles`` with the torso upright."""
        p1 = angles[0]
        p2 = p1 + angles[1]
        p3 = p2 + angles[2]
        hx, hz = self._heel_in_ankle
        x = (
            -self._l1 * math.sin(p1)
            - self._l2 * math.sin(p2)
            + hx * math.cos(p3)
            + hz * math.sin(p3)
        )
        z = (
            -self._l1 * math.cos(p1)
            - self._l2 * math.cos(p2)
            - hx * math.sin(p3)
            + hz * math.cos(p3)
        )
        return np.array([x, z, p3])

    def _landing_posture(self, heel_rel_hip: np.ndarray, pitch: float) -> np.ndarray:
        """Hip, knee, ankle angles [rad] putting the heel-sphere centre at ``heel_rel_hip``
        (x, z) [m] from the hip with the rear foot at ``pitch`` [rad] (knee-forward branch;
        the target is pulled in to 99.5 % of the reach)."""
        hx, hz = self._heel_in_ankle
        c, s_ = math.cos(pitch), math.sin(pitch)
        d = heel_rel_hip - np.array([hx * c + hz * s_, -hx * s_ + hz * c])  # hip -> ankle
        L = float(np.linalg.norm(d))
        l1, l2 = self._l1, self._l2
        Lmax = 0.995 * (l1 + l2)
        if L > Lmax:
            d = d * (Lmax / L)
            L = Lmax
        knee = math.pi - math.acos(max(-1.0, min(1.0, (l1 * l1 + l2 * l2 - L * L) / (2 * l1 * l2))))
        beta = math.atan2(-d[0], -d[1])
        gamma = math.acos(max(-1.0, min(1.0, (l1 * l1 + L * L - l2 * l2) / (2 * l1 * L))))
        p1 = beta - gamma
        p2 = p1 + knee
        return np.array([p1, knee, pitch - p2])

    def _start_swing(self, side: str, t: float, q, v) -> None:
        t_plan = time.perf_counter()
        foot = self.feet[side]
        foot.heel_on = foot.meta_on = False
        foot.unload_start = math.nan
        leg = self._legs[side]
        idx = [leg.hip, leg.knee, leg.ankle]
        td = self._next_touchdown(side, t)
        p0, _, _, _ = self._foot_state(q, v, side)
        if td is None:  # past the reference: land one step ahead
            t_td, x_c = t + 0.5, p0[0] + 0.7
        else:
            t_td, x_c = td
        R = self._radius[f"{side}_heel"]
        s = self.slip.sample(min(t_td, float(self.slip.t[-1])))
        hip = np.array([s.pos[0], s.pos[1] - self._hip_below])
        reach = self.p.reach_fraction * self._reach
        dx_max = math.sqrt(max(reach**2 - hip[1] ** 2, 0.0))
        x_land = min(x_c, hip[0] + dx_max)
        heel = np.array([x_land, R - self.p.landing_depth])
        q1 = self._landing_posture(heel - hip, self.p.landing_pitch)
        # Landing joint rates: the leg rotates back about the hip so the heel stays still
        # horizontally while the hip moves on at the SLIP speed (hip extends at ω, the ankle
        # keeps the foot pitch), which also lowers the heel; no knee motion (the knee is
        # nearly straight at landing, where the leg Jacobian is close to singular).
        rel = self._heel_rel_hip(q1)
        lever = max(-rel[1], 0.3)
        omega = s.vel[0] / lever
        v1 = np.array([omega, 0.0, -omega])
        duration = min(max(t_td - t, self.p.min_swing_time), self.p.max_swing_time)
        # Start from the measured angles; the measured rates at lift-off can be large (the
        # foot is released under load), so the reference starts with them clipped to
        # ``max_start_rate`` (the PD absorbs the difference) instead of carrying them through.
        v0 = np.clip(v[idx], -self.p.max_start_rate, self.p.max_start_rate)
        q_mid = v_mid = None
        if self.p.mid_swing is not None:
            # via point: the foot passes under the hip with the knee flexed (toe clearance)
            q_mid = np.asarray(self.p.mid_swing, dtype=float)
            v_mid = np.array([(q1[0] - q[idx[0]]) / duration, 0.0, 0.0])
        foot.swing = JointSwingTrajectory(
            t,
            duration,
            q[idx].copy(),
            v0,
            q1,
            v1,
            self.p.knee_lift,
            self.p.ankle_lift,
            q_mid,
            v_mid,
            self.p.mid_swing_at,
        )
        self.schedule.set_expected_swing_time(duration)
        self.planning_time += time.perf_counter() - t_plan

    def _pad_forces(self, contact) -> dict[str, float]:
        """Measured normal force per pad of one foot by pad name (``heel``, ``metatarsal``) [N]."""
        pad = self._pad_of
        return {pad[name]: fn for name, fn in contact.sphere_normal_forces().items()}

    # ------------------------------------------------------------------ control
    def precompute_reference(self, times) -> None:
        """Sample the SLIP at the control ticks ``times`` [s] in one pass
        (:meth:`~slipctl.templates.slip.SlipTrajectory.sample_many`, bit-identical to
        sampling each tick); :meth:`compute` then looks them up (other times are sampled on
        demand). Counted as planning before the walk."""
        t0 = time.perf_counter()
        ts = [float(t) for t in times]
        samples = self.slip.sample_many([min(t, self._t_end) for t in ts])
        self._reference = dict(zip(ts, samples, strict=True))
        self.planning_time += time.perf_counter() - t0

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, contacts) -> WbcCommand:
        """Torques for the current tick."""
        p = self.p
        sched = self.schedule
        s = self._reference.get(t)
        if s is None:
            s = self.slip.sample(min(t, self._t_end))
        self.last_slip_sample = (t, s)  # the runner logs the same sample (one per tick)
        # eqns 32-37 on plain floats (x, z, pitch; the SLIP's pitch, rate and acceleration 0),
        # the same operations in the same order as the vector form
        sp, sv, sa = s.pos, s.vel, s.acc
        ref_p = (float(sp[0]), float(sp[1]), 0.0)
        ref_v = (float(sv[0]), float(sv[1]), 0.0)
        ref_a = (float(sa[0]), float(sa[1]), 0.0)
        qb, vb = q[:3].tolist(), v[:3].tolist()
        kp, kd, ki = self._kp, self._kd, self._ki
        err = [ref_p[i] - qb[i] for i in range(3)]
        acc = [ref_a[i] + kp[i] * err[i] + kd[i] * (ref_v[i] - vb[i]) for i in range(3)]
        if self._ki_on:
            ei = self._err_int
            if self._t_prev is not None and t > self._t_prev:
                h = t - self._t_prev
                ei = [ei[i] + err[i] * h for i in range(3)]
            lim = self._i_lim
            ei = [min(max(ei[i], -lim[i]), lim[i]) for i in range(3)]
            self._err_int = ei
            acc = [acc[i] + ki[i] * ei[i] for i in range(3)]
        torso_acc = np.array(acc)
        self._t_prev = t
        self.last_torso_acc = torso_acc
        cps: list[ContactPoint] = []
        point_tasks: list[PointTask] = []
        angle_tasks: list[AngleTask] = []
        joint_tasks: list[JointTask] = []
        stance_sides = [sched.stance_side] if sched.phase == "single" else list(SIDES)
        for side in SIDES:
            foot = self.feet[side]
            if side in stance_sides and foot.swing is None:
                sph = self._pad_forces(contacts[side])
                if not foot.heel_on and not foot.meta_on:
                    foot.heel_on = True
                if not foot.meta_on and sph.get("metatarsal", 0.0) > p.metatarsal_on_force:
                    foot.meta_on = True
                if (
                    foot.heel_on
                    and foot.meta_on
                    and t - foot.touchdown_t > p.heel_off_after
                    and self._leg_extended(q, side)
                ):
                    foot.heel_on = False
                fz_max = math.inf
                if t - foot.touchdown_t < 0.5:
                    fz_max = (
                        foot.load_force
                        + self._weight * (t - foot.touchdown_t) / p.load_in_time
                    )
                if (
                    sched.phase == "double"
                    and side == sched.swing_side
                    and not math.isnan(foot.unload_start)
                ):
                    frac = (t - foot.unload_start) / max(foot.unload_time, 1e-3)
                    if frac >= 1.0:
                        self._start_swing(side, t, q, v)
                    else:
                        fz_max = foot.unload_force * (1.0 - frac)
                if foot.swing is None:
                    # A flat foot: the heel pad takes (f_x, f_z), the metatarsal pad f_z only
                    # (together the foot's planar wrench); a single pad rolls.
                    if foot.heel_on:
                        cps.append(ContactPoint(f"{side}_heel", fz_max))
                    if foot.meta_on:
                        cps.append(
                            ContactPoint(f"{side}_metatarsal", fz_max, tangential=not foot.heel_on)
                        )
                    if foot.heel_on and not foot.meta_on:
                        leg = self._legs[side]
                        angle_tasks.append(
                            AngleTask(
                                (leg.hip, leg.knee, leg.ankle),
                                0.0,
                                0.0,
                                0.0,
                                p.roll_kp,
                                p.roll_kd,
                                p.roll_weight,
                            )
                        )
            elif side not in stance_sides and foot.swing is None:
                self._start_swing(side, t, q, v)
            if foot.swing is not None:
                qr, vr, ar = foot.swing.sample(t)
                leg = self._legs[side]
                joint_tasks.append(
                    JointTask(
                        (leg.hip, leg.knee, leg.ankle),
                        qr,
                        vr,
                        ar,
                        p.swing_kp,
                        p.swing_kd,
                        p.swing_weight,
                    )
                )
        share = ()
        if sched.phase == "double":
            lead, trail = sched.stance_side, sched.swing_side
            fz_lead = max(float(s.leg_forces[self.leg_of_side[lead]][1]), 0.0)
            fz_trail = max(float(s.leg_forces[self.leg_of_side[trail]][1]), 0.0)
            share = ((lead, trail, fz_lead, fz_trail),)
        ref = WbcReference(
            torso_acc,
            tuple(cps),
            tuple(point_tasks),
            tuple(angle_tasks),
            self.posture,
            p.posture_kp,
            p.posture_kd,
            share,
            tuple(joint_tasks),
        )
        cmd = self.wbc.compute(q, v, ref)
        self.last = cmd
        return cmd
