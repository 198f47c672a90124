"""Declaring and validating node parameters: once each, with a one-line error.

Every TrafficFluid node declares its parameters through :func:`declare`, which checks the
value's type and range and raises :class:`NodeParameterError` with a message of the form
``name=value is invalid: accepted range is ...`` (the style of tf_core.params). A node's
``main`` catches it before spinning, prints it on one line and exits with status 2.

The parameters of the run that world and vehicles must agree on (scenario, family, safety
layer, V2V reliability, the V2V radio) are declared in one place, :func:`declare_run`. An
override on the command line that the node does not declare (``-p vehicels:=3``) is named
in a warning that lists the accepted names (:func:`undeclared_overrides`, called by every
``main``).

Parameters are declared with dynamic typing and type-checked here, so that
``-p time_s:=2`` (an integer literal) is accepted for a float parameter and a wrong type
gets the same one-line error as a value out of range.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
from dataclasses import dataclass
from typing import Any, Callable

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from tf_core.params import HOLD_RISK, LOSS_MODELS, SAFETY_MODES, ParameterError, Radio, Scenario, \
    Strategy, family_names, load_scenario, road_names, scenario_names

from . import qos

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
    if kind is tuple:
        return isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value)
    raise TypeError(kind)


def declare(node: Node, name: str, default: Any, accepted: str, description: str = '',
            check: Callable[[Any], bool] | None = None, kind: type | None = None) -> Any:
    """Declare parameter ``name`` once and return its validated value.

    Args:
        node: the node.
        name: parameter name.
        default: the value when not overridden; its type is the parameter's type (``kind``
            must be given for an empty list default: ``list`` = integer array, ``tuple`` =
            string array). None: the parameter is required (``kind`` must be given).
        accepted: the accepted range, in words, for the error message.
        description: the parameter's description (shown by ``ros2 param describe``).
        check: predicate on the (type-correct) value.
        kind: bool, int, float, str, list or tuple (default: type of ``default``).

    Returns the value; a string array as a list without its empty strings (so that
    ``['']``, which rclpy can type where ``[]`` it cannot, means none).
    """
    kind = kind or type(default)
    descriptor = ParameterDescriptor(description=f'{description} Accepted: {accepted}.',
                                     dynamic_typing=True, read_only=True)
    value = node.declare_parameter(name, default, descriptor).value
    if value is None and default is None:
        near = difflib.get_close_matches(name, sorted(given_overrides(node) - {name}), 3, 0.7)
        hint = f'; given instead: {", ".join(near)} (misspelt?)' if near else ''
        raise NodeParameterError(f'parameter {name} is required: give it with '
                                 f'--ros-args -p {name}:=VALUE ({accepted}){hint}')
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        value = list(value)
    if value is None and kind in (list, tuple):
        value = []
    given = value
    if not _type_ok(kind, value):
        raise NodeParameterError(f'{name}={given!r} is invalid: accepted range is {accepted}')
    if kind is list:
        value = [int(v) for v in value]
    elif kind is tuple:
        value = [v for v in value if v]
    else:
        value = kind(value)
    if check is not None and not check(value):
        raise NodeParameterError(f'{name}={given!r} is invalid: accepted range is {accepted}')
    return value


def accepted_after(err: ParameterError) -> str:
    """The 'accepted ...' part of a tf_core ParameterError message, else what follows its
    'is invalid: ' (e.g. 'vehicle 99 does not exist (ids 0..59)'), else all of it."""
    text = str(err)
    i = text.find('accepted')
    if i >= 0:
        return text[i:]
    return text.split(' is invalid: ', 1)[-1]


@functools.lru_cache(maxsize=16)
def run_scenario(name: str, family: str, safety: str, steps: int = 0, window: int = 0,
                 radio: Radio | None = None, road_length: float = 0.0,
                 traffic: tuple[float, float, int] = (1.0, 0.0, 0)
                 ) -> tuple[Scenario, int, int]:
    """The scenario of the node parameters, with K = steps (0: the preset's), the flow
    window (0: the preset's, capped at K as engine.run does) and the V2V radio (None: the
    default, a perfect radio). ``name`` is a ring scenario of the family or an open road
    (tf_core.params.road_names) with the family's strategy; ``road_length`` (m, an open
    road's; 0: the preset's); ``traffic``: (cav_share, truck_share, emergency), the mixed
    traffic (tf_core.params.Traffic; the default: every vehicle a CAV car).

    Returns (scenario, K, W). Raises NodeParameterError naming the node parameter. Cached:
    the n CAV nodes of a host share one load.
    """
    try:
        names = scenario_names(family)
    except ParameterError as err:
        raise NodeParameterError(f'family={family!r} is invalid: '
                                 + accepted_after(err)) from None
    if name not in names + road_names():
        raise NodeParameterError(f'scenario={name!r} is invalid: accepted are '
                                 + ', '.join(names + road_names()))
    base = load_scenario(name, family, strategy={'safety': safety})
    k = steps or base.measurement.steps
    w = window or min(base.measurement.window, k)
    if w > k:
        raise NodeParameterError(f'window={window} is invalid: accepted range is '
                                 f'[0, steps={k}] (0 = the scenario\'s, capped at steps)')
    scenario = base.replace(measurement={'steps': k, 'window': w})
    if road_length:
        if scenario.road.kind != 'open':
            raise NodeParameterError(f'road_length={road_length!r} is invalid on a ring '
                                     f'(scenario={name!r}): accepted only on an open road')
        try:
            scenario = scenario.replace(road={'length': road_length})
        except ParameterError as err:
            raise NodeParameterError(f'road_length={road_length!r} is invalid: '
                                     + accepted_after(err)) from None
    if radio is not None and radio != Radio():
        try:
            scenario = scenario.replace(radio=dataclasses.asdict(radio))
        except ParameterError as err:   # the safety layer needs a perfect radio
            raise NodeParameterError(f'safety={safety!r} is invalid: '
                                     + accepted_after(err)) from None
    if traffic != (1.0, 0.0, 0):
        try:
            scenario = scenario.replace(traffic=dict(zip(TRAFFIC_PARAMS, traffic)))
        except ParameterError as err:   # traffic.<field>: the node parameter's name
            field = (err.name or '').removeprefix('traffic.')
            name = field if field in TRAFFIC_PARAMS else 'cav_share'
            value = traffic[TRAFFIC_PARAMS.index(name)]
            raise NodeParameterError(f'{name}={value!r} is invalid: '
                                     + accepted_after(err)) from None
    return scenario, k, w


# The mixed traffic's node parameters: the tf_core.params.Traffic fields of the same names.
TRAFFIC_PARAMS = ('cav_share', 'truck_share', 'emergency')


# The radio's node parameters: name -> (Radio field, default, type, accepted range for a
# value of the wrong type). 0 stands for None (the default) where the field is optional; a
# value of the right type is checked by tf_core.params.Radio (its ParameterError's range).
RADIO_PARAMS: dict[str, tuple[str, Any, type, str]] = {
    'v2v_range': ('range_m', 0.0, float, 'a ring distance > 0 m, or 0 = Delta'),
    'v2v_loss': ('loss', 0.0, float, '[0, 1)'),
    'v2v_latency': ('latency', 0, int, 'an integer >= 0 (steps)'),
    'v2v_loss_model': ('loss_model', 'bernoulli', str, 'one of ' + ', '.join(LOSS_MODELS)),
    'v2v_burst': ('burst', 4.0, float, '>= 1 (steps)'),
    'v2v_hold': ('hold', 0, int, 'an integer >= 1 (steps), or 0 = the default'),
}
RADIO_DESCRIPTIONS = {
    'v2v_range': 'V2V radio: beacons reach receivers within this ring distance, m.',
    'v2v_loss': 'V2V radio: the chance that a beacon is lost on a link.',
    'v2v_latency': 'V2V radio: beacons are delivered this many steps after sending.',
    'v2v_loss_model': 'V2V radio: bernoulli (independent losses) or gilbert_elliott '
                      '(bursts).',
    'v2v_burst': 'V2V radio: mean loss burst of gilbert_elliott, steps.',
    'v2v_hold': 'V2V radio: assumption H of docs/safety.md, steps (0: 1 without loss, else '
                f'from a {HOLD_RISK:g} risk).',
}


def radio_value(name: str, value: Any) -> Any:
    """The Radio field value of radio node parameter ``name`` (0 -> None where optional);
    NodeParameterError with tf_core's accepted range for a bad one."""
    field, default, _, accepted = RADIO_PARAMS[name]
    if field in ('range_m', 'hold') and value == 0:
        return None
    if field == 'range_m' and value < 0:
        raise NodeParameterError(f'{name}={value!r} is invalid: accepted range is {accepted}')
    try:
        Radio(**{field: value})
    except ParameterError as err:
        more = ', or 0 = the default' if field == 'hold' else ''
        raise NodeParameterError(f'{name}={value!r} is invalid: ' + accepted_after(err)
                                 + more) from None
    return value


def radio_text(radio: Radio, strategy: Strategy) -> str:
    """The radio in one line: 'perfect', or its settings (range in m, latency, burst and
    hold in steps), e.g. 'range_m=100 loss=0.3 latency=1 loss_model=bernoulli hold=18'."""
    if radio.perfect(strategy):
        return 'perfect'
    burst = f' burst={radio.burst:g}' if radio.loss_model == 'gilbert_elliott' else ''
    return (f'range_m={radio.reach(strategy):g} loss={radio.loss:g} latency={radio.latency} '
            f'loss_model={radio.loss_model}{burst} hold={radio.hold_steps}')


@dataclass(frozen=True)
class RunParams:
    """The parameters of a run that the world and every vehicle must agree on.

    The radio's (``v2v_*``, see :data:`RADIO_PARAMS`): range in m (0 = Delta), loss in
    [0, 1), latency in steps, loss model, mean burst in steps, hold H in steps (0 = the
    default); the defaults are a perfect radio. ``road_length``: an open road's length, m
    (0 = the preset's; python -m tf_core.run's --length). ``cav_share``, ``truck_share``,
    ``emergency``: the mixed traffic (tf_core.params.Traffic; docs/mixed_traffic.md), the
    defaults every vehicle a CAV car.
    """

    scenario: str
    family: str
    safety: str
    v2v_reliability: str
    v2v_range: float = 0.0
    v2v_loss: float = 0.0
    v2v_latency: int = 0
    v2v_loss_model: str = 'bernoulli'
    v2v_burst: float = 4.0
    v2v_hold: int = 0
    road_length: float = 0.0
    cav_share: float = 1.0
    truck_share: float = 0.0
    emergency: int = 0

    def overrides(self) -> list[Parameter]:
        """The same values as parameter overrides (for the CAV nodes a host creates)."""
        return [Parameter(k, value=getattr(self, k)) for k in RunParams.__dataclass_fields__]

    @property
    def radio(self) -> Radio:
        """The V2V radio of these parameters (tf_core.params.Radio)."""
        return Radio(**{field: radio_value(name, getattr(self, name))
                        for name, (field, *_) in RADIO_PARAMS.items()})


def declare_run(node: Node) -> RunParams:
    """Declare the run parameters (see :class:`RunParams`) and return them, validated
    except for family and scenario, which :func:`run_scenario` checks together (with the
    safety mode against the radio)."""
    p = functools.partial(declare, node)
    values = dict(
        family=p('family', 'paper', 'one of ' + ', '.join(family_names()), 'Preset family.'),
        scenario=p('scenario', 'nominal_nudging', 'a scenario name of the family',
                   'Preset scenario.'),
        safety=p('safety', 'filter', 'one of ' + ', '.join(SAFETY_MODES),
                 'What keeps the vehicles apart: none, layer or filter (docs/safety.md).',
                 check=lambda v: v in SAFETY_MODES),
        v2v_reliability=p('v2v_reliability', qos.DEFAULT_V2V_RELIABILITY,
                          'one of ' + ', '.join(qos.V2V_RELIABILITY),
                          'QoS of beacons and commands; world and vehicles must agree.',
                          check=lambda v: v in qos.V2V_RELIABILITY))
    for name, (_, default, kind, accepted) in RADIO_PARAMS.items():
        values[name] = p(name, default, accepted, RADIO_DESCRIPTIONS[name], kind=kind)
        radio_value(name, values[name])
    values['road_length'] = p('road_length', 0.0, ">= 0 m (0 = the preset's)",
                              "Open roads: the road's length; world and vehicles must agree.",
                              check=lambda v: v >= 0, kind=float)
    values['cav_share'] = p('cav_share', 1.0, '[0, 1]', 'Mixed traffic: the CAVs\' share '
                            '(the rest human drivers, whom the world drives); world and '
                            'vehicles must agree.', kind=float)
    values['truck_share'] = p('truck_share', 0.0, '[0, 1)', 'Mixed traffic: the trucks\' '
                              'share; world and vehicles must agree.', kind=float)
    values['emergency'] = p('emergency', 0, 'an integer >= 0', 'Mixed traffic: how many '
                            'CAV cars are emergency vehicles; world and vehicles must agree.')
    return RunParams(**values)


def given_overrides(node: Node) -> set[str]:
    """The names given to the node as parameter overrides (command line and
    ``parameter_overrides``).

    rclpy keeps them in ``Node._parameter_overrides`` (no public accessor) and ignores
    those that no declaration takes, silently.
    """
    return set(node._parameter_overrides)


def undeclared_overrides(node: Node) -> tuple[list[str], list[str]]:
    """(names given to the node as parameter overrides that it does not declare, the names
    it declares)."""
    declared = sorted(node.get_parameters_by_prefix(''))
    return sorted(given_overrides(node) - set(declared)), declared


def scenario_of(run: RunParams, steps: int = 0, window: int = 0) -> tuple[Scenario, int, int]:
    """:func:`run_scenario` of the run parameters."""
    return run_scenario(run.scenario, run.family, run.safety, steps, window, run.radio,
                        run.road_length, (run.cav_share, run.truck_share, run.emergency))
