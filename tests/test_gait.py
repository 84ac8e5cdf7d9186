"""Walking runner: the paper's fall is reproduced; a short smooth walk runs; bad input is
rejected; the two examples run headless with --quick."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from slipctl.errors import ParameterError
from slipctl.gait.metrics import walk_metrics
from slipctl.gait.runner import walk

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def paper_run():
    return walk(steps=2, controller="paper")


def test_paper_controller_falls_before_double_stance(paper_run):
    m = walk_metrics(paper_run)
    assert m["fell"] is True
    assert m["double_stance_reached"] is False
    # the single stance before the end of swing is tracked well (paper: < 1 mm)
    assert m["first_single_stance_tracking_max_m"] < 1e-3
    # the zeroed swing targets saturate a joint (the torque spike of Fig. 9)
    assert max(m["peak_joint_torque_nm"].values()) >= 0.99 * 250.0
    assert "zero" in m["fall_reason"]


def test_smooth_short_walk_runs_and_reports():
    res = walk(steps=1)
    m = walk_metrics(res)
    assert m["steps_completed"] >= 1
    assert m["first_single_stance_tracking_max_m"] < 0.02
    assert m["torque_limit_exceeded"] is False
    assert set(m["peak_joint_torque_nm"]) == {
        f"{s}_{j}" for s in ("left", "right") for j in ("hip", "knee", "ankle")
    }
    # the schedule's first transition is the swing foot's touchdown (other events, e.g. a
    # recorded QP relaxation, may come earlier)
    sched = [e for e in res.log.events if e["kind"] in ("touchdown", "liftoff")]
    assert sched and sched[0]["kind"] == "touchdown"
    assert m["real_time_factor"] > 0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"speed": 5.0}, "speed"),
        ({"steps": 0}, "steps"),
        ({"controller": "pid"}, "controller"),
        ({"height": 3.0}, "height"),
        ({"control_dt": 3e-4, "sim_dt": 2e-4}, "control_dt"),
    ],
)
def test_bad_input_is_rejected(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        walk(**kwargs)


@pytest.mark.parametrize("script", ["paper_fall_reproduction.py", "human_walking.py"])
def test_examples_run_quick(tmp_path, script):
    out = tmp_path / script.removesuffix(".py")
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert {"grf.png", "torso_tracking.png", "joint_torques.png"} <= set(pngs)
    assert (out / "report.json").is_file()
