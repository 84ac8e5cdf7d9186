"""Frame Jacobians, drift terms and the simulator's contact-point kinematics vs finite differences
(perturbations applied with pin.integrate; central differences, tolerance from the step)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from slipctl.multibody import Simulator, load_human
from slipctl.multibody.model import REQUIRED_FRAMES

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
H = 1e-6  # FD step [rad or m]; central-difference error O(H²) ≈ 1e-12, rounding ≈ 1e-10


@pytest.fixture(scope="module")
def human():
    return load_human()


def _pose(model, data, q, fid):
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[fid]
    return M.translation.copy(), M.rotation.copy()


@pytest.mark.parametrize("frame", REQUIRED_FRAMES)
def test_frame_jacobian_vs_fd(human, frame):
    m = human.model
    d = m.createData()
    fid = human.frame_id(frame)
    rng = np.random.default_rng(11)
    for _ in range(3):
        q = rng.uniform(-0.8, 0.8, m.nq)
        J = pin.computeFrameJacobian(m, d, q, fid, LWA)
        Jfd = np.zeros((6, m.nv))
        for k in range(m.nv):
            e = np.zeros(m.nv)
            e[k] = H
            p1, R1 = _pose(m, d, pin.integrate(m, q, e), fid)
            p0, R0 = _pose(m, d, pin.integrate(m, q, -e), fid)
            Jfd[:3, k] = (p1 - p0) / (2 * H)
            Jfd[3:, k] = pin.log3(R1 @ R0.T) / (2 * H)  # world-aligned angular velocity
        assert np.abs(J - Jfd).max() < 1e-8
        # planar: no out-of-plane rows
        assert np.abs(J[[1, 3, 5]]).max() < 1e-14


def test_point_drift_vs_fd(human):
    """J̇ v (classical acceleration at a = 0) vs the FD of J(q + t v) v."""
    m = human.model
    d = m.createData()
    rng = np.random.default_rng(3)
    q = rng.uniform(-0.8, 0.8, m.nq)
    v = rng.normal(size=m.nv)
    for frame in ("left_heel", "right_metatarsal", "left_toe"):
        fid = human.frame_id(frame)
        pin.forwardKinematics(m, d, q, v, np.zeros(m.nv))
        drift = pin.getFrameClassicalAcceleration(m, d, fid, LWA).linear.copy()
        Jp = pin.computeFrameJacobian(m, d, pin.integrate(m, q, H * v), fid, LWA)[:3]
        Jm = pin.computeFrameJacobian(m, d, pin.integrate(m, q, -H * v), fid, LWA)[:3]
        assert np.abs(drift - (Jp - Jm) @ v / (2 * H)).max() < 1e-7


def test_com_jacobian_vs_fd(human):
    m = human.model
    d = m.createData()
    q = np.random.default_rng(5).uniform(-0.8, 0.8, m.nq)
    Jc = pin.jacobianCenterOfMass(m, d, q)
    for k in range(m.nv):
        e = np.zeros(m.nv)
        e[k] = H
        c1 = pin.centerOfMass(m, d, pin.integrate(m, q, e)).copy()
        c0 = pin.centerOfMass(m, d, pin.integrate(m, q, -e)).copy()
        assert np.abs(Jc[:, k] - (c1 - c0) / (2 * H)).max() < 1e-8


def test_simulator_contact_kinematics_vs_fd(human):
    """The simulator's own sphere positions (from data.J) and penetration rates vs FK + FD."""
    sim = Simulator(human)
    m = human.model
    d = m.createData()
    rng = np.random.default_rng(9)
    q = human.standing_configuration(height_above_ground=-0.002)
    q[3:] += rng.normal(scale=0.02, size=8)
    v = rng.normal(scale=0.1, size=m.nv)
    sim.contacts(q, v)
    depth0 = list(sim.sphere_row("depth"))
    for i, c in enumerate(human.contact_spheres):
        pin.framesForwardKinematics(m, d, q)
        p = d.oMf[c.frame_id].translation
        assert sim.sphere_row("px")[i] == pytest.approx(p[0], abs=1e-14)
        assert depth0[i] == pytest.approx(c.radius - p[2], abs=1e-14)
    # penetration rate: ḋ = -ż of the centre (= of the point below it)
    sim.contacts(pin.integrate(m, q, H * v), v)
    dp = list(sim.sphere_row("depth"))
    sim.contacts(pin.integrate(m, q, -H * v), v)
    dm = list(sim.sphere_row("depth"))
    sim.contacts(q, v)
    a_v = sim.contact_params.damping
    k_v = sim.contact_params.stiffness
    for i in range(4):
        rate = (dp[i] - dm[i]) / (2 * H)
        expect = k_v * sim.sphere_row("volume")[i] * (1 + a_v * rate)
        assert sim.sphere_row("fz")[i] == pytest.approx(max(expect, 0.0), rel=1e-6)
