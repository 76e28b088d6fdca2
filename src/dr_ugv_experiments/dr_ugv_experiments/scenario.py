"""Scenario files: one H-path run (or a grid of them) in YAML, validated into a :class:`Scenario`.

A scenario names the path, the strategy and N, the real wheel servos, the model and controller the
wheel controllers are designed with, the output disturbance, the actuator non-linearities, the
sensor loss pattern and energy model, the pure-pursuit settings, the duration limit and the seed.
``compare`` names the grid that ``dr-ugv scenario compare`` runs: strategies × N × cases, each case a
set of overrides of the top-level keys. Every error is one line naming the file and the key.
"""
from __future__ import annotations

import copy
import dataclasses
import itertools
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from dr_ugv_base.errors import InputError
from dr_ugv_base.limits import COEFFICIENT, DURATION_S, SEED, blamed_field, within
from dr_ugv_base.share import resolve
from dr_ugv_base.yamlio import read_named
from dr_ugv_control.loopfile import LoopFileError, LoopSpec, parse_loop
from dr_ugv_control.strategies import STRATEGIES
from dr_ugv_control.synthesis import SynthesisError, design, zoh_delayed
from dr_ugv_pursuit.path import PathFileError, Polyline, load_path
from dr_ugv_pursuit.pursuit import PursuitParams
from dr_ugv_ros.interfaces import WHEELS
from dr_ugv_sim.diff_drive import OutputDisturbance
from dr_ugv_sim.gate import GateParams
from dr_ugv_sim.kinematics import DiffDriveGeometry, Pose2D
from dr_ugv_sim.servo import ServoParams

__all__ = ['ScenarioError', 'Scenario', 'load_scenario', 'parse_scenario', 'grid', 'servo_plant']

KEYS = {'name', 'T', 'N', 'strategy', 'path', 'duration_limit', 'seed', 'robot', 'servo', 'actuator',
        'model', 'controller', 'mbdr', 'disturbance', 'sensor', 'pursuit', 'compare'}


class ScenarioError(InputError):
    """A scenario that cannot be run: its source, the key, the message."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``data`` is the normalized YAML mapping (stored in each bag)."""

    name: str
    T: float
    N: int
    strategy: str
    path: Polyline
    path_file: Path
    duration_limit: float
    seed: int
    geometry: DiffDriveGeometry
    servos: dict[str, ServoParams]
    disturbance: OutputDisturbance
    sensor: GateParams
    pursuit: PursuitParams
    loops: dict[str, LoopSpec]
    data: dict
    source: str

    @property
    def initial_pose(self) -> Pose2D:
        """The robot starts on the first vertex of the path, heading along its first segment."""
        x, y = self.path.points[0]
        return Pose2D(float(x), float(y), self.path.heading(0))

    def with_overrides(self, **changes: Any) -> Scenario:
        """The same scenario with some top-level keys replaced (validated again)."""
        return parse_scenario({**self.data, **changes}, self.source, base=Path(self.source).parent)

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.data, sort_keys=False)


def load_scenario(name: str | Path) -> Scenario:
    """The scenario file ``name``: a path, or ``package://<pkg>/<file>`` (an installed one)."""
    data, path = read_named(name, ScenarioError, 'scenario')
    return parse_scenario(data, str(path), base=path.parent)


def parse_scenario(data: Any, source: str = '<scenario>', base: Path = Path('.')) -> Scenario:
    """Validate a scenario mapping; relative paths are resolved against ``base``."""
    def fail(key: str, msg: str) -> ScenarioError:
        return ScenarioError(source, key, msg)

    if not isinstance(data, dict):
        raise ScenarioError(source, '', 'the scenario must be a mapping of keys')
    data = copy.deepcopy(data)
    unknown = sorted(set(map(str, data)) - KEYS)
    if unknown:
        raise fail(unknown[0], f'unknown key (expected {", ".join(sorted(KEYS))})')
    for key in ('name', 'T', 'N', 'strategy', 'path', 'duration_limit', 'controller'):
        if key not in data:
            raise fail(key, 'missing')
    if not plain_name(data['name']):
        raise fail('name', f'must be a plain name ({PLAIN_NAME}: it names bag folders), got {data["name"]!r}')
    if data['strategy'] not in STRATEGIES:
        raise fail('strategy', f'must be one of {", ".join(STRATEGIES)}, got {data["strategy"]!r}')
    try:
        path_file = resolve(str(data['path']), base).resolve()
        path = load_path(path_file)
    except (PathFileError, ValueError) as exc:
        raise fail('path', str(exc)) from None
    duration = data['duration_limit']
    if isinstance(duration, bool) or not isinstance(duration, int | float) \
            or not within(duration, DURATION_S, low_open=True):
        raise fail('duration_limit', f'must be a number of seconds in (0, {DURATION_S[1]:g}], '
                                     f'got {duration!r}')
    seed = data.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not within(seed, SEED):
        raise fail('seed', f'must be an integer in [{SEED[0]}, {SEED[1]}], got {seed!r}')

    geometry = _section(data, 'robot', DiffDriveGeometry, fail)
    servos = _servos(data, fail)
    loops = {w: _loop(data, servos[w], fail) for w in WHEELS}
    if duration < loops['left'].T:
        raise fail('duration_limit', f'must be at least one period T = {loops["left"].T:g} s, '
                                     f'got {duration!r}')
    disturbance = _section(data, 'disturbance', OutputDisturbance, fail)
    sensor = _section({**data, 'sensor': {**_mapping(data.get('sensor', {}), 'sensor', fail),
                                          'period': data['T'], 'N': data['N'], 'seed': seed}},
                      'sensor', GateParams, fail)
    pursuit = _section({**data, 'pursuit': {**_mapping(data.get('pursuit', {}), 'pursuit', fail),
                                            'wheel_radius': geometry.wheel_radius,
                                            'wheel_separation': geometry.wheel_separation}},
                       'pursuit', PursuitParams, fail)
    return Scenario(str(data['name']), loops['left'].T, loops['left'].N, data['strategy'], path, path_file,
                    float(duration), seed, geometry, servos, disturbance, sensor, pursuit, loops, data,
                    source)


def grid(scenario: Scenario) -> list[tuple[str, Scenario]]:
    """The runs of ``compare``: (run name, scenario) for each case × strategy × N, in that order."""
    spec = scenario.data.get('compare')
    if spec is None:
        return [(run_name(scenario, scenario.name), scenario)]
    if not isinstance(spec, dict) or set(spec) - {'strategies', 'N', 'cases'}:
        raise ScenarioError(scenario.source, 'compare', 'a mapping of strategies, N and cases')
    strategies = spec.get('strategies', [scenario.strategy])
    Ns = spec.get('N', [scenario.N])
    for key, values in (('strategies', strategies), ('N', Ns)):
        if not isinstance(values, list) or not values:
            raise ScenarioError(scenario.source, f'compare.{key}', f'a non-empty list, got {values!r}')
    cases = spec.get('cases', {scenario.name: {}})
    if not isinstance(cases, dict) or not cases or not all(isinstance(c, dict) for c in cases.values()):
        raise ScenarioError(scenario.source, 'compare.cases', 'a non-empty mapping of case name to overrides')
    bad = next((c for c in cases if not plain_name(c)), None)
    if bad is not None:
        raise ScenarioError(scenario.source, 'compare.cases', f'{bad!r} is not a plain name ({PLAIN_NAME}: '
                            'it names a bag folder)')
    runs = []
    for (case, overrides), strategy, N in itertools.product(cases.items(), strategies, Ns):
        try:
            run = scenario.with_overrides(**overrides, strategy=strategy, N=N)
        except ScenarioError as exc:
            # a bad strategy or N came from the compare lists; any other key from the case's overrides
            key = {'strategy': 'compare.strategies', 'N': 'compare.N'}.get(exc.key,
                                                                          f'compare.cases.{case}.{exc.key}')
            raise ScenarioError(scenario.source, key, exc.message) from None
        runs.append((run_name(run, case), run))
    return runs


# Scenario and case names become folder names: no separator, no leading dot (so never '..').
PLAIN_NAME = '[A-Za-z0-9_][A-Za-z0-9_.+-]*'


def plain_name(name: object) -> bool:
    """A name that can name a folder: no separator, no leading dot (so never '..')."""
    return isinstance(name, str) and re.fullmatch(PLAIN_NAME, name) is not None


def run_name(scenario: Scenario, case: str) -> str:
    return f'{case}_{scenario.strategy}_N{scenario.N}'.replace('+', '-').replace(' ', '_')


def _mapping(value: Any, key: str, fail) -> dict:
    if not isinstance(value, dict):
        raise fail(key, 'must be a mapping')
    return value


def _section(data: dict, key: str, cls, fail, label=None):
    """``data[key]`` as the frozen dataclass ``cls``; its ValueError names the field. ``label(field)``: the
    key a field's error names (default ``key.field``)."""
    label = label or (lambda name: f'{key}.{name}')
    fields = _mapping(data.get(key, {}), key, fail)
    _known(fields, cls, label, fail)
    try:
        return cls(**fields)
    except (TypeError, ValueError) as exc:
        field = blamed_field(exc, cls) if isinstance(exc, ValueError) else None
        raise fail(label(field.name) if field else key, str(exc)) from None


def _known(fields: dict, cls, label, fail) -> None:
    names = {f.name for f in dataclasses.fields(cls)}
    extra = sorted(set(map(str, fields)) - names)
    if extra:
        raise fail(label(extra[0]), f'unknown key (expected {", ".join(sorted(names))})')


def _servos(data: dict, fail) -> dict[str, ServoParams]:
    """Each wheel's servo: ``actuator`` (both wheels' battery and dead zone) under ``servo.<wheel>``; an
    error names the key it was given under."""
    actuator = _mapping(data.get('actuator', {}), 'actuator', fail)
    _known(actuator, ServoParams, lambda name: f'actuator.{name}', fail)
    given = _mapping(data.get('servo', {}), 'servo', fail)
    extra = sorted(map(str, set(given) - set(WHEELS)))
    if extra:
        raise fail(f'servo.{extra[0]}', 'unknown key (expected left, right)')
    servos = {}
    for w in WHEELS:
        own = _mapping(given.get(w, {}), f'servo.{w}', fail)
        servos[w] = _section({'servo': {**actuator, **own}}, 'servo', ServoParams, fail,
                             label=lambda name, own=own, w=w: f'servo.{w}.{name}' if name in own or
                             name not in actuator else f'actuator.{name}')
    return servos


def servo_plant(servo: ServoParams, T: float) -> dict[str, Any]:
    """A wheel servo's linear part as a loop file's plant: eq. 12, K / (tau s + 1); with an unmodelled
    extra pole or delay (dr_ugv_sim.servo), the exact discrete K / ((lag s + 1)(tau s + 1)) by ZOH at T
    times z^-delay: what the servo computes period by period. A pole so fast that exp(-T/lag) is below the
    loop files' coefficient resolution (1e-9, a lag under T/20) is at z = 0 here."""
    if not servo.lag and not servo.delay:
        return {'num': [servo.gain], 'den': [servo.tau, 1]}
    den = np.polymul([servo.tau, 1], [servo.lag, 1]) if servo.lag else [servo.tau, 1]
    g = zoh_delayed([servo.gain], den, T, servo.delay)
    num, den = (np.where(np.abs(c) < 1 / COEFFICIENT, 0.0, c) for c in (g.num[0][0], g.den[0][0]))
    return {'num': np.trim_zeros(num, 'f').tolist(), 'den': den.tolist(), 'dt': T}


def _loop(data: dict, servo: ServoParams, fail) -> LoopSpec:
    """The wheel loop the controller is designed for; the real plant is this wheel's servo."""
    plant = servo_plant(servo, data['T'])
    model = data.get('model', 'plant')
    loop = {'T': data['T'], 'N': data['N'], 'plant': plant, 'model': plant if model == 'plant' else model,
            'controller': data['controller'], 'mbdr': data.get('mbdr', {})}
    try:
        spec = parse_loop(loop, 'loop')
        design(spec).require(data['strategy'])
    except (LoopFileError, SynthesisError) as exc:
        # the loop's keys are the scenario's (T, N, model, controller, mbdr), but its plant: the servo
        raise fail('servo' if exc.key.startswith('plant') else exc.key, exc.message) from None
    return spec
