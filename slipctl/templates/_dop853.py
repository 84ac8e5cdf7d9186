"""A lean adaptive Dormand–Prince 8(5,3) integrator for 4-state planar point-mass models.

Why: ``scipy.integrate.solve_ivp`` spends most of its time in per-step numpy overhead on a
4-element state (≈300 µs per step here). This module takes the Butcher tableau and the
error-estimator weights of DOP853 (Hairer, Nørsett & Wanner, *Solving ODEs I*, 2nd ed.,
Sec. II.10) from ``scipy.integrate._ivp.dop853_coefficients`` and generates, once at import,
a straight-line step function on plain floats (only the non-zero coefficients), about ten
times faster. Error norm and step-size control follow Hairer's DOP853 (combined 5th/3rd
order estimate, safety 0.9, factor limits [0.2, 10]).

Events are located on the step length: a first guess from a quintic Hermite interpolant,
then secant iterations in which each trial is an actual RK step from the last accepted
point, so the located state has the integrator's accuracy (no interpolation error).
Dense output is done the same way (a step of length ``t - t_i`` from the accepted point
``t_i`` before ``t``).

The right-hand side has the signature ``f(t, x, y, vx, vy) -> (ẋ, ẏ, ẍ, ÿ)``; guards
``g(t, x, y, vx, vy) -> float``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from scipy.integrate._ivp import dop853_coefficients as _coef

__all__ = ["rk_step", "integrate", "PhaseResult"]

_N_STAGES = 12


def _nz(values, n):
    return [(j, float(values[j])) for j in range(n) if float(values[j]) != 0.0]


def _generate_step_source() -> str:
    A, B, C, E3, E5 = _coef.A, _coef.B, _coef.C, _coef.E3, _coef.E5
    lines = [
        "def rk_step(f, t, z0, z1, z2, z3, k0_0, k0_1, k0_2, k0_3, h, rtol, atol):",
    ]
    for i in range(1, _N_STAGES):
        terms = _nz(A[i], i)
        args = []
        for m in range(4):
            s = " + ".join(f"{a!r} * k{j}_{m}" for j, a in terms)
            args.append(f"z{m} + h * ({s})")
        lines.append(
            f"    k{i}_0, k{i}_1, k{i}_2, k{i}_3 = f(t + {float(C[i])!r} * h, {', '.join(args)})"
        )
    bt = _nz(B, _N_STAGES)
    for m in range(4):
        s = " + ".join(f"{b!r} * k{j}_{m}" for j, b in bt)
        lines.append(f"    n{m} = z{m} + h * ({s})")
    kn = ", ".join(f"k{_N_STAGES}_{m}" for m in range(4))
    lines.append(f"    {kn} = f(t + h, n0, n1, n2, n3)")
    e5 = _nz(E5, _N_STAGES + 1)
    e3 = _nz(E3, _N_STAGES + 1)
    lines.append("    e5 = 0.0")
    lines.append("    e3 = 0.0")
    for m in range(4):
        lines.append(f"    sc = atol + rtol * max(abs(z{m}), abs(n{m}))")
        s5 = " + ".join(f"{w!r} * k{j}_{m}" for j, w in e5)
        s3 = " + ".join(f"{w!r} * k{j}_{m}" for j, w in e3)
        lines.append(f"    q = ({s5}) / sc")
        lines.append("    e5 += q * q")
        lines.append(f"    q = ({s3}) / sc")
        lines.append("    e3 += q * q")
    lines.append("    if e5 == 0.0 and e3 == 0.0:")
    lines.append("        err = 0.0")
    lines.append("    else:")
    lines.append("        err = abs(h) * e5 / sqrt((e5 + 0.01 * e3) * 4.0)")
    lines.append(
        f"    return n0, n1, n2, n3, k{_N_STAGES}_0, k{_N_STAGES}_1, k{_N_STAGES}_2, "
        f"k{_N_STAGES}_3, err"
    )
    return "\n".join(lines) + "\n"


def _generate_state_step_source() -> str:
    """``rk_state_step``: the stages and the new state of :func:`rk_step`, written by the same
    generator term for term (so the arithmetic is identical), without the error estimate, for
    arguments that may be NumPy arrays (many steps at once)."""
    lines = _generate_step_source().split("\n")
    head = "def rk_state_step(f, t, z0, z1, z2, z3, k0_0, k0_1, k0_2, k0_3, h):"
    body = [ln for ln in lines[1:] if ln.startswith("    k") or ln.startswith("    n")]
    body = [ln for ln in body if not ln.startswith(f"    k{_N_STAGES}_0")]
    return "\n".join([head, *body, "    return n0, n1, n2, n3"]) + "\n"


_ns: dict = {"sqrt": math.sqrt}
exec(compile(_generate_step_source(), "<dop853-generated>", "exec"), _ns)  # noqa: S102
#: ``rk_step(f, t, z0..z3, k0..k3, h, rtol, atol) -> (z_new0..3, k_new0..3, err_norm)``: one
#: DOP853 step of length ``h`` from ``(t, z)`` with ``k = f(t, z)``; ``err_norm < 1`` accepts.
rk_step: Callable = _ns["rk_step"]
exec(compile(_generate_state_step_source(), "<dop853-generated>", "exec"), _ns)  # noqa: S102
#: ``rk_state_step(f, t, z0..z3, k0..k3, h) -> (z_new0..3)``: the state of :func:`rk_step`
#: with the same arithmetic; the arguments may be arrays (``f`` then works on arrays).
rk_state_step: Callable = _ns["rk_state_step"]

_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_ORDER_EXP = -1.0 / 8.0  # error exponent of the 7th-order estimate (Hairer's DOP853)


class PhaseResult:
    """Output of :func:`integrate` for one continuous phase.

    Attributes:
        ts: Accepted step times [s] (first = start, last = end).
        zs: States at ``ts`` (tuples of 4 floats).
        ks: Derivatives at ``ts``.
        hit: Index of the terminal guard that ended the phase, or None (reached ``t_stop``).
        crossings: ``(guard index, t, z)`` of every located non-terminal guard crossing.
        h_last: Last accepted step size [s] (a good first step for the next phase).
        n_steps: Accepted steps.
        n_rejected: Rejected steps.
    """

    __slots__ = ("ts", "zs", "ks", "hit", "crossings", "h_last", "n_steps", "n_rejected")

    def __init__(self):
        self.ts: list[float] = []
        self.zs: list[tuple] = []
        self.ks: list[tuple] = []
        self.hit: int | None = None
        self.crossings: list[tuple[int, float, tuple]] = []
        self.h_last = 0.0
        self.n_steps = 0
        self.n_rejected = 0


def _crossed(g_old: float, g_new: float, direction: float) -> bool:
    if direction < 0:
        return g_old > 0.0 and g_new <= 0.0
    if direction > 0:
        return g_old < 0.0 and g_new >= 0.0
    return (g_old > 0.0 and g_new <= 0.0) or (g_old < 0.0 and g_new >= 0.0)


def _hermite(z0, k0, z1, k1, h, s):
    """Quintic Hermite interpolant of a point-mass state ``(x, y, vx, vy)`` on a step, from
    position, velocity and acceleration at both ends (``k = (vx, vy, ax, ay)``), at ``s`` in
    [0, 1]. Error O(h⁶) in position, O(h⁵) in velocity: a first guess for event location."""
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    s5 = s4 * s
    h0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5
    h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5
    h2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5
    h3 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5
    h4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5
    h5 = 0.5 * s3 - s4 + 0.5 * s5
    d0 = -30.0 * s2 + 60.0 * s3 - 30.0 * s4
    d1 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4
    d2 = s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4
    d4 = -12.0 * s2 + 28.0 * s3 - 15.0 * s4
    d5 = 1.5 * s2 - 4.0 * s3 + 2.5 * s4
    hh = h * h
    out = []
    for m in (0, 1):
        out.append(
            h0 * z0[m]
            + h1 * h * k0[m]
            + h2 * hh * k0[m + 2]
            + h3 * z1[m]
            + h4 * h * k1[m]
            + h5 * hh * k1[m + 2]
        )
    for m in (0, 1):
        out.append(
            (d0 * z0[m] - d0 * z1[m]) / h
            + d1 * k0[m]
            + d2 * h * k0[m + 2]
            + d4 * k1[m]
            + d5 * h * k1[m + 2]
        )
    return out


def _illinois(fun, a, fa, b, fb, tol, max_iter=60):
    """Illinois regula falsi on a bracket; returns ``(a, fa, b, fb)`` with ``|b - a| <= tol``
    or the best bracket after ``max_iter`` (``b`` on the side of the original ``b``)."""
    side = 0
    for _ in range(max_iter):
        if abs(b - a) <= tol:
            break
        c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        fc = fun(c)
        if fc == 0.0:
            return c, fc, c, fc
        if (fc > 0) == (fb > 0):
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return a, fa, b, fb


def _locate(f, t, z, k, h, g, g_old, g_new, rtol, atol, t_tol, z1, k1):
    """Step length τ in (0, h] where ``g`` crosses zero, and the RK step to it (None: τ = h).

    A root of ``g`` on the quintic Hermite interpolant gives a first guess; secant steps on
    the guard evaluated at actual RK steps from the step start refine it to ``t_tol``, so the
    located state has the integrator's accuracy. Falls back to Illinois on the whole step.
    """

    def g_interp(tau):
        return g(t + tau, *_hermite(z, k, z1, k1, h, tau / h))

    def g_true(tau):
        out = rk_step(f, t, *z, *k, tau, rtol, atol)
        return g(t + tau, *out[:4]), out

    a, fa, b, fb = _illinois(g_interp, 0.0, g_old, h, g_new, 1e-14 * h, 60)
    t0 = a - fa * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
    g0, o0 = g_true(t0)
    if g0 == 0.0:
        return t0, o0
    d = 1e-7 * h
    slope = (g_interp(min(t0 + d, h)) - g_interp(max(t0 - d, 0.0))) / (
        min(t0 + d, h) - max(t0 - d, 0.0)
    )
    t1 = t0 - g0 / slope if slope != 0.0 else t0
    for _ in range(8):
        if not (0.0 < t1 <= h):
            break
        g1, o1 = g_true(t1)
        if g1 == 0.0 or abs(t1 - t0) <= t_tol:
            return t1, o1
        if g1 == g0:
            break
        t0, g0, t1 = t1, g1, t1 - g1 * (t1 - t0) / (g1 - g0)
    # robust fallback: Illinois with true values over the whole step
    cache = {}

    def g_true_val(tau):
        val, out = g_true(tau)
        cache[tau] = out
        return val

    a, fa, b, fb = _illinois(g_true_val, 0.0, g_old, h, g_new, t_tol)
    if b == h:
        return h, None
    return b, cache.get(b) or rk_step(f, t, *z, *k, b, rtol, atol)


def integrate(
    f: Callable,
    t0: float,
    z0: tuple,
    t_stop: float,
    guards: list[tuple[Callable, float, bool]],
    rtol: float,
    atol: float,
    h0: float | None = None,
    keep: bool = True,
    t_tol: float = 1e-13,
) -> PhaseResult:
    """Integrate one phase until ``t_stop`` or the first terminal guard crossing.

    Args:
        f: Right-hand side ``f(t, x, y, vx, vy) -> 4-tuple``.
        t0: Start time [s].
        z0: Start state (4 floats).
        t_stop: End time [s] (> t0).
        guards: ``(g, direction, terminal)``: a crossing counts when ``g`` goes from strictly
            positive to ``<= 0`` (direction -1), strictly negative to ``>= 0`` (+1), or either
            (0). A guard that starts at exactly zero does not trigger at the start.
        rtol: Relative tolerance.
        atol: Absolute tolerance.
        h0: First step [s] (default: a heuristic from the derivative).
        keep: Keep every accepted step (needed for dense output); else only the ends.
        t_tol: Event-time tolerance [s].

    Returns:
        The :class:`PhaseResult`.
    """
    res = PhaseResult()
    t = t0
    z = tuple(z0)
    k = f(t, *z)
    if h0 is None or h0 <= 0:
        scale = max(abs(k[2]), abs(k[3]), 1e-3)
        h0 = min(0.01, 0.1 * (rtol**0.125) * math.sqrt(max(abs(z[1]), 1e-3) / scale))
    h = min(h0, t_stop - t)
    g_vals = [g(t, *z) for g, _d, _term in guards]
    res.ts.append(t)
    res.zs.append(z)
    res.ks.append(k)
    while t < t_stop:
        if t + h > t_stop:
            h = t_stop - t
        if h <= 1e-15 * max(1.0, abs(t)):
            break
        out = rk_step(f, t, *z, *k, h, rtol, atol)
        err = out[8]
        if err > 1.0:
            res.n_rejected += 1
            h *= max(_MIN_FACTOR, _SAFETY * err**_ORDER_EXP)
            continue
        t_new = t + h
        z_new = out[:4]
        new_g = [g(t_new, *z_new) for g, _d, _term in guards]
        # earliest terminal crossing; non-terminal crossings before it are recorded
        crossed = [
            i
            for i, (gd, gn) in enumerate(zip(g_vals, new_g, strict=True))
            if _crossed(gd, gn, guards[i][1])
        ]
        term_hit = None
        if crossed:
            located = []
            k_new = tuple(out[4:8])
            for i in crossed:
                tau, o = _locate(
                    f,
                    t,
                    z,
                    k,
                    h,
                    guards[i][0],
                    g_vals[i],
                    new_g[i],
                    rtol,
                    atol,
                    t_tol,
                    z_new,
                    k_new,
                )
                located.append((tau, i, out if o is None else o))
            located.sort(key=lambda x: x[0])
            for tau, i, o in located:
                if guards[i][2]:
                    term_hit = (tau, i, o)
                    break
                res.crossings.append((i, t + tau, tuple(o[:4])))
        if term_hit is not None:
            tau, i, o = term_hit
            t = t + tau
            z = tuple(o[:4])
            k = tuple(o[4:8])
            res.ts.append(t)
            res.zs.append(z)
            res.ks.append(k)
            res.hit = i
            res.n_steps += 1
            res.h_last = h
            return res
        t, z, k = t_new, tuple(z_new), tuple(out[4:8])
        g_vals = new_g
        res.n_steps += 1
        res.h_last = h
        if keep:
            res.ts.append(t)
            res.zs.append(z)
            res.ks.append(k)
        fac = _MAX_FACTOR if err == 0.0 else min(_MAX_FACTOR, _SAFETY * err**_ORDER_EXP)
        h *= fac
    if not keep:
        res.ts.append(t)
        res.zs.append(z)
        res.ks.append(k)
    return res
