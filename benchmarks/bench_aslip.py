"""ASLIP and torque-sharing speed. Goal: one torque-sharing QP solve of the ASLIP's size
(4 unknowns, 3 task rows + 1 sharing row, 2 contacts -> 6 friction/unilateral rows, 2
bounded hip torques) <= 20 us median, measured the way a user calls it (the public
``TorqueSharingQP.solve``, right-hand side changing every call). Each figure has a baseline
measured in the same run: the QP solves against ``numpy.linalg.solve`` of the same 4x4 system
(eqns 27-31, the closed form), the ASLIP simulation against the bipedal SLIP's (same gait, same
number of steps). Reported separately: the numpy path of the same solve (``use_kernel=False``,
what runs without a C compiler), the forced proxsuite path, and proxsuite's own
``update`` + ``solve`` alone (warm start, the portable build). Wall and CPU (process) times,
median and p99, on a shared 2-core box: compare the ratios."""

from __future__ import annotations

import os
import time
from dataclasses import replace

import numpy as np
from _harness import Entry, entry, wall_cpu_times


def _double_stance_problem():
    from slipctl.control.aslip_control import AslipController, double_stance_rows, slip_leg_force
    from slipctl.templates.aslip import _leg_geometry, aslip_preset, simulate_aslip

    params, s0, _ = aslip_preset("millard2011")
    tr = simulate_aslip(params, s0, AslipController(params), n_steps=2)
    td = tr.events_of("touchdown")[0].t
    lo = tr.events_of("liftoff")[0].t
    st = tr.state_at(0.5 * (td + lo))
    L = params.torso_length
    g0 = _leg_geometry(L, st.x, st.y, st.theta, st.contact_x[0])
    g1 = _leg_geometry(L, st.x, st.y, st.theta, st.contact_x[1])
    f0, f1 = slip_leg_force(params, g0), slip_leg_force(params, g1)
    B = double_stance_rows(params, g0, g1)
    b = np.array([f0[1] + f1[1], f0[2] + f1[2], 0.0])
    S = np.zeros((4, 4))
    for i, g in enumerate((g0, g1)):
        S[2 * i, i], S[2 * i, 2 + i] = g.cos_ta / g.l, -g.sin_ta
        S[2 * i + 1, i], S[2 * i + 1, 2 + i] = g.sin_ta / g.l, g.cos_ta
    w = np.array([[f0[2], f1[2]]])
    return params, s0, B, b, S, w


def _stats(fn, repeat: int, warmup: int = 10) -> dict[str, float]:
    """Median and p99 of per-call wall and CPU (process) time [s] of ``repeat`` calls."""
    wall, cpu = wall_cpu_times(fn, repeat, warmup)
    n = len(wall)
    return {
        "wall median": wall[n // 2],
        "wall p99": wall[int(0.99 * n)],
        "CPU median": cpu[n // 2],
        "CPU p99": cpu[int(0.99 * n)],
    }


def benchmarks(quick: bool) -> list[Entry]:
    from slipctl.control.aslip_control import AslipController
    from slipctl.control.torque_sharing import build_torque_sharing
    from slipctl.templates.aslip import simulate_aslip
    from slipctl.templates.slip import SlipState, simulate_slip

    params, s0, B, b, S, w = _double_stance_problem()
    rng = np.random.default_rng(0)
    # 64 tick-to-tick variants of the right-hand side, prepared outside the timed calls
    bs = [b + d for d in rng.normal(size=(64, 3)) * 1e-3]
    K = np.vstack([B, [w[0, 1], -w[0, 0], 0.0, 0.0]])
    rhss = [np.r_[bb, 0.0] for bb in bs]
    repeat = 300 if quick else 3000
    k = [0]

    def closed_form():
        k[0] += 1
        return np.linalg.solve(K, rhss[k[0] % 64])

    def make(fast, kernel=True):
        qp = build_torque_sharing(
            4,
            3,
            sharing_pairs=[(0, 1)],
            n_contacts=2,
            mu=1.0,
            bounded=(0, 1),
            lower=[-300, -300, 0, 0],
            upper=[300, 300, 0, 0],
            fast_path=fast,
        )
        qp.use_kernel = kernel
        return qp

    qp_fast, qp_numpy, qp_prox = make(True), make(True, kernel=False), make(False)

    def solve_with(qp):
        def run():
            k[0] += 1
            return qp.solve(B, bs[k[0] % 64], sharing_weights=w, contact_map=S)

        return run

    # min effort with an active friction row (active-set iterations from the previous tick's set)
    def make_me(kernel=True):
        qp = build_torque_sharing(
            4, 3, sharing="min_effort", n_contacts=2, effort_weights=[1, 1, 0.01, 0.01]
        )
        qp.use_kernel = kernel
        u0 = qp.solve(B, b, contact_map=S, mu=10.0).u
        f0 = S @ u0
        mu_active = 0.9 * float(np.max(np.abs(f0[0::2]) / f0[1::2]))
        r = qp.solve(B, b, contact_map=S, mu=mu_active)
        assert r.active_set, r
        return qp

    qp_me, qp_me_numpy = make_me(), make_me(kernel=False)

    def solve_me_with(qp):
        def run():
            k[0] += 1
            return qp.solve(B, bs[k[0] % 64], contact_map=S)

        return run

    # proxsuite alone: the forced path's dense QP object (built at its first solve), warm
    # started; per call only the right-hand side changes (update + solve, no checks)
    qp_prox.solve(B, b, sharing_weights=w, contact_map=S)
    prox = qp_prox._qp
    norms = np.sqrt(np.einsum("ij,ij->i", B, B))
    bns = [np.r_[bb / norms, 0.0] for bb in bs]

    def prox_alone():
        k[0] += 1
        prox.update(b=bns[k[0] % 64], update_preconditioner=False)
        prox.solve()
        return prox.results.x

    st_cf = _stats(closed_form, repeat)
    st_fast = _stats(solve_with(qp_fast), repeat)
    st_numpy = _stats(solve_with(qp_numpy), repeat)
    st_prox = _stats(solve_with(qp_prox), repeat)
    st_prox_alone = _stats(prox_alone, repeat)
    st_me = _stats(solve_me_with(qp_me), repeat)
    st_me_numpy = _stats(solve_me_with(qp_me_numpy), repeat)
    st_cf2 = _stats(closed_form, repeat)  # re-measured: load drifts
    st_cf = {key: min(st_cf[key], st_cf2[key]) for key in st_cf}
    us = 1e6
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    kernel = "compiled kernel" if qp_fast._kern is not None else "numpy (no C compiler)"
    path = qp_fast.solve(B, bs[1], sharing_weights=w, contact_map=S).solver
    me_path = qp_me.solve(B, bs[1], contact_map=S).solver
    out = []
    for name, st, note in (
        (
            "default path",
            st_fast,
            f"goal <= 20 us; {kernel}, solver {path!r}; ratio = QP / closed form",
        ),
        ("default path, numpy (use_kernel=False)", st_numpy, "the path without a C compiler"),
        ("forced proxsuite (warm)", st_prox, "proxsuite + polish + checks"),
        ("proxsuite update+solve alone (warm)", st_prox_alone, "the solver call, no checks"),
        (
            "min_effort, friction row active",
            st_me,
            f"inequality active; {kernel}, solver {me_path!r}",
        ),
        ("min_effort, friction row active, numpy", st_me_numpy, "use_kernel=False"),
    ):
        for clock in ("wall", "CPU"):
            for q in ("median", "p99"):
                key = f"{clock} {q}"
                out.append(
                    entry(
                        f"torque-sharing QP solve, ASLIP size, {name}, {key}",
                        st[key] * us,
                        "us",
                        f"numpy.linalg.solve of eqns 27-31 (4x4), {key}",
                        st_cf[key] * us,
                        f"{note}; load average {load}" if q == "median" else "tail",
                    )
                )

    # ASLIP steps per second vs the SLIP's, same gait, same steps
    n = 4 if quick else 10
    ctrl = AslipController(params)
    t0 = time.perf_counter()
    tr = simulate_aslip(params, s0, ctrl, n_steps=n)
    t_aslip = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = simulate_slip(
        params.slip, SlipState(s0.x, s0.y, s0.vx, s0.vy, s0.contact_x), n_steps=n, rtol=1e-10
    )
    t_slip = time.perf_counter() - t0
    assert not tr.fell and not ref.fell
    out.append(
        entry(
            "bipedal ASLIP simulation (closed loop, QP in the RHS)",
            n / t_aslip,
            "steps/s",
            "bipedal SLIP simulate_slip, same gait",
            n / t_slip,
            f"ratio = ASLIP / SLIP (higher is better); {tr.n_rhs} RHS evaluations, "
            f"{(tr.t_end - tr.t0) / t_aslip:.2f} x real time",
        )
    )
    off = replace(s0, theta=s0.theta + 0.05)
    t0 = time.perf_counter()
    simulate_aslip(params, off, AslipController(params, sharing_forces="own"), n_steps=n)
    t_own = time.perf_counter() - t0
    out.append(
        entry(
            "bipedal ASLIP, exact eqn 31 (sequential QPs), 0.05 rad off",
            n / t_own,
            "steps/s",
            "bipedal ASLIP, linear eqn 31, on target",
            n / t_aslip,
            "ratio < 1: cost of the self-consistent sharing",
        )
    )
    return out
