"""Simulator: generalised contact forces vs pin.aba with LOCAL joint forces, energy conservation,
PD standing (GRF = body weight), fall / non-finite stops, integrators, inputs."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from slipctl.errors import ParameterError
from slipctl.multibody import ContactParameters, Simulator, load_human
from slipctl.multibody.simulator import DEFAULT_DT


@pytest.fixture(scope="module")
def human():
    return load_human()


def _perturbed_stance(human, rng, sink=0.004):
    q = human.standing_configuration(height_above_ground=-sink)
    q[3:] += rng.normal(scale=0.03, size=human.nq - 3)
    v = rng.normal(scale=0.3, size=human.nv)
    return q, v


def test_contact_forces_match_aba_with_local_joint_forces(human):
    """Our path (τ_c = Σ Jᵀ w) against pin.aba with one pin.Force per joint in LOCAL frame."""
    rng = np.random.default_rng(4)
    sim = Simulator(human)
    m = human.model
    d = m.createData()
    for _ in range(10):
        q, v = _perturbed_stance(human, rng)
        tau = np.zeros(human.nv)
        tau[human.actuated_v] = rng.normal(scale=20.0, size=6)
        a = sim.acceleration(q, v, tau)
        c = sim.contacts(q, v)
        assert c.total_normal_force > 0.0
        pin.forwardKinematics(m, d, q)
        fext = pin.StdVec_Force()
        for _j in range(m.njoints):
            fext.append(pin.Force.Zero())
        for foot in (c.left, c.right):
            for sph, cs in zip(
                foot.spheres, [x for x in human.contact_spheres if x.side == foot.side], strict=True
            ):
                if sph.normal_force <= 0.0:
                    continue
                f_world = np.array([sph.force[0], 0.0, sph.force[1]])
                at = np.array([sph.point[0], 0.0, sph.point[1]])
                f = pin.SE3(np.eye(3), at).act(pin.Force(f_world, np.zeros(3)))
                fext[cs.joint_id] = fext[cs.joint_id] + d.oMi[cs.joint_id].actInv(f)
        tau_all = (
            tau
            + np.r_[
                np.zeros(6),
                human.midfoot_torque(q, v)[0],
                np.zeros(3),
                human.midfoot_torque(q, v)[1],
            ]
        )
        a_ref = pin.aba(m, d, q, v, tau_all, fext)
        assert np.abs(a - a_ref).max() < 1e-8 * max(1.0, np.abs(a_ref).max())


def test_passive_energy_conserved_without_contact():
    """RK4, dt = 1e-4, no contact, no midfoot damping: drift < 1e-6 of the energy scale per s."""
    human = load_human(midfoot_damping=0.0)
    rng = np.random.default_rng(7)
    q = human.standing_configuration(height_above_ground=1.5)
    q[3:] += rng.normal(scale=0.2, size=human.nq - 3)
    v = rng.normal(scale=1.0, size=human.nv)
    v[1] = 2.0  # thrown upward: stays airborne during the run
    sim = Simulator(human, dt=1e-4, integrator="rk4")
    duration = 0.5
    r = sim.run(q, v, duration, log_every=50, stop_on_fall=False)
    assert not r.fell
    assert np.all(r.log["normal_force_left"] == 0.0) and np.all(r.log["normal_force_right"] == 0.0)
    e = r.log["energy"]
    scale = human.mass * 9.81 * 1.0 + sim.energy(q, v) - sim.energy(q, 0 * v)  # m g (1 m) + KE0
    drift_per_s = abs(e[-1] - e[0]) / duration
    assert drift_per_s < 1e-6 * scale
    assert np.abs(e - e[0]).max() < 1e-6 * scale


def _pd(human, q_ref, kp=(1500.0, 1500.0, 2000.0), kd=(60.0, 40.0, 300.0)):
    """Joint PD holding ``q_ref``. The ankle's D term acts on the shank's absolute rate (the
    body sway; equal to minus the ankle rate while the foot is flat): a D term on the ankle
    joint rate itself would act on the light foot and limit the explicit step to
    dt < 2 I_foot / kd (I_foot ≈ 0.002 kg·m² about the ankle)."""
    legs = [human.leg_v(s) for s in ("left", "right")]
    ip = human.idx_v("base_pitch")

    def controller(t, q, v, contacts):
        tau = np.zeros(human.nv)
        for leg in legs:
            tau[leg.hip] = kp[0] * (q_ref[leg.hip] - q[leg.hip]) - kd[0] * v[leg.hip]
            tau[leg.knee] = kp[1] * (q_ref[leg.knee] - q[leg.knee]) - kd[1] * v[leg.knee]
            shank_rate = v[ip] + v[leg.hip] + v[leg.knee]
            tau[leg.ankle] = kp[2] * (q_ref[leg.ankle] - q[leg.ankle]) + kd[2] * shank_rate
        return tau

    return controller


def test_pd_standing_settles_on_body_weight(human):
    sim = Simulator(human)
    q_ref = human.standing_configuration(height_above_ground=-0.0035, com_over=0.25)
    r = sim.run(q_ref, np.zeros(human.nv), 2.0, controller=_pd(human, q_ref), log_every=20)
    assert not r.fell, r.fall_reason
    log = r.log
    last = log.time >= 1.5
    total = (log["normal_force_left"] + log["normal_force_right"])[last]
    assert np.abs(total / human.weight - 1.0).max() < 0.005
    assert np.abs(log["grf_left"][last, 0] + log["grf_right"][last, 0]).max() < 0.005 * human.weight
    # both COPs under the feet: between heel and toe of each foot
    pin.framesForwardKinematics(human.model, human.data, r.last_q)
    for side in ("left", "right"):
        heel = human.data.oMf[human.frame_id(f"{side}_heel")].translation[0] - 0.035
        toe = human.data.oMf[human.frame_id(f"{side}_toe")].translation[0]
        cop = log[f"cop_{side}"][last, 0]
        assert np.all((cop > heel) & (cop < toe))
    c = sim.contacts(r.last_q, r.last_v)
    heel_depth = [s.depth for f in (c.left, c.right) for s in f.spheres if "heel" in s.name]
    assert all(0.002 < dd < 0.006 for dd in heel_depth)  # "a few mm"


def test_default_dt_is_stable_for_a_drop(human):
    """Dropped 3 cm onto the feet with the PD: bounded, no fall, settles."""
    sim = Simulator(human, dt=DEFAULT_DT)
    q_ref = human.standing_configuration(height_above_ground=-0.0035, com_over=0.25)
    q0 = human.standing_configuration(height_above_ground=0.03, com_over=0.25)
    r = sim.run(q0, np.zeros(human.nv), 2.0, controller=_pd(human, q_ref), log_every=100)
    assert not r.fell, r.fall_reason
    assert np.abs(r.last_v).max() < 0.05


def test_passive_collapse_is_a_fall_with_log(human):
    sim = Simulator(human)
    q = human.standing_configuration()
    r = sim.run(q, np.zeros(human.nv), 3.0)
    assert r.fell and math.isfinite(r.fall_time) and r.fall_time < 3.0
    assert r.fall_reason
    assert len(r.log) > 10 and r.log.time[-1] == pytest.approx(r.fall_time)
    assert r.log.events_of("fall")[0]["reason"] == r.fall_reason
    for name, unit in (
        ("q", "mixed"),
        ("grf_left", "N"),
        ("cop_right", "m"),
        ("energy", "J"),
        ("normal_force_left", "N"),
        ("torso_com", "m"),
        ("tau", "N·m"),
    ):
        assert r.log.unit(name) == unit


def test_non_finite_state_stops(human):
    sim = Simulator(human)
    q = human.standing_configuration(height_above_ground=0.2)

    def crazy(t, q, v, c):
        tau = np.zeros(human.nv)
        tau[human.actuated_v] = 1e305
        return tau

    r = sim.run(q, np.zeros(human.nv), 0.1, controller=crazy, stop_on_fall=False)
    assert r.fell and r.fall_reason == "non-finite state"


def test_integrators_agree_on_a_short_drop(human):
    q = human.standing_configuration(height_above_ground=0.01)
    v = np.zeros(human.nv)
    ref = Simulator(human, dt=2e-5, integrator="rk4").run(
        q, v, 0.05, log_every=10**6, stop_on_fall=False
    )
    for integ, dt, tol in (
        ("semi_implicit", 1e-4, 2e-3),
        ("rk4", 2e-4, 1e-4),
        ("adaptive", 1e-3, 1e-4),
    ):
        r = Simulator(human, dt=dt, integrator=integ, rtol=1e-7, atol=1e-9).run(
            q, v, 0.05, log_every=10**6, stop_on_fall=False
        )
        assert r.log.time[-1] == pytest.approx(0.05)
        assert np.abs(r.last_q - ref.last_q).max() < tol, integ


def test_step_api(human):
    sim = Simulator(human)
    q = human.standing_configuration(height_above_ground=-0.003)
    v = np.zeros(human.nv)
    q1, v1, c = sim.step(q, v, np.zeros(human.nv))
    assert q1.shape == (11,) and c.left.in_contact
    a = sim.acceleration(q, v, np.zeros(human.nv))
    assert np.allclose(v1, DEFAULT_DT * a) and np.allclose(q1, q + DEFAULT_DT * v1)


def test_external_push_obeys_newton_in_flight(human):
    """In the air, total momentum rate = push + weight: m a_com = F + m g."""
    push = (120.0, -50.0, 10.0)
    sim = Simulator(human, external_wrench=lambda t: push)
    q = human.standing_configuration(height_above_ground=0.5)
    q[3:] += np.random.default_rng(2).normal(scale=0.1, size=8)
    v = np.zeros(human.nv)
    a = sim.acceleration(q, v, np.zeros(human.nv))
    d = human.model.createData()
    pin.centerOfMass(human.model, d, q, v, a)
    acc = d.acom[0]
    assert acc[0] * human.mass == pytest.approx(push[0], rel=1e-9)
    assert acc[2] * human.mass == pytest.approx(push[1] - human.weight, rel=1e-9)


def test_bad_inputs(human):
    with pytest.raises(ParameterError, match="dt"):
        Simulator(human, dt=0.0)
    with pytest.raises(ParameterError, match="integrator"):
        Simulator(human, integrator="euler")
    with pytest.raises(ParameterError, match="human"):
        Simulator("human")  # type: ignore[arg-type]
    sim = Simulator(human)
    q = human.standing_configuration()
    with pytest.raises(ParameterError, match="tau"):
        sim.step(q, np.zeros(11), np.ones(11))  # base torques
    with pytest.raises(ParameterError, match="q"):
        sim.step(q[:5], np.zeros(11), np.zeros(11))
    with pytest.raises(ParameterError, match="v"):
        sim.step(q, np.full(11, np.nan), np.zeros(11))
    with pytest.raises(ParameterError, match="duration"):
        sim.run(q, np.zeros(11), -1.0)
    with pytest.raises(ParameterError, match="controller output"):
        sim.run(q, np.zeros(11), 0.01, controller=lambda t, q, v, c: np.zeros(3))


def test_bad_callbacks(human):
    q = human.standing_configuration()
    v = np.zeros(human.nv)
    with pytest.raises(ParameterError, match="ground_height"):
        Simulator(human, ground_height=lambda x: float("nan")).contacts(q, v)
    with pytest.raises(ParameterError, match="external_wrench"):
        Simulator(human, external_wrench=lambda t: (1.0, 2.0)).acceleration(q, v, v)
    with pytest.raises(ParameterError, match="fall"):
        Simulator(human, fall="never")  # type: ignore[arg-type]


def _pushed_stance(human, friction, push, duration=2.5, t_on=0.5, model="bristle"):
    """PD standing (stiff gains), a horizontal push ``push`` [N] on the torso from ``t_on``
    with the moment that cancels its tipping about the ground (pure shear on the feet).
    Returns (result, largest sphere-centre x displacement after t_on [m])."""
    q_ref = human.standing_configuration(height_above_ground=-0.0035, com_over=0.25)
    height = q_ref[human.idx_v("base_z")]
    sim = Simulator(
        human,
        contact=ContactParameters(friction=friction, friction_model=model),
        external_wrench=lambda t: (push, 0.0, -push * height) if t >= t_on else (0.0, 0.0, 0.0),
    )
    ctrl = _pd(human, q_ref, kp=(5000.0, 5000.0, 6000.0))
    r = sim.run(q_ref, np.zeros(human.nv), duration, controller=ctrl, log_every=50)
    fids = [c.frame_id for c in human.contact_spheres]
    x = []
    for q in r.log["q"][r.log.time >= t_on]:
        pin.framesForwardKinematics(human.model, human.data, q)
        x.append([human.data.oMf[f].translation[0] for f in fids])
    x = np.array(x)
    return r, float(np.abs(x - x[0]).max())


def test_bristle_foot_does_not_creep_below_the_friction_limit(human):
    """100 N shear on 785 N (F_t/F_n = 0.13 < μ = 0.8) for 2 s: feet move < 1 mm (the
    regularised Coulomb law creeps ≈ 40 mm here, docs/multibody.md)."""
    r, disp = _pushed_stance(human, 0.8, 100.0)
    assert not r.fell, r.fall_reason
    assert disp < 1e-3
    last = r.log.time >= 2.0
    shear = (r.log["grf_left"][last, 0] + r.log["grf_right"][last, 0]).mean()
    assert shear == pytest.approx(-100.0, rel=0.05)  # the feet carry the push (body settling)


def test_bristle_foot_slides_above_the_friction_limit(human):
    """μ = 0.1, the same 100 N push (F_t/F_n would have to be 0.13): the feet slide and the
    friction is exactly μ F_n."""
    r, disp = _pushed_stance(human, 0.1, 100.0)
    assert disp > 0.5
    last = r.log.time >= 2.0
    fx = r.log["grf_left"][last, 0] + r.log["grf_right"][last, 0]
    fn = r.log["normal_force_left"][last] + r.log["normal_force_right"][last]
    assert np.allclose(-fx / fn, 0.1, rtol=1e-9)


def test_repeated_runs_are_bit_identical(human):
    """Same inputs, same simulator or a fresh one: identical logs (bristle state reset by run)."""
    q0 = human.standing_configuration(height_above_ground=0.01, com_over=0.25)
    q_ref = human.standing_configuration(height_above_ground=-0.0035, com_over=0.25)
    sim = Simulator(human, external_wrench=lambda t: (40.0, 0.0, 0.0))
    runs = [sim.run(q0, np.zeros(human.nv), 0.1, controller=_pd(human, q_ref)) for _ in range(2)]
    runs.append(
        Simulator(human, external_wrench=lambda t: (40.0, 0.0, 0.0)).run(
            q0, np.zeros(human.nv), 0.1, controller=_pd(human, q_ref)
        )
    )
    for r in runs[1:]:
        assert np.array_equal(r.log["q"], runs[0].log["q"])
        assert np.array_equal(r.log["grf_left"], runs[0].log["grf_left"])
    assert np.any(runs[0].log["grf_left"][:, 0] != 0.0)  # friction was active


def _passive_drop(human, dt, q0, v0, duration):
    """Total vertical GRF [BW] on a 1 ms grid, mean heel depth [m] every 5 ms, energy change [J]."""
    sim = Simulator(human, dt=dt)
    every = 100 if dt == 1e-5 else 1
    r = sim.run(q0, v0, duration, log_every=every, stop_on_fall=False)
    assert not r.fell
    log = r.log
    grid = np.arange(0.0, duration + 1e-9, 1e-3)
    grf = np.interp(grid, log.time, log["normal_force_left"] + log["normal_force_right"])
    grf /= human.weight
    qs = np.array([np.interp(grid[::5], log.time, log["q"][:, k]) for k in range(human.nv)]).T
    heel = []
    for q in qs:
        c = sim.contacts(q, np.zeros(human.nv))
        heel.append(np.mean([s.depth for f in c for s in f.spheres if "heel" in s.name]))
    return grf, np.array(heel), float(log["energy"][-1] - log["energy"][0])


def _drops(human):
    nv = human.nv
    flat = human.standing_configuration(height_above_ground=0.03, com_over=0.25)
    heel_first = human.standing_configuration(height_above_ground=0.0, com_over=0.25)
    for side in ("left", "right"):
        heel_first[human.leg_v(side).ankle] -= 0.15  # toes up: the heels land first
    d = human.model.createData()
    pin.framesForwardKinematics(human.model, d, heel_first)
    lowest = min(d.oMf[c.frame_id].translation[2] - c.radius for c in human.contact_spheres)
    heel_first[human.idx_v("base_z")] -= lowest - 0.0005
    v_heel = np.zeros(nv)
    v_heel[human.idx_v("base_z")] = -0.5  # Bennett & Ker's 0.5 m/s
    return {
        "flat 3 cm": (flat, np.zeros(nv), 0.25),
        "heel-first 0.5 m/s": (heel_first, v_heel, 0.15),
    }


def test_default_dt_is_accurate_for_passive_drops(human):
    """The default step against a dt = 1e-5 s reference (passive model, bristle friction,
    midfoot spring): total vertical GRF within 2 % of the reference peak at every 1 ms sample,
    mean heel compression within 0.1 mm, mechanical energy change within 1 %. The same
    criterion fails at 3e-4 s (the 3 cm flat drop's 8-BW forefoot impact rings), which is
    why the default is not larger (docs/multibody.md, "Default step")."""

    def errors(dt, q0, v0, dur, ref):
        grf, heel, de = _passive_drop(human, dt, q0, v0, dur)
        g_ref, h_ref, de_ref = ref
        return (
            float(np.abs(grf - g_ref).max() / g_ref.max()),
            float(np.abs(heel - h_ref).max()),
            abs(de - de_ref) / abs(de_ref),
        )

    for name, (q0, v0, dur) in _drops(human).items():
        ref = _passive_drop(human, 1e-5, q0, v0, dur)
        assert ref[0].max() > 4.0 and ref[1].max() > 0.007, name  # an impact, pads loaded
        e_grf, e_heel, e_energy = errors(DEFAULT_DT, q0, v0, dur, ref)
        assert e_grf < 0.02 and e_heel < 1e-4 and e_energy < 0.01, (name, e_grf, e_heel)
        if name == "flat 3 cm":
            assert errors(3e-4, q0, v0, dur, ref)[0] > 0.05
