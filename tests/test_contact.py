"""Volumetric sphere-plane contact: cap formula, normal law, friction, heel-drop energy return."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from slipctl.errors import ParameterError
from slipctl.multibody import ContactParameters, Simulator, load_human
from slipctl.multibody.contact import (
    bristle_friction,
    cap_centroid_depth,
    cap_volume,
    friction_force,
    normal_force,
)


@pytest.fixture(scope="module")
def human():
    return load_human()


@pytest.mark.parametrize("depth", [1e-4, 2e-3, 0.01, 0.035, 0.06])
def test_cap_volume_and_centroid_by_quadrature(depth):
    """Slice the sphere: area π(R² − z²) from z = R − d to R (z measured down from the centre)."""
    R = 0.035
    area = lambda z: math.pi * (R * R - z * z)  # noqa: E731
    vol, _ = quad(area, R - depth, R)
    first, _ = quad(lambda z: z * area(z), R - depth, R)
    assert cap_volume(depth, R) == pytest.approx(vol, rel=1e-12)
    # centroid depth below the plane z = R - d
    assert cap_centroid_depth(depth, R) == pytest.approx(first / vol - (R - depth), rel=1e-9)
    assert cap_volume(-0.01, R) == 0.0
    assert cap_volume(1.0, R) == pytest.approx(4.0 / 3.0 * math.pi * R**3)


def test_normal_force_law_and_never_pulls():
    p = ContactParameters()
    R, d = 0.035, 0.004
    v_cap = math.pi * d * d * (3 * R - d) / 3
    assert normal_force(d, 0.0, R, p) == pytest.approx(p.stiffness * v_cap, rel=1e-14)
    assert normal_force(d, 0.3, R, p) == pytest.approx(p.stiffness * v_cap * (1 + p.damping * 0.3))
    assert normal_force(d, -10.0, R, p) == 0.0  # fast separation: clipped, never pulls
    assert normal_force(-1e-3, 0.0, R, p) == 0.0


def test_friction_opposes_slip_and_is_bounded():
    p = ContactParameters()
    for slip in (-1.0, -0.01, 0.01, 1.0):
        f = friction_force(300.0, slip, p)
        assert np.sign(f) == -np.sign(slip)
        assert abs(f) < p.friction * 300.0
    assert friction_force(300.0, 10.0, p) == pytest.approx(-p.friction * 300.0, rel=1e-4)


def test_contact_parameters_validate():
    with pytest.raises(ParameterError, match="stiffness"):
        ContactParameters(stiffness=-1.0)
    with pytest.raises(ParameterError, match="slip_velocity"):
        ContactParameters(slip_velocity=0.0)
    with pytest.raises(ParameterError, match="friction"):
        ContactParameters(friction=float("nan"))


def test_heel_drop_returns_70_percent():
    """Bennett & Ker (1990): the heel pad returns ≈ 70 % of the energy. Point mass on the
    heel sphere dropped at 0.5 m/s, integrated with scipy (independent of the simulator)."""
    p = ContactParameters()
    R = 0.035
    for mass in (2.0, 20.0):  # the returned fraction does not depend on the mass

        def rhs(t, y, mass=mass):
            return [y[1], normal_force(-y[0], -y[1], R, p) / mass - 0.0]

        leave = lambda t, y: y[0]  # noqa: E731
        leave.terminal, leave.direction = True, 1
        sol = solve_ivp(
            rhs, (1e-9, 1.0), [-1e-9, -0.5], events=leave, rtol=1e-10, atol=1e-13, max_step=1e-4
        )
        v_out = sol.y_events[0][0][1]
        assert (v_out / 0.5) ** 2 == pytest.approx(0.70, abs=0.01)


def test_simulator_force_equals_analytic_cap(human):
    """Both feet flat, sunk by δ, at rest: each sphere pushes k_v·π δ²(3R − δ)/3, no friction."""
    sim = Simulator(human)
    delta = 0.003
    q = human.standing_configuration(height_above_ground=-delta)
    c = sim.contacts(q, np.zeros(human.nv))
    k = sim.contact_params.stiffness
    for foot in (c.left, c.right):
        assert foot.in_contact
        for s, sph in zip(
            foot.spheres, [x for x in human.contact_spheres if x.side == foot.side], strict=True
        ):
            expect = k * math.pi * delta**2 * (3 * sph.radius - delta) / 3
            assert s.normal_force == pytest.approx(expect, rel=1e-9)
            assert s.depth == pytest.approx(delta, abs=1e-12)
            assert s.force[0] == pytest.approx(0.0, abs=1e-9)
        # COP between the heel and metatarsal sphere centres, on the ground
        xs = [s.point[0] for s in foot.spheres]
        assert min(xs) < foot.cop[0] < max(xs)
        assert foot.cop[1] == pytest.approx(0.0, abs=1e-12)


def test_simulator_damping_and_unloaded(human):
    sim = Simulator(human)
    delta = 0.003
    q = human.standing_configuration(height_above_ground=-delta)
    v = np.zeros(human.nv)
    v[human.idx_v("base_z")] = -0.2  # the whole body moving down: ḋ = +0.2 m/s
    c0 = sim.contacts(q, np.zeros(human.nv))
    c1 = sim.contacts(q, v)
    a = sim.contact_params.damping
    assert c1.left.normal_force == pytest.approx(c0.left.normal_force * (1 + a * 0.2), rel=1e-9)
    v[human.idx_v("base_z")] = 5.0  # separating fast: 1 + a ḋ < 0 -> clipped to 0
    c2 = sim.contacts(q, v)
    assert c2.total_normal_force == 0.0
    assert np.isnan(c2.left.cop).all()
    q_air = human.standing_configuration(height_above_ground=0.01)
    c3 = sim.contacts(q_air, np.zeros(human.nv))
    assert not c3.left.in_contact and not c3["right"].in_contact


def test_sliding_foot_friction(human):
    q = human.standing_configuration(height_above_ground=-0.003)
    v = np.zeros(human.nv)
    v[human.idx_v("base_x")] = 1.0  # whole body sliding forward at 1 m/s
    sim = Simulator(human, contact=ContactParameters(friction_model="coulomb"))
    c = sim.contacts(q, v)
    mu = sim.contact_params.friction
    for foot in (c.left, c.right):
        ratio = -foot.force[0] / foot.normal_force
        assert 0.99 * mu < ratio < mu  # nearly full Coulomb at 10 × v_s
    # bristle: c_b · 1 m/s = 3 > μ, so the force is saturated at exactly μ F_n
    c = Simulator(human).contacts(q, v)
    for foot in (c.left, c.right):
        assert -foot.force[0] / foot.normal_force == pytest.approx(mu, rel=1e-12)


def test_uneven_ground(human):
    """On a platform 0.1 m high the same posture 0.1 m higher gives the same forces."""
    flat = Simulator(human)
    raised = Simulator(human, ground_height=lambda x: 0.1)
    q = human.standing_configuration(height_above_ground=-0.003)
    q2 = q.copy()
    q2[human.idx_v("base_z")] += 0.1
    a = flat.contacts(q, np.zeros(human.nv))
    b = raised.contacts(q2, np.zeros(human.nv))
    assert b.total_normal_force == pytest.approx(a.total_normal_force, rel=1e-9)
    assert b.left.cop[1] == pytest.approx(0.1)


def test_bristle_law_sticks_saturates_and_dissipates():
    """Bristle law: spring-damper on z below μ F_n, exactly μ F_n when sliding, |z| <= μ/k_b,
    and over a seeded random slip history at constant F_n the work done on the foot never
    exceeds the energy the bristle spring gave back: dissipated = −Σ F v dt − ΔE_spring >= 0."""
    p = ContactParameters()
    mu, kb, cb = p.friction, p.bristle_stiffness, p.bristle_damping
    fn, dt = 300.0, 2e-4
    f, z = bristle_friction(fn, 0.01, 1e-4, dt, p)  # sticking: linear spring-damper
    assert z == pytest.approx(1e-4 + dt * 0.01, rel=1e-12)
    assert f == pytest.approx(-fn * (kb * z + cb * 0.01), rel=1e-12)
    f, z = bristle_friction(fn, 2.0, 0.0, dt, p)  # fast slide: Coulomb
    assert f == pytest.approx(-mu * fn, rel=1e-12)
    assert bristle_friction(0.0, 1.0, 5e-4, dt, p) == (0.0, 0.0)  # unloaded: relaxed
    rng = np.random.default_rng(11)
    z, work = 0.0, 0.0
    for slip in rng.normal(scale=0.05, size=20000) + 0.02 * np.sin(np.arange(20000) * 1e-3):
        f, z = bristle_friction(fn, float(slip), z, dt, p)
        assert abs(z) <= mu / kb * (1 + 1e-12) and abs(f) <= mu * fn * (1 + 1e-12)
        work += f * slip * dt
    dissipated = -work - 0.5 * fn * kb * z * z
    assert dissipated > 0.0


def test_bristle_parameters_validate():
    with pytest.raises(ParameterError, match="friction_model"):
        ContactParameters(friction_model="lugre")
    with pytest.raises(ParameterError, match="bristle_stiffness"):
        ContactParameters(bristle_stiffness=0.0)
    with pytest.raises(ParameterError, match="bristle_damping"):
        ContactParameters(bristle_damping=-1.0)


def test_simulator_bristle_matches_the_law(human):
    """The simulator's inlined bristle force and state update equal :func:`bristle_friction`."""
    rng = np.random.default_rng(5)
    sim = Simulator(human)
    q = human.standing_configuration(height_above_ground=-0.003)
    v = np.zeros(human.nv)
    for _ in range(5):
        v[:] = rng.normal(scale=0.02, size=human.nv)
        z_prev = sim.bristle_deflection
        _, _, c = sim.step(q, v, np.zeros(human.nv))
        spheres = [s for foot in (c.left, c.right) for s in foot.spheres]
        order = [x.name for x in human.contact_spheres]
        for s in spheres:
            i = order.index(s.name)
            f, z = bristle_friction(s.normal_force, s.slip_velocity, z_prev[i], sim.dt,
                                    sim.contact_params)
            assert s.force[0] == pytest.approx(f, rel=1e-12, abs=1e-12)
            assert s.bristle_deflection == pytest.approx(z, rel=1e-12, abs=1e-15)
            assert sim.bristle_deflection[i] == pytest.approx(z, rel=1e-12, abs=1e-15)
    sim.reset_contact_state()
    assert sim.bristle_deflection == (0.0,) * 4
    with pytest.raises(ParameterError, match="deflection"):
        sim.reset_contact_state([1.0, 0.0, 0.0, 0.0])


def test_foot_normal_force_read_alone_equals_the_full_summary():
    """The per-step normal-force read (only the f_z row) gives exactly the sum the full
    summary forms, and that sum is the sphere detail's (positive normal forces only)."""
    from slipctl.multibody.contact import SphereBuffer, foot_contacts_from_snapshot

    names = ("left_heel", "left_metatarsal", "right_heel", "right_metatarsal")
    rng = np.random.default_rng(5)
    for _ in range(200):
        arr = rng.uniform(-50.0, 400.0, (8, 4))
        fast = foot_contacts_from_snapshot(SphereBuffer(names, arr.copy()), (0, 1), (2, 3))
        full = foot_contacts_from_snapshot(SphereBuffer(names, arr.copy()), (0, 1), (2, 3))
        for side, idx in (("left", (0, 1)), ("right", (2, 3))):
            n_fast = fast[side].normal_force  # first read: the f_z row only
            f = full[side].force  # first read: the whole summary
            assert n_fast == full[side].normal_force == f[1]
            expected = sum(max(arr[3, i], 0.0) for i in idx)
            assert n_fast == pytest.approx(expected, rel=1e-15)
            assert n_fast == pytest.approx(
                sum(sp.normal_force for sp in full[side].spheres if sp.normal_force > 0), rel=1e-15
            )


def test_sphere_normal_forces_equal_the_sphere_detail(human):
    sim = Simulator(human, dt=2e-4)
    q = human.standing_configuration(height_above_ground=-0.003)
    c = sim.contacts(q, np.zeros(human.nv))
    for side in ("left", "right"):
        fast = c[side].sphere_normal_forces()
        assert fast == {sp.name: sp.normal_force for sp in c[side].spheres}
        assert sum(fast.values()) == pytest.approx(c[side].normal_force, rel=1e-15)
        assert c[side].normal_force > 100.0  # loaded: the test compares real forces
