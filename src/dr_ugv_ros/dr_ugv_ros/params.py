"""Validated, described parameters: declared once with descriptors and ranges, checked at start-up; the
ones that are safe to change while a node runs are writable, checked by the same ranges when set."""
from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from dr_ugv_base.limits import blamed_field

__all__ = ['ConfigError', 'Params']


class ConfigError(Exception):
    """A parameter that stops the node at start-up: the node, the parameter (when one is to blame) and the
    message, which names it."""

    def __init__(self, node: str, message: str, parameter: str = ''):
        super().__init__(message)
        self.node, self.parameter = node, parameter


class Params:
    """Declare parameters with descriptors and ranges, and validate them once at start-up.

    Every getter declares the parameter (so ``ros2 param describe`` shows its description and range),
    reads the value from the overrides (YAML ``--params-file`` or ``-p``) and raises :class:`ConfigError`
    with one message naming the parameter when the value is of the wrong type or out of range. A parameter
    is read-only unless declared ``runtime``; the node applies a runtime one through :meth:`on_set`, after
    rclpy has checked its type and range against the same descriptor.
    """

    def __init__(self, node: Node):
        self.node = node

    def error(self, name: str, message: str) -> ConfigError:
        return ConfigError(self.node.get_name(), f"parameter '{name}': {message}", name)

    def _declare(self, name: str, default, descriptor: ParameterDescriptor, kind: str, runtime: bool = False):
        descriptor.name = name
        descriptor.read_only = not runtime
        if runtime:
            descriptor.additional_constraints = ' '.join(
                (descriptor.additional_constraints, 'may be set while the node runs')).strip()
        try:
            return self.declared(name, default, descriptor).value
        except InvalidParameterTypeException as err:
            raise self.error(name, f'must be {kind} ({descriptor.description}); {err}') from None
        except InvalidParameterValueException as err:
            # rclpy's message holds the value given: "Invalid parameter value (V) for parameter. Reason: ..."
            given = re.search(r'Invalid parameter value \((.*)\) for parameter', str(err))
            value = given.group(1) if given else str(err)
            raise self.error(name, f'{value} is out of range {_range_text(descriptor)} '
                                   f'({descriptor.description})') from None

    def declared(self, name: str, default, descriptor: ParameterDescriptor) -> Parameter:
        """The parameter ``name``, declared now; or, on a managed node's second configure, as declared by the
        first (read-only: the same value; its checks are made again)."""
        if self.node.has_parameter(name):
            try:
                return self.node.get_parameter(name)
            except ParameterUninitializedException:     # declared by type, given no value
                return Parameter(name)
        return self.node.declare_parameter(name, default, descriptor)

    def double(self, name: str, default: float, description: str, low: float = -math.inf,
               high: float = math.inf, low_open: bool = False, finite: bool = True,
               runtime: bool = False) -> float:
        """A double in [low, high] ((low, high] with ``low_open``); finite unless ``finite`` is False."""
        rng = [FloatingPointRange(from_value=float(low), to_value=float(high))] \
            if (low, high) != (-math.inf, math.inf) else []
        value = self._declare(name, float(default), ParameterDescriptor(
            description=description, floating_point_range=rng), 'a double (write 3.0, not 3)', runtime)
        if math.isnan(value) or (finite and math.isinf(value)):
            raise self.error(name, f'must be a finite number, got {value} ({description})')
        if low_open and value <= low:
            raise self.error(name, f'must be > {low}, got {value} ({description})')
        return value

    def integer(self, name: str, default: int, description: str, low: int, high: int,
                runtime: bool = False) -> int:
        return self._declare(name, int(default), ParameterDescriptor(
            description=description, integer_range=[IntegerRange(from_value=low, to_value=high, step=1)]),
            'an integer', runtime)

    def string(self, name: str, default: str, description: str, choices: Sequence[str] | None = None,
               runtime: bool = False) -> str:
        constraints = f'one of: {", ".join(choices)}' if choices else ''
        value = self._declare(name, default, ParameterDescriptor(
            description=description, additional_constraints=constraints), 'a string', runtime)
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
            value = self.declared(name, Parameter.Type.STRING_ARRAY, descriptor).value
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
        name the field's metadata gives), each declared with the description, unit, default, range or
        choices and runtime flag of its field (limits.setting); the fields in ``given`` are not
        parameters. The dataclass's own checks name the parameter."""
        values = dict(given)
        for f in dataclasses.fields(cls):
            if f.name in given:
                continue
            meta = f.metadata
            name = prefix + param_name(f)
            doc = meta.get('doc', f.name) + (f", {meta['unit']}" if meta.get('unit') else '')
            low, high = meta.get('bounds') or (-math.inf, math.inf)
            how = {'runtime': meta.get('runtime', False)}
            if f.type in ('int', int):
                values[f.name] = self.integer(name, f.default, doc, int(low), int(high), **how)
            elif f.type in ('str', str):
                values[f.name] = self.string(name, f.default, doc, meta.get('choices') or None, **how)
            else:
                values[f.name] = self.double(name, f.default, doc, low, high,
                                             low_open=meta.get('low_open', False),
                                             finite=meta.get('finite', True), **how)
        try:
            return cls(**values)
        except ValueError as err:
            raise self.error(*_blame(err, cls, prefix)) from None

    @staticmethod
    def updated(instance: Any, changes: Mapping[str, Any], prefix: str = '') -> Any:
        """The dataclass ``instance`` (built by :meth:`dataclass`) with the parameters of ``changes`` that
        carry its fields; ValueError naming the parameter when the dataclass refuses the new values."""
        fields = {prefix + param_name(f): f.name for f in dataclasses.fields(instance)}
        values = {fields[n]: v for n, v in changes.items() if n in fields}
        if not values:
            return instance
        try:
            return dataclasses.replace(instance, **values)
        except ValueError as err:
            name, message = _blame(err, type(instance), prefix)
            raise ValueError(f"parameter '{name}': {message}") from None

    def on_set(self, apply: Callable[[dict[str, Any]], None]) -> None:
        """Call ``apply({name: value})`` when runtime parameters are set (rclpy has checked their type and
        range); a ValueError it raises refuses the whole set, its message the reason ``ros2 param set``
        shows."""
        def callback(parameters: list[Parameter]) -> SetParametersResult:
            try:
                apply({p.name: p.value for p in parameters})
            except ValueError as err:
                return SetParametersResult(successful=False, reason=str(err))
            return SetParametersResult(successful=True)
        self.node.add_on_set_parameters_callback(callback)

    @contextmanager
    def core(self, names: str):
        """Turn a core ValueError raised while building from the parameters ``names`` into a ConfigError."""
        try:
            yield
        except ValueError as err:
            raise ConfigError(self.node.get_name(), f'parameter {names}: {err}') from None


def param_name(f: dataclasses.Field) -> str:
    """The parameter that carries the field ``f`` (limits.setting's ``param``, else its name)."""
    return f.metadata.get('param') or f.name


def _blame(err: ValueError, cls: type, prefix: str) -> tuple[str, str]:
    """(the parameter, the message) of a dataclass's refusal, which names the field (limits.blamed_field)."""
    text, f = str(err), blamed_field(err, cls)
    if f is None:
        return prefix + '*', text
    return prefix + param_name(f), prefix + param_name(f) + text[len(f.name):]


def _range_text(descriptor: ParameterDescriptor) -> str:
    if descriptor.floating_point_range:
        r = descriptor.floating_point_range[0]
        return f'[{r.from_value}, {r.to_value}]'
    if descriptor.integer_range:
        r = descriptor.integer_range[0]
        return f'[{r.from_value}, {r.to_value}]'
    return ''
