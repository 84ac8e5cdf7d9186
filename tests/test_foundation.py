"""Tests of the shared foundation: errors, validation helpers, GaitLog, atomic output, CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from slipctl import GaitLog, LogRecorder, ParameterError, SlipctlError
from slipctl._validate import (
    require_array,
    require_choice,
    require_int,
    require_positive,
    require_range,
)
from slipctl.io.atomic import atomic_path, to_json, write_json


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: require_positive("mass", -1.0, "kg"), "mass"),
        (lambda: require_positive("mass", 0.0, "kg"), "mass"),
        (lambda: require_positive("stiffness", float("nan")), "stiffness"),
        (lambda: require_positive("stiffness", "12"), "stiffness"),
        (lambda: require_positive("flag", True), "flag"),
        (lambda: require_range("angle", 2.0, 0.0, 1.5, "rad"), "angle"),
        (lambda: require_range("angle", 0.0, 0.0, 1.5, "rad", lo_open=True), "angle"),
        (lambda: require_int("steps", 2.5, 1), "steps"),
        (lambda: require_int("steps", 0, 1), "steps"),
        (lambda: require_array("q", np.zeros(3), (11,)), "q"),
        (lambda: require_array("q", [np.nan] * 11, (11,)), "q"),
        (lambda: require_choice("sharing", "equal", ("proportional", "min_effort")), "sharing"),
    ],
)
def test_validation_errors_name_parameter_value_and_range(call, name):
    with pytest.raises(ParameterError) as info:
        call()
    err = info.value
    assert isinstance(err, SlipctlError) and isinstance(err, ValueError)
    assert err.name == name
    assert str(err).startswith(f"{name}=")
    assert "expected" in str(err)


def test_validation_passes_good_values_through():
    assert require_positive("m", 3) == 3.0
    assert require_positive("m", 0.0, allow_zero=True) == 0.0
    assert require_range("a", 1.5, 0, 1.5) == 1.5
    assert require_int("n", np.int64(4), 1) == 4
    np.testing.assert_array_equal(require_array("v", [1, 2], (None,)), [1.0, 2.0])


def _small_log() -> GaitLog:
    rec = LogRecorder()
    rec.declare("q", "rad", labels=("hip", "knee"))
    rec.declare("energy", "J")
    for k in range(5):
        rec.record(0.01 * k, q=[k, -k], energy=10.0 + k)
    rec.event(0.02, "touchdown", side="left")
    return rec.finish(meta={"run": "test"})


def test_gaitlog_channels_units_labels_events():
    log = _small_log()
    assert len(log) == 5 and log.names == ["q", "energy"]
    assert log.unit("q") == "rad" and log.unit("energy") == "J"
    np.testing.assert_array_equal(log.column("q", "knee"), -np.arange(5))
    assert log["energy"].shape == (5,)
    assert math.isclose(log.duration, 0.04)
    assert log.events_of("touchdown") == [{"t": 0.02, "kind": "touchdown", "side": "left"}]
    part = log.slice(0.01, 0.03)
    assert len(part) == 3 and part.events_of("touchdown")
    assert log.equals(_small_log()) and not log.equals(part)
    with pytest.raises(ParameterError):
        log["nope"]
    with pytest.raises(ParameterError):
        log.column("q", "ankle")


def test_recorder_rejects_missing_or_extra_channels():
    rec = LogRecorder()
    rec.declare("a", "m")
    with pytest.raises(ParameterError):
        rec.record(0.0, b=1.0)
    rec.record(0.0, a=1.0)
    with pytest.raises(ParameterError):
        rec.declare("late", "s")


def test_recorder_copies_values():
    rec = LogRecorder()
    rec.declare("v", "m/s", labels=("x", "z"))
    buf = np.array([1.0, 2.0])
    rec.record(0.0, v=buf)
    buf[:] = 7.0  # a live buffer changed after recording must not change the log
    np.testing.assert_array_equal(rec.finish()["v"][0], [1.0, 2.0])


def test_atomic_write_leaves_no_partial_file(tmp_path):
    target = tmp_path / "r.json"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash mid-write")
    assert not target.exists() and list(tmp_path.iterdir()) == []
    write_json(target, {"x": np.float64(1.5), "n": np.int32(2), "bad": float("nan")})
    assert json.loads(target.read_text()) == {"x": 1.5, "n": 2, "bad": None}
    assert to_json({"a": np.arange(3)}) == '{"a": [0, 1, 2]}'


def test_atomic_write_has_ordinary_permissions(tmp_path):
    import os

    umask = os.umask(0o022)
    try:
        path = write_json(tmp_path / "p.json", {})
    finally:
        os.umask(umask)
    assert (path.stat().st_mode & 0o777) == 0o644


def test_cli_bad_command_line_is_one_line_exit_2():
    proc = subprocess.run(
        [sys.executable, "-m", "slipctl", "no-such-command"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "error" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_log_recorder_grows_and_rejects_misshapen_samples():
    """Buffers double past their first capacity with every sample kept; a value of the
    wrong shape for its channel is a ParameterError naming the channel (never broadcast)."""
    from slipctl.errors import ParameterError
    from slipctl.log import LogRecorder

    rec = LogRecorder()
    rec.declare("p", "m", ("x", "z"))
    rec.declare("f", "N")
    n = 3 * LogRecorder._CAPACITY0 + 5
    for i in range(n):
        rec.record(i * 1e-3, p=np.array([i, -i], dtype=float), f=float(i))
    log = rec.finish()
    assert len(log) == n and log["p"].shape == (n, 2)
    np.testing.assert_array_equal(log["p"][:, 0], np.arange(n))
    np.testing.assert_array_equal(log["f"], np.arange(n))
    np.testing.assert_array_equal(log.time, np.arange(n) * 1e-3)
    for bad in (dict(p=1.0, f=0.0), dict(p=(1.0, 2.0, 3.0), f=0.0), dict(p=(1.0, 2.0), f=(1.0,))):
        with pytest.raises(ParameterError) as exc:
            rec.record(1.0, **bad)
        assert exc.value.name in ("p", "f")
    assert len(rec.finish()) == n  # the rejected samples are not counted
