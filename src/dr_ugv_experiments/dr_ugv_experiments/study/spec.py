"""A study file: a base scenario and the axes of the study, drawn on a grid or at random, into points.

```yaml
name: paper_claim
scenario: package://dr_ugv_bringup/scenarios/h_path.yaml   # the base (its compare grid is not used)
sampling: random            # grid: every combination of the axes' lists; random: `samples` draws
samples: 120
seed: 1                     # of the draws
strategies: [ic, mbdr]      # each point runs each, on the same draw
reference: fast             # and this one at N = 1 (the single-rate loop), the yardstick
axes:                       # random: [low, high] is a range (log-uniform for ratios), a list of more
  gain_ratio: [0.5, 2.0]    #   values (or of integers for N) is a choice; grid: every value listed
  tau_ratio: [0.5, 2.0]     # model gain and time constant over the real servo's (eq. 12)
  N: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
  loss: [0.0, 0.5]          # probability that a scheduled sample is lost
  burst_stay: [0.0]         # > 0: losses come in bursts (probability of staying lost)
  disturbance: [0.0, 2.0]   # amplitude of d(t) = A sin(omega t), rad/s
  disturbance_omega: [0.2]  # rad/s
  saturation: [true, false] # false: the servo's battery saturation lifted (the linear regime)
  lag_ratio: [0.0, 0.5]     # unmodelled: an extra pole of the real servo, its time constant over tau's
  delay: [0, 1, 2, 3]       # unmodelled: the real servo's transport delay, fast periods
  seed: [0]                 # of the sensor's losses
```
An axis left out keeps the base scenario's value.

``sampling: factorial`` tests conditions instead: ``factors`` names some of :data:`FACTORS` (sample losses,
a disturbance, model error, unmodelled dynamics), each on or off in every combination (2^k cells,
``samples`` draws each). Where a factor is on its axes are drawn from their ranges in ``axes``, where it is
off they take the nominal value (no loss, no disturbance, the model equal to the real servo, no extra pole
or delay); the other axes are drawn as for ``random``.
Each draw carries its ``cell`` (the factors on, joined by ``+``; ``nominal`` for none) and its ``regime``:
``saturated`` where the battery's saturation is kept and the disturbance is more than the wheels can
reject at full voltage while they follow the path (the servo's gain times the saturation, less the path's
wheel speed), ``linear`` otherwise. No ROS import.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np

from dr_ugv_base.errors import InputError
from dr_ugv_base.limits import LOSS_P, QFT_MAX_N, SEED, SERVO_DELAY, within
from dr_ugv_base.share import resolve
from dr_ugv_base.yamlio import read_named
from dr_ugv_control.strategies import STRATEGIES
from dr_ugv_experiments.scenario import PLAIN_NAME, Scenario, ScenarioError, load_scenario, plain_name

__all__ = ['StudyError', 'Point', 'Study', 'load_study', 'parse_study', 'AXES', 'FACTORS', 'NOMINAL',
           'LIFTED_SATURATION_V', 'rejectable_disturbance']

# axis -> (kind, accepted range): ratio (log-uniform at random), real (uniform), int (choice), bool
AXES = {'gain_ratio': ('ratio', (0.05, 20.0)), 'tau_ratio': ('ratio', (0.05, 20.0)),
        'N': ('int', (1, QFT_MAX_N)), 'loss': ('real', LOSS_P), 'burst_stay': ('real', LOSS_P),
        'disturbance': ('real', (0.0, 100.0)), 'disturbance_omega': ('real', (0.0, 100.0)),
        'saturation': ('bool', None), 'lag_ratio': ('real', (0.0, 0.5)), 'delay': ('int', SERVO_DELAY),
        'seed': ('int', SEED)}
KEYS = {'name', 'scenario', 'sampling', 'samples', 'seed', 'strategies', 'reference', 'axes', 'factors'}
# factor -> its axes and their nominal values (the factor off)
FACTORS = {'losses': {'loss': 0.0, 'burst_stay': 0.0}, 'disturbance': {'disturbance': 0.0},
           'model_error': {'gain_ratio': 1.0, 'tau_ratio': 1.0}, 'unmodelled': {'lag_ratio': 0.0, 'delay': 0}}
NOMINAL = 'nominal'
# "Lifted" saturation: far above any command the loops give on the H path.
LIFTED_SATURATION_V = 1000.0


class StudyError(InputError):
    """A study file that cannot be run: its source, the key, the message."""


@dataclasses.dataclass(frozen=True)
class Point:
    """One point of the study: the axes' values and the strategy run there; ``question``: a point of the
    report's two questions (not of the draws)."""

    index: int                   # the draw (shared by the strategies run on it)
    strategy: str
    values: dict[str, Any]
    question: str = ''

    @property
    def label(self) -> str:
        return f'{self.question or "p"}{self.index:05d}_{self.strategy}'


@dataclasses.dataclass(frozen=True)
class Study:
    name: str
    base: Scenario
    points: tuple[Point, ...]
    strategies: tuple[str, ...]
    reference: str | None
    source: str

    def scenario(self, point: Point) -> Scenario:
        """The base scenario with the point's values (the reference strategy at N = 1)."""
        return scenario_at(self.base, point)


def scenario_at(base: Scenario, point: Point) -> Scenario:
    v, data = point.values, base.data
    real = base.servos['left']
    changes: dict[str, Any] = {'strategy': point.strategy, 'N': int(v['N'])}
    changes['model'] = {'num': [float(v['gain_ratio']) * real.gain],
                        'den': [float(v['tau_ratio']) * real.tau, 1.0]}
    sensor = dict(data.get('sensor', {}))
    if v['burst_stay'] > 0:
        sensor.update(kind='bursts', p_loss=float(v['loss']), burst_stay=float(v['burst_stay']))
    elif v['loss'] > 0:
        sensor.update(kind='random', p_loss=float(v['loss']), burst_stay=0.0)
    changes['sensor'] = sensor
    changes['disturbance'] = {**data.get('disturbance', {}), 'amplitude': float(v['disturbance']),
                              'omega': float(v['disturbance_omega'])}
    if not v['saturation']:
        changes['actuator'] = {**data.get('actuator', {}), 'saturation': LIFTED_SATURATION_V}
    if v['lag_ratio'] or v['delay']:        # what the model lacks, in both real servos (else the base's)
        servo = data.get('servo', {})
        changes['servo'] = {w: {**servo.get(w, {}), 'lag': float(v['lag_ratio']) * base.servos[w].tau,
                                'delay': int(v['delay'])} for w in base.servos}
    changes['seed'] = int(v['seed'])
    changes['name'] = f'{base.name}_{point.label}'
    changes.pop('compare', None)
    return base.with_overrides(**changes)


def load_study(name: str | Path) -> Study:
    """The study file ``name``: a path, or ``package://<pkg>/<file>`` (an installed one)."""
    data, path = read_named(name, StudyError, 'study')
    return parse_study(data, str(path), base=path.parent)


def parse_study(data: Any, source: str = '<study>', base: Path = Path('.')) -> Study:
    def fail(key: str, msg: str) -> StudyError:
        return StudyError(source, key, msg)

    if not isinstance(data, dict):
        raise fail('', 'the study must be a mapping of keys')
    unknown = sorted(set(map(str, data)) - KEYS)
    if unknown:
        raise fail(unknown[0], f'unknown key (expected {", ".join(sorted(KEYS))})')
    try:
        scenario = load_scenario(str(resolve(str(data.get('scenario', '')), base))) if data.get('scenario') \
            else None
    except (ScenarioError, ValueError) as exc:
        raise fail('scenario', str(exc)) from None
    if scenario is None:
        raise fail('scenario', 'missing (the base scenario file)')
    strategies = data.get('strategies', ['ic', 'mbdr'])
    reference = data.get('reference', 'fast')
    for key, names in (('strategies', strategies), ('reference', [reference] if reference else [])):
        if not isinstance(names, list) or not names and key == 'strategies' \
                or any(s not in STRATEGIES for s in names):
            raise fail(key, f'must name strategies of {", ".join(STRATEGIES)}, got {names!r}')
    axes = data.get('axes', {})
    if not isinstance(axes, dict) or set(map(str, axes)) - set(AXES):
        bad = sorted(set(map(str, axes)) - set(AXES)) if isinstance(axes, dict) else ['']
        raise fail(f'axes.{bad[0]}' if bad[0] else 'axes', f'unknown axis (expected {", ".join(AXES)})')
    for axis, values in axes.items():
        _check_axis(axis, values, fail)
    sampling = data.get('sampling', 'grid')
    if sampling not in ('grid', 'random', 'factorial'):
        raise fail('sampling', f"must be grid, random or factorial, got {sampling!r}")
    factors = data.get('factors', [])
    if sampling == 'factorial' and (not isinstance(factors, list) or not factors or any(
            not isinstance(f, str) or f not in FACTORS for f in factors) or len(set(factors)) < len(factors)):
        raise fail('factors', f'must name some of {", ".join(FACTORS)} (each once), got {factors!r}')
    if sampling != 'factorial' and 'factors' in data:
        raise fail('factors', 'is for sampling: factorial')
    samples, seed = data.get('samples', 100), data.get('seed', 0)
    for key, value, low in (('samples', samples, 1), ('seed', seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise fail(key, f'must be an integer >= {low}, got {value!r}')
    draws = _grid(axes, scenario) if sampling == 'grid' else _random(axes, scenario, samples, seed) \
        if sampling == 'random' else _factorial(axes, factors, scenario, samples, seed)
    points = []
    for i, values in enumerate(draws):
        points += [Point(i, s, values) for s in strategies]
        if reference:
            points.append(Point(i, reference, {**values, 'N': 1}))
    name = data.get('name', Path(source).stem)
    if not plain_name(name):
        raise fail('name', f'must be a plain name ({PLAIN_NAME}: it names the output folder), got {name!r}')
    return Study(name, scenario, tuple(points + _questions(scenario)), tuple(strategies), reference,
                 source)


def _questions(scenario: Scenario) -> list[Point]:
    """The points of the report's two questions, on the base scenario's model:
    q1, the paper's d(t) = 2 sin(0.2 t) with the servo's saturation lifted and kept, at N = 3;
    q2, no disturbance and no losses at N = 1 and N = 3 (the paper's "27 % less power")."""
    base = {**_defaults(scenario), 'loss': 0.0, 'burst_stay': 0.0}
    points = []
    for i, saturation in enumerate((False, True)):
        values = {**base, 'N': 3, 'disturbance': 2.0, 'disturbance_omega': 0.2, 'saturation': saturation}
        points += [Point(i, s, values, 'q1') for s in ('ic', 'mbdr')]
        points.append(Point(i, 'fast', {**values, 'N': 1}, 'q1'))
    for i, N in enumerate((1, 3)):
        values = {**base, 'N': N, 'disturbance': 0.0, 'saturation': True}
        points += [Point(i, s, values, 'q2') for s in ('ic', 'mbdr', 'fast')]
    return points


def _defaults(scenario: Scenario) -> dict[str, Any]:
    real, model = scenario.servos['left'], scenario.loops['left'].model
    num, den = np.atleast_1d(model.num[0][0]), np.atleast_1d(model.den[0][0])   # K / (tau s + 1)
    gain = float(num[-1] / den[-1])
    tau = float(den[0] / den[-1]) if len(den) > 1 else 0.0
    return {'gain_ratio': gain / real.gain, 'tau_ratio': tau / real.tau, 'N': scenario.N,
            'loss': scenario.sensor.p_loss, 'burst_stay': scenario.sensor.burst_stay,
            'disturbance': scenario.disturbance.amplitude, 'disturbance_omega': scenario.disturbance.omega,
            'saturation': True, 'lag_ratio': real.lag / real.tau, 'delay': real.delay, 'seed': scenario.seed}


def _check_axis(axis: str, values: Any, fail) -> None:
    kind, bounds = AXES[axis]
    if not isinstance(values, list) or not values:
        raise fail(f'axes.{axis}', f'must be a non-empty list, got {values!r}')
    for v in values:
        ok = isinstance(v, bool) if kind == 'bool' else \
            (not isinstance(v, bool) and isinstance(v, int if kind == 'int' else int | float)
             and math.isfinite(v) and within(v, bounds))
        if not ok:
            what = 'true or false' if kind == 'bool' else f'{"integers" if kind == "int" else "numbers"} ' \
                                                          f'in [{bounds[0]:g}, {bounds[1]:g}]'
            raise fail(f'axes.{axis}', f'values must be {what}, got {v!r}')


def _grid(axes: dict, scenario: Scenario) -> list[dict[str, Any]]:
    defaults = _defaults(scenario)
    names = list(axes)
    return [{**defaults, **dict(zip(names, combo, strict=True))}
            for combo in itertools.product(*(axes[n] for n in names))]


def rejectable_disturbance(scenario: Scenario) -> float:
    """The largest output disturbance (rad/s) the wheels can still reject while following the path at
    full battery voltage: the servo's gain times the saturation, less the path's wheel speed."""
    servo = scenario.servos['left']
    wheel_speed = scenario.pursuit.desired_linear_vel / scenario.geometry.wheel_radius
    return servo.gain * servo.saturation - wheel_speed


def _factorial(axes: dict, factors: list[str], scenario: Scenario, samples: int, seed: int) \
        -> list[dict[str, Any]]:
    """``samples`` draws in each combination of the factors on and off (the first factor varies slowest)."""
    rng = np.random.default_rng(seed)
    reach = rejectable_disturbance(scenario)
    out = []
    for on in itertools.product((False, True), repeat=len(factors)):
        for values in _random(axes, scenario, samples, rng):
            for factor, is_on in zip(factors, on, strict=True):
                if not is_on:
                    values.update(FACTORS[factor])
            values['cell'] = '+'.join(f for f, is_on in zip(factors, on, strict=True) if is_on) or NOMINAL
            values['regime'] = 'saturated' if values['saturation'] and values['disturbance'] > reach \
                else 'linear'
            out.append(values)
    return out


def _random(axes: dict, scenario: Scenario, samples: int, seed: int | np.random.Generator) \
        -> list[dict[str, Any]]:
    """``samples`` draws: a two-value real or ratio axis is a range, any other list a choice."""
    rng = np.random.default_rng(seed)
    defaults = _defaults(scenario)
    out = []
    for _ in range(samples):
        values = dict(defaults)
        for axis, choices in axes.items():
            kind = AXES[axis][0]
            if kind in ('ratio', 'real') and len(choices) == 2:
                low, high = sorted(float(c) for c in choices)
                values[axis] = float(math.exp(rng.uniform(math.log(low), math.log(high)))) \
                    if kind == 'ratio' else float(rng.uniform(low, high))
            else:
                values[axis] = choices[int(rng.integers(len(choices)))]
        out.append(values)
    return out
