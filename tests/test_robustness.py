"""The robustness battery (issue 9): its machinery on a stand-in evaluator (fast), the
scenario hooks on real simulators, and the full battery on the real walk (slow)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from slipctl import robustness as rb
from slipctl.errors import ParameterError
from slipctl.gait.scenario import Push, Scenario, single_stance_middle

REPO = Path(__file__).resolve().parents[1]


class FakeWalk:
    """A stand-in evaluator: a push survives below a threshold per direction; named cases
    fail; records every call."""

    def __init__(self, forward=23.4, backward=12.1, failing=("mass_x1.1",)):
        self.limits = {"forward": forward, "backward": backward}
        self.failing = set(failing)
        self.calls: list[str] = []

    def __call__(self, case, steps_required, speed):
        self.calls.append(case.name)
        sc = case.scenario
        if sc.push is not None:
            ok = sc.push.impulse <= self.limits[sc.push.direction]
        else:
            ok = case.name not in self.failing
        done = steps_required if ok else 3
        return rb.CaseOutcome(
            case.name, case.group, ok, case.figure, done, steps_required, not ok,
            math.nan if ok else 1.5, "" if ok else "fake fall", 0.0,
        )


def _lc_slip():
    from slipctl.templates.slip import simulate_slip

    lc = rb._limit_cycle(1.2)
    return simulate_slip(lc.params, lc.state0, n_steps=rb.PUSH_STEP + 2)


@pytest.fixture(scope="module")
def slip():
    return _lc_slip()


@pytest.mark.parametrize("per_round", [1, 3])
def test_push_bisection_brackets_the_threshold(per_round):
    fake = FakeWalk()

    def survives(imps):
        return [fake(rb.push_case(i, "forward"), 12, 1.2) for i in imps]

    res = rb.largest_push("forward", survives, hi=60.0, tol=0.5, per_round=per_round)
    assert res.largest_survived_ns <= 23.4 < res.smallest_fallen_ns
    assert res.smallest_fallen_ns - res.largest_survived_ns <= 0.5
    # every trial is consistent with the threshold, and was evaluated
    assert all(ok == (imp <= 23.4) for imp, ok in res.trials)
    assert len(fake.calls) == len(res.trials)
    # k-ary search needs fewer rounds: log_(k+1)(60/0.5) rounds after the two end points
    rounds = (len(res.trials) - 2) / per_round
    assert rounds <= math.ceil(math.log(60 / 0.5, per_round + 1)) + 1


def test_push_bisection_edge_cases():
    always = lambda imps: [  # noqa: E731
        rb.CaseOutcome("p", "push", True, ("impulse", i, "N·s"), 12, 12, False, math.nan, "", 0)
        for i in imps
    ]
    never = lambda imps: [  # noqa: E731
        rb.CaseOutcome("p", "push", False, ("impulse", i, "N·s"), 1, 12, True, 0.4, "x", 0)
        for i in imps
    ]
    top = rb.largest_push("backward", always, hi=40.0)
    assert (top.largest_survived_ns, top.smallest_fallen_ns) == (40.0, None)
    none = rb.largest_push("backward", never, hi=40.0)
    assert none.largest_survived_ns is None and none.smallest_fallen_ns == 0.0
    with pytest.raises(ParameterError, match="tol"):
        rb.largest_push("forward", always, hi=40.0, tol=0.0)


def test_battery_cases_are_the_issue_list(slip):
    cases = rb.battery_cases(slip)
    names = [c.name for c in cases]
    assert names == [
        "nominal",
        "mass_x0.9", "mass_x1.1",
        "contact_x0.5", "contact_x2",
        "midfoot_x0.5", "midfoot_x1.5",
        "step_up_1cm", "step_up_2cm", "step_down_1cm", "step_down_2cm",
        "noise",
    ]
    by = {c.name: c.scenario for c in cases}
    assert by["mass_x1.1"].mass_scale == 1.1 and by["contact_x0.5"].contact_stiffness_scale == 0.5
    assert by["step_down_2cm"].step_height == -0.02
    assert by["noise"].angle_noise_sd == pytest.approx(math.radians(0.1))
    assert by["noise"].velocity_noise_sd == pytest.approx(math.radians(1.0))
    # the terrain edge lies between the SLIP footholds of steps 2 and 3
    tds = [e for e in slip.events if e.kind == "touchdown"]
    c2, c3 = (float(e.state.contact_x[e.leg]) for e in tds[1:3])
    assert c2 < by["step_up_1cm"].step_x < c3


def test_run_battery_report_and_json(tmp_path):
    fake = FakeWalk()
    rep = rb.run_battery(steps_after=10, workers=1, push_tol=1.0, evaluator=fake)
    d = rep.as_dict()
    json.dumps(d)  # serialisable (NaN handled by to_json; here only finite or None)
    assert d["largest_push_forward_ns"] <= 23.4 < d["largest_push_forward_ns"] + 1.0
    assert d["largest_push_backward_ns"] <= 12.1 < d["largest_push_backward_ns"] + 1.0
    entries = {e["name"]: e for e in d["cases"]}
    assert entries["mass_x1.1"]["survived"] is False
    assert entries["mass_x1.1"]["fall_reason"] == "fake fall"
    assert entries["mass_x0.9"]["survived"] is True
    assert entries["push_forward"]["figure"]["unit"] == "N·s"
    assert all("survived" in e and "figure" in e for e in d["cases"])
    assert d["goals"] == {
        "push_10ns_both_ways": True,
        "all_mismatch_cases": False,
        "terrain_1cm_up_and_down": True,
    }
    assert d["steps_required"] == rb.PUSH_STEP + 10
    fig = rb.plot_report(rep)
    from slipctl.io.atomic import save_figure

    png = save_figure(fig, tmp_path / "r.png")
    assert png.stat().st_size > 10_000


def test_run_battery_validates():
    with pytest.raises(ParameterError, match="cases"):
        rb.run_battery(groups=["push", "wind"], evaluator=FakeWalk())
    with pytest.raises(ParameterError, match="steps_after"):
        rb.run_battery(steps_after=0, evaluator=FakeWalk())


# ----------------------------------------------------------------------------- scenario hooks
def test_push_is_the_requested_impulse_mid_single_stance(slip):
    sc = Scenario(push=Push(impulse=12.0, duration=0.08, step=2, direction="backward"))
    t_on, t_off = sc.push_window(slip)
    tm = single_stance_middle(slip, 2)
    assert t_on == pytest.approx(tm - 0.04) and t_off == pytest.approx(tm + 0.04)
    # the SLIP is in single stance over the whole push
    for t in np.linspace(t_on, t_off, 9):
        assert slip.sample(float(t)).phase == 1
    w = sc.external_wrench(slip)
    ts = np.arange(0.0, float(slip.t[-1]), 1e-4)
    fx = np.array([w(t)[0] for t in ts])
    assert np.sum(fx) * 1e-4 == pytest.approx(-12.0, rel=2e-3)  # impulse [N·s], backward
    assert fx.min() == pytest.approx(-12.0 / 0.08)


def test_scenario_simulator_mismatch_only_in_the_simulator():
    from slipctl.multibody import load_human

    human = load_human()
    sc = Scenario(mass_scale=1.1, contact_stiffness_scale=0.5, midfoot_stiffness_scale=1.5,
                  step_height=0.02, step_x=0.7)
    sim = sc.build_simulator(human, 1.80, 80.0, 1e-4, None)
    assert sim.human is not human
    assert sim.human.mass == pytest.approx(1.1 * human.mass, rel=1e-9)
    assert sim.human.midfoot_stiffness == pytest.approx(1.5 * human.midfoot_stiffness)
    assert sim.contact_params.stiffness == pytest.approx(0.5 * 2.0e8)
    assert sim.ground_height(0.69) == 0.0 and sim.ground_height(0.71) == 0.02
    assert sim.external_wrench is None
    # the controller's model is untouched
    assert human.mass == pytest.approx(load_human().mass)
    # same geometry (Winter: segment lengths depend on height only)
    q = human.standing_configuration()
    import pinocchio as pin

    for h in (human, sim.human):
        pin.framesForwardKinematics(h.model, h.data, q)
    for f in ("left_heel", "right_toe", "left_hip"):
        np.testing.assert_allclose(
            human.data.oMf[human.frame_id(f)].translation,
            sim.human.data.oMf[sim.human.frame_id(f)].translation,
            atol=1e-12,
        )


def test_cli_robustness_bad_cases_is_one_line():
    proc = subprocess.run(
        [sys.executable, "-m", "slipctl", "robustness", "--cases", "nonsense"],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "nonsense" in lines[0] and "Traceback" not in proc.stderr


# ----------------------------------------------------------------------------- the real battery
@pytest.mark.slow
def test_real_battery_quick_runs_and_reports(tmp_path):
    """Two real walks (nominal, noise) through the CLI: the JSON has one entry per case."""
    proc = subprocess.run(
        [sys.executable, "-m", "slipctl", "robustness", "--quick", "--cases", "nominal,noise",
         "--workers", "1", "--json", "--out", str(tmp_path), "--quiet"],
        cwd=REPO, capture_output=True, text=True, timeout=900,
    )
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert [e["name"] for e in d["cases"]] == ["nominal", "noise"]
    for e in d["cases"]:
        assert isinstance(e["survived"], bool) and e["steps_required"] == rb.PUSH_STEP + 2
    assert (tmp_path / "robustness.json").is_file() and (tmp_path / "robustness.png").is_file()


@pytest.mark.slow
def test_full_battery(tmp_path):
    """The whole battery (tens of walks; minutes): issue 9's goals — pushes of at least
    10 N·s both ways, every model-mismatch case, 1 cm terrain steps up and down (the figures
    go to README / docs/reliability.md)."""
    rep = rb.run_battery(workers=2)
    d = rep.as_dict()
    (tmp_path / "robustness.json").write_text(json.dumps(d, default=str))
    assert len(d["cases"]) == 14
    assert all(isinstance(e["survived"], bool) for e in d["cases"])
    assert d["goals"] == {
        "push_10ns_both_ways": True,
        "all_mismatch_cases": True,
        "terrain_1cm_up_and_down": True,
    }
    assert d["largest_push_forward_ns"] >= 10.0 and d["largest_push_backward_ns"] >= 10.0


def test_walk_sees_the_scenario():
    """0.3 s of walking: sensor noise changes the torques the controller commands (it sees
    another state), is reproducible with its seed; mismatch changes the simulated motion
    while the controller's model stays nominal."""
    from slipctl.gait.runner import walk

    lc = rb._limit_cycle(1.2)

    def run(sc):
        return walk(steps=1, limit_cycle=lc, max_time=0.3, scenario=sc).log

    nominal = run(None)
    noise = Scenario(angle_noise_sd=math.radians(0.1), velocity_noise_sd=math.radians(1.0))
    a, b = run(noise), run(noise)
    assert a["tau"].tobytes() == b["tau"].tobytes()
    assert not np.array_equal(a["tau"], nominal["tau"])
    heavy = run(Scenario(mass_scale=1.1))
    n = min(len(heavy), len(nominal))
    # heavier body, same controller: it sinks relative to the nominal walk
    assert heavy["torso_com"][n - 1, 1] < nominal["torso_com"][n - 1, 1]
    assert heavy.meta["scenario"]["mass_scale"] == 1.1
