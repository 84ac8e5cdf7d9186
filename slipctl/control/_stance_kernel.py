"""Compiled single-stance tick: the arithmetic of :meth:`StanceController.compute` after its
Pinocchio calls, in one C call.

The Python tick (:meth:`~slipctl.control.stance.StanceController._compute_python`) spends most
of its ~130 µs in some forty small numpy calls around one LAPACK solve. This kernel does the
same arithmetic — torso targets (eqns 32–37), the COP pin's Jacobian rows and drift
(:meth:`~slipctl.control.control_model.ControlModel.contact_at`), the feedback-linearization
system of eqn 40 in the fixed structure of
:class:`~slipctl.control.control_model.FeedbackLinearization` (LU with partial pivoting in
place of LAPACK's ``dgesv``), the flat foot's support check with its re-solve at the support
edge, and the torque assembly with the limit check — reading ``M`` and ``h`` straight out of
the Pinocchio ``Data`` the controller's ``computeAllTerms`` filled. Every dynamics term still
comes from Pinocchio; nothing here is a model of the robot.

The kernel gives the Python path's numbers to rounding (``tests/test_stance.py`` checks 1e-9
at random states, both foot models, both swing modes); ticks it does not cover — a singular
system, a clipped torque — are redone by the Python path. Built on first use by
:mod:`slipctl._ccompile`; without a compiler the Python path runs.
"""

from __future__ import annotations

import numpy as np

from .torque_sharing import load_c_function

#: Maximum sizes the buffers are made for (the 11-dof human: n = 11 + 6 + 1 + 3 = 21).
_MAX_ROWS = 3

#: C of the torso targets, eqns 32–37, shared by the compiled ticks (the arithmetic of
#: :func:`~slipctl.control.targets.torso_targets_from_floats`, same operation order):
#: ``p`` = kp_x, kd_x, kp_z, kd_z, kp_pitch, kd_pitch, pitch reference, then the reference
#: x, z, ẋ, ż, ẍ, z̈; ``tg`` = acc, feedforward, feedback, error, error rate (15).
TORSO_TARGETS_C = r"""
static void torso_targets(const double *q, const double *v, const double *p, double *tg)
{
    const double ex = q[0] - p[7], ez = q[1] - p[8], ep = q[2] - p[6];
    const double rx = v[0] - p[9], rz = v[1] - p[10], rp = v[2] - 0.0;
    const double nx = -p[0] * ex - p[1] * rx;
    const double nz = -p[2] * ez - p[3] * rz;
    const double np_ = -p[4] * ep - p[5] * rp;
    const double ax = p[11], az = p[12];
    const double t15[15] = {ax + nx, az + nz, 0.0 + np_, ax, az, 0.0, nx, nz, np_,
                            ex, ez, ep, rx, rz, rp};
    memcpy(tg, t15, sizeof t15);
}
"""

_SOURCE = r"""
#include <math.h>
#include <stdint.h>
#include <string.h>
""" + TORSO_TARGETS_C + r"""

/* One single-stance tick (StanceController._compute_python after its Pinocchio calls).
   ctx (uint64 addresses):
     0 itab (int32), 1 dtab (double), 2 M (Pinocchio data.M: nv x nv column-major, upper
     triangle valid), 3 h (data.nle, nv), 4 q, 5 v, 6 tau_known (passive torques, nv),
     7 J6 (6 x nv column-major, the stance foot frame, LOCAL_WORLD_ALIGNED),
     8 K template of the main system (n x n row-major), 9 K template of the edge system,
     10 limits (nv), 11 x (out, n), 12 tau (out, nv), 13 J (out, 3 x nv row-major),
     14 drift (out, 3), 15 velocity (out, 3), 16 vc (out, nv), 17 targets (out, 15),
     18 misc (out: cop_pred x, z), 19 scratch (n x n + n doubles), 20 foot origin (x, y, z),
     21 classical acceleration of the foot frame (6: linear, angular).
   itab: 0 nv, 1 nu, 2 nl, 3 rows of the main contact (2 pin, 3 flat), 4 midfoot v index of
     the stance side (-1: none), 5 swing mode (0 torques given, 1 accelerations prescribed),
     6 swing torques given (0/1), 7-9 swing actuated v indices, 10-15 unknown-torque v indices,
     16 clip to limits (0/1).
   dtab: 0-5 kp_x kd_x kp_z kd_z kp_pitch kd_pitch, 6 pitch reference, 7-12 reference
     x z xd zd xdd zdd, 13-14 COP (pin) x z, 15-16 pin acceleration x z, 17-18 support lo, hi
     (flat), 19-21 swing torques or accelerations.
   Returns 0 ok, 1 flat foot pinned at a support edge ("rolling"), 2 a torque beyond its limit
   (the caller redoes the tick), -1 singular system. */

#define PTR(T, k) ((T *)(uintptr_t)ctx[k])

static void contact_rows(const double *J6, int nv, double rx, double rz, int rows, double *J)
{
    for (int j = 0; j < nv; j++) {
        const double *c = J6 + 6 * j;
        J[j] = c[0] + rz * c[4];
        J[nv + j] = c[2] + (-rx) * c[4];
        if (rows == 3) J[2 * nv + j] = c[4];
    }
}

/* K x = rhs for the system of eqn 40 (template + M, J blocks); x overwritten. */
static int solve_system(const uint64_t *ctx, const double *Kt, int rows, const double *J,
                        const double *rhs_c, const double *prescribed, double *x)
{
    const int32_t *it = PTR(const int32_t, 0);
    const double *M = PTR(const double, 2), *h = PTR(const double, 3);
    const double *tk = PTR(const double, 6);
    double *K = PTR(double, 19);
    const int nv = it[0], nu = it[1], nl = it[2];
    const int n = nv + nu + nl + rows, lam = nv + nu + nl;
    double *b = K + n * n;
    memcpy(K, Kt, sizeof(double) * (size_t)(n * n));
    for (int i = 0; i < nv; i++)
        for (int j = 0; j < nv; j++) K[i * n + j] = i <= j ? M[j * nv + i] : M[i * nv + j];
    for (int c = 0; c < rows; c++)
        for (int i = 0; i < nv; i++) {
            K[i * n + lam + c] = -J[c * nv + i];
            K[(nv + c) * n + i] = J[c * nv + i];
        }
    for (int i = 0; i < nv; i++) b[i] = tk[i] - h[i];
    for (int c = 0; c < rows; c++) b[nv + c] = rhs_c[c];
    for (int i = 0; i < nl; i++) b[nv + rows + i] = 0.0;
    for (int i = 0; i < nu; i++) b[nv + rows + nl + i] = prescribed[i];
    for (int k = 0; k < n; k++) { /* LU with partial pivoting, rows swapped in place */
        int p = k;
        double best = fabs(K[k * n + k]);
        for (int i = k + 1; i < n; i++)
            if (fabs(K[i * n + k]) > best) best = fabs(K[i * n + k]), p = i;
        if (!(best > 0.0)) return -1;
        if (p != k) {
            for (int j = 0; j < n; j++) {
                double t = K[k * n + j];
                K[k * n + j] = K[p * n + j];
                K[p * n + j] = t;
            }
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        const double d = K[k * n + k];
        for (int i = k + 1; i < n; i++) {
            const double f = K[i * n + k] / d;
            if (f == 0.0) continue;
            for (int j = k + 1; j < n; j++) K[i * n + j] -= f * K[k * n + j];
            b[i] -= f * b[k];
        }
    }
    double s2 = 0.0;
    for (int i = n - 1; i >= 0; i--) {
        double t = b[i];
        for (int j = i + 1; j < n; j++) t -= K[i * n + j] * x[j];
        x[i] = t / K[i * n + i];
        s2 += x[i] * x[i];
    }
    return isfinite(s2) ? 0 : -1;
}

int stance_tick(const uint64_t *ctx)
{
    const int32_t *it = PTR(const int32_t, 0);
    const double *dt = PTR(const double, 1);
    const double *q = PTR(const double, 4), *v = PTR(const double, 5);
    double *tk = PTR(double, 6);
    const double *J6 = PTR(const double, 7);
    const double *lim = PTR(const double, 10);
    double *x = PTR(double, 11), *tau = PTR(double, 12), *J = PTR(double, 13);
    double *drift = PTR(double, 14), *vel = PTR(double, 15), *vc = PTR(double, 16);
    double *tg = PTR(double, 17), *misc = PTR(double, 18);
    const double *po = PTR(const double, 20), *acc = PTR(const double, 21);
    const int nv = it[0], nu = it[1], nl = it[2], rows = it[3], mid = it[4];
    const int mode_acc = it[5], swing_tau = it[6];

    torso_targets(q, v, dt, tg);
    double presc[6] = {tg[0], tg[1], tg[2], 0.0, 0.0, 0.0};
    if (mode_acc)
        for (int i = 0; i < 3; i++) presc[3 + i] = dt[19 + i];
    else if (swing_tau)
        for (int i = 0; i < 3; i++) tk[it[7 + i]] += dt[19 + i];

    /* control-model velocity (stance midfoot locked) and the foot's angular rate */
    memcpy(vc, v, sizeof(double) * (size_t)nv);
    if (mid >= 0) vc[mid] = 0.0;
    double w = 0.0;
    for (int j = 0; j < nv; j++) w += J6[6 * j + 4] * vc[j];
    const double lx = acc[0], lz = acc[2], alpha = acc[4];

    /* the COP pin (ControlModel.contact_at) and the system of eqn 40 */
    double cx = dt[13], cz = dt[14];
    double rx = cx - po[0], rz = cz - po[2];
    double rhs_c[3];
    contact_rows(J6, nv, rx, rz, rows, J);
    drift[0] = lx + alpha * rz - w * w * rx;
    drift[1] = lz - alpha * rx - w * w * rz;
    drift[2] = alpha;
    for (int c = 0; c < rows; c++) rhs_c[c] = -drift[c];
    rhs_c[0] += dt[15];
    rhs_c[1] += dt[16];
    if (solve_system(ctx, PTR(const double, 8), rows, J, rhs_c, presc, x) != 0) return -1;
    int status = 0, nrow = rows;
    const int lam = nv + nu + nl;
    misc[0] = cx;
    misc[1] = cz;
    if (rows == 3) { /* flat foot: the predicted COP, else pinned at the support edge */
        const double fz = x[lam + 1], lo = dt[17], hi = dt[18];
        const double xp = fz > 0 ? cx - x[lam + 2] / fz : -INFINITY;
        if (!(lo <= xp && xp <= hi)) {
            cx = xp < lo ? lo : hi;
            rx = cx - po[0];
            nrow = 2;
            contact_rows(J6, nv, rx, rz, 2, J);
            drift[0] = lx + alpha * rz - w * w * rx;
            drift[1] = lz - alpha * rx - w * w * rz;
            rhs_c[0] = -drift[0] + dt[15];
            rhs_c[1] = -drift[1] + dt[16];
            if (solve_system(ctx, PTR(const double, 9), 2, J, rhs_c, presc, x) != 0) return -1;
            misc[0] = cx;
            status = 1;
        } else {
            misc[0] = xp;
        }
    }
    for (int c = 0; c < nrow; c++) {
        double s = 0.0;
        for (int j = 0; j < nv; j++) s += J[c * nv + j] * vc[j];
        vel[c] = s;
    }
    memset(tau, 0, sizeof(double) * (size_t)nv);
    for (int i = 0; i < nu; i++) tau[it[10 + i]] = x[nv + i];
    if (!mode_acc && swing_tau)
        for (int i = 0; i < 3; i++) tau[it[7 + i]] = dt[19 + i];
    if (it[16])
        for (int i = 0; i < nv; i++)
            if (tau[i] > lim[i] || tau[i] < -lim[i]) return 2;
    return status;
}
"""


def load_kernel():
    """The compiled tick (``int stance_tick(const uint64_t *ctx)``), or ``None``."""
    return load_c_function(_SOURCE, "stance-kernel", "stance_tick")


class StanceKernel:
    """Buffers of one controller's compiled tick; their addresses sit in ``ctx``.

    Args:
        fn: The loaded kernel.
        nv: Velocity dimension.
        nq: Configuration dimension.
        M: Pinocchio ``data.M`` (a view: read in place).
        h: Pinocchio ``data.nle`` (a view).
        limits: Torque limits ``(nv,)`` [N·m].

    Raises:
        ValueError: if ``M`` or ``h`` is a copy rather than a view of Pinocchio's memory.
    """

    def __init__(self, fn, nv, nq, M, h, limits):
        self.fn = fn
        if M.flags["OWNDATA"] or h.flags["OWNDATA"]:
            raise ValueError("data.M / data.nle are not views of Pinocchio's memory")
        n_max = nv + 6 + 2 + _MAX_ROWS
        self.itab = np.zeros(17, dtype=np.int32)
        self.itab[0] = nv
        self.dtab = np.zeros(22)
        self.settings: tuple | None = None
        self.M, self.h = M, h  # kept alive: their addresses are in ctx
        self.q = np.zeros(nq)
        self.v = np.zeros(nv)
        self.tk = np.zeros(nv)
        self.J6 = np.zeros((6, nv), order="F")
        self.K_main = np.zeros((1, 1))
        self.K_edge = np.zeros((1, 1))
        self.limits = np.array(limits, dtype=float)
        self.x = np.zeros(n_max)
        self.tau = np.zeros(nv)
        self.J = np.zeros((_MAX_ROWS, nv))
        self.drift = np.zeros(3)
        self.vel = np.zeros(3)
        self.vc = np.zeros(nv)
        self.targets = np.zeros((5, 3))
        self.misc = np.zeros(2)
        self.scratch = np.zeros(n_max * n_max + n_max)
        self.origin = np.zeros(3)
        self.acc = np.zeros(6)
        arrays = [
            self.itab,
            self.dtab,
            self.M,
            self.h,
            self.q,
            self.v,
            self.tk,
            self.J6,
            self.K_main,
            self.K_edge,
            self.limits,
            self.x,
            self.tau,
            self.J,
            self.drift,
            self.vel,
            self.vc,
            self.targets,
            self.misc,
            self.scratch,
            self.origin,
            self.acc,
        ]
        for a in arrays:
            if not (a.flags["C_CONTIGUOUS"] or a.flags["F_CONTIGUOUS"]):
                raise ValueError("kernel buffers must be contiguous")
        self._arrays = arrays
        self.ctx = np.array([a.ctypes.data for a in arrays], dtype=np.uint64)
        self.ctx_addr = int(self.ctx.ctypes.data)
        self._system_key: tuple | None = None

    def set_settings(self, gains, pitch_reference: float, clip: bool, limits) -> None:
        """Torso gains (eqns 35–37), ``θ_0`` [rad], whether a torque beyond its limit hands the
        tick back, and the limits ``(nv,)`` [N·m] (copied in; the caller's objects kept to
        compare with at the next tick)."""
        self.dtab[:7] = (
            gains.kp_x,
            gains.kd_x,
            gains.kp_z,
            gains.kd_z,
            gains.kp_pitch,
            gains.kd_pitch,
            pitch_reference,
        )
        self.itab[16] = int(clip)
        self.limits[:] = limits
        self.settings = (gains, pitch_reference, clip, limits)

    def set_system(self, key: tuple, K_main: np.ndarray, K_edge: np.ndarray | None, info) -> None:
        """Point the kernel at the system templates of ``key`` (``info``: ``(nu, nl, rows,
        midfoot index or -1, swing mode 0/1, swing indices, unknown-torque indices)``)."""
        if key == self._system_key:
            return
        nu, nl, rows, mid, mode_acc, swing, unknown = info
        self.K_main = np.ascontiguousarray(K_main)
        self.K_edge = np.ascontiguousarray(K_main if K_edge is None else K_edge)
        self._arrays[8], self._arrays[9] = self.K_main, self.K_edge
        self.ctx[8] = self.K_main.ctypes.data
        self.ctx[9] = self.K_edge.ctypes.data
        it = self.itab
        it[1], it[2], it[3], it[4], it[5] = nu, nl, rows, mid, mode_acc
        it[7:10] = swing
        it[10 : 10 + len(unknown)] = unknown
        self._system_key = key
