"""Torso acceleration targets: SLIP feed-forward plus PD feedback ([Millard2011] eqns 32–37).

The multibody torso (the HAT COM, base coordinates ``q[0:3] = (x_M, z_M, pitch)``) is asked to
accelerate like the SLIP point mass, corrected by PD terms on the torso-vs-SLIP error:

.. math::

    \\ddot x_M = \\ddot x_S + \\nu_x,\\quad \\ddot z_M = \\ddot z_S + \\nu_z,\\quad
    \\ddot\\theta_M = \\nu_\\theta                                            \\quad (32–34)

    \\nu_x = -K_x (x_M - x_S) - D_x (\\dot x_M - \\dot x_S)                     \\quad (35)

    \\nu_z = -K_z (z_M - z_S) - D_z (\\dot z_M - \\dot z_S)                     \\quad (36)

    \\nu_\\theta = -K_\\theta (\\theta_M - \\theta_0) - D_\\theta \\dot\\theta_M     \\quad (37)

The paper's ``y`` (up) is world ``z`` here, and its torso angle ``θ`` (from the horizontal,
``θ0 = π/2``) is our pitch (0 upright), so ``θ_M − θ0`` is the pitch error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._validate import require_array, require_finite, require_positive


@dataclass(frozen=True)
class TorsoGains:
    """PD gains of the torso feedback terms (eqns 35–37).

    Attributes:
        kp_x: Horizontal stiffness gain ``K_x`` [1/s²].
        kd_x: Horizontal damping gain ``D_x`` [1/s].
        kp_z: Vertical stiffness gain ``K_y`` of the paper [1/s²].
        kd_z: Vertical damping gain ``D_y`` of the paper [1/s].
        kp_pitch: Orientation stiffness gain ``K_θ`` [1/s²].
        kd_pitch: Orientation damping gain ``D_θ`` [1/s].

    Raises:
        ParameterError: if a gain is negative or not finite.
    """

    kp_x: float = 1e3
    kd_x: float = 1e3
    kp_z: float = 1e3
    kd_z: float = 1e3
    kp_pitch: float = 1e4
    kd_pitch: float = 1e4

    def __post_init__(self) -> None:
        for name in ("kp_x", "kd_x", "kp_z", "kd_z", "kp_pitch", "kd_pitch"):
            object.__setattr__(
                self,
                name,
                require_positive(name, getattr(self, name), "1/s^2 or 1/s", allow_zero=True),
            )
        object.__setattr__(self, "_kp", np.array([self.kp_x, self.kp_z, self.kp_pitch]))
        object.__setattr__(self, "_kd", np.array([self.kd_x, self.kd_z, self.kd_pitch]))

    @classmethod
    def paper(cls) -> TorsoGains:
        """The gains of [Millard2011] Sec. 3.1: ``K_x = K_y = D_x = D_y = 1e3``,
        ``K_θ = D_θ = 1e4`` (strongly over-damped: ζ_x ≈ 15.8, ζ_θ = 50)."""
        return cls()

    @classmethod
    def critically_damped(
        cls, omega_position: float, omega_pitch: float | None = None
    ) -> TorsoGains:
        """Critically damped gains ``kp = ω²``, ``kd = 2√kp = 2ω``.

        Args:
            omega_position: Natural frequency of the x and z error dynamics [rad/s], > 0.
            omega_pitch: Natural frequency of the pitch error dynamics [rad/s]; defaults to
                ``omega_position``.
        """
        wp = require_positive("omega_position", omega_position, "rad/s")
        wt = wp if omega_pitch is None else require_positive("omega_pitch", omega_pitch, "rad/s")
        return cls(wp**2, 2 * wp, wp**2, 2 * wp, wt**2, 2 * wt)

    @property
    def kp(self) -> np.ndarray:
        """``(K_x, K_z, K_θ)`` [1/s²] (a copy)."""
        return self._kp.copy()

    @property
    def kd(self) -> np.ndarray:
        """``(D_x, D_z, D_θ)`` [1/s] (a copy)."""
        return self._kd.copy()


#: Named presets for configuration files and the CLI.
GAIN_PRESETS = {
    "paper": TorsoGains.paper,
    "critical_10hz": lambda: TorsoGains.critically_damped(2 * math.pi * 10.0),
    "critical_5hz": lambda: TorsoGains.critically_damped(2 * math.pi * 5.0),
}


class TorsoTargets(NamedTuple):
    """Commanded torso accelerations and their parts.

    Attributes:
        acc: ``(ẍ_M, z̈_M, θ̈_M)`` commanded torso-COM acceleration [m/s², m/s², rad/s²]
            (eqns 32–34).
        feedforward: ``(ẍ_S, z̈_S, 0)`` the reference (SLIP) accelerations [m/s², rad/s²].
        feedback: ``(ν_x, ν_z, ν_θ)`` the PD terms (eqns 35–37) [m/s², rad/s²].
        error: ``(x_M − x_S, z_M − z_S, θ_M − θ_0)`` [m, m, rad].
        error_rate: ``(ẋ_M − ẋ_S, ż_M − ż_S, θ̇_M − θ̇_0)`` [m/s, m/s, rad/s].
    """

    acc: np.ndarray
    feedforward: np.ndarray
    feedback: np.ndarray
    error: np.ndarray
    error_rate: np.ndarray


def compute_torso_targets(
    torso_pose: np.ndarray,
    torso_velocity: np.ndarray,
    reference_pos: np.ndarray,
    reference_vel: np.ndarray,
    reference_acc: np.ndarray,
    gains: TorsoGains | None = None,
    pitch_reference: float = 0.0,
    pitch_rate_reference: float = 0.0,
    check: bool = True,
) -> TorsoTargets:
    """Torso acceleration targets from the SLIP reference (eqns 32–37).

    Args:
        torso_pose: ``(x_M, z_M, pitch)`` of the torso COM, world frame [m, m, rad]
            (``q[0:3]`` of the multibody model).
        torso_velocity: ``(ẋ_M, ż_M, pitch rate)`` [m/s, m/s, rad/s] (``v[0:3]``).
        reference_pos: SLIP COM ``(x_S, y_S)`` [m] (SLIP ``y`` = world ``z``).
        reference_vel: SLIP COM velocity [m/s].
        reference_acc: SLIP COM acceleration [m/s²].
        gains: PD gains; :meth:`TorsoGains.paper` when ``None``.
        pitch_reference: ``θ_0`` as a pitch [rad] (0 upright).
        pitch_rate_reference: reference pitch rate [rad/s] (0 in the paper's eqn 37).
        check: validate shapes and finiteness (turn off in a tight loop that already did).

    Returns:
        :class:`TorsoTargets`.

    Raises:
        ParameterError: on a wrong shape or a non-finite value.
    """
    g = TorsoGains.paper() if gains is None else gains
    if check:
        torso_pose = require_array("torso_pose", torso_pose, (3,), "m, m, rad")
        torso_velocity = require_array("torso_velocity", torso_velocity, (3,), "m/s, m/s, rad/s")
        reference_pos = require_array("reference_pos", reference_pos, (2,), "m")
        reference_vel = require_array("reference_vel", reference_vel, (2,), "m/s")
        reference_acc = require_array("reference_acc", reference_acc, (2,), "m/s^2")
        pitch_reference = require_finite("pitch_reference", pitch_reference, "rad")
        pitch_rate_reference = require_finite("pitch_rate_reference", pitch_rate_reference, "rad/s")
    return torso_targets_from_floats(
        _floats(torso_pose, 3),
        _floats(torso_velocity, 3),
        _floats(reference_pos, 2),
        _floats(reference_vel, 2),
        _floats(reference_acc, 2),
        g,
        pitch_reference,
        pitch_rate_reference,
    )


def torso_targets_from_floats(
    torso_pose: Sequence[float],
    torso_velocity: Sequence[float],
    reference_pos: Sequence[float],
    reference_vel: Sequence[float],
    reference_acc: Sequence[float],
    gains: TorsoGains,
    pitch_reference: float = 0.0,
    pitch_rate_reference: float = 0.0,
) -> TorsoTargets:
    """:func:`compute_torso_targets` on plain floats, not validated (a controller tick).

    The arguments are those of :func:`compute_torso_targets` as Python sequences of floats
    (``torso_pose`` etc. may be longer: the first 3 / 2 entries are used), ``gains`` given.
    Plain floats do the same IEEE operations as the array maths, for less overhead.
    """
    g = gains
    x, z, pitch = torso_pose[0], torso_pose[1], torso_pose[2]
    xd, zd, pitchd = torso_velocity[0], torso_velocity[1], torso_velocity[2]
    xs, zs = reference_pos[0], reference_pos[1]
    xsd, zsd = reference_vel[0], reference_vel[1]
    ex, ez, ep = x - xs, z - zs, pitch - pitch_reference
    rx, rz, rp = xd - xsd, zd - zsd, pitchd - pitch_rate_reference
    nx = -g.kp_x * ex - g.kd_x * rx  # eqn 35
    nz = -g.kp_z * ez - g.kd_z * rz  # eqn 36
    npitch = -g.kp_pitch * ep - g.kd_pitch * rp  # eqn 37
    ax, az = reference_acc[0], reference_acc[1]
    rows = np.array(
        (
            (ax + nx, az + nz, 0.0 + npitch),  # eqns 32–34
            (ax, az, 0.0),
            (nx, nz, npitch),
            (ex, ez, ep),
            (rx, rz, rp),
        ),
        dtype=float,
    )
    return TorsoTargets(rows[0], rows[1], rows[2], rows[3], rows[4])


def _floats(values, n: int) -> list[float]:
    """The first ``n`` entries of an array or sequence as Python floats."""
    if isinstance(values, np.ndarray) and values.dtype == np.float64:
        return values.tolist()[:n]
    return [float(values[i]) for i in range(n)]
