"""20-step smooth walks at 1.2 and 1.3 m/s (slow): issue 7's acceptance figures, on the
nominal walk and on walks whose sensed joint state carries 1e-9 rad (rad/s) of noise — the walk
is chaotic (a 1e-14 change in a torque moves its figures in the last digits after a few
steps), so the figures must hold on neighbouring trajectories too, not only on one."""

from __future__ import annotations

import pytest
from walk_acceptance import check_acceptance

from slipctl.gait.metrics import walk_metrics
from slipctl.gait.runner import walk
from slipctl.gait.scenario import Scenario


@pytest.mark.slow
@pytest.mark.parametrize("speed", [1.2, 1.3])
def test_twenty_steps_smooth(speed):
    check_acceptance(walk_metrics(walk(speed=speed, steps=20)))


@pytest.mark.slow
@pytest.mark.parametrize("speed, seed", [(1.2, 1), (1.3, 2)])
def test_twenty_steps_smooth_on_a_neighbouring_trajectory(speed, seed):
    tiny = Scenario("tiny_noise", angle_noise_sd=1e-9, velocity_noise_sd=1e-9, noise_seed=seed)
    check_acceptance(walk_metrics(walk(speed=speed, steps=20, scenario=tiny)))
