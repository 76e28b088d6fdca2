"""The wheel servo against closed forms of eq. 12, an independent augmented-state ZOH and quadrature."""
import math

import control as ct
import numpy as np
import pytest
from scipy.integrate import quad

from dr_ugv_sim.servo import ServoParams, ServoSegment, WheelServo

K, TAU, T = 0.1276, 0.1235, 0.1
LINEAR = ServoParams(dead_zone=0.0, saturation=math.inf)


def run(servo: WheelServo, u: float, n: int):
    return [servo.step(u) for _ in range(n)]


def test_step_response_matches_eq12_at_the_samples():
    servo = WheelServo(LINEAR, T)
    steps = run(servo, 5.0, 40)
    t = T * np.arange(1, 41)
    np.testing.assert_allclose([s.speed for s in steps], K * 5.0 * (1 - np.exp(-t / TAU)), rtol=0, atol=1e-12)


def test_wheel_angle_is_the_exact_integral_of_the_step_response():
    servo = WheelServo(LINEAR, T)
    steps = run(servo, 5.0, 40)
    t = T * np.arange(1, 41)
    expected = K * 5.0 * (t - TAU * (1 - np.exp(-t / TAU)))
    np.testing.assert_allclose([s.angle for s in steps], expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize('lag', [0.0, 0.04], ids=['eq12', 'extra-pole'])
def test_speed_and_angle_match_augmented_state_zoh_for_any_input(lag):
    # Independent reference: [w, theta]' = [-1/tau 0; 1 0] x + [K/tau; 0] v, discretized by python-control
    # (the matrix exponential); with the extra pole, [v_f, w, theta] with v_f' = (v - v_f)/lag in front,
    # against the servo's two-exponential closed form
    A, B = [[-1 / TAU, 0], [1, 0]], [[K / TAU], [0]]
    if lag:
        A, B = [[-1 / lag, 0, 0], [K / TAU, -1 / TAU, 0], [0, 1, 0]], [[1 / lag], [0], [0]]
    aug = ct.sample_system(ct.ss(A, B, np.eye(len(A)), 0), T, method='zoh')
    u = np.random.default_rng(1).uniform(-8, 8, 80)
    servo, x = WheelServo(ServoParams(dead_zone=0.0, saturation=math.inf, lag=lag), T), np.zeros(len(A))
    for uk in u:
        s = servo.step(uk)
        x = aug.A @ x + aug.B[:, 0] * uk
        assert s.speed == pytest.approx(x[-2], abs=1e-12)
        assert s.angle == pytest.approx(x[-1], abs=1e-11)


def test_saturation_caps_the_steady_state_and_is_timed():
    servo = WheelServo(ServoParams(), T)
    steps = run(servo, 30.0, 100)
    assert steps[-1].speed == pytest.approx(K * (11.1 - 0.5), abs=1e-12)
    assert steps[-1].voltage == 11.1 and steps[-1].effective_voltage == pytest.approx(10.6)
    assert all(s.saturated and not s.dead_zone for s in steps)
    assert servo.time_saturated == pytest.approx(10.0) and servo.time_dead_zone == 0.0


def test_dead_zone_stalls_the_wheel_and_shifts_larger_commands():
    servo = WheelServo(ServoParams(), T)
    steps = run(servo, -0.4, 30)
    assert all(s.speed == 0.0 and s.dead_zone for s in steps)
    assert servo.time_dead_zone == pytest.approx(3.0)
    assert steps[-1].current == pytest.approx(-0.4 / 2.2)  # stalled: i = V / R_a
    steps = run(servo, -3.0, 100)
    assert steps[-1].speed == pytest.approx(-K * 2.5, abs=1e-12)
    assert not steps[-1].dead_zone and servo.time_dead_zone == pytest.approx(3.0)


def test_steady_state_current_is_the_friction_current_with_default_back_emf():
    # k_e = 1/K by default, so i = (V - k_e K (V - dz)) / R_a = dz / R_a.
    servo = WheelServo(ServoParams(), T)
    s = run(servo, 7.0, 200)[-1]
    assert s.current == pytest.approx(0.5 / 2.2, abs=1e-10)
    assert s.mean_current == pytest.approx(0.5 / 2.2, abs=1e-10)
    assert ServoParams(back_emf=5.0).back_emf == 5.0


def test_period_energy_equals_quadrature_of_v_times_i():
    params = ServoParams(resistance=3.0, back_emf=6.0)
    servo = WheelServo(params, T)
    servo.reset(speed=0.4)
    s = servo.step(9.0)
    v, w0, w_ss = 9.0, 0.4, K * 8.5

    def power(t):
        return v * (v - 6.0 * (w_ss + (w0 - w_ss) * math.exp(-t / TAU))) / 3.0

    assert s.energy == pytest.approx(quad(power, 0, T, epsabs=1e-14)[0], abs=1e-12)
    assert s.mean_current == pytest.approx(s.energy / (v * T), abs=1e-12)
    assert servo.energy == s.energy


def test_reset_gives_the_free_response():
    servo = WheelServo(LINEAR, T)
    servo.reset(speed=1.2, angle=3.0)
    s = run(servo, 0.0, 5)[-1]
    assert s.speed == pytest.approx(1.2 * math.exp(-0.5 / TAU), abs=1e-12)
    assert s.angle == pytest.approx(3.0 + 1.2 * TAU * (1 - math.exp(-0.5 / TAU)), abs=1e-12)


def test_wheels_have_their_own_parameters():
    slow, fast = WheelServo(ServoParams(gain=0.12), T), WheelServo(ServoParams(gain=0.135, tau=0.11), T)
    assert run(slow, 6.0, 100)[-1].speed == pytest.approx(0.12 * 5.5)
    assert run(fast, 6.0, 100)[-1].speed == pytest.approx(0.135 * 5.5)
    assert fast.params.back_emf == pytest.approx(1 / 0.135)


def test_segment_integral_is_consistent_with_its_speed():
    seg = ServoSegment(start=0.3, target=1.1, tau=TAU)
    assert float(seg.integral(T)) == pytest.approx(quad(seg.speed, 0, T, epsabs=1e-15)[0], abs=1e-14)
    assert float(seg.integral(1e-9)) == pytest.approx(0.3e-9, rel=1e-8)


@pytest.mark.parametrize('kwargs, name', [
    ({'gain': 0.0}, 'gain'), ({'tau': -1.0}, 'tau'), ({'tau': math.nan}, 'tau'),
    ({'resistance': 0.0}, 'resistance'), ({'saturation': 0.0}, 'saturation'),
    ({'dead_zone': 12.0}, 'dead_zone'), ({'back_emf': 9.0}, 'back_emf'), ({'back_emf': -1.0}, 'back_emf'),
])
def test_invalid_parameters_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ServoParams(**kwargs)


def test_invalid_period_and_command_raise():
    with pytest.raises(ValueError, match='period'):
        WheelServo(ServoParams(), 0.0)
    with pytest.raises(ValueError, match='command'):
        WheelServo(ServoParams(), T).step(math.nan)


# --- the unmodelled dynamics: an extra pole in front of eq. 12 and a transport delay ---------------------

LAG = 0.04


def test_extra_pole_segment_inside_the_period_is_the_integral_of_its_speed():
    # inside a period: the speed against the matrix exponential at each t, the angle against quadrature
    from scipy.linalg import expm
    servo = WheelServo(ServoParams(dead_zone=0.0, saturation=math.inf, lag=LAG), T)
    servo.step(6.0)
    state = np.array([servo._drive / K, servo.speed, 0.0])       # v_f, w, theta at the period's start
    seg = servo.step(-3.0).segment
    A = np.array([[-1 / LAG, 0, 0, 1 / LAG], [K / TAU, -1 / TAU, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]])
    for t in (0.0, 0.013, 0.05, 0.1):
        x = expm(A * t) @ np.r_[state, -3.0]
        assert seg.speed(t) == pytest.approx(x[1], abs=1e-12)
        assert seg.integral(t) == pytest.approx(quad(seg.speed, 0, t)[0], abs=1e-12)


def test_no_extra_pole_is_the_first_order_servo_bit_for_bit():
    u = np.random.default_rng(2).uniform(-12, 12, 50)
    plain, zero = WheelServo(ServoParams(), T), WheelServo(ServoParams(lag=0.0, delay=0), T)
    for uk in u:
        a, b = plain.step(uk), zero.step(uk)
        assert (a.speed, a.angle, a.energy) == (b.speed, b.angle, b.energy)


@pytest.mark.parametrize('delay', [1, 3])
def test_a_delay_of_d_periods_holds_the_command_of_d_periods_before(delay):
    u = np.random.default_rng(3).uniform(-12, 12, 40)
    late, now = WheelServo(ServoParams(delay=delay), T), WheelServo(ServoParams(), T)
    got = [late.step(uk) for uk in u]
    want = [now.step(uk) for uk in np.r_[np.zeros(delay), u[:-delay]]]
    assert [s.speed for s in got] == [s.speed for s in want]
    assert [s.command for s in got] == [s.command for s in want]
    assert late.energy == now.energy and late.time_saturated == now.time_saturated


@pytest.mark.parametrize('field, value, message', [
    ('lag', 0.07, 'lag must be in [0, tau/2'), ('lag', -0.01, 'lag'), ('delay', 1.5, 'whole number'),
    ('delay', -1, 'delay')])
def test_unmodelled_dynamics_out_of_range_are_refused_by_name(field, value, message):
    with pytest.raises(ValueError, match=message.replace('[', r'\[')):
        ServoParams(**{field: value})
