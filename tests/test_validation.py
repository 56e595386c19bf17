"""Strict input checks across the public API (issue 10): numbers refuse strings, bytes, bools,
None, NaN and inf; flags refuse anything but bools; sizes are bounded before allocation.
Every refusal is a ValueError whose message starts with the field's name."""

import re

import numpy as np
import pytest

from cnc_gym._util import validation as v
from cnc_gym.machine import kinematics, spindle
from cnc_gym.process import materials, trajectory
from cnc_gym import metrics
from cnc_gym.shop import programs
from cnc_gym.machine.kinematics import DHChain, DHLink, clik, tool_chain, translation, workpiece_chain
from cnc_gym.process.materials import Tool, cast_iron, linearise_kienzle, steel
from cnc_gym.process.contact import EndMill
from cnc_gym.machine.spindle import CurrentController, SpeedController, SpindleDrive, SpindleMotor, get_motor
from cnc_gym.process.trajectory import CircularPath, LinearPath, Toolpath, Trajectory, TrapezoidalProfile

#: Values no numeric field may take.
BAD_NUMBERS = ["1", b"1", True, np.True_, None, float("nan"), float("inf")]
BAD_IDS = ["str", "bytes", "bool", "np.bool_", "None", "nan", "inf"]


def _field(name: str):
    """pytest.raises(match=...) for a message that starts with ``name``."""
    return rf"^{re.escape(name)}\b"


def _toolpath():
    return Toolpath(start=(0.0, 0.0), accel=2.0).line_to((0.01, 0.0), feed=0.01)


def _motor_kwargs(**override):
    kwargs = dict(name="m", inertia=0.025, torque_constant=1.2, resistance=0.4, inductance=6e-3,
                  viscous_friction=1e-3, coulomb_friction=0.3, max_voltage=600.0, max_current=40.0)
    kwargs.update(override)
    return kwargs


def _rul_series():
    t = np.linspace(0.0, 9.0, 10)
    return t, 10.0 - t


def _clik_args():
    chain = tool_chain(0.1)
    x_d = np.zeros((5, 2))
    return chain, x_d, np.zeros_like(x_d), np.zeros(2), 1e-3


#: (field named in the message, call taking the bad value)
NUMERIC_FIELDS = {
    # _validation
    "field_x": lambda x: v.finite_scalar("field_x", x),
    "field_n": lambda x: v.positive_int("field_n", x),
    "field_i": lambda x: v.integer("field_i", x),
    "field_size": lambda x: v.bounded_size("field_size", x, 100),
    # trajectory
    "length": lambda x: TrapezoidalProfile(x, 1.0, 1.5),
    "duration": lambda x: TrapezoidalProfile(1.0, x, 1.5),
    "cruise_speed": lambda x: TrapezoidalProfile(1.0, 1.0, x),
    "accel": lambda x: TrapezoidalProfile.from_accel(1.0, 1.0, x),
    "sweep": lambda x: CircularPath(1.0, (0.0, 0.0), (1.0, 0.0), x),
    "rapid_speed": lambda x: Toolpath(start=(0.0, 0.0), rapid_speed=x),
    "feed": lambda x: Toolpath(start=(0.0, 0.0)).line_to((0.01, 0.0), feed=x),
    "rate": lambda x: _toolpath().sample(x),
    # kinematics
    "theta": lambda x: DHLink(a=0.0, alpha=0.0, d=0.0, theta=x, joint="revolute"),
    "d_bar": lambda x: tool_chain(x),
    "a1_bar": lambda x: workpiece_chain(0.1, x, 0.1),
    "z": lambda x: translation(0.0, 0.0, x),
    "dt": lambda x: clik(*_clik_args()[:4], x, 10.0),
    "rank_tol": lambda x: clik(*_clik_args(), 10.0, rank_tol=x),
    # materials
    "tensile_strength": lambda x: steel(x),
    "brinell_hardness": lambda x: cast_iron(x),
    "kc11": lambda x: linearise_kienzle(x, 0.2),
    "mc": lambda x: linearise_kienzle(1.5e9, x),
    "rake_angle": lambda x: Tool("t", EndMill(0.01, 2, 0.02), rake_angle=x),
    "vb_limit": lambda x: Tool("t", EndMill(0.01, 2, 0.02), rake_angle=0.1, vb_limit=x),
    # programs
    "feed_per_tooth": lambda x: programs.feed_rate(x, 4, 200.0),
    "flutes": lambda x: programs.feed_rate(1e-4, x, 200.0),
    "spindle_speed": lambda x: programs.feed_rate(1e-4, 4, x),
    "depth": lambda x: programs.slot_program(0.1, 0.06, 0.02, x, 0.02, 0.01, 200.0),
    "slots": lambda x: programs.slot_program(0.1, 0.06, 0.02, 1e-3, 0.02, 0.01, 200.0, slots=x),
    "passes": lambda x: programs.side_program(0.1, 0.06, 0.02, 1e-3, 1e-3, 0.02, 0.01, 200.0, passes=x),
    "resolution": lambda x: programs.block(0.1, 0.06, 0.02, x),
    # metrics
    "eol": lambda x: metrics.prognostic_horizon(*_rul_series(), x),
    "alpha": lambda x: metrics.alpha_lambda_accuracy(*_rul_series(), 10.0, alpha=x),
    "lambda_start": lambda x: metrics.alpha_lambda_accuracy(*_rul_series(), 10.0, lambda_start=x),
    "lam": lambda x: metrics.relative_accuracy(*_rul_series(), 10.0, lam=x),
    # spindle
    "inertia": lambda x: SpindleMotor(**_motor_kwargs(inertia=x)),
    "design_load": lambda x: SpindleMotor(**_motor_kwargs(design_load=x)),
    "kp": lambda x: SpeedController(kp=x, ki=1.0),
    "ki": lambda x: CurrentController(kp=1.0, ki=x),
    "bandwidth": lambda x: CurrentController.pole_zero_cancellation(get_motor("machining-centre"), x),
    "zeta": lambda x: SpeedController.pole_placement(0.025, 0.0, 1000.0, x),
    "sample_rate": lambda x: SpindleDrive.design(get_motor("machining-centre"), x),
    "contact_damping": lambda x: SpindleDrive.design(get_motor("machining-centre"), 5000.0, x),
    "y1": lambda x: spindle.step_metrics([0.0, 1.0], [0.0, 1.0], 0.0, x),
}


#: Fields whose default is None ("as many as fit").
OPTIONAL_FIELDS = {"slots"}


@pytest.mark.parametrize("bad", BAD_NUMBERS, ids=BAD_IDS)
@pytest.mark.parametrize("field", sorted(NUMERIC_FIELDS))
def test_numeric_fields_refuse_non_numbers(field, bad):
    if bad is None and field in OPTIONAL_FIELDS:
        NUMERIC_FIELDS[field](bad)  # None is the documented default
        return
    with pytest.raises(ValueError, match=_field(field)):
        NUMERIC_FIELDS[field](bad)


@pytest.mark.parametrize("bad", ["1", b"1", True, np.True_, None], ids=BAD_IDS[:5])
def test_message_names_the_value(bad):
    with pytest.raises(ValueError) as info:
        TrapezoidalProfile(bad, 1.0, 1.5)
    assert str(info.value).startswith("length")
    assert repr(bad) in str(info.value)


def test_issue_example_string_length():
    with pytest.raises(ValueError, match=r"^length must be a real number, got '1'"):
        TrapezoidalProfile("1", 1.0, 1.5)


@pytest.mark.parametrize("bad", [[1.0], np.array([1.0]), 1 + 0j, np.complex128(1.0), "nan", object()])
def test_scalars_refuse_arrays_complex_and_objects(bad):
    with pytest.raises(ValueError, match=_field("field")):
        v.finite_scalar("field", bad)


# ---------------------------------------------------------------------------- valid input still passes

def test_numpy_scalars_pass():
    assert v.finite_scalar("x", np.float64(1.5)) == 1.5
    assert v.finite_scalar("x", np.float32(0.5)) == 0.5
    assert v.finite_scalar("x", np.int64(3), positive=True) == 3.0
    assert v.finite_scalar("x", np.array(2.0)) == 2.0
    assert v.positive_int("n", np.int64(3)) == 3
    assert v.positive_int("n", np.uint8(3)) == 3
    assert v.positive_int("n", np.float64(3.0)) == 3
    assert v.positive_int("n", 3.0) == 3
    assert v.bounded_size("n", np.int32(100), 100) == 100
    prof = TrapezoidalProfile(np.float64(1.0), np.float32(1.0), np.float64(1.5))
    assert prof.length == 1.0 and isinstance(prof.duration, float)
    assert programs.feed_rate(np.float64(1e-4), np.int64(4), np.float32(200.0)) == pytest.approx(1e-4 * 4 * 200 / (2 * np.pi))
    assert _toolpath().sample(np.float64(1000.0)).t.size > 1
    drive = SpindleDrive.design(get_motor("machining-centre"), np.int64(5000))
    assert drive.sample_time == pytest.approx(2e-4)
    link = DHLink(a=np.float64(0.1), alpha=np.float32(0.0), d=np.int64(0), theta=0, joint="revolute")
    assert link.a == pytest.approx(0.1)
    assert metrics.relative_accuracy(*_rul_series(), np.float64(10.0), lam=np.float64(0.5)) == pytest.approx(1.0)


@pytest.mark.parametrize("bad", [2.5, 0, -1, float("nan")])
def test_positive_int_still_refuses_non_positive_integers(bad):
    with pytest.raises(ValueError, match=_field("n")):
        v.positive_int("n", bad)


# ---------------------------------------------------------------------------- flags

@pytest.mark.parametrize("good", [True, False, np.True_, np.False_, np.array(True)])
def test_flag_accepts_bools(good):
    assert v.flag("on", good) is bool(good)


@pytest.mark.parametrize("bad", [1, 0, 1.0, "True", "False", b"1", None, np.array([True]), np.int64(1)])
def test_flag_refuses_non_bools(bad):
    with pytest.raises(ValueError, match=_field("on")):
        v.flag("on", bad)


@pytest.mark.parametrize("bad", [np.ones((1, 10)), np.full((1, 10), "yes"), np.ones((1, 10), dtype=int), "yes"])
def test_contact_flags_refuse_non_bool_arrays(bad):
    drive = SpindleDrive.design(get_motor("machining-centre"), 5000.0)
    with pytest.raises(ValueError, match=_field("contact")):
        drive.simulate(np.full((1, 10), 200.0), np.zeros((1, 10)), bad)


# ---------------------------------------------------------------------------- sizes

def test_sample_count_bounded_before_allocation():
    tp = _toolpath()
    with pytest.raises(ValueError, match=r"^samples=.*exceeds the maximum.*rate=1e\+20 Hz over duration="):
        tp.sample(1e20)
    with pytest.raises(ValueError, match=r"^samples=.*exceeds the maximum"):
        tp.sample(1e300)  # duration * rate overflows to inf


def test_bounded_size():
    assert v.bounded_size("cells", 10.0, 10) == 10
    for bad in (11, 1e300, float("inf"), 10**400):
        with pytest.raises(ValueError, match=r"^cells=.*exceeds the maximum of 10"):
            v.bounded_size("cells", bad, 10)
    for bad in (0, 2.5, float("nan"), "3"):
        with pytest.raises(ValueError, match=_field("cells")):
            v.bounded_size("cells", bad, 10)


def test_grid_cells_bounded_before_allocation():
    with pytest.raises(ValueError, match=r"^grid cells=.*exceeds the maximum.*resolution=1e-09"):
        programs.block(1.0, 1.0, 0.1, 1e-9)
    with pytest.raises(ValueError, match=r"^grid cells=.*exceeds the maximum"):
        programs.thesis_stock(1e-9)


def test_program_sizes_bounded():
    with pytest.raises(ValueError, match=r"^slots=.*exceeds the maximum"):
        programs.slot_program(0.1, 1e6, 0.02, 1e-3, 0.02, 0.01, 200.0)
    with pytest.raises(ValueError, match=r"^samples=.*exceeds the maximum"):
        linearise_kienzle(1.5e9, 0.2, samples=1e12)


# ---------------------------------------------------------------------------- arrays

STRING_ARRAY = ["0.0", "1.0"]
OBJECT_ARRAY = np.array([0.0, None], dtype=object)

ARRAY_FIELDS = {
    "p_start": lambda a: LinearPath(a, (1.0, 1.0)),
    "axis_point": lambda a: CircularPath(1.0, a, (1.0, 0.0)),
    "start": lambda a: Toolpath(start=a),
    "t": lambda a: TrapezoidalProfile(1.0, 1.0, 1.5).s(a),
    "s": lambda a: LinearPath((0.0, 0.0), (1.0, 0.0)).point(a),
    "q": lambda a: tool_chain(0.1).fkine(a),
    "base": lambda a: DHChain((DHLink(0.0, 0.0, 0.0, 0.0, "revolute"),), base=np.tile(np.asarray(a)[:1], (4, 4))),
    "points": lambda a: kinematics.transform_points(np.eye(4), np.tile(np.asarray(a)[:1], (1, 3))),
    "x_d": lambda a: clik(tool_chain(0.1), np.array([a]), np.zeros((1, 2)), np.zeros(2), 1e-3, 10.0),
    "K": lambda a: clik(*_clik_args(), np.asarray(a)),
    "vb_est": lambda a: metrics.vb_rmse_um(a, [0.0, 0.0]),
    "soh_at_replacement": lambda a: metrics.unused_life(a, [0.0, 0.0]),
    "omega_ref": lambda a: SpindleDrive.design(get_motor("machining-centre"), 5000.0).simulate(
        np.array([a]), np.zeros((1, 2)), np.zeros((1, 2), bool)),
    "h_range": lambda a: linearise_kienzle(1.5e9, 0.2, h_range=a),
}


@pytest.mark.parametrize("bad", [STRING_ARRAY, OBJECT_ARRAY, np.array([True, False]), [b"0", b"1"]],
                         ids=["strings", "objects", "bools", "bytes"])
@pytest.mark.parametrize("field", sorted(ARRAY_FIELDS))
def test_array_fields_refuse_non_numeric_arrays(field, bad):
    with pytest.raises(ValueError, match=_field(field)):
        ARRAY_FIELDS[field](bad)


def test_ragged_array_named():
    with pytest.raises(ValueError, match=_field("q")):
        tool_chain(0.1).fkine([[0.0, 0.0], [0.0]])


def test_circle_axis_refuses_bool():
    with pytest.raises(ValueError, match=_field("axis")):
        CircularPath(True, (0.0, 0.0), (1.0, 0.0))


# ---------------------------------------------------------------------------- other typed fields

def test_kinds_names_and_types():
    path = LinearPath((0.0, 0.0), (0.01, 0.0))
    with pytest.raises(ValueError, match=_field("kind")):
        Toolpath(start=(0.0, 0.0)).append(path, 0.01, kind=1)
    with pytest.raises(ValueError, match=_field("path")):
        Trajectory("line", TrapezoidalProfile(1.0, 1.0, 1.5))
    with pytest.raises(ValueError, match=_field("profile")):
        Trajectory(path, 1.0)
    with pytest.raises(ValueError, match=_field("joint")):
        DHLink(0.0, 0.0, 0.0, 0.0, joint=["revolute"])
    with pytest.raises(ValueError, match=re.escape("task_axes[0]")):
        clik(*_clik_args(), 10.0, task_axes=("0", "2"))
    with pytest.raises(ValueError, match=re.escape("task_axes[1]")):
        clik(*_clik_args(), 10.0, task_axes=(0, True))
    with pytest.raises(ValueError, match=_field("name")):
        SpindleMotor(**_motor_kwargs(name=3))
    with pytest.raises(ValueError, match=_field("family")):
        materials.Material("x", ["steel"], 1.5e9, 0.2, 1e8, 1e8, 0.5, 0.5, tensile_strength=5e8)
    with pytest.raises(ValueError, match=_field("geometry")):
        Tool("t", "end mill", rake_angle=0.1)
    with pytest.raises(ValueError, match=_field("current_substeps")):
        SpindleDrive(get_motor("machining-centre"), 2e-4, (SpeedController(1.0, 1.0),) * 2,
                     CurrentController(1.0, 1.0), current_substeps="4")
    with pytest.raises(ValueError, match=_field("controllers")):
        SpindleDrive(get_motor("machining-centre"), 2e-4, (SpeedController(1.0, 1.0),),
                     CurrentController(1.0, 1.0))
    with pytest.raises(ValueError, match=_field("motor")):
        SpindleDrive.design("machining-centre", 5000.0)


@pytest.mark.parametrize("field, value", [("depth", "3"), ("spindle_speed", True), ("pass_budget", 2.5),
                                          ("resolution", float("nan"))])
def test_scenario_fields_are_strict(field, value):
    from dataclasses import replace

    from cnc_gym.shop.scenarios import get_scenario

    with pytest.raises(ValueError, match=field):
        replace(get_scenario("steel-slot"), **{field: value})


@pytest.mark.parametrize("kwargs, field", [({"noise_std": ("0.1", 0.0, 0.0)}, "noise_std"),
                                           ({"outlier_rate": 1.5}, "outlier_rate"),
                                           ({"channels": ("torque", "torque", "speed")}, "distinct"),
                                           ({"gain": (1.0, 0.0, 1.0)}, "gain")])
def test_sensor_model_is_strict(kwargs, field):
    from cnc_gym.machine.sensors import SensorModel

    with pytest.raises(ValueError, match=field):
        SensorModel(**kwargs)
