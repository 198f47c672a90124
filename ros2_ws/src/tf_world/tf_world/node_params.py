"""Declaring and validating node parameters: once each, with a one-line error.

Every TrafficFluid node declares its parameters through :func:`declare`, which checks the
value's type and range and raises :class:`NodeParameterError` with a message of the form
``name=value is invalid: accepted range is ...`` (the style of tf_core.params). A node's
``main`` catches it before spinning, prints it on one line and exits with status 2.

Parameters are declared with dynamic typing and type-checked here, so that
``-p time_s:=2`` (an integer literal) is accepted for a float parameter and a wrong type
gets the same one-line error as a value out of range.
"""

from __future__ import annotations

import functools
import math
from typing import Any, Callable

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from tf_core.params import ParameterError, Scenario, load_scenario, scenario_names

# Exit statuses of the TrafficFluid executables.
EXIT_OK = 0
EXIT_FAILURE = 1          # a runtime failure (missing vehicles, duplicate ids, ...)
EXIT_BAD_PARAMETER = 2    # a parameter out of its accepted range (before spinning)

UINT32_MAX = 2 ** 32 - 1


class NodeParameterError(ValueError):
    """A node parameter is outside its accepted range; the message names both."""


def _type_ok(kind: type, value: Any) -> bool:
    if kind is bool:
        return isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind is float:
        return (isinstance(value, (int, float)) and not isinstance(value, bool)
                and math.isfinite(float(value)))
    if kind is str:
        return isinstance(value, str)
    if kind is list:
        return isinstance(value, (list, tuple)) and all(
            isinstance(v, int) and not isinstance(v, bool) for v in value)
    raise TypeError(kind)


def declare(node: Node, name: str, default: Any, accepted: str, description: str = '',
            check: Callable[[Any], bool] | None = None, kind: type | None = None) -> Any:
    """Declare parameter ``name`` once and return its validated value.

    Args:
        node: the node.
        name: parameter name.
        default: the value when not overridden; its type is the parameter's type (``kind``
            must be given for an empty list default: ``list`` = integer array).
        accepted: the accepted range, in words, for the error message.
        description: the parameter's description (shown by ``ros2 param describe``).
        check: predicate on the (type-correct) value.
        kind: bool, int, float, str or list (default: type of ``default``).
    """
    kind = kind or type(default)
    descriptor = ParameterDescriptor(description=f'{description} Accepted: {accepted}.',
                                     dynamic_typing=True, read_only=True)
    value = node.declare_parameter(name, default, descriptor).value
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        value = list(value)
    if value is None and kind is list:
        value = []
    if not _type_ok(kind, value) or (check is not None and not check(kind(value))):
        raise NodeParameterError(f'{name}={value!r} is invalid: accepted range is {accepted}')
    return kind(value) if kind is not list else [int(v) for v in value]


def accepted_after(err: ParameterError) -> str:
    """The 'accepted ...' part of a tf_core ParameterError message."""
    text = str(err)
    i = text.find('accepted')
    return text[i:] if i >= 0 else text


@functools.lru_cache(maxsize=16)
def run_scenario(name: str, family: str, safety_layer: bool, steps: int = 0,
                 window: int = 0) -> tuple[Scenario, int, int]:
    """The scenario of the node parameters, with K = steps (0: the preset's) and the
    flow window (0: the preset's, capped at K as engine.run does).

    Returns (scenario, K, W). Raises NodeParameterError naming the node parameter. Cached:
    the n CAV nodes of a host share one load.
    """
    try:
        names = scenario_names(family)
    except ParameterError as err:
        raise NodeParameterError(f'family={family!r} is invalid: '
                                 + accepted_after(err)) from None
    if name not in names:
        raise NodeParameterError(f'scenario={name!r} is invalid: accepted are '
                                 + ', '.join(names))
    base = load_scenario(name, family, strategy={'safety_layer': safety_layer})
    k = steps or base.measurement.steps
    w = window or min(base.measurement.window, k)
    if w > k:
        raise NodeParameterError(f'window={window} is invalid: accepted range is '
                                 f'[0, steps={k}] (0 = the scenario\'s, capped at steps)')
    scenario = base.replace(measurement={'steps': k, 'window': w})
    return scenario, k, w
