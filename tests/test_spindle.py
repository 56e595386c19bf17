"""Spindle drive: controller specification, equilibrium, bumpless switching, limits, stall,
energy balance, and the fast (modal) path against the step-by-step recursion."""

import numpy as np
import pytest

from cnc_gym.machine.spindle import (
    MOTORS,
    SPEC_OVERSHOOT,
    SPEC_RISE_TIME,
    SPEC_SETTLING_TIME,
    SpindleDrive,
    get_motor,
    step_metrics,
)

FS = 5000.0
MOTOR = get_motor("machining-centre")
LOAD = 14.2  # N m: the Ø20 mm slot in C45 at a_p = 5 mm (tests/test_cutting.py)
DRIVE = SpindleDrive.design(MOTOR, FS, contact_damping=LOAD / 200.0)


@pytest.mark.parametrize("contact", [False, True])
def test_step_response_meets_thesis_spec(contact, capsys):
    """Rise < 3 ms, settling < 10 ms, overshoot < 12 % (thesis sec. 5.4), both controllers."""
    samples = 400
    t = np.arange(samples) / FS
    load = LOAD if contact else 0.0
    x0 = DRIVE.equilibrium([200.0], load)
    # a 1 rad/s step: small enough to stay linear (the peak torque stays below k_t I_max)
    res = DRIVE.simulate(np.full((1, samples), 201.0), np.full((1, samples), load), np.full((1, samples), contact), x0)
    rise, settle, overshoot = step_metrics(t, res.speed[0], 200.0, 201.0)
    with capsys.disabled():
        print(f"\n  {'contact' if contact else 'no contact'}: rise {rise * 1e3:.2f} ms, settling {settle * 1e3:.2f} ms, "
              f"overshoot {100 * overshoot:.2f} %")
    assert not res.saturated[0]
    assert rise < SPEC_RISE_TIME and settle < SPEC_SETTLING_TIME and overshoot < SPEC_OVERSHOOT


def test_equilibrium_holds_and_current_is_torque_over_kt_plus_friction():
    x0 = DRIVE.equilibrium([200.0], LOAD)
    res = DRIVE.simulate(np.full((1, 1000), 200.0), np.full((1, 1000), LOAD), np.ones((1, 1000), bool), x0)
    np.testing.assert_allclose(res.speed, 200.0, atol=1e-9)
    expected = (LOAD + MOTOR.viscous_friction * 200.0 + MOTOR.coulomb_friction) / MOTOR.torque_constant
    np.testing.assert_allclose(res.current, expected, rtol=1e-9)
    np.testing.assert_allclose(res.voltage, MOTOR.resistance * expected + MOTOR.torque_constant * 200.0, rtol=1e-9)


def test_mean_motor_torque_balances_a_periodic_load():
    """Energy check: at constant speed the mean motor torque equals the mean load plus friction
    (within 1 %), and the mean current the mean torque over k_t plus the friction current."""
    samples = 50_000
    t = np.arange(samples) / FS
    tooth = 4 * 200.0 / (2 * np.pi)  # tooth passing frequency of a 4-flute cutter at 200 rad/s
    load = LOAD * (1.0 + 0.6 * np.sin(2 * np.pi * tooth * t) + 0.2 * np.sin(4 * np.pi * tooth * t + 0.3))
    x0 = DRIVE.equilibrium([200.0], LOAD)
    res = DRIVE.simulate(np.full((1, samples), 200.0), load[None], np.ones((1, samples), bool), x0)
    friction = MOTOR.viscous_friction * res.speed[0] + MOTOR.coulomb_friction
    assert np.mean(res.motor_torque[0] - friction) == pytest.approx(load.mean(), rel=0.01)
    assert res.current[0].mean() == pytest.approx((load.mean() + friction.mean()) / MOTOR.torque_constant, rel=0.01)
    assert np.abs(res.speed[0] - 200.0).max() < 0.5  # speed held within 0.25 %


def test_switching_controllers_is_bumpless():
    samples = 2000
    x0 = DRIVE.equilibrium([200.0], LOAD)
    contact = np.zeros((1, samples), bool)
    contact[0, 500:1200] = True
    contact[0, 1500:] = True
    res = DRIVE.simulate(np.full((1, samples), 200.0), np.full((1, samples), LOAD), contact, x0)
    # at constant load and speed a switch changes nothing: the torque reference stays put
    np.testing.assert_allclose(res.torque_reference, res.torque_reference[0, 0], rtol=1e-9)
    np.testing.assert_allclose(res.speed, 200.0, atol=1e-9)


def test_fast_path_equals_step_by_step_recursion():
    samples = 3000
    rng = np.random.default_rng(3)
    load = LOAD * (1 + 0.3 * rng.standard_normal((2, samples)))
    contact = np.zeros((2, samples), bool)
    contact[:, 1000:2500] = True
    x0 = DRIVE.equilibrium([200.0, 200.0], LOAD)
    inputs = np.stack([np.full((2, samples), 200.0), load + MOTOR.coulomb_friction], axis=-1)
    outputs, final_fast = DRIVE._loop(inputs[..., 0], inputs[..., 1], contact, x0)
    fast = np.stack(outputs, axis=-1)
    slow, final_slow, stalled = DRIVE._stepwise(inputs, contact, x0)
    np.testing.assert_allclose(fast[..., :2], slow[..., :2], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(final_fast, final_slow, rtol=1e-9, atol=1e-9)
    assert not stalled.any()


def test_limits_are_respected_on_a_large_step():
    samples = 3000
    x0 = DRIVE.equilibrium([100.0])
    res = DRIVE.simulate(np.full((1, samples), 400.0), np.zeros((1, samples)), np.zeros((1, samples), bool), x0)
    assert res.saturated[0] and not res.stalled[0]
    assert res.current.max() <= MOTOR.max_current * 1.02
    assert np.abs(res.voltage).max() <= MOTOR.max_voltage + 1e-9
    assert res.speed[0, -1] == pytest.approx(400.0, abs=0.5)
    # acceleration at the current limit: I domega/dt = k_t I_max - friction
    expected_rate = (MOTOR.max_torque - MOTOR.viscous_friction * 250 - MOTOR.coulomb_friction) / MOTOR.inertia
    mid = np.flatnonzero((res.speed[0] > 200) & (res.speed[0] < 300))
    measured_rate = np.polyfit(mid / FS, res.speed[0, mid], 1)[0]
    assert measured_rate == pytest.approx(expected_rate, rel=0.03)


def test_stall_is_defined():
    """A load beyond k_t I_max decelerates the spindle at the current limit until it stops;
    it stays at rest (a cut cannot reverse it) and the pass reports ``stalled``."""
    samples = 5000
    x0 = DRIVE.equilibrium([200.0], LOAD)
    load = np.full((1, samples), 3 * MOTOR.max_torque)
    res = DRIVE.simulate(np.full((1, samples), 200.0), load, np.ones((1, samples), bool), x0)
    assert res.stalled[0] and res.saturated[0]
    assert res.speed.min() == 0.0 and res.speed[0, -1] == 0.0
    assert np.all(res.speed >= 0.0)
    assert res.current.max() <= MOTOR.max_current * 1.02
    stop = np.argmax(res.speed[0] == 0.0)
    expected_time = 200.0 * MOTOR.inertia / (3 * MOTOR.max_torque - MOTOR.max_torque)
    assert stop / FS == pytest.approx(expected_time, rel=0.1)


def test_presets_and_bad_input():
    assert {"machining-centre", "nasa-mc510v", "thesis"} <= set(MOTORS)
    with pytest.raises(KeyError, match="machining-centre"):
        get_motor("warp-drive")
    with pytest.raises(ValueError, match="omega_ref"):
        DRIVE.simulate(np.full((1, 10), -1.0), np.zeros((1, 10)), np.zeros((1, 10), bool))
    with pytest.raises(ValueError, match="finite"):
        DRIVE.simulate(np.full((1, 10), 200.0), np.full((1, 10), np.nan), np.zeros((1, 10), bool))


def test_spindle_held_at_rest_is_not_a_limit_hit():
    x0 = DRIVE.equilibrium([0.0])
    res = DRIVE.simulate(np.zeros((1, 200)), np.zeros((1, 200)), np.zeros((1, 200), bool), x0)
    assert not res.saturated[0] and not res.stalled[0]
    np.testing.assert_allclose(res.speed, 0.0, atol=1e-12)
