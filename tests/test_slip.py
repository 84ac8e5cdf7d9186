"""Bipedal / sliding SLIP dynamics: invariants, events, independent formulations, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from slipctl.errors import ConfigurationError, ParameterError, SlipctlError
from slipctl.templates.presets import slip_preset
from slipctl.templates.slip import (
    SlipParameters,
    SlipState,
    leg_forces,
    simulate_slip,
    slip_energy,
)

# Geyer 2006 walking apex near its fixed point (d, y, vx) [m, m, m/s]: only needs to walk
# 10+ steps, not to be exactly periodic (the planner tests check periodicity).
GEYER_APEX = (0.0, 0.97117, 1.09795)
# A sliding gait of the paper's model near its 1.2 m/s fixed point (swing angle 0.536 rad).
WALK_APEX = (0.0, 1.2490, 1.0699)


def geyer() -> SlipParameters:
    return slip_preset("geyer2006")[0]


def walk_params() -> SlipParameters:
    return slip_preset("millard2011_walk")[0].with_touchdown_angle(0.5362)


def apex(a, leg=0) -> SlipState:
    c = [None, None]
    c[leg] = 0.0
    return SlipState(a[0], a[1], a[2], 0.0, tuple(c))


def energy_cop(p: SlipParameters, tr) -> np.ndarray:
    """Energy in the frame moving at v_cop [J] (independent of the code under test)."""
    e = 0.5 * p.mass * ((tr.vx - p.cop_velocity) ** 2 + tr.vy**2) + p.mass * p.gravity * tr.y
    for i in (0, 1):
        c = tr.contact_x[:, i]
        r = np.hypot(tr.x - c, tr.y)
        e = e + np.where(np.isnan(c), 0.0, 0.5 * p.stiffness * (r - p.rest_length) ** 2)
    return e


@pytest.fixture(scope="module")
def geyer_traj():
    return simulate_slip(geyer(), apex(GEYER_APEX), n_steps=10)


def test_energy_conserved_over_10_steps(geyer_traj):
    tr = geyer_traj
    assert tr.termination == "n_steps"
    assert len(tr.events_of("touchdown")) == 10
    e = tr.energy()
    assert np.max(np.abs(e - e[0])) / e[0] < 1e-8
    # energy from the module function agrees with the trajectory method
    st = tr.final_state
    assert slip_energy(geyer(), st) == pytest.approx(e[-1], rel=1e-12)


def test_energy_conserved_with_solve_ivp_backend():
    tr = simulate_slip(geyer(), apex(GEYER_APEX), n_steps=10, integrator="solve_ivp")
    e = tr.energy()
    assert np.max(np.abs(e - e[0])) / e[0] < 1e-8


def test_sliding_conserves_moving_frame_energy_not_world_energy():
    p = walk_params()
    tr = simulate_slip(p, apex(WALK_APEX), n_steps=6)
    assert tr.termination == "n_steps"
    e_cop = energy_cop(p, tr)
    assert np.max(np.abs(e_cop - e_cop[0])) / e_cop[0] < 1e-8
    e = tr.energy()
    assert np.max(np.abs(e - e[0])) / e[0] > 1e-4  # the moving contacts do work


def test_sliding_is_plain_slip_in_moving_frame():
    """Galilean check: sliding SLIP from (x, vx) == plain SLIP from (x, vx - v_cop) + v t."""
    p = walk_params()
    v = p.cop_velocity
    plain = SlipParameters(
        p.mass,
        p.stiffness,
        p.rest_length,
        p.gravity,
        touchdown="relative_swing_angle",
        swing_angle=p.swing_angle,
    )
    a = WALK_APEX
    tr_s = simulate_slip(p, apex(a), t_final=3.0)
    tr_p = simulate_slip(plain, apex((a[0], a[1], a[2] - v)), t_final=3.0)
    for t in np.linspace(0.0, 3.0, 37):
        ss, sp = tr_s.sample(t), tr_p.sample(t)
        assert ss.pos[0] - v * t == pytest.approx(sp.pos[0], abs=1e-8)
        assert ss.pos[1] == pytest.approx(sp.pos[1], abs=1e-8)
        assert ss.vel[0] - v == pytest.approx(sp.vel[0], abs=1e-7)
        np.testing.assert_allclose(ss.leg_forces, sp.leg_forces, atol=1e-4)
    kinds_s = [(e.kind, e.leg) for e in tr_s.events]
    kinds_p = [(e.kind, e.leg) for e in tr_p.events]
    assert kinds_s == kinds_p


def test_events_are_continuous_and_on_their_guards(geyer_traj):
    tr = geyer_traj
    p = tr.params
    segs = tr.segments
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        assert a.t1 == b.t0
        za, zb = a.sol(a.t1), b.sol(b.t0)
        np.testing.assert_allclose(za, zb, atol=1e-12)
        for leg in set(a.legs) & set(b.legs):  # a contact that stays is where it was
            assert a.contact_x0[leg] + p.cop_velocity * (a.t1 - a.t0) == pytest.approx(
                b.contact_x0[leg], abs=1e-12
            )
    for e in tr.events:
        st = e.state
        if e.kind == "touchdown":
            assert st.leg_length(e.leg) == pytest.approx(p.rest_length, abs=1e-12)
            # the foot touched at the attack angle: leg at -alpha0
            assert st.leg_angle(e.leg) == pytest.approx(-p.attack_angle, abs=1e-9)
        elif e.kind == "liftoff":
            pre = [s for s in segs if s.t1 == e.t][0]
            c = pre.contact_x0[e.leg]
            assert math.hypot(st.x - c, st.y) == pytest.approx(p.rest_length, abs=1e-10)
        elif e.kind == "apex":
            assert abs(st.vy) < 1e-10


def test_events_continuous_sliding():
    p = walk_params()
    tr = simulate_slip(p, apex(WALK_APEX), n_steps=4)
    segs = tr.segments
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        np.testing.assert_allclose(a.sol(a.t1), b.sol(b.t0), atol=1e-12)
    for e in tr.events_of("touchdown"):
        st = e.state
        stance = 1 - e.leg
        # swing leg at phi relative to the stance leg at touchdown
        assert st.leg_angle(e.leg) - st.leg_angle(stance) == pytest.approx(p.swing_angle, abs=1e-9)


def _polar_rhs(p: SlipParameters, c_fixed: tuple[float, float], t0: float, legs):
    """Independent formulation: polar coordinates (r, θ) of the mass about the contact of the
    first stance leg (moving at v_cop; θ from the horizontal, mass at c + r(cos θ, sin θ)).

    r̈ = r θ̇² - g sin θ + F_r/m,  r θ̈ + 2 ṙ θ̇ = -g cos θ + F_θ/m, with the first leg's spring
    purely radial (F_r = k (r0 - r)) and the second leg's force projected on (e_r, e_θ).
    """
    a = legs[0]
    other = legs[1] if len(legs) == 2 else None
    k, m, g, r0 = p.stiffness, p.mass, p.gravity, p.rest_length

    def f(t, s):
        r, th, rd, thd = s
        fr, fth = k * (r0 - r), 0.0
        if other is not None:
            # mass position relative to the other contact (both contacts move at v_cop)
            px = r * math.cos(th) + (c_fixed[a] - c_fixed[other])
            py = r * math.sin(th)
            rb = math.hypot(px, py)
            fb = k * (r0 - rb)
            fx, fy = fb * px / rb, fb * py / rb
            fr += fx * math.cos(th) + fy * math.sin(th)
            fth += -fx * math.sin(th) + fy * math.cos(th)
        rdd = r * thd**2 - g * math.sin(th) + fr / m
        thdd = (-g * math.cos(th) + fth / m - 2 * rd * thd) / r
        return [rd, thd, rdd, thdd]

    return f


@pytest.mark.parametrize("which", ["geyer", "walk"])
def test_polar_formulation_agrees_with_cartesian(which):
    p = geyer() if which == "geyer" else walk_params()
    a0 = GEYER_APEX if which == "geyer" else WALK_APEX
    tr = simulate_slip(p, apex(a0), n_steps=3)
    v = p.cop_velocity
    checked = {1: 0, 2: 0}
    for seg in tr.segments:
        if seg.t1 - seg.t0 < 1e-6:
            continue
        legs = seg.legs
        c = seg.contact_x0
        x0, y0, vx0, vy0 = seg.sol(seg.t0)
        dx, dvx = x0 - c[legs[0]], vx0 - v
        r, th = math.hypot(dx, y0), math.atan2(y0, dx)
        rd = (dx * dvx + y0 * vy0) / r
        thd = (dx * vy0 - y0 * dvx) / r**2
        sol = solve_ivp(
            _polar_rhs(p, c, seg.t0, legs),
            (seg.t0, seg.t1),
            [r, th, rd, thd],
            method="DOP853",
            rtol=1e-12,
            atol=1e-13,
            dense_output=True,
        )
        for t in np.linspace(seg.t0, seg.t1, 7):
            r_, th_, rd_, thd_ = sol.sol(t)
            cx = c[legs[0]] + v * (t - seg.t0)
            x = cx + r_ * math.cos(th_)
            y = r_ * math.sin(th_)
            vx = v + rd_ * math.cos(th_) - r_ * thd_ * math.sin(th_)
            vy = rd_ * math.sin(th_) + r_ * thd_ * math.cos(th_)
            z = seg.sol(t)
            np.testing.assert_allclose(z, [x, y, vx, vy], atol=2e-9)
        checked[len(legs)] += 1
    assert checked[1] >= 2 and checked[2] >= 2


def test_backends_agree(geyer_traj):
    tr_ref = simulate_slip(geyer(), apex(GEYER_APEX), n_steps=10, integrator="solve_ivp")
    assert [(e.kind, e.leg) for e in tr_ref.events] == [(e.kind, e.leg) for e in geyer_traj.events]
    for a, b in zip(tr_ref.events, geyer_traj.events, strict=True):
        assert a.t == pytest.approx(b.t, abs=1e-8)
    for t in np.linspace(0.0, geyer_traj.t[-1], 23):
        np.testing.assert_allclose(tr_ref.sample(t).pos, geyer_traj.sample(t).pos, atol=1e-8)


def test_sample_acceleration_is_rhs_and_consistent_with_velocity(geyer_traj):
    rng = np.random.default_rng(7)
    tr = geyer_traj
    p = tr.params
    h = 1e-5
    for t in rng.uniform(0.01, tr.t[-1] - 0.01, 25):
        s = tr.sample(t)
        # Newton: m a = sum of leg forces - m g (eqns 1-2)
        f = s.leg_forces.sum(axis=0)
        np.testing.assert_allclose(p.mass * s.acc, [f[0], f[1] - p.mass * p.gravity], atol=1e-9)
        if any(abs(t - e.t) < 2 * h for e in tr.events):
            continue  # finite differences across a kink
        fd = (tr.sample(t + h).vel - tr.sample(t - h).vel) / (2 * h)
        np.testing.assert_allclose(s.acc, fd, atol=1e-4)
        fdx = (tr.sample(t + h).pos - tr.sample(t - h).pos) / (2 * h)
        np.testing.assert_allclose(s.vel, fdx, atol=1e-7)


@pytest.mark.parametrize("sliding", [False, True])
def test_sample_many_is_bit_identical_to_sample(geyer_traj, sliding):
    """The vectorised sampler reproduces sample() exactly: grid, random and event times."""
    if sliding:
        tr = simulate_slip(walk_params(), apex(WALK_APEX), n_steps=4)
        assert tr.params.cop_velocity != 0.0
    else:
        tr = geyer_traj
    rng = np.random.default_rng(11)
    t_end = float(tr.t[-1])
    times = np.concatenate(
        [np.arange(0.0, t_end, 1e-3), rng.uniform(0.0, t_end, 200), [e.t for e in tr.events]]
    )
    many = tr.sample_many(times)
    assert len(many) == times.size
    for t, a in zip(times, many, strict=True):
        b = tr.sample(float(t))
        assert a.phase == b.phase
        for fa, fb in zip(a[:5], b[:5], strict=True):
            np.testing.assert_array_equal(fa, fb)
    assert tr.sample_many([]) == []
    with pytest.raises(ParameterError, match="times"):
        tr.sample_many([0.0, t_end + 1.0])
    with pytest.raises(ParameterError, match="times"):
        tr.sample_many([math.nan])


def test_grf_along_legs_and_balances_acceleration(geyer_traj):
    tr = geyer_traj
    p = tr.params
    np.testing.assert_allclose(tr.grf[:, :, 0].sum(axis=1), p.mass * tr.ax, atol=1e-8)
    np.testing.assert_allclose(tr.grf[:, :, 1].sum(axis=1), p.mass * (tr.ay + p.gravity), atol=1e-8)
    for i in (0, 1):
        stance = ~np.isnan(tr.contact_x[:, i])
        lx = tr.x[stance] - tr.contact_x[stance, i]
        ly = tr.y[stance]
        cross = lx * tr.grf[stance, i, 1] - ly * tr.grf[stance, i, 0]
        assert np.max(np.abs(cross)) < 1e-8  # force along the leg (massless leg, eqns 4-5)
        assert np.all(tr.grf[stance, i, 1] >= -1e-9)  # springs push, never pull
        assert np.all(tr.grf[~stance, i] == 0.0)
    # module-level leg_forces agrees
    f = leg_forces(p, tr.x[5], tr.y[5], tr.contact_x[5])
    np.testing.assert_allclose(f, tr.grf[5], atol=1e-12)


def test_phase_alternates_single_double(geyer_traj):
    kinds = [e.kind for e in geyer_traj.events if e.kind in ("touchdown", "liftoff")]
    assert kinds[:6] == ["touchdown", "liftoff"] * 3
    assert set(np.unique(geyer_traj.phase)) == {1, 2}


# ------------------------------------------------------------------ falls and guards
def test_fall_too_slow_stops_with_event():
    tr = simulate_slip(geyer(), apex((0.0, 0.97, 0.05)), n_steps=10)
    assert tr.fell and tr.events[-1].kind == "fall"
    assert tr.events[-1].reason in ("y_min", "vx")


def test_flight_is_a_fall():
    # very fast and high: the stance leg unloads and the mass leaves the ground
    tr = simulate_slip(geyer(), SlipState(-0.2, 0.97, 4.0, 1.0, (0.0, None)), n_steps=5)
    assert tr.fell
    assert tr.events[-1].reason == "flight"


def test_initial_stance_leg_longer_than_rest_length_rejected():
    with pytest.raises(ParameterError) as ei:
        simulate_slip(geyer(), SlipState(0.5, 0.99, 1.0, 0.0, (0.0, None)), n_steps=1)
    assert ei.value.name == "contact_x"


def test_no_stance_leg_rejected():
    with pytest.raises(ParameterError, match="contact_x"):
        simulate_slip(geyer(), SlipState(0.0, 0.99, 1.0, 0.0), n_steps=1)


def test_stopping_criterion_required():
    with pytest.raises(ConfigurationError):
        simulate_slip(geyer(), apex(GEYER_APEX))


def test_sample_outside_interval(geyer_traj):
    with pytest.raises(ParameterError, match="t="):
        geyer_traj.sample(geyer_traj.t[-1] + 1.0)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"mass": 0.0}, "mass"),
        ({"mass": -80.0}, "mass"),
        ({"mass": float("nan")}, "mass"),
        ({"stiffness": 0.0}, "stiffness"),
        ({"stiffness": -1.0}, "stiffness"),
        ({"rest_length": 0.0}, "rest_length"),
        ({"rest_length": -1.0}, "rest_length"),
        ({"attack_angle": 0.0}, "attack_angle"),
        ({"attack_angle": math.pi / 2}, "attack_angle"),
        ({"attack_angle": 2.0}, "attack_angle"),
        ({"cop_velocity": -0.1}, "cop_velocity"),
        ({"gravity": 0.0}, "gravity"),
        ({"touchdown": "magic"}, "touchdown"),
    ],
)
def test_bad_parameters_named(kwargs, name):
    base = {"mass": 80.0, "stiffness": 14000.0, "rest_length": 1.0, "attack_angle": 1.2}
    base.update(kwargs)
    with pytest.raises(ParameterError) as ei:
        SlipParameters(**base)
    assert ei.value.name == name
    assert str(kwargs[next(iter(kwargs))]) in str(ei.value) or "nan" in str(ei.value)
    assert ei.value.valid


@pytest.mark.parametrize("phi", [0.0, -0.2, math.pi, 4.0])
def test_bad_swing_angle(phi):
    with pytest.raises(ParameterError) as ei:
        SlipParameters(54.2, 13000.0, 1.28, touchdown="relative_swing_angle", swing_angle=phi)
    assert ei.value.name == "swing_angle"
    assert "(0, 3.14159] rad" in ei.value.valid or "(0, 3.14159)" in ei.value.valid


def test_policy_angle_mismatch():
    with pytest.raises(ConfigurationError):
        SlipParameters(80.0, 14000.0, 1.0, touchdown="relative_swing_angle", attack_angle=1.2)
    with pytest.raises(ConfigurationError):
        SlipParameters(80.0, 14000.0, 1.0)
    with pytest.raises(SlipctlError):
        SlipParameters(80.0, 14000.0, 1.0, attack_angle=1.2, swing_angle=0.6)


def test_bad_state():
    with pytest.raises(ParameterError, match="y"):
        SlipState(0.0, -1.0, 1.0, 0.0, (0.0, None))
    with pytest.raises(ParameterError, match="vx"):
        SlipState(0.0, 1.0, float("inf"), 0.0, (0.0, None))


def test_presets():
    p, t = slip_preset("millard2011")
    assert p.rest_length == pytest.approx(0.530 * 1.8 + 0.626 * 0.288 * 1.8, rel=1e-12)
    assert p.mass == 54.2 and p.stiffness == 13000.0 and p.cop_velocity == 0.25
    assert t["speed"] == 1.75 and p.swing_angle == 0.6
    p, t = slip_preset("geyer2006")
    assert p.stiffness == pytest.approx(17.8 * 80 * 9.81)
    assert p.attack_angle == pytest.approx(math.radians(69))
    assert t["energy"] == 816.2
    p, t = slip_preset("millard2011_walk")
    assert p.cop_velocity == 0.20 and t["speed"] == 1.2
    with pytest.raises(ParameterError, match="geyer2006"):
        slip_preset("nope")
