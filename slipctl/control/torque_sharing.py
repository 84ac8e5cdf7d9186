"""Torque sharing as a dense quadratic programme (proxsuite), generic in the unknowns.

When more actuators than task equations act on a body (the bipedal ASLIP in double stance,
eqns 27-31 of [Millard2011]; the multibody model in double stance, eqns 47-58), the task
equations leave a family of solutions and a *sharing rule* picks one. This module writes that
choice once, for any unknown vector ``u`` (torques [N·m] and/or forces [N], any size):

.. math::

    \\min_u \\tfrac12 \\sum_k W_k u_k^2
    \\quad\\text{s.t.}\\quad A_{eq} u = b_{eq},\\;
    P(w) u = 0 \\;(\\text{proportional only}),\\;
    f_{y,c} \\ge f_{min},\\; |f_{x,c}| \\le \\mu f_{y,c},\\; u_{lo} \\le u \\le u_{hi},

where ``f_c = S_c u`` are the contact forces [N] as linear functions of the unknowns (the
``contact_map``; a selection matrix when the forces are unknowns themselves) and each row of
``P(w)`` is the linear form of eqn 31, ``w_j u_i - w_i u_j = 0``: unknowns ``u_i`` and ``u_j``
in proportion to the weights ``w_i, w_j`` (the reference SLIP's vertical leg forces [N]).

Sharing options:

* ``"proportional"``: eqn 31 rows are hard equalities (weights given each tick). The effort
  term only breaks ties left by the equalities.
* ``"min_effort"``: no heuristic; the weighted effort picks the solution.

Relaxation options (chosen at build, since they change the QP's size):

* ``"none"``: every equality is hard; an infeasible problem raises :class:`NoSolutionFound`.
* ``"slack"``: the proportional rows become a penalty ``relaxation_weight/2 · ||P u||²``
  (a slack on each row, eliminated), so friction or actuator limits can win over the
  heuristic.
* ``"least_squares"``: every equality row (the caller's and the proportional ones) becomes a
  penalty ``relaxation_weight/2 · ||A u - b||²``; only the inequalities stay hard.

Rows are normalised to unit norm before the solve, so ``relaxation_weight`` and the solver
tolerance act on distances in ``u``-space, whatever the units of the caller's rows.

Solve path: the equality-constrained optimum (one KKT solve) is computed first; if it satisfies
every inequality it is the QP's optimum (convexity), and it is returned as is
(``solver="kkt"``). Otherwise (relaxation ``"none"``, ``H = diag(W)``) active-set iterations
start from the previous tick's active set (or from none): each iterate is one range-space
KKT solve (Cholesky of ``A_a W⁻¹ A_aᵀ``) with the working rows at their bound; a multiplier
of the wrong sign drops its row, else the most violated row joins; a feasible iterate with
multipliers of the right sign satisfies the KKT conditions, so it is the optimum
(``solver="active-set"``; at most 12 changes). When that does not certify a point,
proxsuite's dense solver runs, warm-started from its previous result, and its solution is
*polished*: the KKT system with the active inequality rows as equalities is solved again,
and the polished point is kept if it is feasible with multipliers of the right sign
(``solver="proxsuite+polish"``); its active set seeds the next tick. ``fast_path=False``
always runs proxsuite. Known proxsuite 0.8 quirks handled here (PINOCCHIO_NOTES §4):
``l > u`` is rejected before the solve, ``max_iter``/``max_iter_in`` are bounded, infeasible
inequalities (which the solver does not flag) are detected from the returned point's
violation, box constraints are rows of ``C`` (the warm start with box constraints is broken).

References:
    [Millard2011] Millard, Kubica & McPhee, Procedia IUTAM 2 (2011) 142-157.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.linalg import get_lapack_funcs

from .. import _ccompile
from .._validate import require_choice, require_int, require_positive
from ..errors import ConfigurationError, NoSolutionFound, ParameterError

SHARING_OPTIONS = ("proportional", "min_effort")
RELAXATION_OPTIONS = ("none", "slack", "least_squares")

_GESV, _GETRS, _POTRF, _POTRS, _POSV = get_lapack_funcs(
    ("gesv", "getrs", "potrf", "potrs", "posv"), (np.zeros((2, 2)),)
)
#: Below this weight [N] (both weights of a pair) the proportional row is dropped (0 = 0).
_W_MIN = 1e-9
#: An inequality row within this distance of its bound (normalised rows) is reported active.
_ACTIVE_TOL = 1e-7


def _solve_refined(K: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """``K x = rhs`` by LU with one step of iterative refinement (KKT systems with a large
    penalty weight are ill-conditioned); ``None`` if ``K`` is singular."""
    lu, piv, x, info = _GESV(K, rhs)
    if info != 0:
        return None
    dx, info = _GETRS(lu, piv, rhs - K @ x)
    return x + dx if info == 0 else x


def _independent_rows(A: np.ndarray, C: np.ndarray, order: np.ndarray) -> list[int]:
    """Greedy: the rows ``C[k]`` (``k`` in ``order``) linearly independent of ``A``'s rows and
    of the rows kept before them (one Gram-Schmidt pass with reorthogonalisation; replaces a
    rank test per candidate). Tolerance 1e-9 on unit-norm rows."""
    n = C.shape[1]
    if A.shape[0]:
        Q, R = np.linalg.qr(A.T)  # A's rows are independent (else the KKT path fails first)
        basis = [Q[:, i] for i in range(Q.shape[1]) if abs(R[i, i]) > 1e-12]
    else:
        basis = []
    keep: list[int] = []
    for k in order.tolist():
        if len(basis) >= n:
            break
        r = C[k].copy()
        nrm0 = math.sqrt(float(r @ r))
        if nrm0 == 0.0:
            continue
        if basis:
            Qb = np.array(basis).T
            r -= Qb @ (Qb.T @ r)
            r -= Qb @ (Qb.T @ r)  # second pass: Gram-Schmidt loses orthogonality otherwise
        nrm = math.sqrt(float(r @ r))
        if nrm > 1e-9 * nrm0:
            basis.append(r / nrm)
            keep.append(int(k))
    return keep


#: Working-set changes allowed to the active-set iterations before proxsuite takes over.
_MAX_SWAPS = 12


def _absmax(v: np.ndarray) -> float:
    """``max |v|`` of a short vector (python-level: cheaper than two numpy reductions)."""
    return max(map(abs, v.tolist()), default=0.0)


# ---------------------------------------------------------------------- compiled kernel
#: C source of the hot path (relaxation ``"none"``): the same active-set iterations and checks
#: as :meth:`TorqueSharingQP._warm_solve`, :meth:`TorqueSharingQP._range_space` and
#: :meth:`TorqueSharingQP._result_warm`, with the row normalisation of
#: :meth:`TorqueSharingQP._assemble_hard`, in one call. It exists because those numpy steps
#: cost 150-300 us per solve at the sizes used here against < 15 us in C (docs/torque_sharing.md,
#: "Speed"); the Python path stays, and is used when no compiler is found, with
#: ``SLIPCTL_NO_CKERNEL=1``, or with ``qp.use_kernel = False``.
_KERNEL_SOURCE = r"""
#include <math.h>
#include <stdint.h>
#include <string.h>

/* Torque-sharing QP, relaxation "none", H = diag(W), g = 0: the active-set iterations of
   TorqueSharingQP._warm_solve / _range_space and the checks of _result_warm, in one call.

   ctx (uint64 addresses): 0 itab (int32), 1 dtab (double), 2 A (m x n), 3 b (m),
   4 S (2 nc x n), 5 P (n_share x n, sharing rows), 6 mu (nc), 7 lo (n_in, caller units),
   8 hi (n_in), 9 W (n), 10 W^-1 (n), 11 work (int32, n_in), 12 side (uint8, n_in),
   13 x (n, out), 14 out (4 doubles: eq residual, share residual, max violation, objective),
   15 active (uint8, n_in, out), 16 scratch (doubles), 17 bounded indices (int32).
   itab: 0 n, 1 m, 2 n_share, 3 nc, 4 friction, 5 n_bound, 6 n_work (in/out),
         7 max swaps, 8 swaps done (out).
   dtab: 0 feasibility tol, 1 active tol, 2 min normal force (unused: in lo).
   Returns 0: certified optimum; 1: not certified (dependent rows, cycle, swaps exhausted,
   non-finite numbers): the caller's Python path decides. */

#define PTR(T, k) ((T *)(uintptr_t)ctx[k])

static int chol(double *G, int r)
{ /* lower Cholesky in place (row-major r x r); j + 1 if row j depends on the rows before it
     (pivot <= 1e-12 of its diagonal entry, or not a number), 0 otherwise */
    for (int j = 0; j < r; j++) {
        double d0 = G[j * r + j], s = d0;
        for (int k = 0; k < j; k++) s -= G[j * r + k] * G[j * r + k];
        if (!(s > 1e-12 * d0)) return j + 1;
        double d = sqrt(s);
        G[j * r + j] = d;
        for (int i = j + 1; i < r; i++) {
            double t = G[i * r + j];
            for (int k = 0; k < j; k++) t -= G[i * r + k] * G[j * r + k];
            G[i * r + j] = t / d;
        }
    }
    return 0;
}

static void chol_solve(const double *L, int r, double *y)
{
    for (int i = 0; i < r; i++) {
        double t = y[i];
        for (int k = 0; k < i; k++) t -= L[i * r + k] * y[k];
        y[i] = t / L[i * r + i];
    }
    for (int i = r - 1; i >= 0; i--) {
        double t = y[i];
        for (int k = i + 1; k < r; k++) t -= L[k * r + i] * y[k];
        y[i] = t / L[i * r + i];
    }
}

int ts_solve(const uint64_t *ctx)
{
    int32_t *it = PTR(int32_t, 0);
    const double *dt = PTR(const double, 1);
    const double *A = PTR(const double, 2), *b = PTR(const double, 3);
    const double *S = PTR(const double, 4), *P = PTR(const double, 5);
    const double *mu = PTR(const double, 6), *lo = PTR(const double, 7);
    const double *hi = PTR(const double, 8), *W = PTR(const double, 9);
    const double *Wi = PTR(const double, 10);
    int32_t *work = PTR(int32_t, 11);
    uint8_t *side = PTR(uint8_t, 12);
    double *x = PTR(double, 13), *out = PTR(double, 14);
    uint8_t *active = PTR(uint8_t, 15);
    double *sc = PTR(double, 16);
    const int32_t *bidx = PTR(const int32_t, 17);
    const int n = it[0], m = it[1], nsh = it[2], nc = it[3], fr = it[4], nb = it[5];
    const int max_swaps = it[7];
    const int ne = m + nsh, ncr = nc * (fr ? 3 : 1), nin = ncr + nb, rmax = ne + nin;
    const double tol = dt[0], atol = dt[1];
    int nw = it[6];
    it[8] = 0;

    double *Ah = sc;                 /* ne x n  */
    double *bh = Ah + ne * n;        /* ne      */
    double *Cn = bh + ne;            /* nin x n */
    double *lon = Cn + nin * n, *hin = lon + nin, *cn = hin + nin;
    double *Aa = cn + nin;           /* rmax x n */
    double *AW = Aa + rmax * n;      /* rmax x n */
    double *ba = AW + rmax * n;      /* rmax */
    double *G = ba + rmax;           /* rmax^2 */
    double *y = G + rmax * rmax, *dy = y + rmax;
    double *cu = dy + rmax, *viol = cu + nin, *yprev = viol + nin;
    int last = -1; /* row added at the previous iteration */
    for (int r = 0; r < nin; r++) yprev[r] = 0.0;

    /* normalised rows (TorqueSharingQP._assemble_hard / _fill_contact_rows) */
    for (int i = 0; i < m; i++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += A[i * n + j] * A[i * n + j];
        s = sqrt(s);
        if (!(s >= 1e-300)) s = (s != s) ? s : 1e-300;
        for (int j = 0; j < n; j++) Ah[i * n + j] = A[i * n + j] / s;
        bh[i] = b[i] / s;
    }
    for (int i = 0; i < nsh; i++) {
        memcpy(Ah + (m + i) * n, P + i * n, sizeof(double) * n);
        bh[m + i] = 0.0;
    }
    for (int c = 0; c < nc; c++) {
        const double *sx = S + (2 * c) * n, *sy = S + (2 * c + 1) * n;
        for (int j = 0; j < n; j++) {
            Cn[c * n + j] = sy[j];
            if (fr) {
                double t = mu[c] * sy[j];
                Cn[(nc + c) * n + j] = sx[j] - t;
                Cn[(2 * nc + c) * n + j] = sx[j] + t;
            }
        }
    }
    for (int r = 0; r < ncr; r++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += Cn[r * n + j] * Cn[r * n + j];
        s = sqrt(s);
        if (!(s >= 1e-300)) s = (s != s) ? s : 1e-300;
        cn[r] = s;
        for (int j = 0; j < n; j++) Cn[r * n + j] /= s;
    }
    for (int r = 0; r < nb; r++) {
        double *row = Cn + (ncr + r) * n;
        for (int j = 0; j < n; j++) row[j] = 0.0;
        row[bidx[r]] = 1.0;
        cn[ncr + r] = 1.0;
    }
    for (int r = 0; r < nin; r++) {
        lon[r] = lo[r] / cn[r];
        hin[r] = hi[r] / cn[r];
    }

    for (int iter = 0; iter < max_swaps; iter++) {
        const int rows = ne + nw;
        /* range-space KKT point with the working rows at their bound */
        memcpy(Aa, Ah, sizeof(double) * ne * n);
        memcpy(ba, bh, sizeof(double) * ne);
        for (int t = 0; t < nw; t++) {
            int r = work[t];
            memcpy(Aa + (ne + t) * n, Cn + r * n, sizeof(double) * n);
            ba[ne + t] = side[r] ? lon[r] : hin[r];
        }
        double ymax = 0.0;
        if (rows == 0) {
            for (int j = 0; j < n; j++) x[j] = 0.0;
        } else {
            for (int r = 0; r < rows; r++)
                for (int j = 0; j < n; j++) AW[r * n + j] = Aa[r * n + j] * Wi[j];
            for (int r = 0; r < rows; r++)
                for (int s = 0; s <= r; s++) {
                    double t = 0.0;
                    for (int j = 0; j < n; j++) t += AW[r * n + j] * Aa[s * n + j];
                    G[r * rows + s] = t;
                    G[s * rows + r] = t;
                }
            int dep = chol(G, rows);
            if (dep) {
                /* A working row of C that depends on the rows before it (a degenerate vertex,
                   e.g. two friction rows of a symmetric stance) leaves the set: its bound
                   still holds if the point stays feasible (checked below), with multiplier 0. */
                if (dep - 1 < ne) return 1;
                int t0 = dep - 1 - ne;
                if (last >= 0) {
                    /* the row added last made the set dependent: it replaces the working row
                       with the smallest multiplier at the previous iterate */
                    t0 = -1;
                    for (int t = 0; t < nw; t++)
                        if (work[t] != last && (t0 < 0 || yprev[work[t]] < yprev[work[t0]]))
                            t0 = t;
                    if (t0 < 0) return 1;
                }
                for (int t = t0; t < nw - 1; t++) work[t] = work[t + 1];
                nw--;
                it[8]++;
                last = -1;
                continue;
            }
            memcpy(y, ba, sizeof(double) * (size_t)rows);
            chol_solve(G, rows, y);
            for (int pass = 0; pass < 2; pass++) {
                for (int j = 0; j < n; j++) {
                    double t = 0.0;
                    for (int r = 0; r < rows; r++) t += y[r] * AW[r * n + j];
                    x[j] = t;
                }
                if (pass) break;
                for (int r = 0; r < rows; r++) { /* one step of iterative refinement */
                    double t = ba[r];
                    for (int j = 0; j < n; j++) t -= Aa[r * n + j] * x[j];
                    dy[r] = t;
                }
                chol_solve(G, rows, dy);
                for (int r = 0; r < rows; r++) y[r] += dy[r];
            }
            for (int r = 0; r < rows; r++) {
                double a = fabs(y[r]);
                if (!(a <= ymax)) ymax = a;
            }
            if (!isfinite(ymax)) return 1;
            for (int t = 0; t < nw; t++) yprev[work[t]] = fabs(y[ne + t]);
        }
        double worst = 1e-9 * (ymax > 1.0 ? ymax : 1.0);
        int drop = -1;
        for (int t = 0; t < nw; t++) { /* lambda = -y: an active lower row needs lambda <= 0 */
            double yk = y[ne + t], bad = side[work[t]] ? -yk : yk;
            if (bad > worst) { worst = bad; drop = t; }
        }
        if (drop >= 0) {
            for (int t = drop; t < nw - 1; t++) work[t] = work[t + 1];
            nw--;
            it[8]++;
            last = -1;
            continue;
        }
        int rv = -1;
        double vbest = 0.0;
        for (int r = 0; r < nin; r++) {
            double t = 0.0;
            for (int j = 0; j < n; j++) t += Cn[r * n + j] * x[j];
            cu[r] = t;
            double vl = lon[r] - t, vh = t - hin[r];
            double v = vl > vh ? vl : vh;
            if (v != v) return 1;
            viol[r] = v;
            if (rv < 0 || v > vbest) { rv = r; vbest = v; }
        }
        if (rv >= 0 && vbest > tol) {
            for (int t = 0; t < nw; t++)
                if (work[t] == rv) return 1; /* violated although held at its bound */
            int t = nw;
            while (t > 0 && work[t - 1] > rv) { work[t] = work[t - 1]; t--; }
            work[t] = rv;
            nw++;
            side[rv] = (lon[rv] - cu[rv]) >= (cu[rv] - hin[rv]);
            it[8]++;
            last = rv;
            continue;
        }
        double eq = 0.0;
        for (int i = 0; i < ne; i++) {
            double t = -bh[i];
            for (int j = 0; j < n; j++) t += Ah[i * n + j] * x[j];
            t = fabs(t);
            if (!(t <= eq)) eq = t;
        }
        if (!(eq <= tol)) return 1;
        it[6] = nw;
        /* result in the caller's units (TorqueSharingQP._result_warm) */
        double er = 0.0;
        for (int i = 0; i < m; i++) {
            double t = 0.0;
            for (int j = 0; j < n; j++) t += A[i * n + j] * x[j];
            t = fabs(t - b[i]);
            if (!(t <= er)) er = t;
        }
        double sr = 0.0;
        for (int i = 0; i < nsh; i++) {
            double t = 0.0;
            for (int j = 0; j < n; j++) t += P[i * n + j] * x[j];
            t = fabs(t);
            if (t > sr) sr = t;
        }
        double vmax = -INFINITY;
        for (int r = 0; r < nin; r++) {
            double v = viol[r] * cn[r];
            int k = r < ncr ? r % nc : r;
            double s = 1.0 + fabs(cu[k] * cn[k]);
            active[r] = v > -atol * s;
            if (v > vmax) vmax = v;
        }
        double obj = 0.0;
        for (int j = 0; j < n; j++) obj += W[j] * x[j] * x[j];
        out[0] = er;
        out[1] = sr;
        out[2] = vmax;
        out[3] = 0.5 * obj;
        if (!(isfinite(er) && isfinite(obj))) return 1;
        return 0;
    }
    return 1;
}
"""

_KERNEL: list = []  # [ctypes function or None], loaded once


def _kernel_cache_dir(source: str = _KERNEL_SOURCE, name: str = "qp-kernel") -> Path:
    """The folder of a kernel's build (:func:`slipctl._ccompile.library_path`)."""
    return _ccompile.library_path(source, name, "lib.so").parent


def _load_kernel():
    """The compiled ``ts_solve`` (ctypes), compiled with the system ``cc`` on first use into a
    cache folder keyed by the source's hash; ``None`` without a compiler or with
    ``SLIPCTL_NO_CKERNEL=1``."""
    if not _KERNEL:
        _KERNEL.append(load_c_function(_KERNEL_SOURCE, "qp-kernel", "ts_solve"))
    return _KERNEL[0]


def load_c_function(source: str, name: str, symbol: str):
    """``int symbol(const uint64_t *ctx)`` from C ``source`` (ctypes), compiled on first use by
    :func:`slipctl._ccompile.load_library` (IEEE order, no fast-math); ``None`` without a
    compiler, if compiling fails, or with ``SLIPCTL_NO_CKERNEL`` set."""
    dll = _ccompile.load_library(source, name, f"lib{symbol}.so")
    if dll is None:
        return None
    fn = getattr(dll, symbol)
    fn.argtypes = (ctypes.c_void_p,)
    fn.restype = ctypes.c_int
    return fn


class _KernelState:
    """Buffers of one QP's compiled solve (their addresses are in ``ctx``)."""

    def __init__(self, qp: TorqueSharingQP, fn):
        n, m, nc, nin = qp.n, qp.n_eq_user, qp.n_contacts, qp.n_in
        nsh = len(qp.pairs)
        ne, rmax = m + nsh, m + nsh + nin
        self.fn = fn
        self.A = np.zeros((max(m, 1), n))
        self.b = np.zeros(max(m, 1))
        self.S = np.zeros((max(2 * nc, 1), n))
        self.mu = np.ones(max(nc, 1))
        self.W = np.ones(n)
        self.Wi = np.ones(n)
        self.work = np.zeros(max(nin, 1), dtype=np.int32)
        self.side = np.zeros(max(nin, 1), dtype=np.uint8)
        self.x = np.zeros(n)
        self.out = np.zeros(4)
        self.active = np.zeros(max(nin, 1), dtype=np.uint8)
        size = ne * n + ne + nin * n + 3 * nin + 2 * rmax * n + 3 * rmax + rmax * rmax + 3 * nin
        self.scratch = np.zeros(size + 1)
        self.bidx = np.array(list(qp.bounded) or [0], dtype=np.int32)
        self.itab = np.array(
            [n, m, nsh, nc, int(qp.friction), len(qp.bounded), 0, _MAX_SWAPS, 0], dtype=np.int32
        )
        self.dtab = np.array([qp.feasibility_tol, _ACTIVE_TOL, 0.0])
        self.P = qp._P if nsh else np.zeros((1, n))
        self.lo, self.hi = qp._lo, qp._hi  # updated in place by set_limits & co.
        arrays = (
            self.itab,
            self.dtab,
            self.A,
            self.b,
            self.S,
            self.P,
            self.mu,
            self.lo,
            self.hi,
            self.W,
            self.Wi,
            self.work,
            self.side,
            self.x,
            self.out,
            self.active,
            self.scratch,
            self.bidx,
        )
        self.keep = arrays  # the ctx holds raw addresses: keep the arrays alive
        self.ctx = np.array([a.ctypes.data for a in arrays], dtype=np.uint64)
        self.ctx_addr = int(self.ctx.ctypes.data)
        self.version: tuple | None = None  # (W, mu) versions copied in
        self.warm: object = None  # the qp._warm_set the work/side buffers hold
        self.labels: dict[bytes, tuple[str, ...]] = {}
        self.S_src: object = None  # the contact map last copied into S
        self.warm_key: tuple | None = None  # bytes of the working set behind warm_built
        self.warm_built: object = None  # the qp._warm_set tuple last built from the kernel


_PROXQP: list = []  # proxsuite's proxqp module, imported at the first proxsuite solve


def _load_proxqp():
    from .._proxsuite import proxqp

    _PROXQP.append(proxqp())
    return _PROXQP[0]


class TorqueSharingProblem(NamedTuple):
    """The QP as handed to the solver (normalised rows), for inspection and error reports.

    ``min 1/2 u^T H u + g^T u  s.t.  A u = b,  l <= C u <= u``.

    Attributes:
        H: Hessian (n, n).
        g: Linear term (n,).
        A: Hard equality rows (n_eq, n), unit-norm rows.
        b: Equality right-hand side (n_eq,).
        C: Inequality rows (n_in, n), unit-norm rows.
        l: Lower bounds of ``C u`` (n_in,), ``-inf`` allowed.
        u: Upper bounds of ``C u`` (n_in,), ``+inf`` allowed.
        eq_labels: Name of each equality row (``"eq[0]"``, ``"share[0]"``, ...).
        in_labels: Name of each inequality row (``"unilateral[c]"``, ``"friction-[c]"``
            (``f_x - mu f_y <= 0``), ``"friction+[c]"`` (``f_x + mu f_y >= 0``), ``"bound[k]"``).
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    eq_labels: tuple[str, ...]
    in_labels: tuple[str, ...]


class TorqueSharingResult(NamedTuple):
    """One torque-sharing solution.

    Attributes:
        u: The unknowns, in the caller's units ([N·m] torques, [N] forces) (n,).
        status: ``"solved"`` (KKT path) or the proxsuite status name (``"PROXQP_SOLVED"``...).
        solver: ``"kkt"`` (the equality-constrained optimum was feasible), ``"proxsuite"`` or
            ``"proxsuite+polish"``.
        iterations: proxsuite iterations (0 on the KKT path).
        active_set: Labels of the inequality rows at their bound (see
            :attr:`TorqueSharingProblem.in_labels`).
        eq_residual: ``max |A_eq u - b_eq|`` over the caller's equality rows, caller's units.
        share_residual: ``max |w_j u_i - w_i u_j| / max(w_i, w_j)`` over the proportional rows
            (units of ``u``); 0 for ``min_effort``.
        ineq_violation: Largest violation of an inequality row in the caller's units ([N] for
            contact rows, units of ``u`` for bounds); ``<= 0`` when feasible (``-inf``: none).
        objective: ``1/2 sum W_k u_k^2`` plus any relaxation penalty.
    """

    u: np.ndarray
    status: str
    solver: str
    iterations: int
    active_set: tuple[str, ...]
    eq_residual: float
    share_residual: float
    ineq_violation: float
    objective: float


def _index_list(name: str, values: Sequence[int] | None, n: int) -> tuple[int, ...]:
    if values is None:
        return ()
    out = [require_int(name, v, 0, n - 1) for v in values]
    if len(set(out)) != len(out):
        raise ParameterError(name, list(values), "distinct indices")
    return tuple(out)


def _weights(name: str, value, n: int) -> np.ndarray:
    W = np.asarray(value, dtype=float)
    if W.shape != (n,) or not np.all(np.isfinite(W)) or np.any(W <= 0):
        raise ParameterError(name, np.asarray(value).tolist(), f"({n},) finite values > 0")
    return W.copy()


class TorqueSharingQP:
    """A torque-sharing QP built once and re-solved every control tick.

    Build it with :func:`build_torque_sharing` (the structure: sizes, sharing pairs, which
    inequalities exist); store slowly-changing numbers with :meth:`set_friction`,
    :meth:`set_limits`, :meth:`set_effort_weights`; call :meth:`solve` with the numbers of
    the tick. The proxsuite object is created at the first solve that needs it and reused
    (warm start from the previous accepted result).
    """

    def __init__(
        self,
        n_unknowns: int,
        n_equalities: int,
        sharing: str,
        sharing_pairs: tuple[tuple[int, int], ...],
        n_contacts: int,
        friction: bool,
        bounded: tuple[int, ...],
        effort_weights: np.ndarray,
        relaxation: str,
        relaxation_weight: float,
        eps_abs: float,
        max_iter: int,
        fast_path: bool,
        feasibility_tol: float,
    ):
        n, m, nc = n_unknowns, n_equalities, n_contacts
        self.n = n
        self.n_eq_user = m
        self.sharing = sharing
        self.pairs = sharing_pairs if sharing == "proportional" else ()
        self.n_contacts = nc
        self.friction = friction
        self.bounded = bounded
        self.relaxation = relaxation
        self.relaxation_weight = relaxation_weight
        self.eps_abs = eps_abs
        self.max_iter = max_iter
        self.fast_path = fast_path
        self.feasibility_tol = feasibility_tol

        n_share = len(self.pairs)
        self._hard_user = relaxation != "least_squares"
        self._hard_share = relaxation == "none"
        self.n_eq = (m if self._hard_user else 0) + (n_share if self._hard_share else 0)
        eq_labels = [f"eq[{k}]" for k in range(m)] if self._hard_user else []
        eq_labels += [f"share[{k}]" for k in range(n_share)] if self._hard_share else []
        in_labels = [f"unilateral[{c}]" for c in range(nc)]
        if friction:
            in_labels += [f"friction-[{c}]" for c in range(nc)]
            in_labels += [f"friction+[{c}]" for c in range(nc)]
        in_labels += [f"bound[{k}]" for k in bounded]
        self.eq_labels = tuple(eq_labels)
        self.in_labels = tuple(in_labels)
        self.n_in = len(in_labels)
        self._n_contact_rows = nc * (3 if friction else 1)

        # Buffers, filled in place every tick.
        self._P = np.zeros((n_share, n))
        # Working rows of the active-set iterations: the hard equalities, then the rows of C
        # held at a bound. The equality rows are views into it, so the rows are written once
        # and never concatenated.
        self._Aa = np.zeros((self.n_eq + self.n_in, n))
        self._ba = np.zeros(self.n_eq + self.n_in)
        self._Ah = self._Aa[: self.n_eq]
        self._bh = self._ba[: self.n_eq]
        self._aa_key: tuple | None = None  # (working rows, sides, _c_version) in _Aa[n_eq:]
        self._c_version = 0  # bumped whenever C or its bounds change
        self._lohi_version = -1  # _c_version of _lo_n, _hi_n
        self._no_rows = np.zeros(0, dtype=int)
        self._no_sides = np.zeros(self.n_in, dtype=bool)
        # Row whose |value| sets the 'active' tolerance of each inequality row: a contact's
        # unilateral row (|f_y|) for its three rows, a bound row itself (|u_k|).
        scale_map = list(range(nc))
        if friction:
            scale_map += list(range(nc)) * 2
        scale_map += list(range(self._n_contact_rows, self.n_in))
        self._scale_map = np.array(scale_map, dtype=int)
        self._last_cu = self._last_viol = np.zeros(0)
        self._C = np.zeros((self.n_in, n))
        self._lo = np.full(self.n_in, -np.inf)
        self._hi = np.full(self.n_in, np.inf)
        self._cnorm = np.ones(self.n_in)
        self._lo_n = self._lo.copy()
        self._hi_n = self._hi.copy()
        ncr = self._n_contact_rows
        self._lo[:nc] = 0.0  # unilateral: f_y >= f_min (set_min_normal_force)
        if friction:
            self._hi[nc : 2 * nc] = 0.0  # f_x - mu f_y <= 0
            self._lo[2 * nc : 3 * nc] = 0.0  # f_x + mu f_y >= 0
        for r, k in enumerate(bounded):
            self._C[ncr + r, k] = 1.0
        self._bounded_idx = np.asarray(bounded, dtype=int)
        self._mu = np.ones((nc, 1))
        self._mu_list = [1.0] * nc
        self._bounds_list: list[tuple[int, float, float]] = []
        self._share_list: list[tuple[int, int, float, float]] = []
        self._share_prev = [None] * len(self.pairs)
        self._w_last: list | None = None  # weights (list form) of the current share rows
        self._min_normal_force = 0.0
        self._K = np.zeros((n + self.n_eq, n + self.n_eq))
        self._rhs = np.zeros(n + self.n_eq)
        self.set_effort_weights(effort_weights)
        self._qp = None  # proxsuite QP
        self._warm_ok = False
        # Active set of the last accepted solution (rows of C held at a bound, and which bound),
        # tried first on the next tick: one KKT solve when the active set does not change.
        self._warm_set: tuple[np.ndarray, np.ndarray] | None = None
        self._contact_key: tuple | None = None  # (read-only contact map, mu) of the C rows
        #: Use the compiled kernel for relaxation "none" when it can be loaded (see
        #: :data:`_KERNEL_SOURCE`); set False to force the numpy path.
        self.use_kernel = True
        self._kern: _KernelState | None = None

    def __getstate__(self) -> dict:
        """Copies and pickles leave the compiled kernel's buffers behind (their addresses
        are raw pointers into this object); the copy builds its own at its first solve."""
        state = self.__dict__.copy()
        state["_kern"] = None
        return state

    # ------------------------------------------------------------------ slow-changing data
    def set_effort_weights(self, effort_weights) -> None:
        """Store the effort weights ``W > 0`` of ``1/2 sum W_k u_k^2`` [1/unit²] (copied)."""
        self._W = _weights("effort_weights", effort_weights, self.n)
        self._wmu_version = getattr(self, "_wmu_version", 0) + 1
        self._W_list = self._W.tolist()
        self._W_inv = 1.0 / self._W
        self._H0 = np.diag(self._W)
        self._K[: self.n, : self.n] = self._H0  # KKT matrix of the hot path (rhs[:n] = 0)

    def set_friction(self, mu) -> None:
        """Store the friction coefficient(s) ``mu > 0`` [-] (scalar or one per contact)."""
        if self.n_contacts == 0:
            return
        mus = np.broadcast_to(np.asarray(mu, dtype=float), (self.n_contacts,))
        if not (np.all(np.isfinite(mus)) and np.all(mus > 0)):
            raise ParameterError(
                "mu", np.asarray(mu).tolist(), "> 0 and finite (friction coefficient)"
            )
        self._mu = mus.reshape(-1, 1).copy()
        self._wmu_version += 1
        self._mu_list = self._mu.ravel().tolist()

    def set_min_normal_force(self, min_normal_force: float) -> None:
        """Store the lower bound of each contact's ``f_y`` [N] (0: unilateral contact)."""
        f = float(min_normal_force)
        if not math.isfinite(f):
            raise ParameterError("min_normal_force", min_normal_force, "a finite force [N]")
        self._min_normal_force = f
        self._lo[: self.n_contacts] = f
        self._c_version += 1

    def set_limits(self, lower=None, upper=None) -> None:
        """Store actuator limits (n,) in units of ``u``; only the ``bounded`` indices are used.

        Raises:
            ParameterError: NaN, wrong shape, or ``lower > upper`` on a bounded index.
        """
        n = self.n
        lo_b = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=float)
        hi_b = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float)
        for name, arr in (("lower", lo_b), ("upper", hi_b)):
            if arr.shape != (n,) or np.any(np.isnan(arr)):
                raise ParameterError(
                    name, f"<array of shape {arr.shape}>", f"({n},) values, no NaN"
                )
        idx = self._bounded_idx
        bad = lo_b[idx] > hi_b[idx]
        if np.any(bad):
            k = int(idx[np.argmax(bad)])
            raise ParameterError(f"lower[{k}]", float(lo_b[k]), f"<= upper[{k}] = {hi_b[k]:g}")
        ncr = self._n_contact_rows
        self._lo[ncr:] = lo_b[idx]
        self._c_version += 1
        self._hi[ncr:] = hi_b[idx]
        self._bounds_list = list(
            zip(self.bounded, lo_b[idx].tolist(), hi_b[idx].tolist(), strict=True)
        )

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        A_eq: np.ndarray,
        b_eq: np.ndarray,
        *,
        sharing_weights=None,
        contact_map: np.ndarray | None = None,
        mu=None,
        min_normal_force: float | None = None,
        lower: np.ndarray | None = None,
        upper: np.ndarray | None = None,
        effort_weights: np.ndarray | None = None,
    ) -> TorqueSharingResult:
        """Solve the QP with this tick's numbers.

        Args:
            A_eq: Task equality rows (n_equalities, n), caller's units.
            b_eq: Their right-hand side (n_equalities,).
            sharing_weights: (n_pairs, 2) finite weights ``(w_i, w_j)`` [N] of each sharing
                pair (eqn 31: the reference per-leg vertical forces, normally >= 0; a
                negative one is used as is). Rows are normalised by ``max(|w_i|, |w_j|)``;
                if both are below 1e-9 N the row is dropped (no sharing information).
                Required for ``"proportional"``; ignored for ``"min_effort"``.
            contact_map: (2 n_contacts, n) rows ``[f_x; f_y]`` of each contact force [N] as a
                linear function of ``u``. Required when ``n_contacts > 0``.
            mu: If given, :meth:`set_friction` first (friction coefficient ``> 0`` [-]).
            min_normal_force: If given, :meth:`set_min_normal_force` first [N].
            lower, upper: If given, :meth:`set_limits` first (units of ``u``).
            effort_weights: If given, :meth:`set_effort_weights` first.

        Returns:
            The :class:`TorqueSharingResult`.

        Raises:
            ParameterError: Malformed numbers (shape, NaN, ``mu <= 0``, ``lower > upper``).
            ConfigurationError: A required input is missing.
            NoSolutionFound: The constraints cannot all hold (``.problem`` is the
                :class:`TorqueSharingProblem`, ``.status`` the reason or solver status).
        """
        if mu is not None:
            self.set_friction(mu)
        if min_normal_force is not None:
            self.set_min_normal_force(min_normal_force)
        if lower is not None or upper is not None:
            self.set_limits(lower, upper)
        if effort_weights is not None:
            self.set_effort_weights(effort_weights)
        n, m, nc = self.n, self.n_eq_user, self.n_contacts
        A = np.asarray(A_eq, dtype=float)
        b = np.asarray(b_eq, dtype=float)
        if A.shape != (m, n):
            raise ParameterError(
                "A_eq", f"<array of shape {A.shape}>", f"a finite array of shape ({m}, {n})"
            )
        if b.shape != (m,):
            raise ParameterError(
                "b_eq", f"<array of shape {b.shape}>", f"a finite array of shape ({m},)"
            )
        if self.pairs:
            self._fill_share_rows(sharing_weights)
        S = None
        if nc:
            if contact_map is None:
                raise ConfigurationError(["contact_map"], f"required with n_contacts={nc}")
            S = np.asarray(contact_map, dtype=float)
            if S.shape != (2 * nc, n):
                raise ParameterError(
                    "contact_map",
                    f"<array of shape {S.shape}>",
                    f"a finite array of shape ({2 * nc}, {n}): rows [f_x, f_y] per contact",
                )
        if self.use_kernel and self.fast_path and self.relaxation == "none":
            out = self._kernel_solve(A, b, S)
            if out is not None:
                return out
        if self.fast_path and self.relaxation == "none" and self._warm_set is None:
            out = self._fast(A, b, S)
            if out is not None:
                return out
        # General path: normalised rows, KKT check (relaxed options), proxsuite.
        if self.fast_path and self.relaxation == "none" and self.n_in:
            # Active-set iterations (H = diag(W), g = 0) from the previous tick's active set,
            # or from none when the equality-constrained optimum broke an inequality: a KKT
            # point (feasible, multipliers of the right sign) is the optimum of the convex QP.
            # Inputs are checked for NaN/inf only off this path: a NaN reaches the result's
            # residuals, which are checked (:meth:`_result_warm`).
            self._assemble_hard(A, b, S)
            start = self._warm_set or (self._no_rows, self._no_sides)
            x = self._warm_solve(*start)
            if x is not None:
                return self._result_warm(x, A, b, S)
            self._check_inputs(A, b, S)
            H, g = self._H0, np.zeros(n)
            if self._warm_set is not None:
                self._warm_set = None
                out = self._fast(A, b, S)  # overwrites the equality buffers with raw rows
                if out is not None:
                    return out
                H, g = self._assemble(A, b, S)
            x = None
            solver, status, iters = "kkt", "solved", 0
        else:
            self._check_inputs(A, b, S)
            H, g = self._assemble(A, b, S)
            x = None
            solver, status, iters = "kkt", "solved", 0
            if self.fast_path and self._warm_set is not None:
                # Previous tick's active set, checked by one KKT solve (relaxed options).
                x = self._polish_with(self._problem(H, g), *self._warm_set)
                if x is not None:
                    return self._result(x, "solved", "active-set", 0, A, b, S, H, g)
                self._warm_set = None
        pb = self._problem(H, g)
        if self.fast_path and self.relaxation != "none":
            x, _ = self._kkt(H, g, pb.A, pb.b)
            if x is not None:
                viol = self._violation(x)
                if viol.size and max(viol.tolist()) > self.feasibility_tol:
                    x = None
        if x is None:
            x, status, iters, solver = self._proxsuite(pb)
        return self._result(x, status, solver, iters, A, b, S, H, g)

    def solve_prepared(
        self, sharing_weights=None, contact_map: np.ndarray | None = None
    ) -> TorqueSharingResult | None:
        """:meth:`solve` for a caller that wrote this tick's ``A_eq``, ``b_eq`` straight into
        :meth:`kernel_rows` and passes the same read-only ``contact_map`` as at the previous
        solve (the double-stance tick): the compiled path only, without re-validating the
        arrays. Returns ``None`` when that path is not available, the contact map is another
        one, or no optimum was certified — then call :meth:`solve` with the same rows (nothing
        was consumed)."""
        k = self._kern
        if (
            k is None
            or not (self.use_kernel and self.fast_path and self.relaxation == "none")
            or (self.n_contacts and (contact_map is None or contact_map is not k.S_src))
        ):
            return None
        if self.pairs:
            self._fill_share_rows(sharing_weights)
        return self._kernel_solve(k.A, k.b, k.S_src)

    def kernel_rows(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(A_eq, b_eq)`` buffers the compiled solve reads, ``(n_equalities, n)`` and
        ``(n_equalities,)`` (``None`` before the first solve or without a compiler)."""
        k = self._kern
        if k is None or not self.n_eq_user:
            return None
        return k.A, k.b

    def _kernel_solve(self, A, b, S) -> TorqueSharingResult | None:
        """The compiled hot path (:data:`_KERNEL_SOURCE`); ``None`` when the kernel is not
        available or did not certify an optimum (the numpy path then decides, from the same
        state)."""
        k = self._kern
        if k is None:
            fn = _load_kernel()
            if fn is None:
                self.use_kernel = False
                return None
            k = self._kern = _KernelState(self, fn)
        if self.n_eq_user and A is not k.A:  # (a caller may have written the rows in place)
            k.A[...] = A
        if self.n_eq_user and b is not k.b:
            k.b[...] = b
        if self.n_contacts and (S is not k.S_src or S.flags.writeable):
            k.S[...] = S
            k.S_src = S  # a read-only map given again need not be copied again
        if k.version != self._wmu_version:
            k.W[...] = self._W
            k.Wi[...] = self._W_inv
            if self.n_contacts:
                k.mu[...] = self._mu[:, 0]
            k.version = self._wmu_version
        ws = self._warm_set
        if ws is not k.warm:
            if ws is None:
                k.itab[6] = 0
            else:
                idx, side = ws
                k.itab[6] = idx.size
                k.work[: idx.size] = idx
                k.side[: side.size] = side
            k.warm = ws
        if k.fn(k.ctx_addr) != 0:
            k.warm = k  # buffers changed by the failed call: reload them next time
            return None
        nw = int(k.itab[6])
        if ws is None and nw == 0 and k.itab[8] == 0:
            solver = "kkt"  # the equality-constrained optimum was feasible
        else:
            solver = "active-set"
            # the working set as a tuple of arrays, rebuilt only when the kernel changed it
            wkey = (k.work[:nw].tobytes(), k.side[: self.n_in].tobytes())
            if self._warm_set is not k.warm_built or wkey != k.warm_key:
                self._warm_set = (k.work[:nw].astype(int), k.side[: self.n_in].astype(bool))
                k.warm_key, k.warm_built = wkey, self._warm_set
            k.warm = self._warm_set
        key = k.active.tobytes()
        active = k.labels.get(key)
        if active is None:
            mask = k.active[: self.n_in].tolist()
            active = tuple(lab for lab, a in zip(self.in_labels, mask, strict=True) if a)
            k.labels[key] = active
        eq_res, share_res, vmax, objective = k.out.tolist()
        return TorqueSharingResult(
            k.x.copy(), "solved", solver, 0, active, eq_res, share_res, vmax, objective
        )

    def _fast(self, A, b, S) -> TorqueSharingResult | None:
        """Hot path (relaxation "none"): raw rows, one LU; ``None`` if proxsuite is needed."""
        n, m = self.n, self.n_eq_user
        Ah, bh = self._Ah, self._bh
        Ah[:m] = A
        bh[:m] = b
        # the sharing rows Ah[m:] are written by _fill_share_rows; bh[m:] stays 0
        unique = self.n_eq == n
        if unique:
            lu, piv, x, info = _GESV(Ah, bh)
            if info != 0:
                return None
        else:
            K, rhs = self._K, self._rhs
            if self.n_eq:
                K[:n, n:] = Ah.T
                K[n:, :n] = Ah
                rhs[n:] = bh
            x = _solve_refined(K, rhs)
            if x is None:
                return None
            x = x[:n]
        r = Ah @ x
        r -= bh
        res = r.tolist()
        scale = 1.0 + max(map(abs, b.tolist()), default=0.0)
        err = max(map(abs, res), default=0.0)
        if not math.isfinite(err) or err > self.feasibility_tol * scale:
            return None  # singular / inconsistent / NaN input: the general path reports it
        if S is not None and not math.isfinite(float(S.sum())):
            self._check_inputs(A, b, S)  # raises: a non-finite contact map
        xl = x.tolist()
        viol, active, worst = self._check_caller_units(x, S, xl)
        if viol > self.feasibility_tol * (1.0 + abs(viol)):
            if unique:
                self._check_inputs(A, b, S)
                raise NoSolutionFound(
                    f"the equality rows fix u uniquely and it violates {worst}",
                    problem=self._problem(*self._assemble(A, b, S)),
                    status="infeasible_inequalities",
                )
            return None
        eq_res = max(map(abs, res[:m]), default=0.0)
        return self._make_result(x, "solved", "kkt", 0, eq_res, active, viol, None, None, xl)

    def _check_caller_units(self, x: np.ndarray, S, xl=None) -> tuple[float, tuple[str, ...], str]:
        """Inequality violations in the caller's units: (max violation, active labels, worst).

        Plain-float loops: for a handful of rows they cost less than numpy calls.
        """
        nc = self.n_contacts
        v: list[float] = []
        scale: list[float] = []
        if nc:
            f = (S @ x).tolist()
            fmin = self._min_normal_force
            fy = f[1::2]
            scale = [1.0 + abs(y) for y in fy]
            v = [fmin - y for y in fy]
            if self.friction:
                fx = f[0::2]
                mf = [mu * y for mu, y in zip(self._mu_list, fy, strict=True)]
                v += [a - c for a, c in zip(fx, mf, strict=True)]
                v += [-a - c for a, c in zip(fx, mf, strict=True)]
                scale *= 3
        if self.bounded:
            if xl is None:
                xl = x.tolist()
            for k, lk, hk in self._bounds_list:
                xk = xl[k]
                v.append(lk - xk if lk - xk > xk - hk else xk - hk)
                scale.append(1.0 + abs(xk))
        if not v:
            return -math.inf, (), ""
        vmax = max(v)
        tol = -_ACTIVE_TOL
        active = tuple(
            [lab for lab, vr, sr in zip(self.in_labels, v, scale, strict=True) if vr > tol * sr]
        )
        if vmax <= 0.0:
            return vmax, active, ""
        return vmax, active, f"{self.in_labels[v.index(vmax)]} (by {vmax:.3g})"

    def _make_result(
        self, x, status, solver, iters, eq_res, active, viol, H, g, xl=None
    ) -> TorqueSharingResult:
        if xl is None:
            xl = x.tolist()
        share_res = 0.0
        for i, j, ci, cj in self._share_list:
            share_res = max(share_res, abs(ci * xl[i] + cj * xl[j]))
        if H is None or (H is self._H0 and not g.any()):
            objective = 0.5 * sum([w * xk * xk for w, xk in zip(self._W_list, xl, strict=True)])
        else:
            objective = 0.5 * float(x @ (H @ x)) + float(g @ x)
        return TorqueSharingResult(
            x, status, solver, iters, active, eq_res, share_res, viol, objective
        )

    def _assemble_hard(self, A, b, S) -> None:
        """:meth:`_assemble` for relaxation ``"none"``: normalised caller rows into the
        equality buffers (the sharing rows are there already, written by
        :meth:`_fill_share_rows`), contact rows and normalised bounds only when they changed."""
        m = self.n_eq_user
        if m:
            anorm = np.sqrt(np.einsum("ij,ij->i", A, A))
            np.maximum(anorm, 1e-300, out=anorm)
            np.divide(A, anorm[:, None], out=self._Ah[:m])
            np.divide(b, anorm, out=self._bh[:m])
        if self.n_contacts:
            ck = self._contact_key
            if S.flags.writeable or ck is None or ck[0] is not S or ck[1] != self._mu_list:
                self._fill_contact_rows(S)
                self._contact_key = (S, self._mu_list) if not S.flags.writeable else None
        if self._lohi_version != self._c_version:
            np.divide(self._lo, self._cnorm, out=self._lo_n)
            np.divide(self._hi, self._cnorm, out=self._hi_n)
            self._lohi_version = self._c_version

    def _result_warm(self, x, A, b, S) -> TorqueSharingResult:
        """Result of an active-set solution, from the row values :meth:`_warm_solve` computed
        for ``x`` (normalised rows times their norms = the caller's units)."""
        cn = self._cnorm
        viol = self._last_viol * cn
        vmax = float(viol.max())
        eq_res = float(np.abs(A @ x - b).max()) if A.shape[0] else 0.0
        if not (math.isfinite(vmax) and math.isfinite(eq_res)):
            self._check_inputs(A, b, S)
            raise NoSolutionFound(
                "non-finite solution",
                problem=self._problem(self._H0, np.zeros(self.n)),
                status="solved",
            )
        # A row is reported active within 1e-7 of its bound, relative to 1 + |f_y| of its
        # contact (contact rows) or 1 + |u_k| (bounds).
        scale = np.abs((self._last_cu * cn).take(self._scale_map))
        scale += 1.0
        scale *= -_ACTIVE_TOL
        labels = self.in_labels
        active = tuple(labels[r] for r in np.flatnonzero(viol > scale).tolist())
        xl = x.tolist()
        share_res = 0.0
        for i, j, ci, cj in self._share_list:
            share_res = max(share_res, abs(ci * xl[i] + cj * xl[j]))
        objective = 0.5 * float(x @ (self._W * x))
        return TorqueSharingResult(
            x, "solved", "active-set", 0, active, eq_res, share_res, vmax, objective
        )

    def _assemble(self, A, b, S) -> tuple[np.ndarray, np.ndarray]:
        """Normalised rows into the buffers; returns (H, g)."""
        n, m = self.n, self.n_eq_user
        if m:
            anorm = np.maximum(np.sqrt(np.einsum("ij,ij->i", A, A)), 1e-300)
            An, bn = A / anorm[:, None], b / anorm
        else:
            An, bn = A, b
        if self.n_contacts:
            ck = self._contact_key
            if S.flags.writeable or ck is None or ck[0] is not S or ck[1] != self._mu_list:
                self._fill_contact_rows(S)
                # A read-only contact map (e.g. a constant selection matrix) with unchanged
                # friction leaves the normalised contact rows as they are: not refilled.
                self._contact_key = (S, self._mu_list) if not S.flags.writeable else None
        np.divide(self._lo, self._cnorm, out=self._lo_n)
        np.divide(self._hi, self._cnorm, out=self._hi_n)
        H, g = self._H0, np.zeros(n)
        rho = self.relaxation_weight
        r = 0
        if self._hard_user:
            self._Ah[:m] = An
            self._bh[:m] = bn
            r = m
        else:
            H = H + rho * (An.T @ An)
            g = -rho * (An.T @ bn)
        if self.pairs:
            if self._hard_share:
                self._Ah[r:] = self._P
                self._bh[r:] = 0.0
            else:
                H = H + rho * (self._P.T @ self._P)
        return H, g

    # ------------------------------------------------------------------ assembly helpers
    def _fill_share_rows(self, sharing_weights) -> None:
        """Rows of eqn 31's linear form, normalised by ``max(w_i, w_j)`` [dimensionless]."""
        if sharing_weights is None:
            raise ConfigurationError(["sharing_weights"], "required for sharing='proportional'")
        if (
            type(sharing_weights) is list
            and sharing_weights
            and type(sharing_weights[0]) is list
            and sharing_weights == self._w_last
        ):
            return  # the weights of the last tick (validated then; NaN never compares equal)
        w = np.asarray(sharing_weights, dtype=float)
        if w.shape != (len(self.pairs), 2):
            raise ParameterError(
                "sharing_weights",
                f"<array of shape {w.shape}>",
                f"a finite array of shape ({len(self.pairs)}, 2) [N]",
            )
        P = self._P
        share = []
        for k, ((i, j), (wi, wj)) in enumerate(zip(self.pairs, w.tolist(), strict=True)):
            if not (math.isfinite(wi) and math.isfinite(wj)):
                raise ParameterError("sharing_weights", w.tolist(), "finite vertical forces [N]")
            # Negative weights (a leg pulling on the ground, e.g. in an integrator's trial
            # stage just past a lift-off) keep the linear form of eqn 31: the row stays smooth.
            scale = max(abs(wi), abs(wj))
            if scale <= _W_MIN:  # both unloaded: no sharing information, row left as 0 = 0
                ci = cj = 0.0
            else:
                ci, cj = wj / scale, -wi / scale
            if (i, j, ci, cj) != self._share_prev[k]:
                P[k, i], P[k, j] = ci, cj
                if self._hard_share:  # the hot path's rows (after the caller's m rows)
                    row = self._Ah[self.n_eq_user + k]
                    row[i], row[j] = ci, cj
            share.append((i, j, ci, cj))
        self._share_list = share
        self._share_prev = share
        self._w_last = w.tolist()

    def _fill_contact_rows(self, S: np.ndarray) -> None:
        """Normalised contact rows: unilateral, friction-, friction+ (block order)."""
        nc = self.n_contacts
        C = self._C
        Sx, Sy = S[0::2], S[1::2]
        C[:nc] = Sy
        ncr = self._n_contact_rows
        if self.friction:
            mSy = self._mu * Sy
            np.subtract(Sx, mSy, out=C[nc : 2 * nc])
            np.add(Sx, mSy, out=C[2 * nc : ncr])
        cn = np.sqrt(np.einsum("ij,ij->i", C[:ncr], C[:ncr]))
        np.maximum(cn, 1e-300, out=cn)
        self._cnorm[:ncr] = cn
        self._c_version += 1
        C[:ncr] /= cn[:, None]

    def _problem(self, H, g) -> TorqueSharingProblem:
        return TorqueSharingProblem(
            H,
            g,
            self._Ah.copy(),
            self._bh.copy(),
            self._C.copy(),
            self._lo_n.copy(),
            self._hi_n.copy(),
            self.eq_labels,
            self.in_labels,
        )

    def _check_inputs(self, A, b, S) -> None:
        """Finiteness checks, run off the hot path (before proxsuite or on a failure)."""
        checked_S = S is None or (
            not S.flags.writeable and self._contact_key is not None and S is self._contact_key[0]
        )
        total = float(A.sum()) + float(b.sum()) + (0.0 if checked_S else float(S.sum()))
        if math.isfinite(total):
            return  # NaN/inf propagate into the sum; a finite sum means finite inputs
        if not np.all(np.isfinite(A)):
            raise ParameterError("A_eq", "<array with NaN/inf>", "finite values")
        if not np.all(np.isfinite(b)):
            raise ParameterError("b_eq", "<array with NaN/inf>", "finite values")
        if S is not None and not np.all(np.isfinite(S)):
            raise ParameterError("contact_map", "<array with NaN/inf>", "finite values")

    def _violation(self, x: np.ndarray) -> np.ndarray:
        """Per inequality row: ``max(l - Cx, Cx - u)`` (normalised rows; <= 0 feasible)."""
        if not self.n_in:
            return np.zeros(0)
        cu = self._C @ x
        return np.maximum(self._lo_n - cu, cu - self._hi_n)

    def _worst_label(self, viol: np.ndarray) -> str:
        k = int(np.argmax(viol))
        return f"{self.in_labels[k]} violated by {viol[k] * self._cnorm[k]:.3g}"

    def _kkt(self, H, g, Ah, bh) -> tuple[np.ndarray | None, bool]:
        """Equality-constrained optimum; ``unique`` if the equalities alone fix ``u``."""
        n, m = self.n, Ah.shape[0]
        if m == n:
            lu, piv, x, info = _GESV(Ah, bh)
            if info == 0 and _absmax(Ah @ x - bh) <= self.feasibility_tol:
                return x, True
        K = np.zeros((n + m, n + m))
        K[:n, :n] = H
        K[:n, n:] = Ah.T
        K[n:, :n] = Ah
        rhs = np.concatenate([-g, bh])
        x = _solve_refined(K, rhs)
        if x is None:
            return None, False
        x = x[:n]
        if not math.isfinite(float(x.sum())):
            return None, False
        if m and _absmax(Ah @ x - bh) > self.feasibility_tol:
            return None, False  # near-singular (e.g. redundant rows): let proxsuite handle it
        return x, False

    # ------------------------------------------------------------------ proxsuite
    def _proxsuite(self, pb: TorqueSharingProblem) -> tuple[np.ndarray, str, int, str]:
        """Warm-started proxsuite solve; on failure one cold retry (fresh init, new
        preconditioner) before declaring the problem infeasible: a warm start from a very
        different previous tick can make proxsuite 0.8 report PRIMAL_INFEASIBLE wrongly."""
        warm = self._qp is not None and self._warm_ok
        out = self._proxsuite_attempt(pb, cold=not warm)
        if isinstance(out, NoSolutionFound) and warm:
            out = self._proxsuite_attempt(pb, cold=True)
        if isinstance(out, NoSolutionFound):
            self._warm_ok = False
            raise out
        self._warm_ok = True
        return out

    def _proxsuite_attempt(self, pb: TorqueSharingProblem, cold: bool):
        proxqp = _PROXQP[0] if _PROXQP else _load_proxqp()

        n_eq = pb.A.shape[0]
        A = pb.A if n_eq else None
        b = pb.b if n_eq else None
        C = pb.C if self.n_in else None
        lo = pb.l if self.n_in else None
        hi = pb.u if self.n_in else None
        if cold:
            qp = proxqp.dense.QP(self.n, n_eq, self.n_in, False)
            s = qp.settings
            s.eps_abs = self.eps_abs
            s.eps_rel = 0.0
            s.max_iter = self.max_iter
            s.max_iter_in = self.max_iter
            s.check_duality_gap = True
            s.eps_duality_gap_abs = self.eps_abs
            s.initial_guess = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
            qp.init(pb.H, pb.g, A, b, C, lo, hi)
            qp.solve()
            # Switch to the warm start only once a previous result exists: with
            # WARM_START_WITH_PREVIOUS_RESULT the very first solve segfaults (proxsuite 0.8.0).
            s.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._qp = qp
        else:
            self._qp.update(H=pb.H, g=pb.g, A=A, b=b, C=C, l=lo, u=hi, update_preconditioner=False)
            self._qp.solve()
        r = self._qp.results
        status = r.info.status.name
        x = np.array(r.x)
        if not np.all(np.isfinite(x)):
            return NoSolutionFound(
                "proxsuite returned a non-finite point", problem=pb, status=status, results=r
            )
        solver = "proxsuite"
        polished = self._polish(pb, x, np.array(r.z))
        if polished is not None:
            x, solver = polished, "proxsuite+polish"
        eq_res = _absmax(pb.A @ x - pb.b) if n_eq else 0.0
        viol = self._violation(x)
        if eq_res > self.feasibility_tol or (viol.size and viol.max() > self.feasibility_tol):
            what = f"equality residual {eq_res:.3g}"
            if self.n_in:
                what += f", {self._worst_label(viol)}"
            return NoSolutionFound(
                f"torque-sharing QP infeasible: {what}", problem=pb, status=status, results=r
            )
        if (
            status not in ("PROXQP_SOLVED", "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE")
            and solver == "proxsuite"
        ):
            return NoSolutionFound(
                "proxsuite did not converge", problem=pb, status=status, results=r
            )
        return x, status, int(r.info.iter), solver

    def _polish(self, pb: TorqueSharingProblem, x: np.ndarray, z: np.ndarray) -> np.ndarray | None:
        """Re-solve the KKT system with the active rows as equalities (exact active set)."""
        if self.n_in == 0:
            return None
        cu = pb.C @ x
        tol = max(1e-7, 100 * self.eps_abs)
        at_lo = (np.abs(cu - pb.l) <= tol) | (z < -1e-12)
        at_hi = (np.abs(cu - pb.u) <= tol) | (z > 1e-12)
        at_lo &= np.isfinite(pb.l)
        at_hi &= np.isfinite(pb.u) & ~at_lo
        act = np.flatnonzero(at_lo | at_hi)
        if not act.size:
            return None  # no active row: proxsuite's point is the equality-constrained optimum
        if pb.A.shape[0] + act.size <= self.n:
            xp = self._polish_with(pb, act, at_lo)
            if xp is not None:
                self._warm_set = (act, at_lo)
                return xp
        # Degenerate active set (more active rows than freedom, or dependent rows): keep a
        # linearly independent subset, strongest multipliers first.
        keep = _independent_rows(pb.A, pb.C, act[np.argsort(-np.abs(z[act]), kind="stable")])
        keep = np.array(sorted(keep), dtype=int)
        xp = self._polish_with(pb, keep, at_lo)
        if xp is not None:
            self._warm_set = (keep, at_lo)
        return xp

    def _warm_solve(self, act: np.ndarray, at_lo: np.ndarray) -> np.ndarray | None:
        """Active-set iterations from the working set ``act`` for ``H = diag(W)``, ``g = 0``
        (relaxation ``"none"``); ``None`` if not certified within ``_MAX_SWAPS`` changes.

        Each iterate is the range-space KKT solution with the rows ``act`` of C held at their
        bound (:meth:`_range_space`). A multiplier of the wrong sign drops its row, else the most
        violated inequality joins the set; a feasible iterate with multipliers of the right
        sign satisfies the KKT conditions of the convex QP, i.e. it is the optimum, and its
        set is kept for the next tick (``self._warm_set``). Anything else (dependent rows, a
        cycle, too many changes) returns ``None`` and proxsuite decides.
        """
        work = act.tolist()
        side = at_lo.copy()
        side_l = side.tolist()
        tol = self.feasibility_tol
        lo_n, hi_n = self._lo_n, self._hi_n
        idx = act
        last = None  # row added at the previous iteration
        yprev: dict[int, float] = {}  # |multiplier| of each working row at the last iterate
        ne = self.n_eq
        for _ in range(_MAX_SWAPS):
            sol = self._range_space(idx, side)
            if sol is None:
                return None
            if isinstance(sol, int):
                # Working row of C number sol depends on the rows before it (a degenerate
                # vertex): as in the compiled kernel, the row added last replaces the working
                # row with the smallest multiplier, else the dependent row leaves.
                if sol < ne:
                    return None
                out = work[sol - ne]
                if last is not None:
                    others = [r for r in work if r != last]
                    if not others:
                        return None
                    out = min(others, key=lambda r: yprev.get(r, 0.0))
                work.remove(out)
                idx = np.array(work, dtype=int)
                last = None
                continue
            x, ya, ytol = sol
            yprev = {r: abs(yk) for r, yk in zip(work, ya, strict=True)}
            worst, drop = ytol, None
            for r, yk in zip(work, ya, strict=True):
                bad = -yk if side_l[r] else yk  # λ = −y: an active lower row needs λ <= 0
                if bad > worst:
                    worst, drop = bad, r
            if drop is not None:
                work.remove(drop)
                idx = np.array(work, dtype=int)
                last = None
                continue
            cu = self._C @ x
            viol = np.maximum(lo_n - cu, cu - hi_n)
            r = int(viol.argmax())
            if viol[r] > tol:
                if r in work:
                    return None  # violated although held at its bound: numerical trouble
                work.append(r)
                work.sort()
                lo_side = bool(lo_n[r] - cu[r] >= cu[r] - hi_n[r])
                side[r] = lo_side
                side_l[r] = lo_side
                idx = np.array(work, dtype=int)
                last = r
                continue
            if ne and _absmax(self._Aa[:ne] @ x - self._ba[:ne]) > tol:
                return None
            self._warm_set = (idx, side)
            self._last_cu, self._last_viol = cu, viol
            return x
        return None

    def _range_space(self, act: np.ndarray, at_lo: np.ndarray):
        """KKT point with rows ``act`` of C at their bound (``at_lo``: lower bound), for
        ``H = diag(W)``, ``g = 0``, by the range-space method: ``(A_a W⁻¹ A_aᵀ) y = b_a``,
        ``u = W⁻¹ A_aᵀ y`` (Cholesky, one refinement step); the multipliers of
        ``H u + A_aᵀ λ = 0`` are ``λ = −y``. Returns ``(u, y of the C rows (list), sign
        tolerance)``; the index of the first dependent working row (an int) if the rows are
        dependent, ``None`` if the point is not finite.

        The working rows live in ``self._Aa`` (equalities first, written in place by
        :meth:`_assemble`); the rows of C are copied there only when the working set or C
        changed since the last call (one tick to the next, usually neither)."""
        ne, k = self.n_eq, act.size
        if not ne + k:
            return np.zeros(self.n), [], 1e-9
        key = (act.tobytes(), at_lo[act].tobytes(), self._c_version)
        if key != self._aa_key:
            if k:
                self._Aa[ne : ne + k] = self._C[act]
                self._ba[ne : ne + k] = np.where(at_lo[act], self._lo_n[act], self._hi_n[act])
            self._aa_key = key
        Aa, ba = self._Aa[: ne + k], self._ba[: ne + k]
        AW = Aa * self._W_inv
        c, y, info = _POSV(AW @ Aa.T, ba)
        if info != 0:
            return int(info) - 1 if info > 0 else None  # the first dependent row
        with np.errstate(invalid="ignore", over="ignore"):  # a near-singular set: checked below
            x = y @ AW
            dy, _ = _POTRS(c, ba - Aa @ x)
            y += dy
            x = y @ AW
        ymax = float(np.abs(y).max())
        if not math.isfinite(ymax):
            return None
        return x, y[ne:].tolist(), 1e-9 * max(1.0, ymax)

    def _polish_with(self, pb: TorqueSharingProblem, act: np.ndarray, at_lo: np.ndarray):
        """KKT solve with rows ``act`` of C held at their bound; None unless optimal."""
        n = self.n
        Aa = np.vstack([pb.A, pb.C[act]])
        ba = np.concatenate([pb.b, np.where(at_lo[act], pb.l[act], pb.u[act])])
        m = Aa.shape[0]
        K = np.zeros((n + m, n + m))
        K[:n, :n] = pb.H
        K[:n, n:] = Aa.T
        K[n:, :n] = Aa
        sol = _solve_refined(K, np.concatenate([-pb.g, ba]))
        if sol is None or not np.all(np.isfinite(sol)):
            return None
        xp, y = sol[:n], sol[n:]
        # Stationarity H x + g + A^T y = 0: an active row C u >= l needs y <= 0, an active
        # row C u <= u needs y >= 0, otherwise this is not the optimum's active set.
        ya = y[pb.A.shape[0] :]
        ytol = 1e-9 * max(1.0, float(np.abs(y).max()) if y.size else 1.0)
        if act.size and not np.all(np.where(at_lo[act], ya <= ytol, ya >= -ytol)):
            return None
        viol = self._violation(xp)
        if viol.size and viol.max() > self.feasibility_tol:
            return None
        if pb.A.shape[0] and _absmax(pb.A @ xp - pb.b) > self.feasibility_tol:
            return None
        return xp

    # ------------------------------------------------------------------ result
    def _result(self, x, status, solver, iters, A, b, S, H, g) -> TorqueSharingResult:
        if not math.isfinite(float(x.sum())):
            raise NoSolutionFound("non-finite solution", problem=self._problem(H, g), status=status)
        eq_res = _absmax(A @ x - b) if A.shape[0] else 0.0
        viol, active, _ = self._check_caller_units(x, S)
        res = self._make_result(x, status, solver, iters, eq_res, active, viol, H, g)
        if not self._hard_user and A.shape[0]:
            an = np.maximum(np.sqrt(np.einsum("ij,ij->i", A, A)), 1e-300)
            res = res._replace(
                objective=res.objective
                + 0.5 * self.relaxation_weight * float(np.sum((b / an) ** 2))
            )
        return res

    # ------------------------------------------------------------------ exact eqn 31
    def solve_self_consistent(
        self,
        A_eq: np.ndarray,
        b_eq: np.ndarray,
        *,
        normal_force_rows: np.ndarray,
        initial_weights: np.ndarray,
        max_iterations: int = 10,
        tol: float = 1e-9,
        **kwargs,
    ) -> tuple[TorqueSharingResult, int]:
        """Exact (bilinear) eqn 31: weights are the solution's own normal forces [N].

        ``tau_i / f_i(u) - tau_j / f_j(u) = 0`` with ``f(u) = N u`` is bilinear in ``u``.
        Solved by sequential QPs: solve with weights ``w``, set ``w = N u``, repeat until the
        weights change by less than ``tol`` [N] (relative to their size). Each iteration is a
        warm-started QP.

        Args:
            A_eq, b_eq: As in :meth:`solve`.
            normal_force_rows: (n_pairs, 2, n): rows giving ``(f_i, f_j)`` of each pair as
                linear functions of ``u`` [N].
            initial_weights: (n_pairs, 2) starting weights [N] (e.g. the reference SLIP's).
            max_iterations: Upper bound on QP solves.
            tol: Convergence tolerance on the weights, relative to ``max |w|`` [-].
            **kwargs: Passed to :meth:`solve` (contact_map, mu, bounds, ...).

        Returns:
            (result, iterations used).

        Raises:
            NoSolutionFound: Not converged in ``max_iterations`` (``status="not_converged"``),
                or a QP was infeasible.
        """
        if self.sharing != "proportional":
            raise ConfigurationError(
                ["sharing"], "solve_self_consistent needs sharing='proportional'"
            )
        N = np.asarray(normal_force_rows, dtype=float)
        if N.shape != (len(self.pairs), 2, self.n):
            raise ParameterError(
                "normal_force_rows",
                f"<array of shape {N.shape}>",
                f"shape ({len(self.pairs)}, 2, {self.n})",
            )
        w = np.asarray(initial_weights, dtype=float)
        max_iterations = require_int("max_iterations", max_iterations, 1)
        res = None
        for it in range(1, max_iterations + 1):
            res = self.solve(A_eq, b_eq, sharing_weights=w, **kwargs)
            w_new = np.einsum("pkn,n->pk", N, res.u)
            if np.max(np.abs(w_new - w)) <= tol * max(1.0, float(np.abs(w_new).max())):
                return res, it
            w = w_new
        raise NoSolutionFound(
            f"self-consistent sharing did not converge in {max_iterations} iterations",
            problem=None,
            status="not_converged",
            results=res,
        )


def build_torque_sharing(
    n_unknowns: int,
    n_equalities: int,
    *,
    sharing: str = "proportional",
    sharing_pairs: Sequence[tuple[int, int]] = ((0, 1),),
    n_contacts: int = 0,
    friction: bool = True,
    mu: float | Sequence[float] = 1.0,
    min_normal_force: float = 0.0,
    bounded: Sequence[int] | None = None,
    lower: Sequence[float] | np.ndarray | None = None,
    upper: Sequence[float] | np.ndarray | None = None,
    effort_weights: Sequence[float] | np.ndarray | None = None,
    relaxation: str = "none",
    relaxation_weight: float = 1e6,
    eps_abs: float = 1e-10,
    max_iter: int = 200,
    fast_path: bool = True,
    feasibility_tol: float = 1e-9,
) -> TorqueSharingQP:
    """Build a torque-sharing QP: the structure, plus the slowly-changing numbers.

    Args:
        n_unknowns: Size ``n`` of the unknown vector ``u`` (torques [N·m] and/or forces [N]).
        n_equalities: Number of task equality rows ``A_eq u = b_eq`` (e.g. 3 for eqns 27-29).
        sharing: ``"proportional"`` (eqn 31 linear form as equalities) or ``"min_effort"``.
        sharing_pairs: Index pairs ``(i, j)`` of ``u`` shared in proportion to the weights
            ``(w_i, w_j)`` (``proportional`` only).
        n_contacts: Number of contacts whose force ``[f_x, f_y]`` (via ``contact_map``) must be
            unilateral (and inside the friction cone if ``friction``).
        friction: Add ``|f_x| <= mu f_y`` as two linear rows per contact.
        mu: Friction coefficient(s) ``> 0`` [-] (scalar or one per contact).
        min_normal_force: Lower bound of each contact's ``f_y`` [N].
        bounded: Indices of ``u`` with actuator limits.
        lower, upper: Actuator limits (n,) in units of ``u`` (``±inf`` allowed); only the
            ``bounded`` indices are used. Update with :meth:`TorqueSharingQP.set_limits`.
        effort_weights: ``W_k > 0`` of ``1/2 sum W_k u_k^2`` (default all 1) [1/unit²].
        relaxation: ``"none"``, ``"slack"`` (soft proportional rows) or ``"least_squares"``
            (all equality rows soft).
        relaxation_weight: Penalty on the soft rows (normalised rows) [1/unit²].
        eps_abs: proxsuite absolute tolerance (normalised rows).
        max_iter: proxsuite ``max_iter`` and ``max_iter_in`` (bounds the infeasible case).
        fast_path: Try the equality-constrained KKT solution before proxsuite.
        feasibility_tol: Accepted constraint violation on normalised rows [units of u].

    Returns:
        The :class:`TorqueSharingQP`.

    Raises:
        ParameterError: Bad sizes, indices, weights or options.
        ConfigurationError: Options that contradict each other.
    """
    n = require_int("n_unknowns", n_unknowns, 1)
    m = require_int("n_equalities", n_equalities, 0)
    sharing = require_choice("sharing", sharing, SHARING_OPTIONS)
    relaxation = require_choice("relaxation", relaxation, RELAXATION_OPTIONS)
    nc = require_int("n_contacts", n_contacts, 0)
    pairs: list[tuple[int, int]] = []
    if sharing == "proportional":
        for p in sharing_pairs:
            if len(p) != 2:
                raise ParameterError(
                    "sharing_pairs", list(sharing_pairs), "pairs (i, j) of indices"
                )
            i, j = _index_list("sharing_pairs", p, n)
            pairs.append((i, j))
    bounded_t = _index_list("bounded", bounded, n)
    W = np.ones(n) if effort_weights is None else _weights("effort_weights", effort_weights, n)
    rw = require_positive("relaxation_weight", relaxation_weight)
    eps = require_positive("eps_abs", eps_abs)
    mi = require_int("max_iter", max_iter, 1)
    ft = require_positive("feasibility_tol", feasibility_tol)
    if relaxation == "slack" and not pairs:
        raise ConfigurationError(
            ["relaxation", "sharing"],
            "relaxation='slack' softens the proportional rows; none exist",
        )
    qp = TorqueSharingQP(
        n,
        m,
        sharing,
        tuple(pairs),
        nc,
        bool(friction),
        bounded_t,
        W,
        relaxation,
        rw,
        eps,
        mi,
        bool(fast_path),
        ft,
    )
    qp.set_friction(mu)
    qp.set_min_normal_force(min_normal_force)
    qp.set_limits(lower, upper)
    return qp


def solve_torque_sharing(
    qp: TorqueSharingQP, A_eq: np.ndarray, b_eq: np.ndarray, **kwargs
) -> TorqueSharingResult:
    """Functional form of :meth:`TorqueSharingQP.solve` (same arguments)."""
    return qp.solve(A_eq, b_eq, **kwargs)
