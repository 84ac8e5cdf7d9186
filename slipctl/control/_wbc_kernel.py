"""Compiled assembly of the whole-body QP (:class:`slipctl.control.wbc.WholeBodyController`).

After the tick's Pinocchio calls (``computeAllTerms``, then per contact point its frame
Jacobian and classical acceleration), one C call writes every state-dependent entry of the
QP that :meth:`~slipctl.control.wbc.WholeBodyController.compute` builds in numpy: the contact
rows and their right-hand sides, the actuated-torque map ``τ = T x + t₀``, the cost with only
diagonal task terms (torso, joint tasks, posture, the torque regulariser ``Tᵀ T``), the
unactuated dynamics rows, and the torque, normal-force, friction and joint-limit bounds. ``M``
and ``h`` are read straight out of the Pinocchio ``Data`` (numpy views of that memory). The
ticks with point or angle tasks (off-diagonal cost terms) keep the numpy path.

Same arithmetic as the numpy path, term by term; the dot products are summed in index order
(BLAS orders them its own way), so the two agree to rounding (``tests/test_wbc.py`` checks
1e-12 on a replayed walk), not bit for bit. Built on first use by :mod:`slipctl._ccompile`;
without a compiler the numpy path runs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .torque_sharing import load_c_function

SOURCE = r"""
#include <stdint.h>
#include <string.h>

/* ctx (uint64 addresses):
   0 itab (int32): nv, na, n_un, lock_midfoot, n_mf, posture (0/1), n_joint_entries,
     rate bound (0/1), then act[na], un[n_un], mf[n_mf];
   1 dtab: contact_kd, contact_kp, w_torso, w_torque, w_posture, posture_kp, posture_kd,
     limit_kp, limit_kd, big, midfoot k, midfoot d, midfoot rest angle, rate bound * dt;
   2 M (Pinocchio data.M: column-major, upper triangle), 3 h (data.nle), 4 q, 5 v,
   6 J6 per contact (6 x nv row-major each), 7 classical acceleration per contact (x, z),
   8 position per contact (x, z), 9 per contact: anchor x, anchor z (NaN: none), fz_max,
   anchored (0/1), 10 torso acceleration target (3), 11 joint-task entries (v index,
   weight, kp, kd, acc, pos, vel each), 12 posture (nv), 13 cost diagonal (n),
   14 previous torques (na), 15 torque limits (na), 16 lower, 17 upper joint limits (na,
   with the margin), then the layout's buffers: 18 H (N x N), 19 g (N), 20 A (n_eq x N),
   21 b, 22 C (n_in x N), 23 lo, 24 hi, 25 T (na x n), 26 t0 (na), 27 layout (int32: n_c,
   n_f, n, N, n_eq, n_in, first contact row, then per contact tangential, ix, iz),
   28 radii (n_c). */

#define PTR(T, k) ((T *)(uintptr_t)ctx[k])
#define MS(i, j) ((i) <= (j) ? M[(j) * nv + (i)] : M[(i) * nv + (j)])

static double pymax(double a, double b) { return b > a ? b : a; }
static double pymin(double a, double b) { return b < a ? b : a; }

int wbc_assemble(const uint64_t *ctx)
{
    const int32_t *it = PTR(const int32_t, 0);
    const double *dt = PTR(const double, 1);
    const double *M = PTR(const double, 2), *h = PTR(const double, 3);
    const double *q = PTR(const double, 4), *v = PTR(const double, 5);
    const double *J6 = PTR(const double, 6), *cacc = PTR(const double, 7);
    const double *cpos = PTR(const double, 8), *cinfo = PTR(const double, 9);
    const double *tacc = PTR(const double, 10), *jt = PTR(const double, 11);
    const double *post = PTR(const double, 12), *diag = PTR(const double, 13);
    const double *tprev = PTR(const double, 14), *tmax = PTR(const double, 15);
    const double *qlo = PTR(const double, 16), *qhi = PTR(const double, 17);
    double *H = PTR(double, 18), *g = PTR(double, 19), *A = PTR(double, 20);
    double *b = PTR(double, 21), *C = PTR(double, 22), *lo = PTR(double, 23);
    double *hi = PTR(double, 24), *T = PTR(double, 25), *t0 = PTR(double, 26);
    const int32_t *lt = PTR(const int32_t, 27);
    const double *rad = PTR(const double, 28);
    const int nv = it[0], na = it[1], nun = it[2], lock = it[3];
    const int posture = it[5], njt = it[6], rate = it[7];
    const int32_t *act = it + 8, *un = act + na, *mf = un + nun;
    const int nc = lt[0], nf = lt[1], n = lt[2], N = lt[3], nin = lt[5], rc = lt[6];
    const int32_t *ct = lt + 7;
    const double big = dt[9];

    /* contact rows J_c (in A), their right-hand sides -K_d J_c v - K_p (p - p_ref) - Jdot v */
    double *Jc = A + rc * N;
    const double neg_kd = -dt[0], kp_c = dt[1];
    int r = 0;
    for (int k = 0; k < nc; k++) {
        const double *J = J6 + k * 6 * nv, *ci = cinfo + 4 * k;
        const int anchored = kp_c > 0 && ci[3] != 0.0;
        if (ct[3 * k]) { /* rolling: the body point at the sphere bottom, J_x - R J_wy */
            double *Jx = Jc + r * N, s = 0.0;
            for (int j = 0; j < nv; j++) Jx[j] = J[j] - rad[k] * J[4 * nv + j];
            for (int j = 0; j < nv; j++) s += Jx[j] * v[j];
            double rhs = neg_kd * s;
            if (anchored && ci[0] == ci[0]) rhs -= kp_c * (cpos[2 * k] - ci[0]);
            b[rc + r] = rhs - cacc[2 * k];
            r++;
        }
        double *Jz = Jc + r * N, s = 0.0;
        for (int j = 0; j < nv; j++) Jz[j] = J[2 * nv + j];
        for (int j = 0; j < nv; j++) s += J[2 * nv + j] * v[j];
        double rhs = neg_kd * s;
        if (anchored && ci[1] == ci[1]) rhs -= kp_c * (cpos[2 * k + 1] - ci[1]);
        b[rc + r] = rhs - cacc[2 * k + 1];
        r++;
    }
    /* torques on the actuated joints: tau = T x + t0 */
    for (int i = 0; i < na; i++) {
        const int ai = act[i];
        for (int j = 0; j < nv; j++) T[i * n + j] = MS(ai, j);
        for (int c = 0; c < nf; c++) T[i * n + nv + c] = -Jc[c * N + ai];
        t0[i] = h[ai];
    }
    /* cost: diagonal task terms, then the torque regulariser w_torque (T^T T, T^T t0) */
    const double wt = dt[3];
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            double s = 0.0;
            for (int k = 0; k < na; k++) s += T[k * n + i] * T[k * n + j];
            H[i * N + j] = s * wt;
        }
        H[i * N + i] += diag[i];
    }
    for (int i = 0; i < n; i++) g[i] = 0.0;
    for (int i = 0; i < 3; i++) g[i] -= dt[2] * tacc[i];
    for (int e = 0; e < njt; e++) {
        const double *x = jt + 7 * e;
        const int j = (int)x[0];
        g[j] -= x[1] * (x[4] + x[2] * (x[5] - q[j]) + x[3] * (x[6] - v[j]));
    }
    if (posture)
        for (int i = 0; i < na; i++) {
            const int j = act[i];
            g[j] -= dt[4] * (dt[5] * (post[j] - q[j]) - dt[6] * v[j]);
        }
    for (int i = 0; i < n; i++) {
        double s = 0.0;
        for (int k = 0; k < na; k++) s += T[k * n + i] * t0[k];
        g[i] += wt * s;
    }
    /* equalities: unactuated dynamics rows (base; midfeet locked or passive) */
    for (int i = 0; i < nun; i++) {
        const int u = lock ? i : un[i];
        for (int j = 0; j < nv; j++) A[i * N + j] = MS(u, j);
        for (int c = 0; c < nf; c++) A[i * N + nv + c] = -Jc[c * N + u];
        double tp = 0.0;
        if (!lock && i >= 3) {
            const int m = mf[i - 3];
            tp = -dt[10] * (q[m] - dt[12]) - dt[11] * v[m];
        }
        b[i] = lock ? 0.0 - h[u] : tp - h[u];
    }
    /* inequalities: torque rows, 0 <= f_z <= f_z,max, friction (fixed), joint limits */
    for (int i = 0; i < na; i++)
        for (int j = 0; j < n; j++) C[i * N + j] = T[i * n + j];
    for (int i = 0; i < na; i++) {
        double tlo = -tmax[i], thi = tmax[i];
        if (rate) {
            const double d = dt[13];
            tlo = pymax(-tmax[i], tprev[i] - d);
            thi = pymin(tmax[i], tprev[i] + d);
            if (tlo > thi) {
                double c = tprev[i] < -tmax[i] ? -tmax[i] : tprev[i];
                c = c > tmax[i] ? tmax[i] : c;
                tlo = thi = c;
            }
        }
        lo[i] = pymax(tlo - t0[i], -big);
        hi[i] = pymin(thi - t0[i], big);
    }
    for (int k = 0; k < nc; k++) {
        lo[na + k] = 0.0;
        hi[na + k] = pymin(pymax(cinfo[4 * k + 2], 0.0), big);
    }
    const int n_fric = nin - 2 * na - nc;
    for (int k = 0; k < n_fric; k++) {
        lo[na + nc + k] = 0.0;
        hi[na + nc + k] = big;
    }
    const double kp_l = dt[7], kd_l = dt[8];
    for (int i = 0; i < na; i++) {
        const int j = act[i];
        double a_lo = kp_l * (qlo[i] - q[j]) - kd_l * v[j];
        double a_hi = kp_l * (qhi[i] - q[j]) - kd_l * v[j];
        if (a_lo > a_hi) a_lo = a_hi = 0.5 * (a_lo + a_hi);
        lo[nin - na + i] = pymax(a_lo, -big);
        hi[nin - na + i] = pymin(a_hi, big);
    }
    return 0;
}
"""


def load_kernel():
    """The compiled assembly (``int wbc_assemble(const uint64_t *ctx)``), or ``None``."""
    return load_c_function(SOURCE, "wbc-kernel", "wbc_assemble")


class WbcKernel:
    """Input buffers of one controller's compiled assembly (addresses in ``ctx``; the layout
    entries 18–28 are switched per contact set by :meth:`use_layout`).

    Args:
        fn: The loaded kernel.
        ctrl: The :class:`~slipctl.control.wbc.WholeBodyController`.
        max_contacts: Contact points a tick may have.
    """

    def __init__(self, fn, ctrl: Any, max_contacts: int = 8):
        p = ctrl.params
        nv, na = ctrl.nv, len(ctrl._act)
        self.fn = fn
        self.params = p  # the settings copied in (the controller compares with it)
        self.max_contacts = max_contacts
        un = list(ctrl._un)
        mf = list(ctrl._mf)
        self.itab = np.zeros(8 + na + len(un) + len(mf), dtype=np.int32)
        self.itab[:5] = (nv, na, len(un), int(p.lock_midfoot), len(mf))
        self.itab[8 : 8 + na] = ctrl._act
        self.itab[8 + na : 8 + na + len(un)] = un
        self.itab[8 + na + len(un) :] = mf
        w = p.weights
        self.dtab = np.array(
            [
                p.contact_kd,
                p.contact_kp,
                w.torso,
                w.torque,
                w.posture,
                0.0,
                0.0,
                p.limit_kp,
                p.limit_kd,
                1e6,
                ctrl._mf_k,
                ctrl._mf_d,
                ctrl._mf_q0,
                0.0,
            ]
        )
        self.M, self.h = ctrl.data.M, ctrl.data.nle  # Pinocchio's memory, read in place
        if self.M.flags["OWNDATA"] or self.h.flags["OWNDATA"]:
            raise ValueError("data.M / data.nle are not views")
        self.q = np.zeros(ctrl.model.nq)
        self.v = np.zeros(nv)
        self.J6 = np.zeros((max_contacts, 6, nv))
        self.cacc = np.zeros((max_contacts, 2))
        self.cpos = np.zeros((max_contacts, 2))
        self.cinfo = np.zeros((max_contacts, 4))
        self.tacc = np.zeros(3)
        self.jt = np.zeros((4 * nv, 7))
        self.posture = np.zeros(nv)
        self.diag = np.zeros(nv + 2 * max_contacts)
        self.tprev = np.zeros(na)
        self.tmax = np.ascontiguousarray(ctrl._tau_max, dtype=float)
        self.qlo = np.ascontiguousarray(ctrl._q_lo, dtype=float)
        self.qhi = np.ascontiguousarray(ctrl._q_hi, dtype=float)
        self._inputs = [
            self.itab,
            self.dtab,
            self.M,
            self.h,
            self.q,
            self.v,
            self.J6,
            self.cacc,
            self.cpos,
            self.cinfo,
            self.tacc,
            self.jt,
            self.posture,
            self.diag,
            self.tprev,
            self.tmax,
            self.qlo,
            self.qhi,
        ]
        self._base = [a.ctypes.data for a in self._inputs]

    def layout_ctx(self, lay: Any) -> tuple[np.ndarray, int]:
        """``(ctx, address)`` of a contact set's :class:`~slipctl.control.wbc._QpLayout`
        (built once per layout and kept on it)."""
        n_c = len(lay.fids)
        if n_c > self.max_contacts:
            raise ValueError(f"{n_c} contact points, kernel built for {self.max_contacts}")
        lt = [n_c, lay.nf, lay.n, lay.N, lay.A.shape[0], lay.n_in, lay.r_contact]
        for k in range(n_c):
            lt += [int(lay.ix_of[k] >= 0), lay.ix_of[k], lay.iz_of[k]]
        lay.k_itab = np.array(lt, dtype=np.int32)
        lay.k_radii = np.array(lay.radii, dtype=float)
        lay.k_t0 = np.zeros(len(self.tmax))
        out = [lay.H, lay.g, lay.A, lay.b, lay.C, lay.lo, lay.hi, lay.T, lay.k_t0]
        for a in out:
            if not a.flags["C_CONTIGUOUS"]:
                raise ValueError("layout buffers must be C-contiguous")
        ctx = np.array(
            self._base
            + [a.ctypes.data for a in out]
            + [lay.k_itab.ctypes.data, lay.k_radii.ctypes.data],
            dtype=np.uint64,
        )
        return ctx, int(ctx.ctypes.data)
