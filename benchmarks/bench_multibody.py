"""Multibody simulator speed (goals: one dynamics evaluation <= 3x a bare ``pin.aba``; passive
real-time factor >= 20x at the default step).

Baselines measured in the same run, interleaved with the figure they normalise (the box is
shared, so each repetition times both back to back and the median ratio is reported). Per-call
figures are CPU time of this process (``time.process_time``: on a shared, oversubscribed box
wall time measures the other jobs); the real-time factors are given in wall and CPU time:

* a bare ``pin.aba`` loop with the same number of evaluations, for the cost of one simulator
  dynamics evaluation (joint Jacobians + 4 volumetric contacts + midfoot + ``pin.aba``), with
  all four spheres loaded (quiet standing) and with none (flight);
* a bare Python loop of ``pin.aba`` + semi-implicit Euler with the same number of steps (the
  ceiling of any Python simulator loop), for the passive real-time factor at the default step;
* a bare ``pin.aba`` for one ``Simulator.step`` (input check, evaluation, bristle commit, Euler
  update, the lazy ``FootContacts``), and the regularised-Coulomb evaluation for the cost of the
  bristle friction (the default);
* the pure-Python evaluation (``SLIPCTL_NO_CKERNEL=1``, the fallback without a C compiler) for
  what the compiled contact kernel (``slipctl/multibody/_ckernel.py``) buys.

The simulator's numbers use the compiled kernel when a C compiler is present (the default on
this box); the note of each entry says which path ran.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin
from _harness import Entry, entry


def _interleaved(fa, fb, n: int, reps: int) -> tuple[float, float, float]:
    """Median per-call CPU time of fa and fb [s] and the median of their ratio, interleaved."""
    ta, tb, ratio = [], [], []
    clock = time.process_time
    for _ in range(reps):
        t0 = clock()
        for _ in range(n):
            fa()
        a = (clock() - t0) / n
        t0 = clock()
        for _ in range(n):
            fb()
        b = (clock() - t0) / n
        ta.append(a)
        tb.append(b)
        ratio.append(a / b)
    return float(np.median(ta)), float(np.median(tb)), float(np.median(ratio))


def benchmarks(quick: bool) -> list[Entry]:
    import os

    from slipctl.multibody import ContactParameters, Simulator, load_human
    from slipctl.multibody.simulator import DEFAULT_DT

    human = load_human()
    m = human.model
    d = m.createData()
    sim = Simulator(human)
    path = "compiled kernel" if sim._kern is not None else "pure Python (no C compiler)"
    old_env = os.environ.get("SLIPCTL_NO_CKERNEL")
    os.environ["SLIPCTL_NO_CKERNEL"] = "1"
    try:
        sim_py = Simulator(human)
    finally:
        if old_env is None:
            del os.environ["SLIPCTL_NO_CKERNEL"]
        else:
            os.environ["SLIPCTL_NO_CKERNEL"] = old_env
    nv = human.nv
    tau = np.zeros(nv)
    q_stand = human.standing_configuration(height_above_ground=-0.0035, com_over=0.25)
    q_air = human.standing_configuration(height_above_ground=0.3)
    v = np.zeros(nv)
    n, reps = (2000, 5) if quick else (5000, 15)
    c = sim.contacts(q_stand, v)
    assert sum(s.normal_force > 0 for f in (c.left, c.right) for s in f.spheres) == 4

    def aba_stand():
        pin.aba(m, d, q_stand, v, tau)

    t_sim, t_aba, r_stand = _interleaved(lambda: sim._accel(q_stand, v, tau, 0.0), aba_stand,
                                         n, reps)
    t_air, t_aba2, r_air = _interleaved(lambda: sim._accel(q_air, v, tau, 0.0),
                                        lambda: pin.aba(m, d, q_air, v, tau), n, reps)

    t_step, t_aba3, r_step = _interleaved(lambda: sim.step(q_stand, v, tau), aba_stand, n, reps)
    sim_c = Simulator(human, contact=ContactParameters(friction_model="coulomb"))
    t_br, t_co, r_br = _interleaved(lambda: sim._accel(q_stand, v, tau, 0.0),
                                    lambda: sim_c._accel(q_stand, v, tau, 0.0), n, reps)
    t_k, t_py, r_k = _interleaved(lambda: sim._accel(q_stand, v, tau, 0.0),
                                  lambda: sim_py._accel(q_stand, v, tau, 0.0), n, reps)
    t_py2, t_aba4, r_py = _interleaved(lambda: sim_py._accel(q_stand, v, tau, 0.0), aba_stand,
                                       n, reps)

    # passive real-time factor at the default step (from quiet standing, no controller)
    duration = 0.2 if quick else 0.5
    steps = int(round(duration / DEFAULT_DT))

    def bare_loop():
        q, vv = q_stand.copy(), np.zeros(nv)
        for _ in range(steps):
            a = pin.aba(m, d, q, vv, tau)
            vv = vv + DEFAULT_DT * a
            q = q + DEFAULT_DT * vv
        return q

    rtf, rtf_bare, rtf_ratio, rtf_cpu, rtf_cpu_bare = [], [], [], [], []
    for _ in range(3 if quick else 5):
        t0, c0 = time.perf_counter(), time.process_time()
        sim.run(q_stand, np.zeros(nv), duration, log_every=10**9, stop_on_fall=False)
        w_sim, c_sim = time.perf_counter() - t0, time.process_time() - c0
        t0, c0 = time.perf_counter(), time.process_time()
        bare_loop()
        w_bare, c_bare = time.perf_counter() - t0, time.process_time() - c0
        rtf.append(duration / w_sim)
        rtf_bare.append(duration / w_bare)
        rtf_ratio.append(w_sim / w_bare)
        rtf_cpu.append(duration / c_sim)
        rtf_cpu_bare.append(duration / c_bare)
    us = 1e6

    def met(ok: bool) -> str:
        return "met" if ok else "NOT met"

    rtf_c = float(np.median(rtf_cpu))
    return [
        entry("multibody: dynamics evaluation, 4 contacts loaded", t_sim * us, "us",
              "bare pin.aba, same count, same run", t_aba * us,
              f"median interleaved ratio {r_stand:.2f}; goal <= 3 {met(r_stand <= 3)}; {path}"),
        entry("multibody: dynamics evaluation, in flight", t_air * us, "us",
              "bare pin.aba, same count, same run", t_aba2 * us,
              f"median interleaved ratio {r_air:.2f}; goal <= 3 {met(r_air <= 3)}; {path}"),
        entry("multibody: Simulator.step, 4 contacts loaded", t_step * us, "us",
              "bare pin.aba, same count, same run", t_aba3 * us,
              f"median interleaved ratio {r_step:.2f} (no goal); {path}"),
        entry("multibody: evaluation with bristle friction (default)", t_br * us, "us",
              "same with regularised Coulomb, same run", t_co * us,
              f"median interleaved ratio {r_br:.2f}; {path}"),
        entry("multibody: evaluation, compiled kernel vs pure Python", t_k * us, "us",
              "pure-Python fallback evaluation, same run", t_py * us,
              f"median interleaved ratio {r_k:.2f} (lower = kernel faster); {path}"),
        entry("multibody: pure-Python evaluation (no-compiler fallback)", t_py2 * us, "us",
              "bare pin.aba, same count, same run", t_aba4 * us,
              f"median interleaved ratio {r_py:.2f}; the fallback does not meet <= 3"),
        entry(f"multibody: passive real-time factor, dt={DEFAULT_DT:g} s",
              float(np.median(rtf)), "x real time", "bare aba+Euler python loop, same steps",
              float(np.median(rtf_bare)),
              f"wall time (load-sensitive); goal >= 20x; simulator wall / bare-loop wall = "
              f"{np.median(rtf_ratio):.2f}; {path}"),
        entry(f"multibody: passive real-time factor (CPU time), dt={DEFAULT_DT:g} s",
              rtf_c, "x real time", "bare aba+Euler python loop, same steps",
              float(np.median(rtf_cpu_bare)),
              f"goal >= 20x {met(rtf_c >= 20)}; process CPU time; {path}"),
    ]
