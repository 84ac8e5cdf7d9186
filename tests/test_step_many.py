"""``Simulator.step_many`` (n steps with the torque held) against n calls of ``Simulator.step``.

The block path must give the same doubles (compared with ``==``): the states after each step,
each step's contact snapshot (all per-sphere rows) and normal forces, and the bristle
deflections it leaves behind; the fallback (a loop over ``step``) covers pushes, terrain and
the other integrators. A walk is chaotic (a 1e-14 change moves its figures), so equality is
the only check that means anything.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from slipctl.errors import ParameterError
from slipctl.multibody import ContactParameters, Simulator, _ckernel, load_human
from slipctl.multibody import simulator as simulator_module

needs_cc = pytest.mark.skipif(
    _ckernel.load() is None, reason="no C compiler: only the loop over step() exists here"
)


@pytest.fixture(scope="module")
def human():
    return load_human()


def _torques(human, rng, k: int) -> np.ndarray:
    """A rocking torque pattern: a 20 Hz ankle/hip swing in antiphase between the legs that
    loads and unloads the heel and metatarsal pads in turn (seeded noise on top)."""
    tau = np.zeros(human.nv)
    phase = 2.0 * math.pi * 20.0 * k * 2e-4
    for s, sgn in (("left", 1.0), ("right", -1.0)):
        tau[human.idx_v(f"{s}_ankle")] = 80.0 * sgn * math.sin(phase)
        tau[human.idx_v(f"{s}_hip")] = 40.0 * sgn * math.sin(phase)
    tau[3:] += rng.normal(scale=2.0, size=human.nv - 3)
    return tau


def _sequence(human, sim_a: Simulator, sim_b: Simulator, blocks: int, seed: int = 7):
    """Drive ``sim_a`` by step() and ``sim_b`` by step_many (block sizes cycling 1..7); assert
    equality step by step. Returns the per-step normal forces of the spheres and whether a
    bristle deflection was ever non-zero."""
    rng = np.random.default_rng(seed)
    q = human.standing_configuration(height_above_ground=0.002)  # drops onto the feet
    v = np.zeros(human.nv)
    qb, vb = q.copy(), v.copy()
    forces, bristle = [], []
    k = 0
    for i in range(blocks):
        n = 1 + i % 7
        tau = _torques(human, rng, k)
        blk = sim_b.step_many(qb, vb, tau, n, k0=k)
        assert blk.steps == n and blk.error is None and blk.check_from == n
        for j in range(n):
            q, v, c = sim_a.step(q, v, tau, k * sim_a.dt)
            assert (blk.q[j] == q).all() and (blk.v[j] == v).all()
            cb = blk.contacts(j)
            assert np.array_equal(np.asarray(c.left._rows()[1:]), np.asarray(cb.left._rows()[1:]))
            for side, col in (("left", 0), ("right", 1)):
                assert c[side].normal_force == cb[side].normal_force == blk.normal_forces[j, col]
                assert (c[side].force == cb[side].force).all()
                assert np.array_equal(c[side].cop, cb[side].cop, equal_nan=True)
                assert [s[:4] for s in c[side].spheres] == [s[:4] for s in cb[side].spheres]
            forces.append([sp.normal_force for sd in ("left", "right") for sp in c[sd].spheres])
            k += 1
        assert sim_a.bristle_deflection == sim_b.bristle_deflection
        bristle.append(any(z != 0.0 for z in sim_b.bristle_deflection))
        qb, vb = blk.q[-1], blk.v[-1]
    return forces, any(bristle)


@needs_cc
@pytest.mark.parametrize("friction_model", ["bristle", "coulomb"])
def test_block_equals_single_steps_walking_like(human, friction_model):
    prm = ContactParameters(friction_model=friction_model)
    a, b = Simulator(human, contact=prm), Simulator(human, contact=prm)
    assert b._kern is not None
    forces, bent = _sequence(human, a, b, blocks=140)  # 560 steps, 0.11 s
    forces = np.array(forces)
    # the pads were loaded and unloaded inside the sequence (contacts made and broken)
    changes = np.abs(np.diff((forces > 0.0).astype(int), axis=0)).sum(axis=0)
    assert changes.sum() >= 6 and changes.max() >= 2, changes
    assert bent == (friction_model == "bristle")  # the bristle state was carried


def test_fallback_with_push_equals_single_steps(human):
    """external_wrench set: the loop over step(), at the times (k0 + j) dt of the grid."""
    seen_a, seen_b = [], []

    def push(log):
        def f(t):
            log.append(t)
            return (40.0 if 0.0104 <= t < 0.03 else 0.0, 0.0, 0.0)

        return f

    a = Simulator(human, external_wrench=push(seen_a))
    b = Simulator(human, external_wrench=push(seen_b))
    _sequence(human, a, b, blocks=30)
    assert seen_a == seen_b and seen_b[:3] == [0.0, 2e-4, 2 * 2e-4]
    assert seen_b[52] == 52 * 2e-4  # the grid time k dt itself, not a running sum


def test_fallback_python_path_and_rk4_equal_single_steps(monkeypatch, human):
    monkeypatch.setenv("SLIPCTL_NO_CKERNEL", "1")
    a, b = Simulator(human), Simulator(human)
    monkeypatch.delenv("SLIPCTL_NO_CKERNEL")
    assert b._kern is None
    _sequence(human, a, b, blocks=14)
    _sequence(human, Simulator(human, integrator="rk4"), Simulator(human, integrator="rk4"),
              blocks=8)


@needs_cc
def test_block_paths_agree_kernel_vs_python(monkeypatch, human):
    """The compiled block and the pure-Python loop (no compiler) to 1e-12 relative."""
    monkeypatch.setenv("SLIPCTL_NO_CKERNEL", "1")
    ref = Simulator(human)
    monkeypatch.delenv("SLIPCTL_NO_CKERNEL")
    fast = Simulator(human)
    q = human.standing_configuration(height_above_ground=0.002)
    v = np.zeros(human.nv)
    tau = np.zeros(human.nv)
    tau[3:] = np.random.default_rng(3).normal(scale=10.0, size=human.nv - 3)
    b1, b2 = fast.step_many(q, v, tau, 40), ref.step_many(q, v, tau, 40)
    assert b1.steps == b2.steps == 40
    for x, y in ((b1.q, b2.q), (b1.v, b2.v), (b1.normal_forces, b2.normal_forces)):
        assert np.allclose(x, y, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(y).max()))
    assert b2.normal_forces.max() > 0.0


@needs_cc
def test_block_stops_at_a_non_finite_state(human):
    sim = Simulator(human)
    q = human.standing_configuration(height_above_ground=0.2)
    tau = np.zeros(human.nv)
    tau[human.actuated_v] = 1e305  # overflows the state within a few steps
    blk = sim.step_many(q, np.zeros(human.nv), tau, 20)
    bad = ~(np.isfinite(blk.q).all(axis=1) & np.isfinite(blk.v).all(axis=1))
    assert 1 <= blk.steps < 20 and bad[-1] and not bad[:-1].any()
    assert blk.error is None
    big = (np.abs(np.hstack((blk.q, blk.v))) >= 1e150).any(axis=1) | bad
    assert blk.check_from == int(np.argmax(big)) < blk.steps
    # the same steps by step(): the same states
    ref = Simulator(human)
    qa, va = q, np.zeros(human.nv)
    for j in range(blk.steps):
        qa, va, _ = ref.step(qa, va, tau)
        assert np.array_equal(qa, blk.q[j], equal_nan=True)


@needs_cc
def test_ctrl_c_inside_a_block_keeps_the_steps_before_it(monkeypatch, human):
    sim, ref = Simulator(human), Simulator(human)
    q = human.standing_configuration(height_above_ground=0.001)
    v, tau = np.zeros(human.nv), np.zeros(human.nv)
    real, calls = simulator_module.pin.aba, []

    def aba(*args):
        calls.append(1)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(simulator_module.pin, "aba", aba)
    blk = sim.step_many(q, v, tau, 7)
    monkeypatch.setattr(simulator_module.pin, "aba", real)
    assert blk.steps == 3 and isinstance(blk.error, KeyboardInterrupt)
    for j in range(3):
        q, v, _ = ref.step(q, v, tau)
        assert (blk.q[j] == q).all() and (blk.v[j] == v).all()


def test_fallback_error_in_a_later_step_is_kept(human):
    """A push that turns invalid mid-block: the steps before it, the error of that step."""

    def push(t):
        return (0.0, 0.0, 0.0) if t < 3e-4 else (math.nan, 0.0, 0.0)

    sim = Simulator(human, external_wrench=push)
    q = human.standing_configuration(height_above_ground=0.01)
    blk = sim.step_many(q, np.zeros(human.nv), np.zeros(human.nv), 5)
    assert blk.steps == 2 and isinstance(blk.error, ParameterError)
    with pytest.raises(ParameterError, match="external_wrench"):  # at the first step: raised
        sim.step_many(q, np.zeros(human.nv), np.zeros(human.nv), 5, t0=1.0)


@pytest.mark.parametrize("kernel", [True, False])
def test_bad_input_names_the_parameter(monkeypatch, human, kernel):
    if not kernel:
        monkeypatch.setenv("SLIPCTL_NO_CKERNEL", "1")
    sim = Simulator(human)
    q = human.standing_configuration()
    v, tau = np.zeros(human.nv), np.zeros(human.nv)
    for n in (0, -3, 2.5, "4"):
        with pytest.raises(ParameterError, match="n"):
            sim.step_many(q, v, tau, n)
    bad = tau.copy()
    bad[0] = 1.0
    with pytest.raises(ParameterError, match=r"tau\[0:3\]"):
        sim.step_many(q, v, bad, 3)
    nan_q = q.copy()
    nan_q[4] = math.nan
    with pytest.raises(ParameterError, match="q"):
        sim.step_many(nan_q, v, tau, 3)
    with pytest.raises(ParameterError, match="v"):
        sim.step_many(q, np.zeros(3), tau, 3)
    blk = sim.step_many(list(q), list(v), list(tau), 2)  # sequences are converted
    assert blk.steps == 2 and np.isfinite(blk.q).all()


@needs_cc
def test_blocks_stay_valid_across_record_buffers_and_copies(human):
    """Blocks are views into record buffers that are never reused: an old block keeps its
    values after thousands of later steps; a deep copy steps on its own buffers."""
    sim = Simulator(human)
    q = human.standing_configuration(height_above_ground=0.001)
    v, tau = np.zeros(human.nv), np.zeros(human.nv)
    first = sim.step_many(q, v, tau, 5)
    saved = (first.q.copy(), first.normal_forces.copy(), first.contacts(4).left.force.copy())
    twin = copy.deepcopy(sim)
    qq, vv = first.q[-1], first.v[-1]
    b_twin = twin.step_many(qq, vv, tau, 7)
    for _ in range(sim._CHUNK_ROWS // 7 + 3):  # past the end of the first record buffer
        blk = sim.step_many(qq, vv, tau, 7)
        qq, vv = blk.q[-1], blk.v[-1]
    assert (first.q == saved[0]).all() and (first.normal_forces == saved[1]).all()
    assert (first.contacts(4).left.force == saved[2]).all()
    b_orig = Simulator(human).step_many(first.q[-1], first.v[-1], tau, 7)
    assert (b_twin.q == b_orig.q).all()
    with pytest.raises(IndexError):
        first.contacts(5)
