"""The whole-body QP's documented relaxation and its recording (issue 9, "faults during a run").

* :class:`~slipctl.control.wbc.WholeBodyController`: a strict problem made infeasible (feet
  that must not fall while no ground force is allowed and the torques are ~0) is solved by
  the relaxation (joint-limit rows, then torque rows dropped, torques clipped): status
  ``*_RELAXED``, torques within the limits, the equality rows still met (checked with
  Pinocchio). A problem whose equality rows contradict each other (both pads of a spinning
  foot held by rolling rows) is infeasible even relaxed: ``NoSolutionFound``.
* :func:`slipctl.gait.runner.walk`: with tight torque limits some ticks need the relaxation;
  the ``qp_relaxed`` events (one at each start of a run of relaxed ticks, with its time and
  status) and ``meta["qp_relaxed_ticks"]`` (and the JSON figure) are compared with what the
  controller returned tick by tick; a QP that fails even relaxed stops the walk with a
  structured result (``fell``, time, reason, the log so far).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from slipctl.control.wbc import ContactPoint, WbcParameters, WbcReference, WholeBodyController
from slipctl.errors import NoSolutionFound
from slipctl.multibody import load_human

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
G = 9.81  #: [m/s²]
PADS = ("left_heel", "left_metatarsal", "right_heel", "right_metatarsal")


@pytest.fixture(scope="module")
def human():
    return load_human()


def _standing(human):
    return human.standing_configuration(knee_flexion=0.3, height_above_ground=-0.002)


def _unloaded_feet():
    """Both feet flat and held still, but no normal force allowed (``fz_max = 0``)."""
    return tuple(ContactPoint(name, fz_max=0.0, tangential=name.endswith("heel")) for name in PADS)


def _heel_acc_bound(human, q, tau_max):
    """At ``v = 0`` with no ground force, the rigid-foot model (midfoot locked) gives the left
    heel the vertical acceleration ``c0 + G τ`` [m/s²] for actuated torques ``τ``. Returns
    ``(c0, min over |τ_i| <= tau_max_i of |c0 + G τ|)`` computed with Pinocchio (crba,
    gravity, Jacobian), independently of the QP."""
    m, d = human.model, human.model.createData()
    M = pin.crba(m, d, q)
    M = np.triu(M) + np.triu(M, 1).T
    grav = pin.computeGeneralizedGravity(m, d, q)
    Minv = np.linalg.inv(M)
    act, mf = list(human.actuated_v), list(human.midfoot_v)
    # lock: a_mf = 0 fixes the midfoot torques u as an affine function of τ
    #   a = M⁻¹ (S_actᵀ τ + S_mfᵀ u − g),  (M⁻¹)[mf, mf] u = (M⁻¹ g)[mf] − (M⁻¹)[mf, act] τ
    K = Minv[np.ix_(mf, mf)]
    u0 = np.linalg.solve(K, (Minv @ grav)[mf])
    U = -np.linalg.solve(K, Minv[np.ix_(mf, act)])
    a0 = Minv[:, mf] @ u0 - Minv @ grav
    A = Minv[:, act] + Minv[:, mf] @ U
    J = pin.computeFrameJacobian(m, d, q, human.frame_id("left_heel"), LWA)
    c0, row = float(J[2] @ a0), J[2] @ A
    return c0, abs(c0) - float(np.abs(row) @ tau_max)


def test_infeasible_strict_qp_is_relaxed(human):
    scale = 1e-4
    q, v = _standing(human), np.zeros(human.nv)
    effort = np.asarray(human.effort_limit, dtype=float)[list(human.actuated_v)]
    tau_max = scale * effort  # 0.025–0.03 N·m
    # The strict problem is infeasible: with ~zero torque and no ground force the body falls
    # freely (every point at -g), but the contact rows ask for zero heel acceleration.
    c0, margin = _heel_acc_bound(human, q, tau_max)
    assert c0 == pytest.approx(-G, abs=1e-6)
    assert margin > 9.0  # |heel z-acceleration| >= 9 m/s² for every admissible torque

    wbc = WholeBodyController(human, WbcParameters(torque_limit_scale=scale))
    cmd = wbc.compute(q, v, WbcReference(np.zeros(3), _unloaded_feet()))
    assert cmd.status.endswith("_RELAXED"), cmd.status
    tau = cmd.tau[list(human.actuated_v)]
    assert np.all(np.abs(tau) <= tau_max * (1 + 1e-12))
    assert np.abs(tau).max() == pytest.approx(tau_max.max())  # clipped: the limits bind
    # what the relaxation keeps: no ground force, the contact rows and the base rows
    f = np.array([cmd.contact_forces[n] for n in PADS])
    assert np.abs(f).max() < 1e-6
    m, d = human.model, human.model.createData()
    pin.forwardKinematics(m, d, q, v, cmd.accel)
    pin.updateFramePlacements(m, d)
    for name in PADS:
        acc = pin.getFrameClassicalAcceleration(m, d, human.frame_id(name), LWA).linear
        assert abs(acc[2]) < 1e-5, name
    base = pin.rnea(m, d, q, v, cmd.accel)[:3]  # = Σ Jᵀ f on the base = 0
    assert np.abs(base).max() < 1e-4
    assert abs(cmd.accel[human.midfoot_v]).max() < 1e-8  # the rigid-foot model's lock

    # control: the same problem with the URDF limits is feasible without relaxation
    # (the torques it needs, ~58 N·m, are below the efforts, 250–300 N·m)
    cmd = WholeBodyController(human).compute(q, v, WbcReference(np.zeros(3), _unloaded_feet()))
    assert not cmd.status.endswith("_RELAXED"), cmd.status


def test_qp_infeasible_even_relaxed_raises(human):
    """Heel and metatarsal both held by rolling (x, z) rows on a foot spinning at ω: the four
    rows ask the rigid foot for point accelerations differing by a rigid field, but a spinning
    body's points differ by the centripetal ``−ω² r`` too, so the rows contradict each other
    by ``ω² |r|`` (≈ 1.4 m/s² here); no inequality is involved, so no relaxation helps."""
    q = _standing(human)
    v = np.zeros(human.nv)
    v[human.idx_v("base_pitch")] = 3.0  # [rad/s], every segment spins with it
    m, d = human.model, human.model.createData()
    pin.framesForwardKinematics(m, d, q)
    r = (
        d.oMf[human.frame_id("left_metatarsal")].translation
        - d.oMf[human.frame_id("left_heel")].translation
    )
    assert 3.0**2 * np.linalg.norm(r[[0, 2]]) > 1.0  # the contradiction [m/s²]
    both_rolling = (ContactPoint("left_heel"), ContactPoint("left_metatarsal"))
    with pytest.raises(NoSolutionFound) as info:
        WholeBodyController(human).compute(q, v, WbcReference(np.zeros(3), both_rolling))
    assert "whole-body QP failed" in str(info.value)
    # control: the second pad by its height row only (as the walking controller does) solves
    one_rolling = (ContactPoint("left_heel"), ContactPoint("left_metatarsal", tangential=False))
    cmd = WholeBodyController(human).compute(q, v, WbcReference(np.zeros(3), one_rolling))
    assert np.isfinite(cmd.tau).all()
    # and without spin the four rows agree
    v[:] = 0.0
    cmd = WholeBodyController(human).compute(q, v, WbcReference(np.zeros(3), both_rolling))
    assert np.isfinite(cmd.tau).all()


# --------------------------------------------------------------------------- the walk runner
@pytest.fixture(scope="module")
def limit_cycle():
    from slipctl.robustness import _limit_cycle

    return _limit_cycle(1.2)


def _walk_with_spy(monkeypatch, limit_cycle, scale: float, max_time: float):
    """A short smooth walk with torque limits ``scale`` × URDF; returns the result and the
    controller's ``(t, status)`` per tick, recorded by a wrapper around its compute()."""
    from slipctl.gait.runner import walk
    from slipctl.gait.smooth import SmoothParameters, SmoothWalkController

    seen: list[tuple[float, str]] = []
    real = SmoothWalkController.compute

    def compute(self, t, *args, **kwargs):
        cmd = real(self, t, *args, **kwargs)
        seen.append((t, str(cmd.status)))
        return cmd

    monkeypatch.setattr(SmoothWalkController, "compute", compute)
    params = SmoothParameters(wbc=WbcParameters(torque_limit_scale=scale))
    r = walk(steps=1, limit_cycle=limit_cycle, max_time=max_time, params=params)
    monkeypatch.undo()
    return r, seen


def test_walk_records_each_relaxation(monkeypatch, limit_cycle, human):
    from slipctl.gait.metrics import walk_metrics

    scale = 0.5
    r, seen = _walk_with_spy(monkeypatch, limit_cycle, scale, 0.4)
    assert not r.fell, r.fall_reason
    relaxed = [s.endswith("_RELAXED") for _, s in seen]
    # expected events: each tick that is relaxed while the previous one was not
    starts = [
        (t, s) for k, (t, s) in enumerate(seen) if relaxed[k] and (k == 0 or not relaxed[k - 1])
    ]
    assert sum(relaxed) > 0, "torque limits at 50 % no longer force the relaxation"
    events = r.log.events_of("qp_relaxed")
    assert [(e["t"], e["status"]) for e in events] == starts
    assert r.meta["qp_relaxed_ticks"] == sum(relaxed)
    assert r.log.meta["qp_relaxed_ticks"] == sum(relaxed)
    assert walk_metrics(r)["qp_relaxed_ticks"] == sum(relaxed)
    # one log sample per tick; the relaxed ticks' torques are clipped to the limits
    np.testing.assert_array_equal(r.log.time, [t for t, _ in seen])
    act = list(human.actuated_v)
    tau_max = scale * np.asarray(human.effort_limit, dtype=float)[act]
    tau = r.log["tau"][:, act]
    assert np.all(np.abs(tau[np.array(relaxed)]) <= tau_max * (1 + 1e-12))
    assert np.all(np.abs(tau) <= tau_max + 1e-3)  # strict ticks: to the QP's tolerance

    # control: the URDF limits need no relaxation over the same walk
    r, seen = _walk_with_spy(monkeypatch, limit_cycle, 1.0, 0.4)
    assert not any(s.endswith("_RELAXED") for _, s in seen)
    assert r.meta["qp_relaxed_ticks"] == 0 and not r.log.events_of("qp_relaxed")


def test_walk_stops_when_the_qp_fails_even_relaxed(monkeypatch, limit_cycle):
    """Every solve fails from t = 0.1 s on (strict and both relaxations): the WBC raises
    NoSolutionFound and the walk stops there with a structured result."""
    from slipctl.gait.metrics import walk_metrics
    from slipctl.gait.runner import walk
    from slipctl.gait.smooth import SmoothWalkController

    t_fail = 0.1
    real_compute, real_solve = SmoothWalkController.compute, WholeBodyController._solve
    solves_after = []

    def compute(self, t, *args, **kwargs):
        self.wbc._failing = t >= t_fail - 1e-9
        return real_compute(self, t, *args, **kwargs)

    def solve(self, key, *args):
        if getattr(self, "_failing", False):
            solves_after.append(key)
            return None, "PROXQP_PRIMAL_INFEASIBLE", 0
        return real_solve(self, key, *args)

    monkeypatch.setattr(SmoothWalkController, "compute", compute)
    monkeypatch.setattr(WholeBodyController, "_solve", solve)
    r = walk(steps=1, limit_cycle=limit_cycle, max_time=0.3)
    # strict, then without the joint-limit rows, then without the torque rows: all tried
    assert len(solves_after) == 3
    assert solves_after[1][-1] == "nolim" and solves_after[2][-1] == "relaxed"
    assert r.fell and r.fall_time == pytest.approx(t_fail, abs=1e-12)
    assert r.fall_reason.startswith("controller failed: whole-body QP failed")
    assert "PROXQP_PRIMAL_INFEASIBLE" in r.fall_reason
    assert r.log.events_of("fall")[0]["reason"] == r.fall_reason
    assert r.log.time[-1] < t_fail and len(r.log) == round(t_fail / r.meta["control_dt"])
    assert np.isfinite(r.log["q"]).all()
    assert r.meta["qp_relaxed_ticks"] == 0  # a failed relaxation is not a relaxed tick
    rep = walk_metrics(r)
    assert rep["fell"] is True and math.isclose(rep["fall_time_s"], t_fail)
