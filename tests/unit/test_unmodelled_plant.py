"""The wheel loop's real plant with unmodelled dynamics (scenario.servo_plant), which the analysis (spectral
radius, QFT) uses, is what the simulated servo does: its discrete response to any input equals the
servo's speed at the samples, for an extra pole, a delay, both and neither."""
import math

import control as ct
import numpy as np
import pytest

from dr_ugv_control.synthesis import design
from dr_ugv_sim.servo import WheelServo

from conftest import small_h


@pytest.fixture(scope='module')
def base(tmp_path_factory):
    return small_h(tmp_path_factory.mktemp('plant'), name='plant')


@pytest.mark.parametrize('lag, delay', [(0.0, 0), (0.03, 0), (0.0, 3), (0.05, 2), (0.002, 1)])
def test_the_analysed_plant_is_the_simulated_servo(base, lag, delay):
    scn = base(actuator={'saturation': math.inf, 'dead_zone': 0.0, 'lag': lag, 'delay': delay})
    plant = design(scn.loops['left']).plant_T
    u = np.random.default_rng(5).uniform(-8, 8, 60)
    servo = WheelServo(scn.servos['left'], scn.T)
    speeds = [0.0] + [servo.step(uk).speed for uk in u[:-1]]          # w(kT), k = 0..59
    _, y = ct.forced_response(plant, T=np.arange(len(u)) * scn.T, U=u)
    np.testing.assert_allclose(y, speeds, rtol=0, atol=1e-9)
    assert plant.dt == scn.T and len(plant.den[0][0]) == 2 + (lag > 0) + delay       # its order


def test_the_wheel_controller_node_gets_the_discrete_plant(base):
    from dr_ugv_experiments.runner import scenario_overrides
    scn = base(actuator={'delay': 2})
    params = scenario_overrides(scn)['left_wheel_controller']
    assert params['plant.dt'] == scn.T and params['plant.den'][-2:] == [0.0, 0.0]
    assert scenario_overrides(base())['left_wheel_controller']['plant.dt'] == 0.0
