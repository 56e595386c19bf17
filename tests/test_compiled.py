"""The compiled physics core against the numpy oracle of cnc-gym 0.1 (tests/oracle/).

Each kernel is compared on random inputs; the whole pipeline on every scenario, clean and
shop, over whole tool lives (features and VB within 1e-9 relative).
"""

import numpy as np
import pytest

from cnc_gym.spindle import MOTORS, SpindleDrive
from oracle.spindle import OracleDrive

SAMPLES = 6000


def _rel(a, b):
    scale = np.maximum(np.abs(b).max(axis=tuple(range(b.ndim - 1)) if b.ndim > 1 else None), 1e-300)
    return np.abs(a - b).max(axis=tuple(range(a.ndim - 1)) if a.ndim > 1 else None) / scale


@pytest.mark.parametrize("motor", sorted(MOTORS))
def test_closed_loop_equals_the_modal_filters(motor):
    m = MOTORS[motor]
    drive = SpindleDrive.design(m, 5000.0, contact_damping=m.design_load / 300.0)
    rng = np.random.default_rng(1)
    omega = min(300.0, 0.5 * m.no_load_speed)
    load = m.design_load * (1 + 0.3 * rng.standard_normal((3, SAMPLES)))
    contact = np.zeros((3, SAMPLES), bool)
    contact[:, 1000:5000] = True
    contact[1, 2000:2050] = False  # a machine whose contact switches elsewhere
    x0 = drive.equilibrium(np.full(3, omega)) * (1 + 0.01 * rng.standard_normal((3, 5)))
    inputs = np.stack([np.full((3, SAMPLES), omega), load + m.coulomb_friction], axis=-1)
    out, final = drive._linear(inputs, contact, x0)
    ref, ref_final = OracleDrive(drive)._linear(inputs, contact, x0)
    # the oracle filters modes (eigen-decomposition), the kernel recurs on the states:
    # the same linear map, rounded differently
    assert np.all(_rel(out, ref) < 1e-9), _rel(out, ref)
    np.testing.assert_allclose(final, ref_final, rtol=1e-9, atol=1e-9 * np.abs(ref_final).max())


def test_limited_loop_equals_the_numpy_stepwise_loop_bit_for_bit():
    m = MOTORS["machining-centre"]
    drive = SpindleDrive.design(m, 5000.0)
    contact = np.zeros((2, SAMPLES), bool)
    contact[:, 500:] = True
    load = np.stack([np.full(SAMPLES, 0.5 * m.max_torque), np.full(SAMPLES, 3.0 * m.max_torque)])  # second stalls
    inputs = np.stack([np.full((2, SAMPLES), 400.0), load + m.coulomb_friction], axis=-1)
    x0 = drive.equilibrium(np.full(2, 100.0))  # a speed step too: the limits bite
    out, final, stalled = drive._stepwise(inputs, contact, x0)
    ref, ref_final, ref_stalled = OracleDrive(drive)._stepwise(inputs, contact, x0)
    np.testing.assert_array_equal(out, ref)
    np.testing.assert_array_equal(final, ref_final)
    assert stalled.tolist() == ref_stalled.tolist() == [False, True]
