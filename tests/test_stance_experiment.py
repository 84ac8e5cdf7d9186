"""The tracking experiment: CLI and example (quick horizon), acceptance figures (slow)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_example_runs_quick(tmp_path):
    sys.path.insert(0, str(ROOT / "examples"))
    import human_single_stance_tracking as ex

    s = ex.main(["--quick", "--out", str(tmp_path)])
    assert (tmp_path / "tracking.png").stat().st_size > 10_000
    assert s["completed"]
    assert s["max_distance_m"] < 1e-3 and s["max_pitch_error_deg"] < 0.5
    assert s["control_model_accel_error"] < 1e-8


def test_double_stance_example_runs_quick(tmp_path):
    """examples/human_double_stance_tracking.py --quick: the first 30 % of the double stance,
    tracked within the single-stance figures (< 1 mm, < 0.5°), a picture written."""
    sys.path.insert(0, str(ROOT / "examples"))
    import human_double_stance_tracking as ex

    s = ex.main(["--quick", "--quiet", "--out", str(tmp_path)])
    assert (tmp_path / "tracking.png").stat().st_size > 10_000
    assert s["phase"] == "double" and s["completed"]
    assert s["max_distance_m"] < 1e-3 and s["max_pitch_error_deg"] < 0.5
    assert s["control_model_accel_error"] < 1e-8


def test_cli_json_keys(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "slipctl",
            "stance",
            "--quick",
            "--json",
            "--quiet",
            "--out",
            str(tmp_path),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    for key in (
        "phase",
        "max_distance_m",
        "max_pitch_error_deg",
        "control_model_accel_error",
        "peak_joint_torque_nm",
    ):
        assert key in data
    assert data["phase"] == "single"


def test_cli_bad_input():
    out = subprocess.run(
        [sys.executable, "-m", "slipctl", "stance", "--dt", "1.0"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and "dt" in out.stderr


@pytest.mark.slow
def test_whole_single_stance_tracks_within_1mm():
    """Acceptance: the whole single stance of the planner's 1.2 m/s gait, compliant contact."""
    from slipctl.commands.stance import run_tracking

    s = run_tracking(phase="single", quick=False).summary
    assert s["completed"]
    assert s["max_distance_m"] < 1e-3
    assert s["max_pitch_error_deg"] < 0.5


@pytest.mark.slow
@pytest.mark.parametrize("sharing", ["proportional", "min_effort"])
def test_double_stance_runs(sharing):
    from slipctl.commands.stance import run_tracking

    s = run_tracking(phase="double", sharing=sharing, quick=True).summary
    assert s["control_model_accel_error"] < 1e-8


@pytest.mark.slow
@pytest.mark.parametrize("sharing", ["min_effort", "proportional"])
def test_whole_double_stance_tracks_within_1mm(sharing):
    """Acceptance: the whole double stance (from 50 %, where the Winter legs first reach the
    SLIP's contact points) of the planner's 1.2 m/s gait, compliant contact, feet rolling.

    Measured at commit time: max distance 0.454 mm, pitch 0.062 deg, peak torque 83.9 N·m,
    mean total vertical GRF 0.99 m (g + z̈_SLIP), |F_x| / F_z <= 0.69 per foot (the sim's
    friction is 0.8: no foot slides). Before the roll tasks: 34 ticks of 325, torques at the
    URDF limits (300 N·m), QP infeasible.
    """
    from slipctl.commands.stance import run_tracking, slip_trajectory
    from slipctl.multibody import load_human

    res = run_tracking(phase="double", sharing=sharing)
    s = res.summary
    assert s["completed"] and s["ticks"] == 325, s["stop_reason"]
    assert s["foot_model"] == "flat"
    assert s["max_distance_m"] < 1e-3
    assert s["max_pitch_error_deg"] < 0.5
    assert s["control_model_accel_error"] < 1e-8
    assert s["peak_joint_torque_nm"] < 120.0  # URDF limits 250-300 N·m
    # min-effort with the roll tasks (proportional rows cannot also hold while a foot rolls)
    status = "ok" if sharing == "min_effort" else "min_effort_fallback"
    assert s["status_counts"] == {status: 325}
    human = load_human()
    tr = slip_trajectory("millard2011_walk", robot=human)
    acc_z = np.array([tr.sample(min(t, s["t_end_s"] - 1e-9)).acc[1] for t in res.t])
    fz = res.grf[:, :, 1].sum(axis=1)
    expected = human.weight / 9.81 * (9.81 + acc_z)  # whole body moving like the SLIP
    assert abs(fz.mean() / expected.mean() - 1.0) < 0.05
    assert np.all(fz > 0.5 * expected) and np.all(fz < 1.6 * expected)
    ratio = np.abs(res.grf[:, :, 0]) / np.maximum(res.grf[:, :, 1], 1.0)
    assert ratio.max() < 0.75


@pytest.mark.slow
def test_double_stance_foot_model_is_passed_through():
    """``--foot-model pin`` reaches the double-stance controller and the JSON says so (it
    used to say "pin" while the controller ran "flat")."""
    from slipctl.commands.stance import run_tracking

    flat = run_tracking(phase="double", quick=True).summary
    pin_ = run_tracking(phase="double", foot_model="pin", quick=True).summary
    assert flat["foot_model"] == "flat" and pin_["foot_model"] == "pin"
    assert flat["max_distance_m"] != pin_["max_distance_m"]
