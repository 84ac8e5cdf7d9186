"""Issue 7's acceptance figures of a 20-step walk, asserted on ``walk_metrics`` output (shared
by the slow walking tests)."""

from __future__ import annotations


def check_acceptance(m: dict, steps: int = 20, min_corr: float = 0.9) -> None:
    """Steady state (from the third step): RMS < 5 mm, max < 20 mm, pitch within ±3°,
    torques within the URDF limits; per-foot vertical GRF double-humped, no landing spike
    above 1.5 BW, stride shape correlating with Winter's at >= ``min_corr`` (issue 7: 0.9)."""
    assert m["steps_completed"] == steps and m["fell"] is False
    assert m["torso_tracking_rms_m"] < 0.005
    assert m["torso_tracking_max_m"] < 0.020
    assert m["torso_pitch_max_deg"] < 3.0
    assert m["torque_limit_exceeded"] is False
    assert m["grf_double_humped"] is True
    assert m["impact_peak_bw"] <= 1.5
    assert m["grf_vertical_corr_winter"] >= min_corr
