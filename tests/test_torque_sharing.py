"""Tests of the generic torque-sharing QP (slipctl.control.torque_sharing).

Oracles used here are independent of the code under test: a numpy.linalg.solve of eqns 27-31
written out in the test, a brute-force active-set enumeration for the inequality-constrained
cases, and a Newton solve of the bilinear eqn 31.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from slipctl.control.torque_sharing import (
    TorqueSharingResult,
    build_torque_sharing,
    solve_torque_sharing,
)
from slipctl.errors import ConfigurationError, NoSolutionFound, ParameterError, SlipctlError

M, J, L, G = 54.2, 3.6, 0.3, 9.81


def aslip_rows(theta, alphas, lengths):
    """Eqns 16-18 (n=2) as rows acting on u = (tau1, tau2, p1, p2): [m xdd, m(ydd+g), J thdd]."""
    a1, a2 = alphas
    l1, l2 = lengths
    c1, c2 = np.cos(theta + a1), np.cos(theta + a2)
    s1, s2 = np.sin(theta + a1), np.sin(theta + a2)
    return np.array(
        [
            [c1 / l1, c2 / l2, -s1, -s2],
            [s1 / l1, s2 / l2, c1, c2],
            [
                (l1 - L * np.sin(a1)) / l1,
                (l2 - L * np.sin(a2)) / l2,
                -L * np.cos(a1),
                -L * np.cos(a2),
            ],
        ]
    )


def contact_map(theta, alphas, lengths):
    """GRF [f_x; f_y] of each leg from eqns 14-15, rows acting on u."""
    S = np.zeros((4, 4))
    for i, (a, l) in enumerate(zip(alphas, lengths, strict=True)):
        S[2 * i, i], S[2 * i, 2 + i] = np.cos(theta + a) / l, -np.sin(theta + a)
        S[2 * i + 1, i], S[2 * i + 1, 2 + i] = np.sin(theta + a) / l, np.cos(theta + a)
    return S


def random_double_stance(rng):
    """A SLIP-like double-stance configuration: toes on the ground, spring forces along the
    virtual legs (COM -> toe), a small torso correction nu. Returns the rows of eqns 27-29,
    their right-hand side and the SLIP's per-leg vertical forces (eqn 31 weights)."""
    com = np.array([0.0, rng.uniform(1.1, 1.25)])
    toes = [np.array([rng.uniform(-0.45, -0.2), 0.0]), np.array([rng.uniform(0.2, 0.45), 0.0])]
    theta = np.pi / 2 + rng.uniform(-0.1, 0.1)
    hip = com - L * np.array([np.cos(theta), np.sin(theta)])
    alphas, lengths, force = [], [], np.zeros(2)
    w = np.zeros(2)
    for i, toe in enumerate(toes):
        d = toe - hip
        lengths.append(np.hypot(*d))
        alphas.append(np.arctan2(d[1], d[0]) - theta + np.pi / 2)  # leg angle w.r.t. the torso
        r = com - toe
        p_s = rng.uniform(150.0, 600.0)  # spring force along the virtual leg [N]
        f = p_s * r / np.hypot(*r)
        force += f
        w[i] = f[1]
    nu = rng.uniform(-2, 2)
    A = aslip_rows(theta, alphas, lengths)
    b = np.array([force[0], force[1], J * nu])
    return theta, tuple(alphas), tuple(lengths), A, b, w


def closed_form(A, b, w):
    """Eqns 27-31 as one 4x4 linear system (eqn 31 with known weights)."""
    K = np.vstack([A, [w[1], -w[0], 0.0, 0.0]])
    return np.linalg.solve(K, np.r_[b, 0.0])


@pytest.mark.parametrize("fast_path", [True, False])
def test_proportional_matches_closed_form(fast_path):
    rng = np.random.default_rng(3)
    qp = build_torque_sharing(
        4, 3, sharing="proportional", sharing_pairs=[(0, 1)], fast_path=fast_path
    )
    for _ in range(50):
        _, _, _, A, b, w = random_double_stance(rng)
        res = qp.solve(A, b, sharing_weights=[w])
        ref = closed_form(A, b, w)
        assert np.max(np.abs(res.u - ref)) < 1e-9, (res, ref)
        assert res.eq_residual < 1e-8 and res.share_residual < 1e-9
        assert res.solver == ("kkt" if fast_path else "proxsuite+polish") or not fast_path


def test_proportional_with_inactive_inequalities_matches_closed_form():
    """Friction cone, unilateral contact and loose actuator limits present but not active."""
    rng = np.random.default_rng(5)
    for fast_path in (True, False):
        qp = build_torque_sharing(
            4,
            3,
            sharing_pairs=[(0, 1)],
            n_contacts=2,
            friction=True,
            bounded=(0, 1, 2, 3),
            fast_path=fast_path,
        )
        n_checked = 0
        for _ in range(60):
            theta, alphas, lengths, A, b, w = random_double_stance(rng)
            S = contact_map(theta, alphas, lengths)
            ref = closed_form(A, b, w)
            f = S @ ref
            if np.any(f[1::2] <= 1.0) or np.any(np.abs(f[0::2]) >= 0.99 * f[1::2]):
                continue  # the closed form would violate an inequality: not this test
            n_checked += 1
            res = qp.solve(
                A,
                b,
                sharing_weights=[w],
                contact_map=S,
                mu=1.0,
                lower=-1e4 * np.ones(4),
                upper=1e4 * np.ones(4),
            )
            assert np.max(np.abs(res.u - ref)) < 1e-9
            assert res.active_set == ()
        assert n_checked > 20


def brute_force_qp(H, g, A, b, C, lo, hi):
    """Independent oracle: enumerate active sets of a small QP, keep the best feasible KKT point."""
    n = H.shape[0]
    rows = []
    for k in range(C.shape[0]):
        if np.isfinite(lo[k]):
            rows.append((C[k], lo[k]))
        if np.isfinite(hi[k]):
            rows.append((C[k], hi[k]))
    best, best_f = None, np.inf
    for r in range(0, n - A.shape[0] + 1):
        for act in itertools.combinations(range(len(rows)), r):
            Aa = np.vstack([A] + [rows[i][0][None] for i in act])
            ba = np.concatenate([b] + [[rows[i][1]] for i in act])
            K = np.block([[H, Aa.T], [Aa, np.zeros((Aa.shape[0], Aa.shape[0]))]])
            try:
                sol = np.linalg.solve(K, np.r_[-g, ba])
            except np.linalg.LinAlgError:
                continue
            x = sol[:n]
            cx = C @ x
            if (
                np.all(cx >= lo - 1e-9)
                and np.all(cx <= hi + 1e-9)
                and np.allclose(Aa @ x, ba, atol=1e-7)
            ):
                f = 0.5 * x @ H @ x + g @ x
                if f < best_f - 1e-12:
                    best, best_f = x, f
    return best


def test_min_effort_active_inequalities_vs_brute_force():
    """Active friction cone / actuator limits: every constraint to 1e-8, optimum = oracle;
    a reported infeasibility is confirmed by the oracle."""
    rng = np.random.default_rng(11)
    qp = build_torque_sharing(
        4, 3, sharing="min_effort", n_contacts=2, friction=True, bounded=(0, 1)
    )
    free = build_torque_sharing(4, 3, sharing="min_effort")
    W = np.array([1e-2, 1e-2, 1e-4, 1e-4])  # torques [N m] and forces [N] on a common footing
    n_active = n_infeasible = 0
    for _ in range(60):
        theta, alphas, lengths, A, b, _ = random_double_stance(rng)
        S = contact_map(theta, alphas, lengths)
        u0 = free.solve(A, b, effort_weights=W).u  # unconstrained optimum
        f0 = S @ u0
        lim = rng.uniform(0.6, 1.5) * np.abs(u0[:2]).max()
        mu = rng.uniform(0.8, 1.3) * np.max(np.abs(f0[0::2]) / np.maximum(f0[1::2], 1e-3))
        mu = max(mu, 0.05)
        C = np.vstack([S[1::2], S[0::2] - mu * S[1::2], S[0::2] + mu * S[1::2], np.eye(4)[:2]])
        lo = np.r_[0, 0, -np.inf, -np.inf, 0, 0, -lim, -lim]
        hi = np.r_[np.inf, np.inf, 0, 0, np.inf, np.inf, lim, lim]
        ref = brute_force_qp(np.diag(W), np.zeros(4), A, b, C, lo, hi)
        try:
            res = qp.solve(
                A,
                b,
                contact_map=S,
                mu=mu,
                lower=[-lim, -lim, 0, 0],
                upper=[lim, lim, 0, 0],
                effort_weights=W,
            )
        except NoSolutionFound as exc:
            assert ref is None, "reported infeasible but the oracle found a solution"
            assert exc.problem is not None
            n_infeasible += 1
            continue
        assert ref is not None
        f = S @ res.u
        assert np.max(np.abs(A @ res.u - b)) < 1e-8
        assert np.all(f[1::2] >= -1e-8)
        assert np.all(np.abs(f[0::2]) <= mu * f[1::2] + 1e-8)
        assert np.all(np.abs(res.u[:2]) <= lim + 1e-8)
        assert res.ineq_violation <= 1e-8
        assert np.max(np.abs(res.u - ref)) < 1e-7 * max(1.0, np.abs(ref).max())
        n_active += len(res.active_set) > 0
    assert n_active >= 10 and n_infeasible >= 1


def test_forces_sum_to_commanded_wrench():
    """Unknowns are the contact forces themselves (the multibody use): wrench balance holds."""
    rng = np.random.default_rng(2)
    qp = build_torque_sharing(4, 3, sharing="min_effort", n_contacts=2, friction=True)
    S = np.eye(4)  # u = [f1x, f1y, f2x, f2y]
    for _ in range(30):
        p1, p2 = np.array([rng.uniform(-0.4, -0.1), 0.0]), np.array([rng.uniform(0.1, 0.5), 0.0])
        com = np.array([0.0, rng.uniform(1.0, 1.3)])
        F = np.array([rng.uniform(-60, 60), rng.uniform(400, 900)])
        # a net moment whose centre of pressure lies between the feet (feasible)
        cop = rng.uniform(0.8 * p1[0], 0.8 * p2[0])
        Mz = (cop - com[0]) * F[1] + com[1] * F[0]
        r1, r2 = p1 - com, p2 - com
        A = np.array([[1, 0, 1, 0], [0, 1, 0, 1], [-r1[1], r1[0], -r2[1], r2[0]]], dtype=float)
        res = qp.solve(A, np.r_[F, Mz], contact_map=S, mu=0.6)
        f1, f2 = res.u[:2], res.u[2:]
        assert np.allclose(f1 + f2, F, atol=1e-8)
        moment = r1[0] * f1[1] - r1[1] * f1[0] + r2[0] * f2[1] - r2[1] * f2[0]
        assert abs(moment - Mz) < 1e-8
        assert f1[1] >= -1e-9 and f2[1] >= -1e-9
        assert abs(f1[0]) <= 0.6 * f1[1] + 1e-8 and abs(f2[0]) <= 0.6 * f2[1] + 1e-8


def test_infeasible_raises_with_problem_and_status():
    rng = np.random.default_rng(4)
    _, _, _, A, b, w = random_double_stance(rng)
    # Demand a large horizontal acceleration with a tiny friction coefficient.
    b = b.copy()
    b[0] = M * 8.0
    for fast_path in (True, False):
        qp = build_torque_sharing(4, 3, n_contacts=2, sharing="min_effort", fast_path=fast_path)
        S = contact_map(np.pi / 2, (-1.8, -1.3), (0.9, 0.9))
        with pytest.raises(NoSolutionFound) as ei:
            qp.solve(aslip_rows(np.pi / 2, (-1.8, -1.3), (0.9, 0.9)), b, contact_map=S, mu=0.05)
        assert ei.value.problem is not None and ei.value.status
        assert ei.value.problem.C.shape == (6, 4)
    # Proportional: the unique solution violates the bound on tau1 -> immediate report.
    qp = build_torque_sharing(4, 3, sharing_pairs=[(0, 1)], bounded=(0,))
    ref = closed_form(A, b, w)
    with pytest.raises(NoSolutionFound, match="bound"):
        qp.solve(
            A,
            b,
            sharing_weights=[w],
            lower=[-abs(ref[0]) / 2, 0, 0, 0],
            upper=[abs(ref[0]) / 2, 0, 0, 0],
        )


def test_slack_relaxation_trades_sharing_for_limits():
    rng = np.random.default_rng(8)
    _, _, _, A, b, w = random_double_stance(rng)
    ref = closed_form(A, b, w)
    lim = 0.5 * abs(ref[0])
    lower, upper = [-lim, -1e4, -1e5, -1e5], [lim, 1e4, 1e5, 1e5]
    qp = build_torque_sharing(4, 3, sharing_pairs=[(0, 1)], bounded=(0, 1), relaxation="slack")
    res = qp.solve(A, b, sharing_weights=[w], lower=lower, upper=upper)
    assert res.eq_residual < 1e-8  # task rows stay hard
    assert abs(abs(res.u[0]) - lim) < 1e-8  # the limit is active
    assert res.share_residual > 1e-3  # the heuristic gave way
    assert "bound[0]" in res.active_set
    # Without active limits the slack version equals the hard one.
    res2 = qp.solve(A, b, sharing_weights=[w], lower=[-1e4] * 4, upper=[1e4] * 4)
    assert np.max(np.abs(res2.u - ref)) < 1e-3  # penalty 1e6: deviation ~W/rho relative


def test_least_squares_relaxation_on_inconsistent_equalities():
    # Two contradictory rows u0 = 1 and u0 = 3: the least-squares point is u0 = 2.
    A = np.array([[1.0, 0.0], [1.0, 0.0]])
    qp = build_torque_sharing(
        2, 2, sharing="min_effort", relaxation="least_squares", relaxation_weight=1e8
    )
    res = qp.solve(A, np.array([1.0, 3.0]))
    assert abs(res.u[0] - 2.0) < 1e-6 and abs(res.u[1]) < 1e-9
    hard = build_torque_sharing(2, 2, sharing="min_effort")
    with pytest.raises(NoSolutionFound):
        hard.solve(A, np.array([1.0, 3.0]))


def test_zero_weight_guard():
    rng = np.random.default_rng(9)
    _, _, _, A, b, _ = random_double_stance(rng)
    qp = build_torque_sharing(4, 3, sharing_pairs=[(0, 1)])
    res = qp.solve(A, b, sharing_weights=[[0.0, 350.0]])  # leg 1 unloaded -> no torque on it
    assert abs(res.u[0]) < 1e-10 and np.all(np.isfinite(res.u))
    res = qp.solve(A, b, sharing_weights=[[0.0, 0.0]])  # no information: min effort, no NaN
    assert np.all(np.isfinite(res.u)) and res.eq_residual < 1e-8
    res = qp.solve(A, b, sharing_weights=[[-5.0, 100.0]])  # a pulling leg: linear form kept
    assert abs(100.0 * res.u[0] + 5.0 * res.u[1]) < 1e-9 * 100
    with pytest.raises(ParameterError, match="sharing_weights"):
        qp.solve(A, b, sharing_weights=[[np.nan, 100.0]])
    with pytest.raises(ParameterError, match="sharing_weights"):
        qp.solve(A, b, sharing_weights=[[1.0, 2.0, 3.0]])


def test_bad_input_is_reported():
    qp = build_torque_sharing(4, 3, n_contacts=2, bounded=(0,))
    A, b = aslip_rows(np.pi / 2, (-1.8, -1.3), (0.9, 0.9)), np.array([0.0, M * G, 0.0])
    S = contact_map(np.pi / 2, (-1.8, -1.3), (0.9, 0.9))
    for mu in (0.0, -0.3, np.nan):
        with pytest.raises(ParameterError, match="mu"):
            qp.solve(A, b, sharing_weights=[[1, 1]], contact_map=S, mu=mu)
    with pytest.raises(ParameterError, match="lower"):
        qp.solve(
            A, b, sharing_weights=[[1, 1]], contact_map=S, lower=[5, 0, 0, 0], upper=[1, 0, 0, 0]
        )
    with pytest.raises(ParameterError, match="A_eq"):
        qp.solve(np.full((3, 4), np.nan), b, sharing_weights=[[1, 1]], contact_map=S)
    with pytest.raises(ParameterError, match="b_eq"):
        qp.solve(A, b[:2], sharing_weights=[[1, 1]], contact_map=S)
    with pytest.raises(ConfigurationError):
        qp.solve(A, b, sharing_weights=[[1, 1]])  # contact_map missing
    with pytest.raises(ConfigurationError):
        qp.solve(A, b, contact_map=S)  # weights missing
    with pytest.raises(ParameterError, match="sharing"):
        build_torque_sharing(4, 3, sharing="equal")
    with pytest.raises(ParameterError, match="sharing_pairs"):
        build_torque_sharing(4, 3, sharing_pairs=[(0, 4)])
    with pytest.raises(ParameterError, match="effort_weights"):
        build_torque_sharing(4, 3, effort_weights=[1, 1, -1, 1])
    with pytest.raises(SlipctlError):
        build_torque_sharing(0, 3)


def test_self_consistent_sharing_vs_newton():
    """Exact (bilinear) eqn 31: tau1 f_y2(u) - tau2 f_y1(u) = 0 with the ASLIP's own forces."""
    rng = np.random.default_rng(13)
    qp = build_torque_sharing(4, 3, sharing_pairs=[(0, 1)])
    for _ in range(10):
        theta, alphas, lengths, A, b, w = random_double_stance(rng)
        S = contact_map(theta, alphas, lengths)
        N = S[[1, 3]][None]  # (1, 2, 4): f_y1, f_y2
        if np.any(N[0] @ closed_form(A, b, w) <= 10.0):
            continue  # a leg that pulls: eqn 31 with its own force is not meaningful
        res, it = qp.solve_self_consistent(A, b, normal_force_rows=N, initial_weights=[w])
        # Newton on F(u) = [A u - b; u0 (N1 u) - u1 (N0 u)] = 0 from the linear solution.
        u = closed_form(A, b, w)
        for _ in range(30):
            F = np.r_[A @ u - b, u[0] * (N[0, 1] @ u) - u[1] * (N[0, 0] @ u)]
            dF = np.vstack(
                [
                    A,
                    u[0] * N[0, 1]
                    + (N[0, 1] @ u) * np.eye(4)[0]
                    - u[1] * N[0, 0]
                    - (N[0, 0] @ u) * np.eye(4)[1],
                ]
            )
            u = u - np.linalg.solve(dF, F)
        assert np.max(np.abs(res.u - u)) < 1e-7
        assert it <= 10


def test_warm_resolve_sequence_and_functional_form():
    rng = np.random.default_rng(21)
    qp = build_torque_sharing(4, 3, sharing_pairs=[(0, 1)], n_contacts=2, fast_path=False)
    for _ in range(30):
        theta, alphas, lengths, A, b, w = random_double_stance(rng)
        S = contact_map(theta, alphas, lengths)
        ref = closed_form(A, b, w)
        f = S @ ref
        if np.any(f[1::2] <= 0) or np.any(np.abs(f[0::2]) >= f[1::2]):
            continue
        res = solve_torque_sharing(qp, A, b, sharing_weights=[w], contact_map=S, mu=1.0)
        assert isinstance(res, TorqueSharingResult)
        assert np.max(np.abs(res.u - ref)) < 1e-9
        assert res.iterations >= 1


def test_multibody_sized_problem():
    """Unknowns [tau (6), lambda (4)] with dynamics-like rows: documented caller shape."""
    rng = np.random.default_rng(17)
    n_tau, n_lam = 6, 4
    n = n_tau + n_lam
    Sel = np.zeros((4, n))
    Sel[:, n_tau:] = np.eye(4)
    qp = build_torque_sharing(n, 7, sharing_pairs=[(0, 3)], n_contacts=2, bounded=range(6))
    for _ in range(10):
        A = rng.normal(size=(7, n))
        lam = np.array(
            [
                rng.uniform(-20, 20),
                rng.uniform(200, 500),
                rng.uniform(-20, 20),
                rng.uniform(200, 500),
            ]
        )
        tau = rng.normal(size=6) * 30
        b = A @ np.r_[tau, lam]
        w = lam[[1, 3]]
        try:
            res = qp.solve(
                A,
                b,
                sharing_weights=[w],
                contact_map=Sel,
                mu=0.8,
                lower=-300 * np.ones(n),
                upper=300 * np.ones(n),
            )
        except NoSolutionFound:
            continue
        assert res.eq_residual < 1e-8 and res.ineq_violation < 1e-8
        assert abs(w[1] * res.u[0] - w[0] * res.u[3]) < 1e-8 * max(w)


def test_docs_worked_example_runs():
    """The multibody-sized worked example of docs/torque_sharing.md runs and meets its rows."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "torque_sharing.md").read_text()
    block = re.findall(r"```python\n(.*?)```", text, re.S)[-1]
    ns: dict = {}
    exec(compile(block, "docs/torque_sharing.md", "exec"), ns)
    res = ns["res"]
    assert res.eq_residual < 1e-8 and res.ineq_violation < 1e-8
    assert np.max(np.abs(ns["a"][:3] - ns["a_base_target"])) < 1e-9
    lam = res.u[6:]
    assert lam[1] > 0 and lam[3] > 0 and abs(lam[0]) <= 0.8 * lam[1] + 1e-9


def test_warm_active_set_sequence_vs_brute_force():
    """Slowly varying ticks with an active friction row: the active-set iterations (from the
    previous tick's set) replace proxsuite (``solver="active-set"``); every tick equals the
    brute-force oracle, also when the active set changes along the sequence."""
    rng = np.random.default_rng(21)
    theta, alphas, lengths, A, b, _ = random_double_stance(rng)
    S = contact_map(theta, alphas, lengths)
    W = np.array([1e-2, 1e-2, 1e-4, 1e-4])
    free = build_torque_sharing(4, 3, sharing="min_effort")
    f0 = S @ free.solve(A, b, effort_weights=W).u
    mu0 = float(np.max(np.abs(f0[0::2]) / f0[1::2]))
    qp = build_torque_sharing(
        4, 3, sharing="min_effort", n_contacts=2, effort_weights=W, mu=0.9 * mu0
    )
    solvers, actives = [], []
    # mu sweeps from 0.9 to 1.1 of the unconstrained ratio: the friction row is active, then
    # not (the equality-constrained optimum becomes feasible again)
    for k, scale in enumerate(np.linspace(0.9, 1.1, 41)):
        mu = scale * mu0
        bk = b + rng.normal(size=3) * 1e-3
        C = np.vstack([S[1::2], S[0::2] - mu * S[1::2], S[0::2] + mu * S[1::2]])
        lo = np.r_[0, 0, -np.inf, -np.inf, 0, 0]
        hi = np.r_[np.inf, np.inf, 0, 0, np.inf, np.inf]
        ref = brute_force_qp(np.diag(W), np.zeros(4), A, bk, C, lo, hi)
        res = qp.solve(A, bk, contact_map=S, mu=mu)
        assert ref is not None
        assert np.max(np.abs(res.u - ref)) < 1e-7 * max(1.0, np.abs(ref).max()), (k, res)
        assert np.max(np.abs(A @ res.u - bk)) < 1e-8 and res.ineq_violation <= 1e-8
        solvers.append(res.solver)
        actives.append(res.active_set)
    assert solvers.count("active-set") >= 10, solvers
    assert not any(s.startswith("proxsuite") for s in solvers[1:]), solvers
    assert actives[0] and not actives[-1]  # the friction row left the active set


def test_active_set_iterations_vs_brute_force_random():
    """Cold and warm active-set iterations on random problems with limits and friction
    (several rows active at once): optimum = brute-force oracle; proxsuite is the fallback."""
    rng = np.random.default_rng(23)
    W = np.array([1e-2, 1e-2, 1e-4, 1e-4])
    qp = build_torque_sharing(
        4, 3, sharing="min_effort", n_contacts=2, bounded=(0, 1), effort_weights=W
    )
    free = build_torque_sharing(4, 3, sharing="min_effort", effort_weights=W)
    n_as = 0
    for _ in range(40):
        theta, alphas, lengths, A, b, _ = random_double_stance(rng)
        S = contact_map(theta, alphas, lengths)
        u0 = free.solve(A, b).u
        f0 = S @ u0
        lim = rng.uniform(0.5, 1.2) * np.abs(u0[:2]).max()
        mu = max(0.05, rng.uniform(0.7, 1.2) * np.max(np.abs(f0[0::2]) / f0[1::2]))
        C = np.vstack([S[1::2], S[0::2] - mu * S[1::2], S[0::2] + mu * S[1::2], np.eye(4)[:2]])
        lo = np.r_[0, 0, -np.inf, -np.inf, 0, 0, -lim, -lim]
        hi = np.r_[np.inf, np.inf, 0, 0, np.inf, np.inf, lim, lim]
        ref = brute_force_qp(np.diag(W), np.zeros(4), A, b, C, lo, hi)
        try:
            res = qp.solve(
                A, b, contact_map=S, mu=mu, lower=[-lim, -lim, 0, 0], upper=[lim, lim, 0, 0]
            )
        except NoSolutionFound:
            assert ref is None
            continue
        assert ref is not None
        assert np.max(np.abs(res.u - ref)) < 1e-7 * max(1.0, np.abs(ref).max()), res
        n_as += res.solver == "active-set"
    assert n_as >= 10


# ---------------------------------------------------------------------- compiled kernel
def _kernel_or_skip():
    from slipctl.control import torque_sharing as ts

    if ts._load_kernel() is None:
        pytest.skip("no C compiler: the numpy path is the only one")
    return ts


def _pair(**kw):
    """The same QP twice: compiled kernel and numpy path."""
    a, b = build_torque_sharing(**kw), build_torque_sharing(**kw)
    b.use_kernel = False
    return a, b


def _agree(ra, rb, tol=1e-12):
    scale = max(1.0, float(np.abs(rb.u).max()))
    assert np.max(np.abs(ra.u - rb.u)) <= tol * scale, (ra, rb)
    assert ra.active_set == rb.active_set, (ra.active_set, rb.active_set)
    assert abs(ra.objective - rb.objective) <= 1e-10 * max(1.0, abs(rb.objective))
    assert ra.eq_residual < 1e-8 and ra.ineq_violation <= 1e-8


def test_kernel_and_numpy_paths_agree_aslip_size():
    """Random eqns 27-31 sequences, proportional and min_effort, with friction rows and torque
    limits active on some ticks: the compiled kernel equals the numpy path to 1e-12 (relative
    to max |u|), tick after tick (warm active sets), and it is the path that ran."""
    _kernel_or_skip()
    rng = np.random.default_rng(31)
    W = np.array([1e-2, 1e-2, 1e-4, 1e-4])
    n_kernel = n_active = 0
    for sharing in ("proportional", "min_effort"):
        ka, kb = _pair(
            n_unknowns=4,
            n_equalities=3,
            sharing=sharing,
            sharing_pairs=[(0, 1)],
            n_contacts=2,
            bounded=(0, 1),
            effort_weights=W,
        )
        for _ in range(40):
            theta, alphas, lengths, A, b, w = random_double_stance(rng)
            S = contact_map(theta, alphas, lengths)
            lim = rng.uniform(5.0, 200.0)
            mu = rng.uniform(0.05, 1.2)
            kw = dict(contact_map=S, mu=mu, lower=[-lim, -lim, 0, 0], upper=[lim, lim, 0, 0])
            if sharing == "proportional":
                kw["sharing_weights"] = [w]
            for k in range(3):  # three ticks of a slowly changing problem
                bk = b + rng.normal(size=3) * 1e-2 * k
                try:
                    rb = kb.solve(A, bk, **kw)
                except NoSolutionFound:
                    with pytest.raises(NoSolutionFound):
                        ka.solve(A, bk, **kw)
                    continue
                ra = ka.solve(A, bk, **kw)
                _agree(ra, rb)
                n_kernel += ra.solver in ("kkt", "active-set")
                n_active += bool(ra.active_set)
    assert n_kernel >= 150 and n_active >= 20, (n_kernel, n_active)


def test_kernel_and_numpy_paths_agree_multibody_size():
    """Unknowns [tau (6), lambda (4)] as in test_multibody_sized_problem, limits that bind."""
    _kernel_or_skip()
    rng = np.random.default_rng(37)
    n = 10
    Sel = np.zeros((4, n))
    Sel[:, 6:] = np.eye(4)
    ka, kb = _pair(
        n_unknowns=n, n_equalities=7, sharing_pairs=[(0, 3)], n_contacts=2, bounded=range(6)
    )
    n_ok = 0
    for _ in range(30):
        A = rng.normal(size=(7, n))
        lam = np.array([rng.uniform(-20, 20), rng.uniform(200, 500)] * 2)
        b = A @ np.r_[rng.normal(size=6) * 30, lam]
        kw = dict(
            sharing_weights=[lam[[1, 3]]],
            contact_map=Sel,
            mu=0.8,
            lower=-40 * np.ones(n),
            upper=40 * np.ones(n),
        )
        try:
            rb = kb.solve(A, b, **kw)
        except NoSolutionFound:
            continue
        _agree(ka.solve(A, b, **kw), rb, tol=1e-11)
        n_ok += 1
    assert n_ok >= 10


def test_kernel_bad_input_and_infeasible_like_numpy():
    """NaN input: ParameterError naming the argument; infeasible inequalities: NoSolutionFound
    with the problem and status, as on the numpy path."""
    _kernel_or_skip()
    rng = np.random.default_rng(41)
    theta, alphas, lengths, A, b, w = random_double_stance(rng)
    S = contact_map(theta, alphas, lengths)
    qp = build_torque_sharing(4, 3, sharing_pairs=[(0, 1)], n_contacts=2)
    qp.solve(A, b, sharing_weights=[w], contact_map=S, mu=1.0)
    assert qp._kern is not None
    bad = A.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ParameterError, match="A_eq"):
        qp.solve(bad, b, sharing_weights=[w], contact_map=S)
    with pytest.raises(ParameterError, match="contact_map"):
        qp.solve(A, b, sharing_weights=[w], contact_map=np.full((4, 4), np.inf))
    with pytest.raises(NoSolutionFound) as exc:
        qp.solve(A, b, sharing_weights=[w], contact_map=S, mu=1e-4)  # no tangential force
    assert exc.value.problem is not None and exc.value.status


def test_kernel_compiles_into_cache_and_can_be_disabled(tmp_path, monkeypatch):
    """Compiled lazily into $SLIPCTL_CACHE_DIR/qp-kernel/<source hash>/; SLIPCTL_NO_CKERNEL=1
    or no compiler: no kernel, and the QP solves on the numpy path."""
    from slipctl.control import torque_sharing as ts

    monkeypatch.setattr(ts, "_KERNEL", [])
    monkeypatch.setenv("SLIPCTL_CACHE_DIR", str(tmp_path))
    fn = ts._load_kernel()
    if fn is not None:
        libs = list((tmp_path / "qp-kernel").glob("*/libts_solve.so"))
        assert len(libs) == 1 and libs[0].parent.name in str(ts._kernel_cache_dir())
    monkeypatch.setattr(ts, "_KERNEL", [])
    monkeypatch.setenv("SLIPCTL_NO_CKERNEL", "1")
    assert ts._load_kernel() is None
    rng = np.random.default_rng(43)
    _, _, _, A, b, w = random_double_stance(rng)
    qp = build_torque_sharing(4, 3, sharing_pairs=[(0, 1)])
    res = qp.solve(A, b, sharing_weights=[w])
    assert qp.use_kernel is False and res.solver == "kkt"
    assert np.max(np.abs(res.u - closed_form(A, b, w))) < 1e-9
    monkeypatch.setattr(ts, "_KERNEL", [])
    monkeypatch.delenv("SLIPCTL_NO_CKERNEL")
    from slipctl import _ccompile

    monkeypatch.setattr(_ccompile, "compiler", lambda: None)
    monkeypatch.setenv("SLIPCTL_CACHE_DIR", str(tmp_path / "empty"))
    assert ts._load_kernel() is None  # no compiler, nothing cached


def test_copied_qp_builds_its_own_kernel_buffers():
    """A deep copy (or pickle) of a solved QP does not share the kernel's raw buffers: both
    solve the next tick alike and independently."""
    import copy
    import pickle

    rng = np.random.default_rng(47)
    theta, alphas, lengths, A, b, w = random_double_stance(rng)
    S = contact_map(theta, alphas, lengths)
    qp = build_torque_sharing(4, 3, sharing_pairs=[(0, 1)], n_contacts=2)
    r0 = qp.solve(A, b, sharing_weights=[w], contact_map=S, mu=1.0)
    for twin in (copy.deepcopy(qp), pickle.loads(pickle.dumps(qp))):
        assert twin._kern is None
        r1 = twin.solve(A, b + 1.0, sharing_weights=[w], contact_map=S)
        r2 = qp.solve(A, b + 1.0, sharing_weights=[w], contact_map=S)
        np.testing.assert_array_equal(r1.u, r2.u)
        assert np.max(np.abs(qp.solve(A, b, sharing_weights=[w], contact_map=S).u - r0.u)) == 0
