"""Closed-loop walking speed: real-time factor of ``walk`` (smooth controller) with its cost
split between simulation, control and planning, next to the passive simulator in the same run;
and the simulator's block step (``Simulator.step_many``, the torque held over a control period)
against single ``Simulator.step`` calls.

A real-time factor is simulated time / wall time (goal >= 2x: 10 s of walking in <= 5 s, i.e.
the whole loop <= 0.5 s per simulated s).
"""

from __future__ import annotations

import time

import numpy as np
from _harness import Entry, entry, median_time


def benchmarks(quick: bool) -> list[Entry]:
    from slipctl.gait.runner import CONTROL_DT, WALK_SIM_DT, slip_gait_for, walk
    from slipctl.multibody import Simulator, load_human

    lc = slip_gait_for(1.2)
    # the measure: 10 s of walking (16 steps at 1.2 m/s; the first 0.6 s with --quick)
    horizon = 0.6 if quick else 10.0
    res = walk(steps=20, limit_cycle=lc, max_time=horizon)
    sim_t = res.sim_time
    tm = res.timing
    loop = tm["loop"]
    rtf = sim_t / loop
    # baseline: the passive simulator (no controller) over the same simulated time and step
    human = load_human()
    sim = Simulator(human, dt=WALK_SIM_DT)
    path = sim.step_many_path
    q0 = human.standing_configuration(height_above_ground=0.001)
    t0 = time.perf_counter()
    r0 = sim.run(q0, np.zeros(human.nv), sim_t, stop_on_fall=False)
    passive_wall = time.perf_counter() - t0
    passive_rtf = (r0.steps * WALK_SIM_DT) / passive_wall
    decim = int(round(CONTROL_DT["smooth"] / WALK_SIM_DT))
    note = (f"smooth walk, {sim_t:.2f} s simulated at dt {WALK_SIM_DT:g} s, control 1 kHz, "
            f"simulator steps in blocks of {decim} (step_many: {path})")
    out = [
        entry("walk closed-loop real-time factor", rtf, "x real time",
              "passive Simulator.run real-time factor", passive_rtf,
              note=f"goal >= 2 ({'met' if rtf >= 2.0 else 'not met'}); {note}; fell={res.fell}"),
    ]
    for part in ("simulation", "control", "planning"):
        out.append(entry(f"walk wall time per simulated s: {part}", tm[part] / sim_t, "s/s",
                         "whole closed loop per simulated s", loop / sim_t,
                         note="ratio = share of the loop"))
    other = loop - tm["simulation"] - tm["control"] - tm["planning"]
    out.append(entry("walk wall time per simulated s: runner (log, schedule, contacts)",
                     other / sim_t, "s/s", "whole closed loop per simulated s", loop / sim_t,
                     note="the loop minus simulation, control and planning; ratio = share"))
    # the block step against single steps, on a loaded standing state (4 pads in contact)
    q = human.standing_configuration(height_above_ground=-0.003)
    v, tau = np.zeros(human.nv), np.zeros(human.nv)
    reps = 200 if quick else 1000
    a, b = Simulator(human, dt=WALK_SIM_DT), Simulator(human, dt=WALK_SIM_DT)

    def singles():
        for _ in range(reps):
            qq, vv = q, v
            for _ in range(decim):
                qq, vv, _c = a.step(qq, vv, tau)

    def blocks():
        for _ in range(reps):
            b.step_many(q, v, tau, decim)

    t_single = median_time(singles, repeat=5) / (reps * decim)
    t_block = median_time(blocks, repeat=5) / (reps * decim)
    out.append(entry(f"Simulator.step_many per step (blocks of {decim})", t_block * 1e6, "us",
                     "Simulator.step per step", t_single * 1e6,
                     note=f"{path}; same doubles as step() (tests/test_step_many.py); "
                          "ratio < 1 = faster"))
    return out
