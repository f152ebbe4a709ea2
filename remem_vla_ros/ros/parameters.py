# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""ROS parameters declared once per node in a schema, in the spirit of generate_parameter_library.

A node lists ``ParameterSpec`` entries; from them it declares its parameters (typed, with
description, range and read-only flag, so ``ros2 param describe`` shows them), validates what the
user passed with a message naming the parameter, and prints ``--help``. config/<node>.yaml holds
the same defaults; a test keeps the two equal.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import (
    InvalidParameterTypeException, InvalidParameterValueException)
from rclpy.node import Node


class ParameterError(ValueError):
    """A parameter value the node cannot start with; the message names the parameter."""


_TYPE_NAMES = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: its name, default (which fixes the type), meaning and allowed values."""

    name: str
    default: Any
    description: str
    min_value: float | None = None
    max_value: float | None = None
    length: int | None = None          # exact length, for array parameters
    read_only: bool = True

    @property
    def type_name(self) -> str:
        if isinstance(self.default, (list, tuple)):
            return f'{_TYPE_NAMES[type(self.default[0])]}[]'
        return _TYPE_NAMES[type(self.default)]

    def descriptor(self) -> ParameterDescriptor:
        descriptor = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.min_value is not None and self.max_value is not None:
            if isinstance(self.default, float):
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=float(self.min_value), to_value=float(self.max_value))]
            elif isinstance(self.default, int) and not isinstance(self.default, bool):
                descriptor.integer_range = [IntegerRange(
                    from_value=int(self.min_value), to_value=int(self.max_value), step=1)]
        return descriptor

    def check(self, value: Any) -> None:
        """Raise ParameterError unless ``value`` is allowed."""
        values = value if isinstance(value, (list, tuple)) else [value]
        if self.length is not None and len(values) != self.length:
            raise ParameterError(
                f"parameter '{self.name}' needs {self.length} values, got {len(values)}")
        for v in values:
            if self.min_value is not None and v < self.min_value:
                raise ParameterError(
                    f"parameter '{self.name}' = {value} is below the minimum {self.min_value}")
            if self.max_value is not None and v > self.max_value:
                raise ParameterError(
                    f"parameter '{self.name}' = {value} is above the maximum {self.max_value}")

    def allowed(self) -> str:
        parts = []
        if self.min_value is not None or self.max_value is not None:
            parts.append(f'[{self.min_value}, {self.max_value}]')
        if self.length is not None:
            parts.append(f'{self.length} values')
        return ', '.join(parts)


def declare_parameters(node: Node, specs: Sequence[ParameterSpec]) -> dict[str, Any]:
    """Declare every parameter on ``node`` and return the validated values by name.

    :raises ParameterError: for a value of the wrong type or outside its range.
    """
    values = {}
    for spec in specs:
        try:
            parameter = node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except InvalidParameterTypeException as exc:
            raise ParameterError(
                f"parameter '{spec.name}' must be of type {spec.type_name} "
                f'(write 1.0, not 1, for a double): {exc}') from None
        except InvalidParameterValueException:
            raise ParameterError(
                f"parameter '{spec.name}' is outside its range {spec.allowed()}") from None
        value = parameter.value
        if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
            value = list(value)
        spec.check(value)
        values[spec.name] = value
    return values


def parameters_help(node_name: str, specs: Sequence[ParameterSpec]) -> str:
    """The parameter section of a node's --help."""
    lines = [f'Parameters of {node_name} (set with --ros-args -p NAME:=VALUE or --params-file):']
    for spec in specs:
        allowed = f' {spec.allowed()}' if spec.allowed() else ''
        lines.append(f'  {spec.name} ({spec.type_name}{allowed}, default {spec.default!r})')
        lines.append(f'      {spec.description}')
    return '\n'.join(lines)


def parameters_markdown(specs: Sequence[ParameterSpec]) -> str:
    """A Markdown table of the parameters, for README.md."""
    rows = ['| parameter | type | default | allowed | description |',
            '|---|---|---|---|---|']
    for spec in specs:
        rows.append(f'| `{spec.name}` | {spec.type_name} | `{spec.default!r}` | '
                    f'{spec.allowed() or "-"} | {spec.description} |')
    return '\n'.join(rows)


def defaults_yaml(node_name: str, specs: Sequence[ParameterSpec]) -> dict:
    """The parameters file content (as a dict) that sets every default, dotted names nested."""
    parameters: dict = {}
    for spec in specs:
        *groups, leaf = spec.name.split('.')
        level = parameters
        for group in groups:
            level = level.setdefault(group, {})
        level[leaf] = spec.default
    return {node_name: {'ros__parameters': parameters}}
