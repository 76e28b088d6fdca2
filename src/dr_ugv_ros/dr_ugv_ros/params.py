"""Validated, described parameters: declared once with descriptors and ranges, checked at start-up."""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from contextlib import contextmanager
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ['ConfigError', 'Params']


class ConfigError(Exception):
    """A parameter that stops the node at start-up: the node, the parameter (when one is to blame) and the
    message, which names it."""

    def __init__(self, node: str, message: str, parameter: str = ''):
        super().__init__(message)
        self.node, self.parameter = node, parameter


class Params:
    """Declare read-only parameters with descriptors and ranges, and validate them once at start-up.

    Every getter declares the parameter (so ``ros2 param describe`` shows its description and range),
    reads the value from the overrides (YAML ``--params-file`` or ``-p``) and raises :class:`ConfigError`
    with one message naming the parameter when the value is of the wrong type or out of range.
    """

    def __init__(self, node: Node):
        self.node = node

    def error(self, name: str, message: str) -> ConfigError:
        return ConfigError(self.node.get_name(), f"parameter '{name}': {message}", name)

    def _declare(self, name: str, default, descriptor: ParameterDescriptor, kind: str):
        descriptor.name = name
        descriptor.read_only = True
        try:
            return self.node.declare_parameter(name, default, descriptor).value
        except InvalidParameterTypeException as err:
            raise self.error(name, f'must be {kind} ({descriptor.description}); {err}') from None
        except InvalidParameterValueException:
            given = self.node._parameter_overrides.get(name)
            value = given.value if given is not None else default
            raise self.error(name, f'{value!r} is out of range {_range_text(descriptor)} '
                                   f'({descriptor.description})') from None

    def double(self, name: str, default: float, description: str, low: float = -math.inf,
               high: float = math.inf, low_open: bool = False, finite: bool = True) -> float:
        """A double in [low, high] ((low, high] with ``low_open``); finite unless ``finite`` is False."""
        rng = [FloatingPointRange(from_value=float(low), to_value=float(high))] \
            if (low, high) != (-math.inf, math.inf) else []
        value = self._declare(name, float(default), ParameterDescriptor(
            description=description, floating_point_range=rng), 'a double (write 3.0, not 3)')
        if math.isnan(value) or (finite and math.isinf(value)):
            raise self.error(name, f'must be a finite number, got {value} ({description})')
        if low_open and value <= low:
            raise self.error(name, f'must be > {low}, got {value} ({description})')
        return value

    def integer(self, name: str, default: int, description: str, low: int, high: int) -> int:
        return self._declare(name, int(default), ParameterDescriptor(
            description=description, integer_range=[IntegerRange(from_value=low, to_value=high, step=1)]),
            'an integer')

    def string(self, name: str, default: str, description: str, choices: Sequence[str] | None = None) -> str:
        constraints = f'one of: {", ".join(choices)}' if choices else ''
        value = self._declare(name, default, ParameterDescriptor(
            description=description, additional_constraints=constraints), 'a string')
        if choices and value not in choices:
            raise self.error(name, f'unknown value {value!r} (expected {constraints})')
        return value

    def boolean(self, name: str, default: bool, description: str) -> bool:
        return self._declare(name, bool(default), ParameterDescriptor(description=description),
                             'true or false')

    def strings(self, name: str, description: str) -> list[str]:
        """A list of strings, empty when not given."""
        descriptor = ParameterDescriptor(name=name, description=description, read_only=True)
        try:
            value = self.node.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor).value
        except InvalidParameterTypeException as err:
            raise self.error(name, f'must be a list of strings ({description}); {err}') from None
        return list(value or [])

    def doubles(self, name: str, default: Sequence[float], description: str) -> list[float]:
        """A non-empty list of finite doubles."""
        value = self._declare(name, [float(v) for v in default], ParameterDescriptor(
            description=description), 'a list of doubles (write [1.0, 2.0])')
        values = [float(v) for v in value]
        if not values or not all(math.isfinite(v) for v in values):
            raise self.error(name, f'must be a non-empty list of finite numbers, got {values} '
                                   f'({description})')
        return values

    def dataclass(self, cls: type, prefix: str = '', **given: Any) -> Any:
        """An instance of the core dataclass ``cls`` whose fields are parameters (``<prefix><field>``, or the
        name the field's metadata gives), each declared with the description, unit, default and range or
        choices of its field (limits.setting); the fields in ``given`` are not parameters. The dataclass's
        own checks name the parameter."""
        values, names = dict(given), {}
        for f in dataclasses.fields(cls):
            if f.name in given:
                continue
            meta = f.metadata
            name = names[f.name] = prefix + (meta.get('param') or f.name)
            doc = meta.get('doc', f.name) + (f", {meta['unit']}" if meta.get('unit') else '')
            low, high = meta.get('bounds') or (-math.inf, math.inf)
            if f.type in ('int', int):
                values[f.name] = self.integer(name, f.default, doc, int(low), int(high))
            elif f.type in ('str', str):
                values[f.name] = self.string(name, f.default, doc, meta.get('choices') or None)
            else:
                values[f.name] = self.double(name, f.default, doc, low, high,
                                             low_open=meta.get('low_open', False),
                                             finite=meta.get('finite', True))
        try:
            return cls(**values)
        except ValueError as err:
            blamed = [n for n in names if str(err).startswith(n)]   # the longest: p_loss, not p
            raise self.error(names[max(blamed, key=len)] if blamed else prefix + '*', str(err)) from None

    @contextmanager
    def core(self, names: str):
        """Turn a core ValueError raised while building from the parameters ``names`` into a ConfigError."""
        try:
            yield
        except ValueError as err:
            raise ConfigError(self.node.get_name(), f'parameter {names}: {err}') from None


def _range_text(descriptor: ParameterDescriptor) -> str:
    if descriptor.floating_point_range:
        r = descriptor.floating_point_range[0]
        return f'[{r.from_value}, {r.to_value}]'
    if descriptor.integer_range:
        r = descriptor.integer_range[0]
        return f'[{r.from_value}, {r.to_value}]'
    return ''
