"""Optional compiled kernel of the simulator's contact evaluation and Euler update (ctypes).

The same arithmetic as :meth:`Simulator._contact_tau_py` and the semi-implicit Euler update of
:meth:`Simulator.run`, written in C in the same operation order and compiled without
floating-point contraction (``-ffp-contract=off``, no fast-math) so both paths give the same
doubles (``tests/test_simulator_speed_paths.py`` checks them against each other). It exists
because the plain-float Python evaluation of four contacts costs ≈ 20 µs against ≈ 6 µs for the
``pin.aba`` it feeds (docs/multibody.md, "Speed"). Rigid-body dynamics stays ``pin.aba``.

The library is compiled lazily by :mod:`slipctl._ccompile` (system ``cc``) into
``$SLIPCTL_CACHE_DIR/ckernel/<source hash>/`` (default ``~/.cache/slipctl``) on the first
:func:`load`; without a compiler, or with ``SLIPCTL_NO_CKERNEL=1`` in the environment, :func:`load`
returns None and the simulator uses its pure-Python path.

Table layouts (built by the simulator, read here):

* ``ctx`` (uint64 addresses): ``J`` (data.J, 6 × nv column-major), ``x`` (q, v, tau: 3 nv),
  ``out`` (nv generalised force), ``sph`` (9 × n: depth, volume, fx, fz, px, pz, slip, z_eval,
  z_committed), ``dtab``, ``itab``, ``ddq`` (data.ddq, nv), ``tcb`` (nv contact torques +
  any-contact flag).
* ``dtab``: kv, av, mu, vs², kb, cb, z_max, hb, bristle (0/1), k_mf, c_mf, rest_mf, π/3, dt,
  min torso height, max pitch; then one rotation sign per revolute tree entry; then per sphere
  R, sign, r_x, r_z.
* ``itab``: nv, njoints, n, n_rot, n_vel, n_groups, n_mf, i_z, i_pitch, offset of the
  midfoot indices, offset of the joint types; then n_rot × (joint,
  parent, v index); n_vel × (joint, parent, v index); n × (joint, column); per group
  (n_members, members..., n_cols, cols...); n_mf midfoot v indices; n_body, then n_body ×
  (column, rotation sign ±1) of the joints whose origins must stay above the ground; nv ×
  (type: 0 prismatic x, 1 prismatic z, 2 revolute y; rotation sign ±1).
* ``ctx[9]``: the record table of :meth:`Simulator.step_many` (``slip_euler_rec``): row
  buffer address, next row, row length, n_left, n_right, the left then the right sphere
  indices; a row is q, v after the step, the 8 × n sphere rows of its evaluation, and per
  foot (left, right) its force (f_x, normal force) and centre of pressure (x, z).
* ``ctx[8]``: 0 (read ``J`` = data.J, after ``pin.computeJointJacobians``) or the address of
  nv uint64 addresses, the world translation of each v index's joint in data.oMi (the
  kernel forms the Jacobian rows itself after ``pin.forwardKinematics``, 0.6 µs cheaper).
"""

from __future__ import annotations

import ctypes

from .. import _ccompile

#: Largest joint count the kernel's stack workspace holds.
MAX_JOINTS = 64

_SOURCE = r"""
#include <math.h>
#include <stdint.h>

#define MAXJ 64
#define NHEAD 11

/* out = contact torques (if any sphere penetrates) + tau, minus the midfoot spring-damper
   (the operation order of Simulator._finish_accel). */
void slip_finish(const uint64_t *ctx)
{
    const double *x = (const double *)(uintptr_t)ctx[1];
    double *out = (double *)(uintptr_t)ctx[2];
    const double *dt = (const double *)(uintptr_t)ctx[4];
    const int32_t *it = (const int32_t *)(uintptr_t)ctx[5];
    const double *tcb = (const double *)(uintptr_t)ctx[7];
    const int nv = it[0], nmf = it[6];
    const int32_t *mf = it + it[9];
    const double *q = x, *v = x + nv, *tau = x + 2 * nv;
    int k;
    if (tcb[nv] != 0.0) {
        for (k = 0; k < nv; k++) {
            out[k] = tcb[k];
            out[k] += tau[k];
        }
    } else {
        for (k = 0; k < nv; k++) out[k] = tau[k];
    }
    for (k = 0; k < nmf; k++) {
        const int kk = mf[k];
        out[kk] -= dt[9] * (q[kk] - dt[11]) + dt[10] * v[kk];
    }
}

/* Contact generalised forces into tcb (tcb[nv] = 1 if any sphere penetrates), the per-sphere
   buffers into sph, then slip_finish. Returns bit 0: any sphere penetrates, bit 1: a listed
   (hip/knee) joint origin is below z = 0. */
int slip_eval(const uint64_t *ctx)
{
    const double *J = (const double *)(uintptr_t)ctx[0];
    const double *x = (const double *)(uintptr_t)ctx[1];
    double *sph = (double *)(uintptr_t)ctx[3];
    const uint64_t *org = (const uint64_t *)(uintptr_t)ctx[8];
    const double *dt = (const double *)(uintptr_t)ctx[4];
    const int32_t *it = (const int32_t *)(uintptr_t)ctx[5];
    double *tcb = (double *)(uintptr_t)ctx[7];
    const int nv = it[0], n = it[2], nrot = it[3], nvel = it[4], ngr = it[5];
    const double *q = x, *v = x + nv;
    const double kv = dt[0], av = dt[1], mu = dt[2], vs2 = dt[3], kb = dt[4], cb = dt[5];
    const double zmax = dt[6], hb = dt[7], pi3 = dt[12];
    const int bristle = dt[8] != 0.0;
    const double *sgn_rot = dt + 16;
    const double *geo = dt + 16 + nrot;
    const int32_t *trot = it + NHEAD;
    const int32_t *tvel = trot + 3 * nrot;
    const int32_t *gint = tvel + 3 * nvel;
    const int32_t *grp = gint + 2 * n;
    double *depth = sph, *vol = sph + n, *fxl = sph + 2 * n, *fzl = sph + 3 * n;
    double *pxl = sph + 4 * n, *pzl = sph + 5 * n, *slipl = sph + 6 * n, *ze = sph + 7 * n;
    const double *zc = sph + 8 * n;
    double phi[MAXJ], bx[MAXJ], bz[MAXJ], bw[MAXJ], wr[3 * MAXJ], jl[3 * MAXJ];
    int any = 0, i, r, k, JS = 6, JO2 = 2, JO4 = 4;
    if (org) {
        /* the rows v_x, v_z, w_y of the world joint Jacobian from the joint placements
           (data.oMi after pin.forwardKinematics): prismatic x (1, 0, 0), prismatic z
           (0, 1, 0) on an unrotated parent, revolute about +-y through a: (-s a_z, s a_x, s) */
        const int32_t *jt = it + it[10];
        for (k = 0; k < nv; k++) {
            const int typ = jt[2 * k];
            const double s = (double)jt[2 * k + 1];
            if (typ == 0) {
                jl[3 * k] = 1.0; jl[3 * k + 1] = 0.0; jl[3 * k + 2] = 0.0;
            } else if (typ == 1) {
                jl[3 * k] = 0.0; jl[3 * k + 1] = 1.0; jl[3 * k + 2] = 0.0;
            } else {
                const double *a = (const double *)(uintptr_t)org[k];
                jl[3 * k] = 0.0 - a[2] * s;
                jl[3 * k + 1] = a[0] * s;
                jl[3 * k + 2] = s;
            }
        }
        J = jl;
        JS = 3;
        JO2 = 1;
        JO4 = 2;
    }
    for (i = 0; i < MAXJ; i++) phi[i] = bx[i] = bz[i] = bw[i] = 0.0;
    /* absolute pitch of every joint frame: phi_j = phi_parent + s_j q_j */
    for (r = 0; r < nrot; r++)
        phi[trot[3 * r]] = phi[trot[3 * r + 1]] + sgn_rot[r] * q[trot[3 * r + 2]];
    /* sphere centres: a revolute column holds its axis point, J0 = -s a_z, J2 = s a_x */
    for (i = 0; i < n; i++) {
        const double R = geo[4 * i], s = geo[4 * i + 1], rx = geo[4 * i + 2];
        const double rz = geo[4 * i + 3];
        const int jid = gint[2 * i], col = gint[2 * i + 1];
        const double c = cos(phi[jid]), sn = sin(phi[jid]);
        const double px = J[JO2 + JS * col] * s + c * rx + sn * rz;
        const double pz = -J[JS * col] * s - sn * rx + c * rz;
        const double d = 0.0 - pz + R;
        depth[i] = d;
        pxl[i] = px;
        pzl[i] = 0.0;
        vol[i] = fxl[i] = fzl[i] = slipl[i] = ze[i] = 0.0;
        if (d > 0.0) any = 1;
    }
    for (k = 0; k < nv; k++) tcb[k] = 0.0;
    tcb[nv] = any ? 1.0 : 0.0;
    if (any) {
        /* world spatial velocity (at the origin) of every joint: V_j = V_parent + J_j v_j */
        for (r = 0; r < nvel; r++) {
            const int jid = tvel[3 * r], par = tvel[3 * r + 1], kk = tvel[3 * r + 2];
            const double vk = v[kk];
            bx[jid] = bx[par] + J[JS * kk] * vk;
            bz[jid] = bz[par] + J[JO2 + JS * kk] * vk;
            bw[jid] = bw[par] + J[JO4 + JS * kk] * vk;
        }
        for (i = 0; i < n; i++) {
            const double R = geo[4 * i], d = depth[i];
            const int jid = gint[2 * i];
            double px, zg, wy, dd, V, fn, ft, slip;
            if (d <= 0.0) {
                wr[3 * i] = wr[3 * i + 1] = wr[3 * i + 2] = 0.0;
                continue;
            }
            px = pxl[i];
            zg = pzl[i];
            wy = bw[jid];
            dd = d < 2.0 * R ? d : 2.0 * R;
            V = pi3 * dd * dd * (3.0 * R - dd);
            fn = kv * V * (1.0 - av * (bz[jid] - wy * px));
            slip = bx[jid] + wy * zg;
            if (fn <= 0.0) {
                fn = ft = 0.0;
            } else if (bristle) {
                double z = zc[i] + hb * slip, rr;
                z = z > zmax ? zmax : (z < -zmax ? -zmax : z);
                rr = kb * z + cb * slip;
                ft = -fn * (rr > mu ? mu : (rr < -mu ? -mu : rr));
                ze[i] = z;
            } else {
                ft = -mu * fn * slip / sqrt(slip * slip + vs2);
            }
            vol[i] = V;
            fxl[i] = ft;
            fzl[i] = fn;
            slipl[i] = slip;
            wr[3 * i] = ft;
            wr[3 * i + 1] = fn;
            wr[3 * i + 2] = zg * ft - px * fn;
        }
        /* tau_k = J_k . (sum of the wrenches of the spheres supported by joint k) */
        for (r = 0; r < ngr; r++) {
            const int nm = *grp++;
            const int32_t *mem = grp;
            int nc, j;
            double fx = 0.0, fz = 0.0, my = 0.0;
            grp += nm;
            nc = *grp++;
            for (j = 0; j < nm; j++) {
                fx += wr[3 * mem[j]];
                fz += wr[3 * mem[j] + 1];
                my += wr[3 * mem[j] + 2];
            }
            for (j = 0; j < nc; j++) {
                const int kk = grp[j];
                tcb[kk] = J[JS * kk] * fx + J[JO2 + JS * kk] * fz + J[JO4 + JS * kk] * my;
            }
            grp += nc;
        }
    }
    slip_finish(ctx);
    /* body check: a listed joint origin below the flat ground (z = -s J0 of its column) */
    {
        const int32_t *bt = it + it[9] + it[6];
        const int nb = *bt++;
        int below = 0;
        for (r = 0; r < nb; r++)
            if (-J[JS * bt[2 * r]] * (double)bt[2 * r + 1] < 0.0) below = 1;
        return any | (below << 1);
    }
}

/* slip_eval after an input check: -1 (nothing evaluated) if q, v or tau holds a non-finite
   value or tau[0..2] (the base) is not zero. */
int slip_checked_eval(const uint64_t *ctx)
{
    const double *x = (const double *)(uintptr_t)ctx[1];
    const int32_t *it = (const int32_t *)(uintptr_t)ctx[5];
    const int nv = it[0];
    int k;
    for (k = 0; k < 3 * nv; k++)
        if (!isfinite(x[k])) return -1;
    if (x[2 * nv] != 0.0 || x[2 * nv + 1] != 0.0 || x[2 * nv + 2] != 0.0) return -1;
    return slip_eval(ctx);
}

/* Semi-implicit Euler from data.ddq: v += dt a, q += dt v; commit the bristle deflections.
   Returns 0, 1 (non-finite state) or 2 (torso COM below the height or |pitch| beyond the
   limit; flat ground). */
int slip_euler(const uint64_t *ctx)
{
    double *x = (double *)(uintptr_t)ctx[1];
    double *sph = (double *)(uintptr_t)ctx[3];
    const double *dt = (const double *)(uintptr_t)ctx[4];
    const int32_t *it = (const int32_t *)(uintptr_t)ctx[5];
    const double *a = (const double *)(uintptr_t)ctx[6];
    const int nv = it[0], n = it[2], iz = it[7], ip = it[8];
    const double h = dt[13];
    double *q = x, *v = x + nv;
    int k, bad = 0;
    for (k = 0; k < nv; k++) {
        v[k] = v[k] + h * a[k];
        q[k] = q[k] + h * v[k];
        if (!isfinite(v[k]) || !isfinite(q[k])) bad = 1;
    }
    for (k = 0; k < n; k++) sph[8 * n + k] = sph[7 * n + k];
    if (bad) return 1;
    if (q[iz] < dt[14] || fabs(q[ip]) > dt[15]) return 2;
    return 0;
}

/* slip_euler, then one record row of the step: the state after it (q, v), the per-sphere
   rows 0..7 of the evaluation the step used (the contact snapshot at its start), then per
   foot (left, right) what FootContact._summarise forms (same terms, same order, from 0.0):
   force (f_x of all spheres, normal force = f_z > 0 only) and centre of pressure
   (sum f_z p / normal force, NaN unloaded): fx, n, cop_x, cop_z. ctx[9] is the record
   table (uint64): row buffer address, next row (advanced here), row length, n_left,
   n_right, left sphere indices, right sphere indices. Returns the code of slip_euler, plus
   4 when a state entry is non-finite or |x| >= 1e150 (its square could overflow). */
int slip_euler_rec(const uint64_t *ctx)
{
    uint64_t *rt = (uint64_t *)(uintptr_t)ctx[9];
    const double *x = (const double *)(uintptr_t)ctx[1];
    const double *sph = (const double *)(uintptr_t)ctx[3];
    const int32_t *it = (const int32_t *)(uintptr_t)ctx[5];
    const int nv = it[0], n = it[2];
    double *row = (double *)(uintptr_t)rt[0] + rt[1] * rt[2];
    double *sums = row + 2 * nv + 8 * n;
    const double *fxl = sph + 2 * n, *fzl = sph + 3 * n, *pxl = sph + 4 * n, *pzl = sph + 5 * n;
    const uint64_t *idx = rt + 5;
    int code = slip_euler(ctx), k, side;
    for (k = 0; k < 2 * nv; k++) {
        row[k] = x[k];
        if (!(fabs(x[k]) < 1e150)) code |= 4;
    }
    for (k = 0; k < 8 * n; k++) row[2 * nv + k] = sph[k];
    for (side = 0; side < 2; side++) {
        const int ns = (int)rt[3 + side];
        double nt = 0.0, fx = 0.0, mx = 0.0, mz = 0.0;
        for (k = 0; k < ns; k++) {
            const int i = (int)idx[k];
            const double fn = fzl[i];
            if (fn > 0.0) {
                nt += fn;
                mx += fn * pxl[i];
                mz += fn * pzl[i];
            }
            fx += fxl[i];
        }
        sums[4 * side] = fx;
        sums[4 * side + 1] = nt;
        sums[4 * side + 2] = nt > 0.0 ? mx / nt : NAN;
        sums[4 * side + 3] = nt > 0.0 ? mz / nt : NAN;
        idx += ns;
    }
    rt[1] += 1;
    return code;
}
"""

_NAME, _FILE = "ckernel", "slip_kernel.so"

_cached: tuple | None = None
_tried = False


def source_hash() -> str:
    """Hash of the C source, the flags and the platform (the cache folder's name)."""
    return _ccompile.source_hash(_SOURCE)


def load() -> tuple | None:
    """``(slip_eval, slip_euler, slip_finish, slip_checked_eval, slip_euler_rec, dll)``:
    ctypes functions of one ``uint64*`` argument (the simulator's address table), or None.

    None when ``SLIPCTL_NO_CKERNEL`` is set to a non-empty value other than ``0``, when no C
    compiler is found, or when compiling/loading fails (then the pure-Python path runs).
    Compiled once per source hash; later calls return the loaded library.
    """
    global _cached, _tried
    if _ccompile.disabled():
        return None
    if _tried:
        return _cached
    _tried = True
    dll = _ccompile.load_library(_SOURCE, _NAME, _FILE)
    if dll is None:
        return None
    fns = []
    for name in ("slip_eval", "slip_euler", "slip_finish", "slip_checked_eval",
                 "slip_euler_rec"):
        f = getattr(dll, name)
        f.argtypes = [ctypes.c_void_p]
        f.restype = ctypes.c_int if name != "slip_finish" else None
        fns.append(f)
    _cached = (*fns, dll)
    return _cached
