"""Compiled parts of the flat-foot double-stance tick
(:class:`~slipctl.control.double_stance.DoubleStanceController`, ``foot_model="flat"``).

Two C functions share one source, built on first use by :mod:`slipctl._ccompile` (IEEE
order, no fast-math) and called through ctypes with a table of buffer addresses:

* ``ds_tick`` — the whole tick before the QP: torso targets (eqns 32–37), the pads' ground
  points and each foot's reference point, contact drifts and moment arms, the eqn-57 leg-COM
  drifts, then the equality rows of the QP (eqns 47–58 with the accelerations eliminated; the
  arithmetic of
  :meth:`~slipctl.control.double_stance.DoubleStanceController._assemble_flat_numpy`). It
  reads ``M``, ``h``, the frame and joint placements and the
  subtree COM accelerations straight out of the Pinocchio ``Data`` the controller's
  ``computeAllTerms`` / ``centerOfMass`` calls filled (numpy views of that memory, whose
  addresses do not change); every dynamics term is still Pinocchio's;
* ``ds_result`` — after the QP: accelerations, torques, predicted forces, COPs, hip wrenches.

Each equals its numpy twin to rounding (``tests/test_double_stance.py``); without a compiler
the numpy path runs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ConfigurationError, NoSolutionFound
from ._stance_kernel import TORSO_TARGETS_C
from .torque_sharing import load_c_function

#: The layout constants of the flat-foot unknowns (see :data:`double_stance.FLAT_INDEX`).
N_U_FLAT = 20
N_EQ_FLAT = 15
SIDES = ("left", "right")
#: Predicted normal force [N] below which a foot's predicted COP is its reference point
#: (the C source's ``COP_MIN_FORCE``).
COP_MIN_FORCE = 1e-6

SOURCE = r"""
#include <math.h>
#include <stdint.h>
#include <string.h>
""" + TORSO_TARGETS_C + r"""

/* Equality rows of the flat-foot double stance (called by ds_tick): the arithmetic of
   DoubleStanceController._assemble_flat_numpy, except the Cholesky solve (here unblocked, in
   LAPACK dposv there).
   ctx (uint64 addresses): 0 itab (int32), 1 dtab (double), 2 M (nv x nv: its upper triangle
   read column-major, i.e. Pinocchio's data.M after computeAllTerms or any symmetric M), 3 h (nv),
   4 tau_known (nv), 5 J6 left foot (6 x nv), 6 J6 right foot, 7 Jc left leg COM (3 x nv),
   8 Jc right leg, 9 A template (n_eq x 20), 10 A (out), 11 b (out, n_eq),
   12 [B | a0] on the kept coordinates (out, nk x 15), 13 scratch (doubles).
   itab: 0 nv, 1 nk, 2-3 contact rows per foot (2 or 3), 4-5 pinned pad per foot (-1: flat),
         6-8 base velocity indices, 9-14 positions of the actuated coordinates among the kept,
         15... kept coordinates (nk).
   dtab: 0-2 torso targets; per foot f at 3 + 9 f: r_x, r_z, the three contact right-hand
         sides (-drift), the four moment-arm entries of G; per leg i at 21 + 3 i: m_i and the
         two eqn-57 right-hand sides.
   Returns 0, or 1 if the mass matrix of the kept coordinates is not positive definite. */

#define PTR(T, k) ((T *)(uintptr_t)ctx[k])
#define NU 20
#define COP_MIN_FORCE 1e-6 /* [N], as double_stance.COP_MIN_FORCE */

static int assemble(const uint64_t *ctx)
{
    const int32_t *it = PTR(const int32_t, 0);
    const double *dt = PTR(const double, 1);
    const double *M = PTR(const double, 2), *h = PTR(const double, 3);
    const double *tk = PTR(const double, 4);
    const double *J6[2] = {PTR(const double, 5), PTR(const double, 6)};
    const double *Jc[2] = {PTR(const double, 7), PTR(const double, 8)};
    const double *A0 = PTR(const double, 9);
    double *A = PTR(double, 10), *b = PTR(double, 11), *Bk = PTR(double, 12);
    double *sc = PTR(double, 13);
    const int nv = it[0], nk = it[1];
    const int nrow[2] = {it[2], it[3]}, kp[2] = {it[4], it[5]};
    const int32_t *keep = it + 15;
    const int nr = nrow[0] + nrow[1], r0 = 3 + nr, ne = 9 + nr, nE = r0 + 4, ncol = 7 + nr;

    double *E = sc;              /* nE x nv */
    double *c0 = E + nE * nv;    /* nE */
    double *Ek = c0 + nE;        /* nE x nk */
    double *X = Ek + nE * nk;    /* nk x ncol (right-hand sides, then solution) */
    double *L = X + nk * ncol;   /* nk x nk */
    double *G = L + nk * nk;     /* ncol x 15 */
    double *R = G + ncol * 15;   /* nE x 15 */

    memset(E, 0, sizeof(double) * (size_t)(nE * nv));
    for (int i = 0; i < 3; i++) {
        E[i * nv + it[6 + i]] = 1.0;
        c0[i] = dt[i];
    }
    int row = 3;
    for (int f = 0; f < 2; f++) {
        const double *J = J6[f], *d = dt + 3 + 9 * f;
        const double rx = d[0], rz = d[1];
        for (int j = 0; j < nv; j++) {
            E[row * nv + j] = J[0 * nv + j] + rz * J[4 * nv + j];
            E[(row + 1) * nv + j] = J[2 * nv + j] - rx * J[4 * nv + j];
            if (nrow[f] == 3) E[(row + 2) * nv + j] = J[4 * nv + j];
        }
        for (int k = 0; k < nrow[f]; k++) c0[row + k] = d[2 + k];
        row += nrow[f];
    }
    for (int i = 0; i < 2; i++) {
        const double m = dt[21 + 3 * i];
        for (int j = 0; j < nv; j++) {
            E[(r0 + 2 * i) * nv + j] = Jc[i][0 * nv + j] * m;
            E[(r0 + 2 * i + 1) * nv + j] = Jc[i][2 * nv + j] * m;
        }
        c0[r0 + 2 * i] = dt[22 + 3 * i];
        c0[r0 + 2 * i + 1] = dt[23 + 3 * i];
    }
    for (int r = 0; r < nE; r++)
        for (int t = 0; t < nk; t++) Ek[r * nk + t] = E[r * nv + keep[t]];

    /* M_r X = [S_r^T, J_r^T, tau_known - h] (eqn 56 with the accelerations eliminated) */
    memset(X, 0, sizeof(double) * (size_t)(nk * ncol));
    for (int i = 0; i < 6; i++) X[it[9 + i] * ncol + i] = 1.0;
    for (int t = 0; t < nk; t++) {
        for (int c = 0; c < nr; c++) X[t * ncol + 6 + c] = Ek[(3 + c) * nk + t];
        X[t * ncol + 6 + nr] = tk[keep[t]] - h[keep[t]];
    }
    for (int t = 0; t < nk; t++) /* the upper triangle of a column-major (or symmetric) M */
        for (int s = 0; s < nk; s++) {
            const int r = keep[t] < keep[s] ? keep[t] : keep[s];
            const int k = keep[t] < keep[s] ? keep[s] : keep[t];
            L[t * nk + s] = M[k * nv + r];
        }
    for (int j = 0; j < nk; j++) { /* lower Cholesky */
        double s = L[j * nk + j];
        for (int k = 0; k < j; k++) s -= L[j * nk + k] * L[j * nk + k];
        if (!(s > 0.0)) return 1;
        double d = sqrt(s);
        L[j * nk + j] = d;
        for (int i = j + 1; i < nk; i++) {
            double t = L[i * nk + j];
            for (int k = 0; k < j; k++) t -= L[i * nk + k] * L[j * nk + k];
            L[i * nk + j] = t / d;
        }
    }
    for (int c = 0; c < ncol; c++) {
        for (int i = 0; i < nk; i++) {
            double t = X[i * ncol + c];
            for (int k = 0; k < i; k++) t -= L[i * nk + k] * X[k * ncol + c];
            X[i * ncol + c] = t / L[i * nk + i];
        }
        for (int i = nk - 1; i >= 0; i--) {
            double t = X[i * ncol + c];
            for (int k = i + 1; k < nk; k++) t -= L[k * nk + i] * X[k * ncol + c];
            X[i * ncol + c] = t / L[i * nk + i];
        }
    }

    /* G: multipliers of each contact from the 8 pad forces; torques and drift as they are */
    memset(G, 0, sizeof(double) * (size_t)(ncol * 15));
    for (int i = 0; i < 6; i++) G[i * 15 + i] = 1.0;
    G[(6 + nr) * 15 + 14] = 1.0;
    row = 0;
    for (int f = 0; f < 2; f++) {
        const int cols = 6 + 4 * f;
        if (nrow[f] == 3) {
            const double *g = dt + 3 + 9 * f + 5;
            G[(6 + row) * 15 + cols] = 1.0;
            G[(6 + row) * 15 + cols + 2] = 1.0;
            G[(7 + row) * 15 + cols + 1] = 1.0;
            G[(7 + row) * 15 + cols + 3] = 1.0;
            for (int k = 0; k < 4; k++) G[(8 + row) * 15 + cols + k] = g[k];
        } else {
            G[(6 + row) * 15 + cols + 2 * kp[f]] = 1.0;
            G[(7 + row) * 15 + cols + 2 * kp[f] + 1] = 1.0;
        }
        row += nrow[f];
    }
    for (int t = 0; t < nk; t++)
        for (int j = 0; j < 15; j++) {
            double s = 0.0;
            for (int c = 0; c < ncol; c++) s += X[t * ncol + c] * G[c * 15 + j];
            Bk[t * 15 + j] = s;
        }
    for (int r = 0; r < nE; r++)
        for (int j = 0; j < 15; j++) {
            double s = 0.0;
            for (int t = 0; t < nk; t++) s += Ek[r * nk + t] * Bk[t * 15 + j];
            R[r * 15 + j] = s;
        }
    memcpy(A, A0, sizeof(double) * (size_t)(ne * NU));
    for (int r = 0; r < nE; r++) {
        for (int j = 0; j < 14; j++) A[r * NU + j] += R[r * 15 + j];
        b[r] = c0[r] - R[r * 15 + 14];
    }
    for (int r = nE; r < ne; r++) b[r] = 0.0;
    return 0;
}

/* The whole flat-foot tick after its Pinocchio calls (DoubleStanceController._tick_flat's
   Python arithmetic + assemble): torso targets (eqns 32-37), pad contact points and the
   reference point of each foot, the contact drifts, the moment arms and the eqn-57 drifts,
   then the rows. ctx entries 0-13 as assemble (dtab is written here), then
   14 q, 15 vc (control-model velocity, midfeet 0), 16 ptab: kp_x kd_x kp_z kd_z kp_p kd_p,
   pitch reference, reference x z xd zd xdd zdd, heel and metatarsal pad radii, gravity x z,
   leg masses (left, right), contact damping K_d [1/s] (0: none); 17-20 world origins of
   the pad frames (left heel, left metatarsal, right heel, right metatarsal: Pinocchio
   data.oMf translations, 3 each);
   21-22 foot frame origins; 23-24 classical accelerations of the foot frames (6 each,
   LOCAL_WORLD_ALIGNED, linear then angular); 25-26 rotations of the hip joints (data.oMi,
   3 x 3 column-major); 27-28 subtree COM accelerations of the hips (data.acom, local);
   29 out: pad points (2 x 2 per foot, x z), reference points (x z per foot), each foot's
   angular rate (LOCAL_WORLD_ALIGNED y), 30 out:
   torso targets (acc, feedforward, feedback, error, error rate: 15).
   Returns assemble's code. */
int ds_tick(const uint64_t *ctx)
{
    const int32_t *it = PTR(const int32_t, 0);
    double *dt = PTR(double, 1);
    const double *J6[2] = {PTR(const double, 5), PTR(const double, 6)};
    const double *q = PTR(const double, 14), *vc = PTR(const double, 15);
    const double *pt = PTR(const double, 16);
    double *geo = PTR(double, 29), *tg = PTR(double, 30);
    const int nv = it[0];
    const int nrow[2] = {it[2], it[3]}, kp[2] = {it[4], it[5]};

    torso_targets(q, vc, pt, tg); /* eqns 32-37 */
    dt[0] = tg[0];
    dt[1] = tg[1];
    dt[2] = tg[2];
    for (int f = 0; f < 2; f++) {
        double *pts = geo + 4 * f, *cop = geo + 8 + 2 * f, *d = dt + 3 + 9 * f;
        for (int k = 0; k < 2; k++) {
            const double *o = PTR(const double, 17 + 2 * f + k);
            pts[2 * k] = o[0];
            pts[2 * k + 1] = o[2] - pt[13 + k];
        }
        if (nrow[f] == 3) {
            cop[0] = 0.5 * (pts[0] + pts[2]);
            cop[1] = 0.5 * (pts[1] + pts[3]);
        } else {
            cop[0] = pts[2 * kp[f]];
            cop[1] = pts[2 * kp[f] + 1];
        }
        const double *p = PTR(const double, 21 + f), *a = PTR(const double, 23 + f);
        const double *J = J6[f];
        double w = 0.0;
        for (int j = 0; j < nv; j++) w += J[4 * nv + j] * vc[j];
        const double lx = a[0], lz = a[2], alpha = a[4];
        const double rx = cop[0] - p[0], rz = cop[1] - p[2];
        d[0] = rx;
        d[1] = rz;
        d[2] = -(lx + alpha * rz - w * w * rx);
        d[3] = -(lz - alpha * rx - w * w * rz);
        d[4] = -alpha;
        geo[12 + f] = w;
        if (pt[19] > 0.0) { /* contact damping: J a + Jdot v = -K_d J v */
            const double kd = pt[19];
            double vx = 0.0, vz = 0.0;
            for (int j = 0; j < nv; j++) {
                vx += J[j] * vc[j];
                vz += J[2 * nv + j] * vc[j];
            }
            d[2] = d[2] - kd * (vx + w * rz);
            d[3] = d[3] - kd * (vz - w * rx);
            d[4] = d[4] - kd * w;
        }
        d[5] = d[6] = d[7] = d[8] = 0.0;
        if (nrow[f] == 3) { /* M_y = r_z f_x - r_x f_z of each pad about the reference point */
            d[5] = pts[1] - cop[1];
            d[6] = -(pts[0] - cop[0]);
            d[7] = pts[3] - cop[1];
            d[8] = -(pts[2] - cop[0]);
        }
    }
    for (int i = 0; i < 2; i++) { /* eqn 57: m_i (g - R_i acom_i) */
        const double *R = PTR(const double, 25 + i), *ac = PTR(const double, 27 + i);
        const double m = pt[17 + i];
        const double cx = R[0] * ac[0] + R[3] * ac[1] + R[6] * ac[2];
        const double cz = R[2] * ac[0] + R[5] * ac[1] + R[8] * ac[2];
        dt[21 + 3 * i] = m;
        dt[22 + 3 * i] = m * (pt[15] - cx);
        dt[23 + 3 * i] = m * (pt[16] - cz);
    }
    return assemble(ctx);
}

/* After the QP: accelerations a[keep] = a0 + B u[:14], torques, and per foot the predicted
   ground force, COP (normal-force-weighted pad points, else the reference point) and hip
   wrench. ctx: 0 itab (int32: nv, nk, 6 actuated v indices, then the nk kept indices),
   1 u (20), 2 [B | a0] (nk x 15), 3 pad and reference points (as ds_tick's out 29),
   4 a (out, nv), 5 tau (out, nv), 6 ground forces (out, x z per foot), 7 COPs (out, x z
   per foot), 8 hip wrenches (out, F_x F_z tau_hip per foot). */
int ds_result(const uint64_t *ctx)
{
    const int32_t *it = PTR(const int32_t, 0);
    const double *u = PTR(const double, 1), *Bk = PTR(const double, 2);
    const double *geo = PTR(const double, 3);
    double *a = PTR(double, 4), *tau = PTR(double, 5), *cf = PTR(double, 6);
    double *cop = PTR(double, 7), *hip = PTR(double, 8);
    const int nv = it[0], nk = it[1];
    memset(a, 0, sizeof(double) * (size_t)nv);
    memset(tau, 0, sizeof(double) * (size_t)nv);
    for (int t = 0; t < nk; t++) {
        double s = 0.0;
        for (int j = 0; j < 14; j++) s += Bk[t * 15 + j] * u[j];
        a[it[8 + t]] = Bk[t * 15 + 14] + s;
    }
    for (int i = 0; i < 6; i++) tau[it[2 + i]] = u[i];
    for (int f = 0; f < 2; f++) {
        const int c = 6 + 4 * f; /* heel (x, z), metatarsal (x, z) pad forces */
        const double *pts = geo + 4 * f;
        const double fzh = u[c + 1], fzm = u[c + 3], fz = fzh + fzm;
        cf[2 * f] = u[c] + u[c + 2];
        cf[2 * f + 1] = fz;
        if (fz > COP_MIN_FORCE) {
            cop[2 * f] = (fzh * pts[0] + fzm * pts[2]) / fz;
            cop[2 * f + 1] = (fzh * pts[1] + fzm * pts[3]) / fz;
        } else {
            cop[2 * f] = geo[8 + 2 * f];
            cop[2 * f + 1] = geo[9 + 2 * f];
        }
        hip[3 * f] = u[14 + 2 * f];
        hip[3 * f + 1] = u[15 + 2 * f];
        hip[3 * f + 2] = u[3 * f];
    }
    return 0;
}

"""


def load(symbol: str):
    """``int symbol(const uint64_t *ctx)`` of :data:`SOURCE`, or ``None`` (no compiler)."""
    return load_c_function(SOURCE, "ds-kernel", symbol)


def _view_address(view: np.ndarray, fresh: np.ndarray) -> int:
    """Address of a numpy view of Pinocchio ``Data`` memory, checked against a second view of
    the same member (a copy instead of a view would make the kernel read stale numbers)."""
    if view.ctypes.data != fresh.ctypes.data or view.flags["OWNDATA"]:
        raise ConfigurationError(["pinocchio"], "Data member is not exposed as a stable view")
    return int(view.ctypes.data)


class FlatTick:
    """Buffers of ``ds_tick`` and ``ds_result`` for one controller (and its Pinocchio data);
    their addresses are in ``ctx`` / ``r_ctx``.

    Args:
        ctrl: The :class:`~slipctl.control.double_stance.DoubleStanceController`.
        tick_fn: The loaded ``ds_tick``.
        result_fn: The loaded ``ds_result``.

    Raises:
        ConfigurationError: if a Pinocchio ``Data`` member the kernel reads is not a view.
    """

    def __init__(self, ctrl: Any, tick_fn, result_fn):
        model, data = ctrl._model, ctrl._data
        nv, keep = ctrl.nv, ctrl._keep
        nk = len(keep)
        self.fn = tick_fn
        self.itab = np.zeros(15 + nk, dtype=np.int32)
        self.itab[0], self.itab[1] = nv, nk
        self.itab[6:9] = ctrl.layout.base_v
        self.itab[9:15] = ctrl._act_in(keep)
        self.itab[15:] = keep
        self.dtab = np.zeros(27)
        self.tk = np.zeros(nv)
        self.J6 = (np.zeros((6, nv)), np.zeros((6, nv)))
        self.Jc = (np.zeros((3, nv)), np.zeros((3, nv)))
        self.A = np.zeros((N_EQ_FLAT, N_U_FLAT))
        self.b = np.zeros(N_EQ_FLAT)
        self.Bk = np.zeros((nk, 15))
        n_e, ncol = 13, 13  # at most 3 + 6 + 4 rows, 7 + 6 columns
        size = n_e * nv + n_e + n_e * nk + nk * ncol + nk * nk + ncol * 15 + n_e * 15
        self.scratch = np.zeros(size)
        self._A0 = np.zeros((N_EQ_FLAT, N_U_FLAT))
        self._layout: tuple | None = None
        self.q = np.zeros(model.nq)
        self.vc = np.zeros(nv)
        self.ptab = np.zeros(20)
        self.set_gains(ctrl.gains, ctrl.pitch_reference)
        self.ptab[13:15] = ctrl._pad_radius
        self.ptab[15:17] = ctrl.gravity
        self.ptab[17:19] = ctrl._leg_mass
        self.facc = (np.zeros(6), np.zeros(6))
        self.geo = np.zeros(14)
        self.targets = np.zeros((5, 3))
        # Pinocchio's own memory, read in place (kept alive with the data they view)
        self._views = [data.M, data.nle]
        addr = [_view_address(data.M, data.M), _view_address(data.nle, data.nle)]
        frames = [f for s in SIDES for f in ctrl._pad_frames[s]] + list(ctrl._foot_frames)
        for fid in frames:
            t = data.oMf[fid].translation
            self._views.append(t)
            addr.append(_view_address(t, data.oMf[fid].translation))
        for kind in ("rotation", "acom"):
            for j in ctrl._hip_joints:
                x = data.oMi[j].rotation if kind == "rotation" else data.acom[j]
                fresh = data.oMi[j].rotation if kind == "rotation" else data.acom[j]
                if kind == "rotation" and not x.flags["F_CONTIGUOUS"]:
                    raise ConfigurationError(["pinocchio"], "oMi rotation is not column-major")
                self._views.append(x)
                addr.append(_view_address(x, fresh))
        own = [self.itab, self.dtab, *addr[:2], self.tk, *self.J6, *self.Jc, self._A0, self.A]
        own += [self.b, self.Bk, self.scratch, self.q, self.vc, self.ptab]
        ctx = [a if isinstance(a, int) else a.ctypes.data for a in own]
        ctx += addr[2:8]  # 4 pads, 2 feet
        ctx += [a.ctypes.data for a in self.facc]
        ctx += addr[8:12]  # 2 rotations, 2 subtree COM accelerations
        ctx += [self.geo.ctypes.data, self.targets.ctypes.data]
        self.ctx = np.array(ctx, dtype=np.uint64)
        self.ctx_addr = int(self.ctx.ctypes.data)
        # ds_result
        self.result_fn = result_fn
        self.r_itab = np.zeros(8 + len(keep), dtype=np.int32)
        self.r_itab[0], self.r_itab[1] = nv, len(keep)
        self.r_itab[2:8] = ctrl._act
        self.r_itab[8:] = keep
        self.u = np.zeros(N_U_FLAT)
        self.a = np.zeros(nv)
        self.tau = np.zeros(nv)
        self.out = np.zeros(14)  # ground forces (4), COPs (4), hip wrenches (6)
        r_arrays = [self.r_itab, self.u, self.Bk, self.geo, self.a, self.tau]
        r_ctx = [a.ctypes.data for a in r_arrays]
        r_ctx += [self.out.ctypes.data + 8 * k for k in (0, 4, 8)]
        self.r_ctx = np.array(r_ctx, dtype=np.uint64)
        self.r_ctx_addr = int(self.r_ctx.ctypes.data)
        self._rows: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.rows = (self.A, self.b)

    def set_gains(self, gains: Any, pitch_reference: float) -> None:
        """Torso gains (eqns 35–37) and ``θ_0`` [rad] (the objects kept to compare with)."""
        g = gains
        self.ptab[:7] = (g.kp_x, g.kd_x, g.kp_z, g.kd_z, g.kp_pitch, g.kd_pitch, pitch_reference)
        self.gains, self.pitch_reference = gains, pitch_reference

    def set_layout(self, layout: tuple, A0: np.ndarray) -> None:
        """Contact layout ``((side, rows, pinned pad), ...)`` and its constant rows ``A0``."""
        if layout == self._layout:
            return
        if tuple(side for side, _, _ in layout) != SIDES:
            raise ConfigurationError(["foot_model"], "flat-foot layout must list both sides")
        for f, (_, nrow, kp) in enumerate(layout):
            self.itab[2 + f] = nrow
            self.itab[4 + f] = -1 if kp is None else kp
        self._A0 = A0  # kept alive: its address is in ctx
        self.ctx[9] = A0.ctypes.data
        self._layout = layout
        self._point_rows(A0.shape[0])

    def use_rows(self, n_eq: int, A: np.ndarray, b: np.ndarray) -> None:
        """Write the rows of layouts with ``n_eq`` equalities straight into ``A`` ``(n_eq, 20)``
        and ``b`` ``(n_eq,)`` (the torque-sharing QP's kernel inputs: no copy per tick)."""
        if A.shape != (n_eq, N_U_FLAT) or b.shape != (n_eq,):
            raise ConfigurationError(["A", "b"], f"shapes ({n_eq}, {N_U_FLAT}) and ({n_eq},)")
        if not (A.flags["C_CONTIGUOUS"] and b.flags["C_CONTIGUOUS"]):
            raise ConfigurationError(["A", "b"], "C-contiguous buffers")
        self._rows[n_eq] = (A, b)
        if self._layout is not None and self.rows[0].shape[0] == n_eq:
            self._point_rows(n_eq)

    def _point_rows(self, n_eq: int) -> None:
        rows = self._rows.get(n_eq)
        if rows is None:
            rows = (self.A[:n_eq], self.b[:n_eq])
        self.rows = rows
        self.ctx[10], self.ctx[11] = rows[0].ctypes.data, rows[1].ctypes.data

    def tick(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Run ``ds_tick`` on the buffers filled by the caller; ``(A, b, [B | a0])`` (buffers
        of this object or those given to :meth:`use_rows`, valid until the next call)."""
        if self.fn(self.ctx_addr) != 0:
            raise NoSolutionFound("control-model mass matrix not positive definite", status="1")
        return self.rows[0], self.rows[1], self.Bk

    def result(self, u: np.ndarray) -> None:
        """Run ``ds_result`` for the QP's ``u``: fills ``a``, ``tau`` and ``out``."""
        self.u[:] = u
        self.result_fn(self.r_ctx_addr)
