"""One parameter table per node: declaration, range descriptors, validation and atomic apply.

A node lists its parameters once as :class:`ParameterSpec` rows. :func:`declare_table` turns the
rows into ``ParameterDescriptor`` s (rclpy itself then rejects wrong types, read-only writes,
out-of-range values and NaN with a reason) and installs the two callbacks of the ros2/demos
pattern:

* on-set: *validates only*. It merges the request into the node's current values and calls the
  node's ``build`` function, which constructs the node's frozen config dataclass; a
  ``ValueError`` from it becomes the rejection reason, and the old values stay.
* post-set: rebuilds the config from the new values and hands it to ``apply``. The node swaps one
  reference, so a control cycle sees either the whole old or the whole new config, never half.

Parameters the table does not own (``use_sim_time`` ...) are left alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ['ParameterSpec', 'ParameterTable', 'declare_table', 'markdown_table']


@dataclass(frozen=True)
class ParameterSpec:
    """One row of a node's parameter table.

    ``default`` fixes the type (float, int, bool, str, or a list of float/str).
    ``min_value`` / ``max_value`` become a descriptor range (numbers only); ``choices`` restricts
    a string. ``read_only`` parameters can only be set at start-up (``--ros-args -p``).
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    min_value: float | int | None = None
    max_value: float | int | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.default, float) and not math.isfinite(self.default):
            raise ValueError(f'parameter {self.name}: default must be finite')
        if self.choices and self.default not in self.choices:
            raise ValueError(f'parameter {self.name}: default {self.default!r} not in choices')

    def descriptor(self) -> ParameterDescriptor:
        text = self.description
        if self.unit:
            text += f' [{self.unit}]'
        if self.choices:
            text += ' One of: ' + ', '.join(self.choices) + '.'
        descriptor = ParameterDescriptor(name=self.name, description=text,
                                         read_only=self.read_only)
        if self.choices:
            descriptor.additional_constraints = 'one of: ' + ', '.join(self.choices)
        if self.min_value is not None or self.max_value is not None:
            if isinstance(self.default, bool):
                raise ValueError(f'parameter {self.name}: a bool has no range')
            if isinstance(self.default, int):
                descriptor.integer_range = [IntegerRange(
                    from_value=int(self.min_value if self.min_value is not None else -2**63),
                    to_value=int(self.max_value if self.max_value is not None else 2**63 - 1),
                    step=0)]
            else:
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=float(self.min_value if self.min_value is not None else -math.inf),
                    to_value=float(self.max_value if self.max_value is not None else math.inf),
                    step=0.0)]
        return descriptor


class ParameterTable:
    """The rows of one node's table, looked up by name."""

    def __init__(self, specs: Sequence[ParameterSpec]) -> None:
        names = [spec.name for spec in specs]
        duplicates = {name for name in names if names.count(name) > 1}
        if duplicates:
            raise ValueError(f'parameter table lists {sorted(duplicates)} twice')
        self.specs = tuple(specs)
        self.by_name = {spec.name: spec for spec in specs}

    def defaults(self) -> dict[str, Any]:
        return {spec.name: spec.default for spec in self.specs}

    def __iter__(self):
        return iter(self.specs)


def _check_choices(table: ParameterTable, values: Mapping[str, Any]) -> None:
    for name, value in values.items():
        spec = table.by_name[name]
        if spec.choices and value not in spec.choices:
            raise ValueError(f'{name}: {value!r} is not one of {", ".join(spec.choices)}')


def declare_table(node: Node, table: ParameterTable,
                  build: Callable[[Mapping[str, Any]], Any],
                  apply: Callable[[Any, frozenset[str]], None]) -> Any:
    """Declare every row on ``node``, validate the start-up values, install the callbacks.

    Parameters
    ----------
    build
        ``values -> config``: constructs the node's config from a complete name -> value
        mapping; raises ``ValueError`` with a reason naming the culprit.
    apply
        ``(config, changed_names)``: called with the new config after a successful change, and
        the names of this table's parameters the request set (even to an unchanged value).

    Returns
    -------
    The config built from the start-up values. Raises ``ValueError`` if they fail ``build``
    (rclpy raises its ``ParameterException`` subclasses for out-of-range or wrongly typed
    overrides), so a node refuses to start on a bad params file instead of running with it.

    A row the node declared already (a start-up value that decides the rest of the table,
    e.g. plant_sim's ``model``) is taken as it is.

    Atomicity: rclpy runs on-set for the whole request (``SetParametersAtomically``: all or
    nothing; ``SetParameters``: per parameter) and then ONE post-set for what was set, so
    ``apply`` gets one config with every change of the request (``SetParameters`` applies each
    parameter on its own: use ``SetParametersAtomically`` for coupled values). A node whose
    control loop runs
    in another thread swaps that config under the loop's lock; a single-threaded node applies
    it between two callbacks. Either way no cycle sees half a change.
    """
    for spec in table:
        if not node.has_parameter(spec.name):
            node.declare_parameter(spec.name, spec.default, spec.descriptor())

    def current_values() -> dict[str, Any]:
        return {spec.name: node.get_parameter(spec.name).value for spec in table}

    def on_set(parameters: list[Parameter]) -> SetParametersResult:
        values = current_values()
        ours = {p.name: p.value for p in parameters if p.name in table.by_name}
        if not ours:
            return SetParametersResult(successful=True)
        values.update(ours)
        try:
            _check_choices(table, ours)
            build(values)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def post_set(parameters: list[Parameter]) -> None:
        changed = frozenset(p.name for p in parameters if p.name in table.by_name)
        if changed:
            apply(build(current_values()), changed)

    values = current_values()
    _check_choices(table, values)
    config = build(values)
    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(post_set)
    return config


def markdown_table(table: Iterable[ParameterSpec]) -> str:
    """The README's table of a node's parameters, generated from the node's own rows."""
    lines = ['| parameter | default | unit | range | description |',
             '|---|---|---|---|---|']
    for spec in table:
        if spec.choices:
            span = ' / '.join(spec.choices)
        elif spec.min_value is not None or spec.max_value is not None:
            low = '' if spec.min_value is None else f'{spec.min_value:g}'
            high = '' if spec.max_value is None else f'{spec.max_value:g}'
            span = f'{low} .. {high}'
        else:
            span = ''
        flag = ' (read-only)' if spec.read_only else ''
        lines.append(f'| `{spec.name}` | `{spec.default!r}` | {spec.unit} | {span} | '
                     f'{spec.description}{flag} |')
    return '\n'.join(lines)
