"""The simulator's compiled contact/Euler kernel against its pure-Python reference path.

Both must give the same doubles (the C source repeats the Python operation order, compiled
without floating-point contraction); the tolerance asserted is 1e-12 relative.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.commands.stand import standing_controller
from slipctl.errors import ParameterError
from slipctl.multibody import ContactParameters, Simulator, _ckernel, load_human
from slipctl.multibody.simulator import FallCriteria

REL = 1e-12


@pytest.fixture(scope="module")
def human():
    return load_human()


def _python_sim(monkeypatch, human, **kw) -> Simulator:
    monkeypatch.setenv("SLIPCTL_NO_CKERNEL", "1")
    sim = Simulator(human, **kw)
    monkeypatch.delenv("SLIPCTL_NO_CKERNEL")
    assert sim._kern is None
    return sim


def _close(a, b) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    both_nan = np.isnan(a) & np.isnan(b)
    finite = np.abs(b[~np.isnan(b)])
    scale = max(1.0, float(finite.max()) if finite.size else 1.0)
    return bool(np.all(both_nan | (np.abs(a - b) <= REL * scale)))


needs_cc = pytest.mark.skipif(
    _ckernel.load() is None, reason="no C compiler: only the Python path exists here"
)


@needs_cc
@pytest.mark.parametrize("friction_model", ["bristle", "coulomb"])
def test_kernel_equals_python_on_random_states(monkeypatch, human, friction_model):
    prm = ContactParameters(friction_model=friction_model)
    fast = Simulator(human, contact=prm)
    ref = _python_sim(monkeypatch, human, contact=prm)
    assert fast._kern is not None
    rng = np.random.default_rng(41)
    n_loaded = 0
    for _ in range(60):
        q = human.standing_configuration(height_above_ground=rng.uniform(-0.012, 0.004))
        q[2:] += rng.normal(scale=0.05, size=9)
        v = rng.normal(scale=0.3, size=human.nv)
        tau = np.r_[0.0, 0.0, 0.0, rng.normal(scale=20.0, size=human.nv - 3)]
        z = rng.uniform(-1.0, 1.0, 4) * fast._zmax
        fast.reset_contact_state(z)
        ref.reset_contact_state(z)
        assert _close(fast.acceleration(q, v, tau), ref.acceleration(q, v, tau))
        assert _close(fast._rows(), ref._rows())
        n_loaded += sum(f > 0 for f in fast._rows()[3])
        q1, v1, c1 = fast.step(q, v, tau)
        q2, v2, c2 = ref.step(q, v, tau)
        assert _close(q1, q2) and _close(v1, v2)
        assert _close(fast.bristle_deflection, ref.bristle_deflection)
        for side in ("left", "right"):
            assert _close(c1[side].force, c2[side].force)
            assert _close(c1[side].cop, c2[side].cop)
    assert n_loaded > 60  # the random states did load the pads


@needs_cc
def test_kernel_run_equals_python_run(monkeypatch, human):
    """Passive collapses (torso-height fall in the kernel; hips below the ground), and a
    PD-controlled run with a push."""
    q_ref = human.standing_configuration(height_above_ground=-0.0035, com_over=0.25)
    q0 = human.standing_configuration(height_above_ground=0.02, com_over=0.25)

    def push(t):
        return (30.0 if 0.05 <= t < 0.1 else 0.0, 0.0, 2.0)

    low = FallCriteria(min_torso_height=0.0, max_pitch=10.0)  # only the hip/knee check left
    cases = [
        (dict(), dict(q0=q_ref, duration=0.8, log_every=7)),  # collapses: fall at ≈ 0.67 s
        (dict(fall=low), dict(q0=q_ref, duration=1.0, log_every=50, body_check_every=7)),
        (dict(external_wrench=push),
         dict(q0=q0, duration=0.15, controller=standing_controller(human, q_ref), log_every=3)),
    ]
    for kw, run_kw in cases:
        r1 = Simulator(human, **kw).run(v0=np.zeros(human.nv), **run_kw)
        r2 = _python_sim(monkeypatch, human, **kw).run(v0=np.zeros(human.nv), **run_kw)
        assert (r1.steps, r1.fell, r1.fall_reason) == (r2.steps, r2.fell, r2.fall_reason)
        assert len(r1.log.time) == len(r2.log.time) > 5
        for ch in ("q", "v", "tau", "grf_left", "cop_right", "normal_force_left", "energy"):
            assert _close(r1.log[ch], r2.log[ch]), ch
        assert _close(r1.last_q, r2.last_q) and _close(r1.last_v, r2.last_v)
        if "fall" in kw:
            assert "below the ground" in r1.fall_reason
    assert r1.fell is False


@needs_cc
def test_kernel_step_sequence_with_push_equals_python(monkeypatch, human):
    """Consecutive step() calls (the gait runner's use) carry the bristle state alike."""

    def push(t):
        return (40.0 * math.sin(20.0 * t), 5.0, 3.0)

    fast = Simulator(human, external_wrench=push)
    ref = _python_sim(monkeypatch, human, external_wrench=push)
    rng = np.random.default_rng(5)
    q = human.standing_configuration(height_above_ground=0.005, com_over=0.25)
    v = np.zeros(human.nv)
    qa, va, qb, vb = q, v, q.copy(), v.copy()
    for k in range(400):
        tau = np.r_[0.0, 0.0, 0.0, rng.normal(scale=5.0, size=human.nv - 3)]
        qa, va, ca = fast.step(qa, va, tau, k * fast.dt)
        qb, vb, cb = ref.step(qb, vb, tau, k * ref.dt)
        assert _close(qa, qb) and _close(va, vb)
        assert _close(ca.left.force, cb.left.force) and _close(ca.right.cop, cb.right.cop)
    assert _close(fast.bristle_deflection, ref.bristle_deflection)
    assert ca.left.in_contact  # landed
    bad = np.zeros(human.nv)
    bad[0] = 1.0
    with pytest.raises(ParameterError, match="tau"):
        fast.step(qa, va, bad)
    nan_q = qa.copy()
    nan_q[4] = math.nan
    with pytest.raises(ParameterError, match="q"):
        fast.step(nan_q, va, np.zeros(human.nv))


def test_no_compiler_falls_back_to_python(monkeypatch, tmp_path, human):
    monkeypatch.setattr(_ckernel, "_tried", False)
    monkeypatch.setattr(_ckernel, "_cached", None)
    monkeypatch.setenv("SLIPCTL_CACHE_DIR", str(tmp_path))
    from slipctl import _ccompile

    monkeypatch.setattr(_ccompile, "compiler", lambda: None)
    assert _ckernel.load() is None
    sim = Simulator(human)
    assert sim._kern is None
    q = human.standing_configuration(height_above_ground=-0.0035, com_over=0.25)
    c = sim.contacts(q, np.zeros(human.nv))
    assert c.total_normal_force > 0.9 * human.mass * 9.81


@needs_cc
def test_kernel_compiles_into_a_cache_keyed_by_the_source_hash(monkeypatch, tmp_path):
    monkeypatch.setattr(_ckernel, "_tried", False)
    monkeypatch.setattr(_ckernel, "_cached", None)
    monkeypatch.setenv("SLIPCTL_CACHE_DIR", str(tmp_path))
    assert _ckernel.load() is not None
    lib = tmp_path / "ckernel" / _ckernel.source_hash() / "slip_kernel.so"
    assert lib.is_file()
    monkeypatch.setenv("SLIPCTL_NO_CKERNEL", "1")
    assert _ckernel.load() is None


def test_copies_rebuild_the_kernel_tables(human):
    """deepcopy/pickle give a simulator whose kernel points at its own buffers (the original
    deleted first), with the same bristle state and the same run."""
    import copy
    import gc
    import pickle

    q = human.standing_configuration(height_above_ground=0.01, com_over=0.25)
    sim = Simulator(human)
    ref = sim.run(q, np.zeros(human.nv), 0.2)
    z = (1e-4, 0.0, 0.0, -2e-4)
    sim.reset_contact_state(z)
    copies = [copy.deepcopy(sim), pickle.loads(pickle.dumps(sim))]
    del sim
    gc.collect()
    for c in copies:
        assert c.bristle_deflection == z
        assert (c._kern is None) == (_ckernel.load() is None)
        r = c.run(q, np.zeros(human.nv), 0.2)
        assert np.array_equal(r.log["q"], ref.log["q"]) and r.steps == ref.steps
