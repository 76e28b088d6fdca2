"""The accepted range of every numeric input, one definition read by the loop-file and scenario validators,
the command line and the nodes' parameter descriptors, so that a file the validator accepts starts the
nodes, and a value a node refuses is refused before anything starts. :func:`setting` puts a field's
description and range on a core dataclass, where both its validation (:func:`check_fields`) and a node's
parameter declaration (dr_ugv_ros.params.Params.dataclass) read them. No ROS import."""
from __future__ import annotations

import dataclasses
import math
import sys
from typing import Any

__all__ = ['PERIOD_S', 'RATIO_N', 'DURATION_S', 'SEED', 'COEFFICIENT', 'KP', 'TI_S', 'TD_S', 'ND',
           'SERVO_GAIN', 'SERVO_TAU_S', 'SERVO_DELAY', 'PHYSICAL', 'LOSS_P', 'WHEEL_M', 'MAX_STEPS',
           'QFT_MAX_N',
           'POSITION_M', 'PATH_SIZE_M', 'MIN_SEGMENT_M', 'SIGNAL', 'FREQUENCY_RAD_S',
           'WHEEL_SPEED_RAD_S', 'TINY', 'finite_number', 'within', 'check', 'setting', 'check_fields',
           'blamed_field']

PERIOD_S = (1e-4, 10.0)          # the fast period T, s
RATIO_N = (1, 1000)              # N: the output is measured every N T
DURATION_S = (0.0, 1e7)          # a run's duration (limit), s; 0 excluded
SEED = (0, 2**31 - 1)            # seeds of the loss draws
COEFFICIENT = 1e9                # |c| (when not 0) of a transfer function's coefficients over its leading
                                 # denominator one: in [1/COEFFICIENT, COEFFICIENT]
KP = 1e6                         # |Kp| (when not 0) in [1/KP, KP]
TI_S = (1e-6, float('inf'))      # Ti, s (inf: no integral action)
TD_S = (0.0, 100.0)              # Td, s
ND = (0.0, float('inf'))         # the derivative filter Nd; 0 excluded (inf: the ideal derivative)
SERVO_GAIN = (0.0, 100.0)        # K, rad/s per V; 0 excluded
SERVO_TAU_S = (0.0, 100.0)       # tau, s; 0 excluded
SERVO_DELAY = (0, 100)           # a servo's transport delay, fast periods
# resistance (0 excluded), dead zone, back-EMF, sensor energy and power, pursuit settings (0 excluded)
PHYSICAL = (0.0, 1e3)
LOSS_P = (0.0, 0.999)            # loss and burst probabilities
WHEEL_M = (0.0, 10.0)            # wheel radius and separation, m; 0 excluded
MAX_STEPS = 1_000_000            # fast periods of one `dr-ugv simulate`
QFT_MAX_N = 50                   # N of the QFT gain scan (its lifted loops lose precision beyond)
POSITION_M = (-1e4, 1e4)         # a path point or origin in the odom frame, m (10 km around)
PATH_SIZE_M = (1e-3, 1e4)        # the width and height of a generated path, m (its half legs are segments)
MIN_SEGMENT_M = 1e-6             # a path segment shorter than this (m) is no segment
SIGNAL = (-1e6, 1e6)             # a reference or disturbance amplitude given on the command line
FREQUENCY_RAD_S = (0.0, 1e6)     # an angular frequency (of a disturbance, a reference), rad/s
WHEEL_SPEED_RAD_S = (-1e3, 1e3)  # a wheel speed, or a disturbance on one, rad/s (about 10^4 rpm)
# Below the smallest normal float a number is subnormal: no physical input is that small, and dividing by
# one overflows. Every range here is closed to them (but 0 itself).
TINY = sys.float_info.min


def finite_number_error(value: int) -> str:
    """Why an integer too large for a float is not a number here."""
    digits = int(abs(value).bit_length() * math.log10(2)) + 1
    return f'must be a finite number, got an integer of about {digits} digits'


def finite_number(value: object, allow_inf: bool = False) -> float:
    """``value`` as a float, or ValueError saying why it is not a finite number: not a number at all (a
    string, a bool), NaN, infinite (unless ``allow_inf``), an integer too large for a float, subnormal."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f'must be a number, got {value!r}')
    try:
        number = float(value)
    except OverflowError:
        raise ValueError(finite_number_error(value)) from None
    if math.isnan(number) or (math.isinf(number) and not allow_inf):
        raise ValueError(f'must be a finite number, got {value!r}')
    if 0 < abs(number) < TINY:
        raise ValueError(f'{value!r} is subnormal (below {TINY:.3g}): 0 or a physical value')
    return number


def within(value: float, bounds: tuple[float, float], low_open: bool = False) -> bool:
    """``value`` in [low, high] (``low_open``: (low, high]), and not subnormal (:data:`TINY`)."""
    low, high = bounds
    return (value > low if low_open else value >= low) and value <= high and not 0 < abs(value) < TINY


def check(name: str, value: object, bounds: tuple[float, float], unit: str = '',
          low_open: bool = False) -> None:
    """ValueError naming ``name`` unless ``value`` is a number within ``bounds`` (see :func:`within`) that a
    float holds (an integer of 400 digits is within (0, inf] and no float)."""
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            float(value)
        except OverflowError:
            raise ValueError(f'{name} {finite_number_error(value)}') from None
    if isinstance(value, bool) or not isinstance(value, int | float) or not within(value, bounds, low_open):
        low, high = bounds
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}]{' ' + unit if unit else ''}"
        raise ValueError(f'{name} must be in {interval}, got {value!r}')


def setting(default: Any, doc: str, bounds: tuple[float, float] | None = None, unit: str = '',
            low_open: bool = False, finite: bool = True, param: str = '',
            choices: tuple[str, ...] = (), runtime: bool = False) -> Any:
    """A dataclass field with its description, unit and accepted range or choices (its metadata); ``param``:
    the node parameter's name where it is not the field's; ``runtime``: the parameter may be set while the
    node runs."""
    return dataclasses.field(default=default, metadata={
        'doc': doc, 'bounds': bounds, 'unit': unit, 'low_open': low_open, 'finite': finite, 'param': param,
        'choices': choices, 'runtime': runtime})


# The robot's geometry, one definition for the simulator, the planner and the velocity front end. The
# defaults are assumptions (the paper gives none): a 70 mm wheel on the Pololu 37D shaft, the 0.15 m track
# of the small 3D-printed housing.
def wheel_radius_setting() -> Any:
    """The wheel radius r (m) as a dataclass field."""
    return setting(0.035, 'wheel radius r', WHEEL_M, 'm', low_open=True)


def wheel_separation_setting() -> Any:
    """The wheel separation b (m, between the wheel contact points) as a dataclass field."""
    return setting(0.15, 'wheel separation b', WHEEL_M, 'm', low_open=True)


def check_fields(obj: Any) -> None:
    """:func:`check` every field of the dataclass ``obj`` that has a range (:func:`setting`)."""
    for f in dataclasses.fields(obj):
        bounds = f.metadata.get('bounds')
        if bounds is not None:
            check(f.name, getattr(obj, f.name), bounds, f.metadata['unit'], f.metadata['low_open'])


def blamed_field(err: ValueError, cls: type) -> dataclasses.Field | None:
    """The field of the dataclass ``cls`` that its refusal ``err`` names (its message starts with the name,
    as :func:`check`'s do; the longest such name: p_loss, not p), or None."""
    text = str(err)
    blamed = [f for f in dataclasses.fields(cls) if text.startswith(f.name)]
    return max(blamed, key=lambda f: len(f.name)) if blamed else None
