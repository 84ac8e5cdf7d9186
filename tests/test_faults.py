"""Faults during a run (issue 9): the simulator stops on a non-finite state or a fall with a
structured result and the log so far; a walk interrupted by Ctrl-C still writes its log,
plots and animation up to that point; output files are written atomically.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from slipctl.errors import RunInterrupted


@pytest.fixture(scope="module")
def human():
    from slipctl.multibody import load_human

    return load_human()


# ----------------------------------------------------------------------------- simulator
def test_non_finite_state_stops_with_the_log_so_far(human):
    from slipctl.multibody import Simulator

    sim = Simulator(human)
    q0 = human.standing_configuration(height_above_ground=0.2)
    calls = []

    def runaway(t, q, v, contacts):
        calls.append(t)
        tau = np.zeros(human.nv)
        if t >= 0.01:  # finite for 50 steps, then a torque that overflows the state
            tau[human.actuated_v] = 1e305
        return tau

    r = sim.run(q0, np.zeros(human.nv), 1.0, controller=runaway, stop_on_fall=False)
    assert r.fell and r.fall_reason == "non-finite state"
    assert 0.01 <= r.fall_time < 0.02
    # the log holds the good samples up to the divergence, and a fall event
    assert len(r.log) >= 50 and np.isfinite(r.log["q"][:50]).all()
    assert r.log.time[-1] < r.fall_time
    assert [e["reason"] for e in r.log.events_of("fall")] == ["non-finite state"]
    assert r.steps == len(calls)


@pytest.mark.parametrize(
    "criteria,pitch,expect",
    [
        # torso COM ~1.48 m in the air: below a 1.6 m threshold
        ({"min_torso_height": 1.6, "max_pitch": 1.2}, 0.0, "torso COM height"),
        ({"min_torso_height": 0.6, "max_pitch": 1.2}, 1.3, "pitch"),
    ],
)
def test_fall_criteria_stop_the_run(human, criteria, pitch, expect):
    from slipctl.multibody import Simulator
    from slipctl.multibody.simulator import FallCriteria

    sim = Simulator(human, fall=FallCriteria(**criteria))
    q0 = human.standing_configuration(height_above_ground=0.2)
    q0[human.idx_v("base_pitch")] += pitch
    r = sim.run(q0, np.zeros(human.nv), 0.5)
    assert r.fell and expect in r.fall_reason, r.fall_reason
    assert r.fall_time == pytest.approx(sim.dt)  # detected after the first step
    assert len(r.log) >= 1 and r.log.events_of("fall")
    assert np.isfinite(r.last_q).all()


def test_passive_collapse_is_a_structured_fall(human):
    from slipctl.multibody import Simulator

    sim = Simulator(human)
    r = sim.run(human.standing_configuration(), np.zeros(human.nv), 3.0, log_every=10)
    assert r.fell and 0.05 < r.fall_time < 3.0
    assert r.log.time[-1] == pytest.approx(r.fall_time)
    # the last logged state is the one that fell: below the threshold or pitched over
    q_last = r.log["q"][-1]
    assert q_last[1] < 0.6 or abs(q_last[2]) > 1.2 or "below the ground" in r.fall_reason
    np.testing.assert_array_equal(q_last, r.last_q)


# ----------------------------------------------------------------------------- walk
@pytest.fixture(scope="module")
def limit_cycle():
    # one limit-cycle search per test session (cached by slipctl.robustness)
    from slipctl.robustness import _limit_cycle

    return _limit_cycle(1.2)


def test_walk_knocked_over_stops_with_a_structured_result(limit_cycle):
    """A 100 N·s forward shove at the start: the walk stops early, says why, keeps the log."""
    from slipctl.gait.runner import walk
    from slipctl.gait.scenario import Push, Scenario

    sc = Scenario(name="shove", push=Push(impulse=100.0, duration=0.1, step=0))
    r = walk(steps=4, limit_cycle=limit_cycle, scenario=sc)
    assert r.fell and r.fall_reason and math.isfinite(r.fall_time)
    assert r.fall_time < 0.5
    assert r.log.time[-1] <= r.fall_time + 1e-9
    assert r.log.events_of("fall")[0]["reason"] == r.fall_reason
    assert np.isfinite(r.log["q"]).all()
    assert r.meta["scenario"]["push"]["impulse"] == 100.0
    # the torso was pushed forward of the SLIP before it fell
    dx = r.log["torso_com"][-1, 0] - r.log["slip_com"][-1, 0]
    assert dx > 0.05


class _InterruptAfter:
    """Wraps ``pin.aba`` as the simulator calls it (once per semi-implicit step, in
    ``Simulator.step`` and in ``Simulator.step_many``'s block loop; nothing else in a walk
    calls it): raises KeyboardInterrupt at call ``n``, i.e. in simulator step ``n`` (like a
    Ctrl-C)."""

    def __init__(self, original, n: int):
        self.original, self.n, self.calls = original, n, 0

    def __call__(self, *args, **kwargs):
        self.calls += 1
        if self.calls == self.n:
            raise KeyboardInterrupt
        return self.original(*args, **kwargs)


def _interrupt_simulator_step(monkeypatch, n: int) -> _InterruptAfter:
    from slipctl.multibody import simulator

    hook = _InterruptAfter(simulator.pin.aba, n)
    monkeypatch.setattr(simulator.pin, "aba", hook)
    return hook


def test_interrupted_walk_keeps_its_result(monkeypatch, limit_cycle):
    from slipctl.gait.runner import walk

    hook = _interrupt_simulator_step(monkeypatch, 1000)
    with pytest.raises(KeyboardInterrupt) as info:
        walk(steps=4, limit_cycle=limit_cycle)
    exc = info.value
    assert isinstance(exc, RunInterrupted)
    r = exc.partial
    assert r.meta["interrupted"] is True
    dt, dtc = r.meta["sim_dt"], r.meta["control_dt"]
    assert exc.time == pytest.approx(999 * dt)
    # the log ends at the last controller sample before the interrupted step
    assert r.log.time[-1] == pytest.approx(math.floor(999 * dt / dtc + 1e-9) * dtc, abs=1e-9)
    assert r.log.events_of("interrupted")
    assert hook.calls == 1000  # the block stopped at the interrupted step


@pytest.mark.slow
def test_interrupted_walk_command_writes_outputs(monkeypatch, tmp_path):
    """``slipctl walk --out DIR`` stopped by Ctrl-C: exit 130, log/plots/animation written,
    complete (the JSON parses, the NPZ loads), no temporary files left behind."""
    from slipctl import cli
    from slipctl.io.gaitlog import read_gaitlog

    _interrupt_simulator_step(monkeypatch, 1500)
    code = cli.main(["walk", "--steps", "4", "--out", str(tmp_path), "--quiet"])
    assert code == 130
    files = sorted(p.name for p in tmp_path.iterdir())
    assert not [f for f in files if ".tmp" in f or f.startswith(".")], files
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["interrupted"] is True
    pngs = [f for f in files if f.endswith(".png")]
    assert len(pngs) >= 3, files
    assert any(f.endswith(".html") for f in files), files
    npz = [p for p in tmp_path.iterdir() if p.suffix == ".npz"]
    assert npz
    log = read_gaitlog(npz[0])
    dt, dtc = log.meta["sim_dt"], log.meta["control_dt"]
    assert log.time[-1] == pytest.approx(math.floor(1499 * dt / dtc + 1e-9) * dtc, abs=1e-9)


# ----------------------------------------------------------------------------- atomic outputs
def test_atomic_write_failure_leaves_old_file_and_no_temp(tmp_path):
    from slipctl.io.atomic import atomic_path, write_json

    target = tmp_path / "report.json"
    write_json(target, {"a": 1})
    before = target.read_bytes()
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            tmp.write_text('{"a": 2, "half', encoding="utf-8")  # half-written ...
            raise KeyboardInterrupt  # ... then Ctrl-C
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json"]


def test_atomic_write_never_exposes_a_partial_file(tmp_path, monkeypatch):
    """While a writer is busy, the target either does not exist or has its old content."""
    from slipctl.io import atomic
    from slipctl.io.gaitlog import write_gaitlog_npz
    from slipctl.log import LogRecorder

    rec = LogRecorder()
    rec.declare("x", "m", ("a", "b"))
    for i in range(1000):
        rec.record(i * 1e-3, x=(i, -i))
    log = rec.finish({"run": 1})
    target = tmp_path / "log.npz"
    seen = []
    real_replace = os.replace

    def spy_replace(src, dst):
        seen.append(Path(dst).exists())
        assert Path(src).stat().st_size > 0
        real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", spy_replace)
    write_gaitlog_npz(log, target)
    assert seen == [False]  # the target appeared only through the rename

    def crash(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "replace", crash)
    before = target.read_bytes()
    with pytest.raises(OSError):
        write_gaitlog_npz(log, target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.npz"]


def test_interrupted_simulator_run_keeps_its_log(human):
    from slipctl.multibody import Simulator

    sim = Simulator(human)

    def ctrl(t, q, v, contacts):
        if t >= 0.05:
            raise KeyboardInterrupt
        return np.zeros(human.nv)

    q0 = human.standing_configuration(height_above_ground=0.2)
    with pytest.raises(KeyboardInterrupt) as info:
        sim.run(q0, np.zeros(human.nv), 1.0, controller=ctrl)
    exc = info.value
    assert isinstance(exc, RunInterrupted)
    r = exc.partial
    assert r.steps == 250 and exc.time == pytest.approx(0.05)
    assert r.log.time[-1] == pytest.approx(0.05 - sim.dt)
    assert r.log.events_of("interrupted")
    assert np.isfinite(r.log["q"]).all()


def test_recorder_drops_a_sample_cut_short():
    """A Ctrl-C inside LogRecorder.record (after one channel was written) does not count the
    sample: finish() keeps the complete samples only, and recording can go on."""
    from slipctl.log import LogRecorder

    class CtrlC:
        def __float__(self):
            raise KeyboardInterrupt

    rec = LogRecorder()
    rec.declare("a", "m")
    rec.declare("b", "m")
    rec.record(0.0, a=1.0, b=2.0)
    with pytest.raises(KeyboardInterrupt):
        rec.record(0.1, a=3.0, b=CtrlC())  # "a" is written, then the interrupt
    log = rec.finish()
    assert len(log) == 1 and log["a"].tolist() == [1.0] and log["b"].tolist() == [2.0]
    rec.record(0.2, a=5.0, b=6.0)
    log = rec.finish()
    assert log.time.tolist() == [0.0, 0.2] and log["a"].tolist() == [1.0, 5.0]
