"""Ctrl-C during ``slipctl stand`` / ``slipctl stance`` (issue 9, "nothing is lost").

The Ctrl-C is a ``KeyboardInterrupt`` raised by the controller at a chosen simulated time, so
the point of interruption is deterministic. Expected values come from that schedule (which
ticks ran, which samples the log keeps) and from an uninterrupted / later-interrupted run of
the same experiment (the partial outputs must be its prefix, bit for bit).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from slipctl import cli
from slipctl.errors import RunInterrupted

DT = 2e-4  #: simulator step of both commands here [s] (stand's DEFAULT_DT, stance's --dt)


def _no_temporaries(d) -> list[str]:
    files = sorted(p.name for p in d.iterdir())
    assert not [f for f in files if ".tmp" in f or f.startswith(".")], files
    return files


# ----------------------------------------------------------------------------------- stand
def _interrupting_standing_controller(monkeypatch, t_stop: float) -> None:
    """``slipctl stand``'s controller, raising KeyboardInterrupt at the first t >= t_stop."""
    from slipctl.commands import stand

    real = stand.standing_controller

    def factory(human, q_ref, *a, **k):
        inner = real(human, q_ref, *a, **k)

        def controller(t, q, v, contacts):
            if t >= t_stop - 0.5 * DT:
                raise KeyboardInterrupt
            return inner(t, q, v, contacts)

        return controller

    monkeypatch.setattr(stand, "standing_controller", factory)


def test_interrupted_stand_writes_its_outputs(monkeypatch, tmp_path, capsys):
    from slipctl.io.gaitlog import read_gaitlog

    _interrupting_standing_controller(monkeypatch, 0.1)
    part = tmp_path / "part"
    code = cli.main(["stand", "--duration", "1", "--out", str(part), "--json", "--quiet"])
    assert code == 130
    cap = capsys.readouterr()
    rep = json.loads(cap.out)
    assert "interrupted" in cap.err
    assert rep["interrupted"] is True and rep["fell"] is False
    # the controller raised at step 500 (t = 0.1 s): that state was reached, not logged
    assert rep["t_stop_s"] == pytest.approx(0.1, abs=1e-12)
    assert math.isfinite(rep["grf_over_bw_mean"])
    assert set(_no_temporaries(part)) == {"stand_grf.png", "stand_log.csv", "stand_report.json"}
    assert (part / "stand_grf.png").stat().st_size > 5000
    assert json.loads((part / "stand_report.json").read_text()) == rep
    log = read_gaitlog(part / "stand_log.csv")
    # one sample every 25 steps (5 ms): steps 0, 25, ..., 475 ran their logging before the
    # Ctrl-C at step 500
    np.testing.assert_allclose(log.time, 25 * DT * np.arange(20), atol=1e-12)
    assert log.events_of("interrupted")

    # the partial log is the prefix of an uninterrupted run's
    monkeypatch.undo()
    full = tmp_path / "full"
    code = cli.main(["stand", "--duration", "0.15", "--out", str(full), "--json", "--quiet"])
    assert code == 0
    rep_full = json.loads(capsys.readouterr().out)
    assert rep_full["interrupted"] is False
    assert rep_full["t_stop_s"] == pytest.approx(0.15, abs=1e-12)
    ref = read_gaitlog(full / "stand_log.csv")
    assert len(ref) > len(log)
    for name in log.data:
        np.testing.assert_array_equal(log[name], ref[name][: len(log)], err_msg=name)


def test_stand_interrupted_before_the_first_sample(monkeypatch, tmp_path, capsys):
    """Nothing simulated: no plot or log, but the report still says so; exit 130."""
    _interrupting_standing_controller(monkeypatch, 0.0)
    code = cli.main(["stand", "--duration", "1", "--out", str(tmp_path), "--json", "--quiet"])
    assert code == 130
    rep = json.loads(capsys.readouterr().out)
    assert rep["interrupted"] is True and rep["t_stop_s"] == 0.0
    assert "grf_over_bw_mean" not in rep
    assert _no_temporaries(tmp_path) == ["stand_report.json"]


# ---------------------------------------------------------------------------------- stance
def _interrupt_stance_at_tick(monkeypatch, n: int) -> None:
    """The stance controller raises KeyboardInterrupt at its ``n``-th call (0-based)."""
    from slipctl.control.stance import StanceController

    real = StanceController.compute
    calls = [0]

    def compute(self, *args, **kwargs):
        calls[0] += 1
        if calls[0] == n + 1:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(StanceController, "compute", compute)


def test_interrupted_stance_writes_its_outputs(monkeypatch, tmp_path, capsys):
    from slipctl.commands.stance import run_tracking

    _interrupt_stance_at_tick(monkeypatch, 100)
    code = cli.main(["stance", "--quick", "--out", str(tmp_path), "--json", "--quiet"])
    assert code == 130
    cap = capsys.readouterr()
    rep = json.loads(cap.out)
    assert "interrupted" in cap.err
    assert rep["interrupted"] is True and rep["completed"] is False
    assert rep["stop_reason"] == "interrupted"
    t0 = rep["t_start_s"]
    assert rep["ticks"] == 100  # ticks 0..99 ran; the 101st was interrupted
    assert rep["t_stop_s"] == pytest.approx(t0 + 99 * DT, abs=1e-12)
    assert rep["t_interrupted_s"] == pytest.approx(t0 + 100 * DT, abs=1e-12)
    assert set(_no_temporaries(tmp_path)) == {"summary.json", "tracking.npz", "tracking.png"}
    assert json.loads((tmp_path / "summary.json").read_text()) == {
        k: v for k, v in rep.items() if k != "files"
    }
    assert (tmp_path / "tracking.png").stat().st_size > 5000
    data = np.load(tmp_path / "tracking.npz")
    np.testing.assert_allclose(data["t"], t0 + DT * np.arange(100), atol=1e-12)

    # the same experiment interrupted later: the first 100 ticks are bit-identical
    monkeypatch.undo()
    _interrupt_stance_at_tick(monkeypatch, 150)
    with pytest.raises(KeyboardInterrupt) as info:
        run_tracking(quick=True)
    exc = info.value
    assert isinstance(exc, RunInterrupted)
    later = exc.partial
    assert later.summary["ticks"] == 150 and later.summary["interrupted"] is True
    assert exc.time == pytest.approx(t0 + 150 * DT, abs=1e-12)
    for key in ("t", "torso", "slip", "acc_cmd", "acc_pred", "tau", "grf"):
        np.testing.assert_array_equal(data[key], getattr(later, key)[:100], err_msg=key)
