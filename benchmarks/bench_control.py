"""Controller-tick cost, each figure as a ratio to one ``pin.aba`` call of the same model
measured in the same run (the physical anchor of PINOCCHIO_NOTES §7).

* single stance (eqns 38-46), flat-foot and pin control models, swing torques given;
* double stance (eqns 47-58), flat-foot control model, ``proportional`` and ``min_effort``
  sharing through the torque-sharing QP;
* the smooth walk's whole-body QP tick (``slipctl.control.wbc``), replayed from a short walk
  (goal <= 300 us).

Each tick is one ``compute`` call at a realistic state (inverse kinematics on the SLIP, contacts
measured by the simulator), including the torque-sharing QP. Goal: median ≤ 100 µs on the
reference box, i.e. a ratio of ≈ 30 × ``pin.aba`` (3.3 µs there); p99 is reported too.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
from _harness import Entry, entry, wall_cpu_times  # noqa: E402

from slipctl.control.double_stance import DoubleStanceController  # noqa: E402
from slipctl.control.stance import StanceController  # noqa: E402
from slipctl.control.targets import TorsoGains  # noqa: E402
from slipctl.multibody import Simulator, load_human  # noqa: E402


def _states(human):
    """``[single, double flat, double experiment, double flat infeasible]``, each ``(q, v,
    SLIP sample)``: the start states of the single- and double-stance tracking experiments
    (SLIP + IK); a double-stance state with both feet flat (IK on the SLIP's mid double
    stance, trailing foot 0.10 m behind the COM, leading foot 0.05 m ahead, each pressed in
    for its SLIP leg's vertical force) where the proportional QP of eqns 53-55 is feasible;
    and one with the feet 0.15 m either side, where it is not (the tick falls back to
    min-effort, the proportional rows conflicting with the pads' friction cones)."""
    from slipctl.commands.stance import initial_state, phase_window, slip_trajectory
    from slipctl.multibody.ik import FootPlacement, flat_foot_penetration, state_from_slip

    tr = slip_trajectory("millard2011_walk", use_planner=False)
    out = []
    for phase in ("single", "double"):
        win = phase_window(tr, phase)
        q, v, t0 = initial_state(human, tr, phase, win)
        out.append((q, v, tr.sample(t0)))
    s = tr.sample(0.5 * (win["t_start"] + win["t_end"]))
    f = [max(float(s.leg_forces[i, 1]), 0.0) for i in (win["trail"], win["lead"])]
    pen = [flat_foot_penetration(x, human) for x in f]
    for behind, ahead, at in ((0.10, 0.05, 1), (0.15, 0.15, 3)):
        feet = [
            FootPlacement("left", s.pos[0] - behind, height=-pen[0]),
            FootPlacement("right", s.pos[0] + ahead, height=-pen[1]),
        ]
        res = state_from_slip(human, s.pos, s.vel, feet)
        out.insert(at, (res.q, res.v, s))
    return out


def _entries(name: str, fn, repeat: int, aba: tuple[float, float], note: str) -> list[Entry]:
    """Median and p99, wall and CPU, of one controller tick, each against ``pin.aba``."""
    wall, cpu = wall_cpu_times(fn, repeat)
    us = 1e6
    out = []
    for clock, ts, base in (("wall", wall, aba[0]), ("CPU", cpu, aba[1])):
        med, p99 = ts[len(ts) // 2], ts[int(0.99 * len(ts))]
        out.append(
            entry(f"{name}, median {clock}", med * us, "us", f"pin.aba ({clock})", base * us, note)
        )
        out.append(
            entry(f"{name}, p99 {clock}", p99 * us, "us", f"pin.aba ({clock})", base * us, "tail")
        )
    return out


def _wbc_entries(aba: tuple[float, float], quick: bool) -> list[Entry]:
    """The whole-body QP tick of the smooth walk (slipctl.control.wbc), replayed.

    A short smooth walk records the inputs of every 1 kHz tick; a fresh controller then
    solves the same ticks in order (so the per-contact-set QPs warm-start as in the walk).
    """
    from slipctl.control import wbc as wbc_mod
    from slipctl.gait.runner import slip_gait_for, walk
    from slipctl.gait.smooth import SmoothParameters

    ticks = []
    compute = wbc_mod.WholeBodyController.compute

    def record(self, q, v, ref, dt=1e-3):
        ticks.append((q.copy(), v.copy(), ref))
        return compute(self, q, v, ref, dt)

    wbc_mod.WholeBodyController.compute = record
    try:
        res = walk(steps=2, limit_cycle=slip_gait_for(1.2), max_time=0.3 if quick else 0.8)
    finally:
        wbc_mod.WholeBodyController.compute = compute
    ctrl = wbc_mod.WholeBodyController(res.human, SmoothParameters().wbc)
    solve_time = []
    solve = ctrl._solve

    def timed_solve(*args):
        t0 = time.perf_counter()
        try:
            return solve(*args)
        finally:
            solve_time.append(time.perf_counter() - t0)

    ctrl._solve = timed_solve
    wall, cpu = [], []
    for _ in range(1 if quick else 3):
        ctrl.reset()
        for q, v, ref in ticks:
            t0, c0 = time.perf_counter(), time.process_time()
            ctrl.compute(q, v, ref)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    wall.sort()
    cpu.sort()
    solve_time.sort()
    qp = solve_time[len(solve_time) // 2] * 1e6
    note = (
        f"goal <= 300 us; {len(ticks)} ticks of a {res.sim_time:.2f} s smooth walk replayed in "
        f"order; proxsuite update+solve median {qp:.0f} us of it; session 2: 535 -> ~295 us "
        "(bit-identical), session 3: compiled QP assembly (slipctl.control._wbc_kernel, "
        "equal to 1e-12, not bit for bit) -> ~185 us"
    )
    out = []
    us = 1e6
    for clock, ts, base in (("wall", wall, aba[0]), ("CPU", cpu, aba[1])):
        med, p99 = ts[len(ts) // 2], ts[int(0.99 * len(ts))]
        out.append(
            entry(
                f"whole-body QP tick, median {clock}",
                med * us,
                "us",
                f"pin.aba ({clock})",
                base * us,
                note,
            )
        )
        out.append(
            entry(
                f"whole-body QP tick, p99 {clock}",
                p99 * us,
                "us",
                f"pin.aba ({clock})",
                base * us,
                "tail",
            )
        )
    return out


def benchmarks(quick: bool) -> list[Entry]:
    human = load_human()
    model, data = human.model, human.model.createData()
    sim = Simulator(human)
    n = 300 if quick else 3000
    q0, v0 = pin.neutral(model), np.zeros(model.nv)

    def aba20():
        for _ in range(20):
            pin.aba(model, data, q0, v0, v0)

    wall, cpu = wall_cpu_times(aba20, max(100, n // 10))
    aba = (wall[len(wall) // 2] / 20, cpu[len(cpu) // 2] / 20)
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    us = 1e6
    out = [
        entry(
            "pin.aba (11-dof human), wall",
            aba[0] * us,
            "us",
            "itself",
            aba[0] * us,
            f"baseline; load average {load} on {os.cpu_count()} cores",
        ),
        entry(
            "pin.aba (11-dof human), CPU",
            aba[1] * us,
            "us",
            "itself",
            aba[1] * us,
            "baseline (process time)",
        ),
    ]
    gains = TorsoGains.critically_damped(20.0)
    (q1, v1, ref1), (q2, v2, ref2), (q3, v3, ref3), (q4, v4, ref4) = _states(human)
    c1 = sim.contacts(q1, v1)
    sw = np.array([5.0, -3.0, 0.5])
    from slipctl.control._stance_kernel import load_kernel

    kern = "compiled tick" if load_kernel() is not None else "numpy tick (no compiler)"
    note = (
        f"goal median <= 100 us incl. everything (~30 x aba on the reference box, ~17 x aba "
        f"on the 2-core box where aba is ~5.8 us); {kern} (slipctl.control._stance_kernel); "
        "session 3: 135 -> 61 us pin, 147 -> 68 us flat"
    )
    for foot in ("flat", "pin"):
        ctrl = StanceController(human, "left", gains=gains, foot_model=foot)

        def tick(ctrl=ctrl):
            return ctrl.compute(0.0, q1, v1, ref1, c1, sw)

        out += _entries(f"single-stance tick, {foot} foot", tick, n, aba, note)
    out += _wbc_entries(aba, quick)
    c2 = sim.contacts(q2, v2)
    ds_note = (
        "goal median <= 100 us incl. the torque-sharing QP (~30 x aba on the reference box); "
        "both feet flat; flat-foot tick compiled (slipctl.control._double_stance_kernel); "
        "at the session-2 bench state (the experiment's start) 275 us then, ~104 us now"
    )
    for sharing, kernel in (("proportional", True), ("min_effort", True), ("proportional", False)):
        ctrl = DoubleStanceController(human, sharing, gains=gains, foot_model="flat")
        first = ctrl.compute(0.0, q2, v2, ref2, c2)  # builds the QP of this contact layout
        if not kernel:  # the QP's numpy path (what runs without a C compiler)
            for qps in ctrl._qp_cache.values():
                for qp in qps:
                    if qp is not None:
                        qp.use_kernel = False
        second = ctrl.compute(0.0, q2, v2, ref2, c2)

        def tick(ctrl=ctrl):
            return ctrl.compute(0.0, q2, v2, ref2, c2)

        used = any(q.use_kernel and q._kern for qps in ctrl._qp_cache.values() for q in qps if q)
        how = "compiled QP kernel" if used else "numpy QP path"
        path = f"first tick {first.qp.solver}, then {second.qp.solver}; status {first.status}"
        name = f"double-stance tick, {sharing}" + ("" if kernel else ", numpy QP")
        out += _entries(name, tick, n, aba, f"{ds_note}; {how} ({path})")
    # the controller as `slipctl stance --phase double` runs it, at that run's start state
    # (feet on one pad each: roll tasks, the min-effort QP with slacks)
    from slipctl.commands import stance as stance_cmd

    c3 = sim.contacts(q3, v3)
    ctrl = DoubleStanceController(
        human,
        "min_effort",
        gains=gains,
        foot_model="flat",
        roll_gains=stance_cmd.ROLL_GAINS,
        roll_weight=stance_cmd.ROLL_WEIGHT,
        contact_damping=stance_cmd.CONTACT_DAMPING,
        pad_load_threshold=stance_cmd.PAD_LOAD_THRESHOLD,
    )
    first = ctrl.compute(0.0, q3, v3, ref3, c3)

    def tick(ctrl=ctrl):
        return ctrl.compute(0.0, q3, v3, ref3, c3)

    note = (
        "the double-stance experiment's controller (roll tasks, contact damping, pad-load "
        f"threshold) at its start state; rolling feet {len(ctrl._rolling)}, status "
        f"{first.status}, QP {first.qp.solver}"
    )
    out += _entries("double-stance tick, experiment settings", tick, n, aba, note)
    # the proportional QP infeasible: the compiled active set gives up, proxsuite reports it,
    # then the min-effort QP (what every rolling-foot tick of the experiment would pay
    # without its roll tasks)
    c4 = sim.contacts(q4, v4)
    ctrl = DoubleStanceController(human, "proportional", gains=gains, foot_model="flat")
    first = ctrl.compute(0.0, q4, v4, ref4, c4)

    def tick(ctrl=ctrl):
        return ctrl.compute(0.0, q4, v4, ref4, c4)

    note = f"feet flat 0.15 m either side of the COM; status {first.status} (not a goal)"
    out += _entries(
        "double-stance tick, proportional infeasible", tick, max(30, n // 30), aba, note
    )
    return out


if __name__ == "__main__":
    for e in benchmarks(quick="--quick" in sys.argv):
        print(f"{e.name:48s} {e.value:9.1f} {e.unit}  x{e.ratio:6.1f} {e.baseline}  {e.note}")
