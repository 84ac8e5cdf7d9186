"""Task-space swing-foot trajectory of the ``smooth`` walking controller.

A swing is planned at lift-off **from the measured state** of the foot (heel-sphere centre
position and velocity, rear-foot pitch and pitch rate; WALKING_NOTES §1) to the landing
target given by the SLIP reference (its next touchdown point of that leg, limited by the
leg's reach), with

* the heel ``(x, z)`` on a quintic in time (position, velocity and acceleration matched at
  both ends) plus a ground-clearance bump ``h · 64 s³ (1 − s)³`` on ``z`` (``s = t / T``; zero
  value, slope and curvature at both ends, peak ``h`` at mid-swing);
* the landing aimed slightly **below** the ground with a downward velocity, and after the
  planned end the foot **keeps descending** at that velocity until the schedule senses the
  contact (WALKING_NOTES §2) — the reference never jumps (the paper's fall, SPEC §4);
* the rear-foot pitch on a quintic that reaches the landing pitch at ``pitch_fraction`` of the
  swing, then holds it.

Everything is C² in time, including the switch to the descent (zero acceleration at the end).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import require_positive, require_range


def quintic_coefficients(
    y0: float, v0: float, a0: float, y1: float, v1: float, a1: float, duration: float
) -> np.ndarray:
    """Coefficients ``c0..c5`` of ``y(t) = Σ c_k t^k`` meeting position, velocity and
    acceleration at ``t = 0`` and ``t = duration`` [s] (units of ``y`` per s^k)."""
    T = float(duration)
    c0, c1, c2 = y0, v0, 0.5 * a0
    dy = y1 - (c0 + c1 * T + c2 * T * T)
    dv = v1 - (c1 + 2 * c2 * T)
    da = a1 - 2 * c2
    T3, T4, T5 = T**3, T**4, T**5
    c3 = (10 * dy - 4 * dv * T + 0.5 * da * T * T) / T3
    c4 = (-15 * dy + 7 * dv * T - da * T * T) / T4
    c5 = (6 * dy - 3 * dv * T + 0.5 * da * T * T) / T5
    return np.array([c0, c1, c2, c3, c4, c5])


def _eval_quintic(c: np.ndarray, t: float) -> tuple[float, float, float]:
    p = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
    v = c[1] + t * (2 * c[2] + t * (3 * c[3] + t * (4 * c[4] + t * 5 * c[5])))
    a = 2 * c[2] + t * (6 * c[3] + t * (12 * c[4] + t * 20 * c[5]))
    return float(p), float(v), float(a)


@dataclass(frozen=True)
class FootSwingTrajectory:
    """A planned swing of one foot (module docstring).

    Attributes:
        t0: Start (lift-off) time [s].
        duration: Planned swing time [s] (> 0).
        p0, v0: Heel-sphere centre position [m] and velocity [m/s] at lift-off, world (x, z).
        p1: Landing target of the heel-sphere centre [m] (z below the touching height).
        v1: Velocity at the planned end and during the continued descent [m/s].
        clearance: Height of the mid-swing bump added to z [m].
        pitch0, pitch_rate0: Rear-foot pitch [rad] and rate [rad/s] at lift-off (+ toes down).
        pitch1: Landing pitch [rad] (negative: toes up, heel first).
        pitch_fraction: Fraction of the swing after which the pitch is held [-].
    """

    t0: float
    duration: float
    p0: np.ndarray
    v0: np.ndarray
    p1: np.ndarray
    v1: np.ndarray
    clearance: float
    pitch0: float
    pitch_rate0: float
    pitch1: float
    pitch_fraction: float = 0.6

    def __post_init__(self) -> None:
        require_positive("duration", self.duration, "s")
        require_positive("clearance", self.clearance, "m", allow_zero=True)
        require_range("pitch_fraction", self.pitch_fraction, 0.05, 1.0)
        T = self.duration
        cx = quintic_coefficients(self.p0[0], self.v0[0], 0.0, self.p1[0], self.v1[0], 0.0, T)
        cz = quintic_coefficients(self.p0[1], self.v0[1], 0.0, self.p1[1], self.v1[1], 0.0, T)
        tp = self.pitch_fraction * T
        cp = quintic_coefficients(self.pitch0, self.pitch_rate0, 0.0, self.pitch1, 0.0, 0.0, tp)
        object.__setattr__(self, "_cx", cx)
        object.__setattr__(self, "_cz", cz)
        object.__setattr__(self, "_cp", cp)

    @property
    def t_end(self) -> float:
        """Planned end of the swing [s]; after it the foot keeps descending at ``v1``."""
        return self.t0 + self.duration

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, float]:
        """Reference at time ``t`` [s].

        Returns:
            ``(pos (2,) [m], vel (2,) [m/s], acc (2,) [m/s²], pitch [rad], pitch_rate [rad/s],
            pitch_acc [rad/s²])``. Before ``t0`` the start is held; after the end the heel
            moves on at ``v1`` (no jump, zero acceleration).
        """
        T = self.duration
        tau = min(max(t - self.t0, 0.0), T)
        x, vx, ax = _eval_quintic(self._cx, tau)
        z, vz, az = _eval_quintic(self._cz, tau)
        s = tau / T
        h = self.clearance
        z += h * 64.0 * s**3 * (1 - s) ** 3
        vz += h * 64.0 * (3 * s**2 * (1 - s) ** 3 - 3 * s**3 * (1 - s) ** 2) / T
        az += (
            h * 64.0 * (6 * s * (1 - s) ** 3 - 18 * s**2 * (1 - s) ** 2 + 6 * s**3 * (1 - s)) / T**2
        )
        extra = t - self.t0 - T
        if extra > 0.0:
            x += self.v1[0] * extra
            z += self.v1[1] * extra
        tp = self.pitch_fraction * T
        th, om, al = _eval_quintic(self._cp, min(tau, tp))
        if tau >= tp:
            om, al = 0.0, 0.0
        return np.array([x, z]), np.array([vx, vz]), np.array([ax, az]), th, om, al


@dataclass(frozen=True)
class JointSwingTrajectory:
    """Joint-space swing of one leg's hip, knee and ankle (the ``smooth`` default).

    Each joint follows a quintic from its measured lift-off state ``(q0, v0, 0)`` to the
    landing posture ``(q1, v1, 0)`` over ``duration``; the knee gets a clearance bump
    ``knee_lift · b(s)`` and the ankle ``ankle_lift · b(s)`` with
    ``b(s) ∝ s³ (1 − s)⁴`` (peak 1 at ``s = 3/7``, before mid-swing where the toe passes
    closest to the ground; zero value, slope and curvature at both ends). After the end the
    joints move on at ``v1`` — the landing velocity chosen so the heel keeps descending at
    a constant speed while the hip moves on — so the reference never jumps (SPEC §4) and is
    C² everywhere.

    Attributes:
        t0: Lift-off time [s]. duration: Planned swing time [s].
        q0, v0: (3,) measured hip, knee, ankle angles [rad] and rates [rad/s].
        q1, v1: (3,) landing posture [rad] and joint rates at and after landing [rad/s].
        knee_lift: Peak extra knee flexion [rad]. ankle_lift: Peak extra ankle angle [rad]
            (negative: dorsiflexion, toes up).
        q_mid, v_mid: Optional mid-swing via point (3,) [rad, rad/s] at ``s_mid`` of the
            swing: two quintics (start → via, via → landing; C² at the via point is not
            imposed, C¹ is) replace the straight path; the bumps are then not added.
        s_mid: Fraction of the swing at the via point.
    """

    t0: float
    duration: float
    q0: np.ndarray
    v0: np.ndarray
    q1: np.ndarray
    v1: np.ndarray
    knee_lift: float = 0.5
    ankle_lift: float = -0.2
    q_mid: np.ndarray | None = None
    v_mid: np.ndarray | None = None
    s_mid: float = 0.5

    _BUMP_NORM = (3 / 7) ** 3 * (4 / 7) ** 4

    def __post_init__(self) -> None:
        require_positive("duration", self.duration, "s")
        T = self.duration
        if self.q_mid is not None:
            t1 = self.s_mid * T
            vm = np.zeros(3) if self.v_mid is None else self.v_mid
            # coefficients as Python floats: the same IEEE products and sums as on the arrays
            # (evaluated every control tick), without NumPy scalar overhead
            c1 = [
                quintic_coefficients(
                    self.q0[i], self.v0[i], 0.0, self.q_mid[i], vm[i], 0.0, t1
                ).tolist()
                for i in range(3)
            ]
            c2 = [
                quintic_coefficients(
                    self.q_mid[i], vm[i], 0.0, self.q1[i], self.v1[i], 0.0, T - t1
                ).tolist()
                for i in range(3)
            ]
            object.__setattr__(self, "_c", c1)
            object.__setattr__(self, "_c2", c2)
        else:
            coeffs = [
                quintic_coefficients(
                    self.q0[i], self.v0[i], 0.0, self.q1[i], self.v1[i], 0.0, T
                ).tolist()
                for i in range(3)
            ]
            object.__setattr__(self, "_c", coeffs)

    @property
    def t_end(self) -> float:
        """Planned end of swing [s]."""
        return self.t0 + self.duration

    def _bump(self, tau: float) -> tuple[float, float, float]:
        T = self.duration
        s = tau / T
        k = 1.0 / self._BUMP_NORM
        b = k * s**3 * (1 - s) ** 4
        db = k * (3 * s**2 * (1 - s) ** 4 - 4 * s**3 * (1 - s) ** 3) / T
        ddb = (
            k * (6 * s * (1 - s) ** 4 - 24 * s**2 * (1 - s) ** 3 + 12 * s**3 * (1 - s) ** 2) / T**2
        )
        return b, db, ddb

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q (3,) [rad], v (3,) [rad/s], a (3,) [rad/s²])`` of hip, knee, ankle at ``t`` [s]."""
        T = self.duration
        tau = min(max(t - self.t0, 0.0), T)
        q = np.empty(3)
        v = np.empty(3)
        a = np.empty(3)
        if self.q_mid is not None:
            t1 = self.s_mid * T
            c, tt = (self._c, tau) if tau < t1 else (self._c2, tau - t1)
            for i in range(3):
                q[i], v[i], a[i] = _eval_quintic(c[i], tt)
        else:
            for i in range(3):
                q[i], v[i], a[i] = _eval_quintic(self._c[i], tau)
            b, db, ddb = self._bump(tau)
            for i, h in ((1, self.knee_lift), (2, self.ankle_lift)):
                q[i] += h * b
                v[i] += h * db
                a[i] += h * ddb
        extra = t - self.t0 - T
        if extra > 0.0:
            q = q + self.v1 * extra
        return q, v, a
