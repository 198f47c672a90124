"""Parameter sets of the TrafficFluid model, as frozen dataclasses (data, not code).

Every value the paper gives (Section 4.F-4.G) is a default here; every value it leaves open
is a named field with a documented default and the reason for it. Presets live in
``presets/scenarios.yaml``; :func:`load_scenario` turns a preset name into a validated
:class:`Scenario`. Invalid values raise :class:`ParameterError` naming the parameter and the
accepted range.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Mapping

import yaml


class ParameterError(ValueError):
    """A parameter is outside its accepted range; the message names both."""


def _require(ok: bool, name: str, value: Any, accepted: str) -> None:
    if not ok:
        raise ParameterError(f'{name}={value!r} is invalid: accepted range is {accepted}')


def _positive(name: str, value: float) -> None:
    _require(math.isfinite(value) and value > 0, name, value, '> 0 (finite)')


def _non_negative(name: str, value: float) -> None:
    _require(math.isfinite(value) and value >= 0, name, value, '>= 0 (finite)')


def _unit_interval(name: str, value: float, open_low: bool = False) -> None:
    low = '(0' if open_low else '[0'
    ok = math.isfinite(value) and (value > 0 if open_low else value >= 0) and value <= 1
    _require(ok, name, value, f'{low}, 1]')


@dataclass(frozen=True)
class Road:
    """The ring road (Section 4.G).

    Attributes:
        length: ring length L in m; x wraps modulo L. Paper: 1000 m.
        width: road width W in m; y = 0 is the right boundary, y = W the left one.
            Paper: 10.2 m (11.9 m in the widened scenario).
    """

    length: float = 1000.0
    width: float = 10.2

    def __post_init__(self) -> None:
        _positive('road.length', self.length)
        _positive('road.width', self.width)


@dataclass(frozen=True)
class Strategy:
    """The vehicle movement strategy of Section 4 (forces, potential, bounds).

    Attributes:
        c_x_ca: c_x^ca of eq. (1), m/s^2; also the deceleration in D_x (4.D). Left open by
            the paper; default 5.0, the authors' 2019 code for the nudging runs (SPEC).
        c_y_ca: c_y^ca of eq. (2), m/s^2. Left open; default 1.0 as in the authors' code.
        gamma_x: nudging weight gamma_x of eq. (1), in [0, 1].
        gamma_y: nudging weight gamma_y of eq. (2), in [0, 1].
        n_rp: at most this many downstream vehicles repel (4.E). Paper: 6.
        n_ng: at most this many upstream vehicles nudge (4.E). Paper: 3 (0 = no nudging).
        time_gap_x: T^x of L_x = v_x T^x (4.D), s. Paper: 0.65 s.
        time_gap_y: T^y of L_y = |dv_y| T^y (4.D), s. Paper: 0.25 s.
        omega: omega of D_x (4.D), in [0, 1]. Paper: 0.3.
        eta: exponent of lambda = |f_x^rp|^eta (4.F, SPEC slip 5). Paper: 0.25.
        alpha: speed cap (1 + alpha) v_d of eq. (13). Paper: 0.2.
        beta: lateral speed cap |v_y| <= beta v_x of eq. (14), in (0, 1]. Paper: 0.3.
        ux_min: u_x^b-, most negative longitudinal acceleration, m/s^2. Paper: -4.5.
        ux_max: u_x^b+, largest longitudinal acceleration, m/s^2. Paper: 2.0.
        uy_max: u_y^b, largest lateral acceleration magnitude, m/s^2. Paper: 1.5.
        interaction_range: Delta of 4.C/4.E, m: only vehicles within this forward
            (backward) ring distance repel (nudge). Left open; default 450 m as in the
            authors' code. Must be < L/2 so that no vehicle is both ahead and behind.
        safety_layer: False runs the strategy exactly as the paper writes it (with the
            slips of SPEC resolved); True adds the documented safety layer of
            :mod:`tf_core.safety_layer` (see README).
        guard_horizon: s; the safety layer guards pairs that could come to overlap
            laterally (longitudinally) within this time. Ours; 1.0 s (README, "Safety").
    """

    c_x_ca: float = 5.0
    c_y_ca: float = 1.0
    gamma_x: float = 0.9
    gamma_y: float = 1.0
    n_rp: int = 6
    n_ng: int = 3
    time_gap_x: float = 0.65
    time_gap_y: float = 0.25
    omega: float = 0.3
    eta: float = 0.25
    alpha: float = 0.2
    beta: float = 0.3
    ux_min: float = -4.5
    ux_max: float = 2.0
    uy_max: float = 1.5
    interaction_range: float = 450.0
    safety_layer: bool = True
    guard_horizon: float = 1.0

    def __post_init__(self) -> None:
        _positive('strategy.c_x_ca', self.c_x_ca)
        _positive('strategy.c_y_ca', self.c_y_ca)
        _unit_interval('strategy.gamma_x', self.gamma_x)
        _unit_interval('strategy.gamma_y', self.gamma_y)
        _require(isinstance(self.n_rp, int) and self.n_rp >= 0, 'strategy.n_rp', self.n_rp,
                 'an integer >= 0')
        _require(isinstance(self.n_ng, int) and self.n_ng >= 0, 'strategy.n_ng', self.n_ng,
                 'an integer >= 0')
        _positive('strategy.time_gap_x', self.time_gap_x)
        _positive('strategy.time_gap_y', self.time_gap_y)
        _unit_interval('strategy.omega', self.omega)
        _positive('strategy.eta', self.eta)
        _positive('strategy.alpha', self.alpha)
        _unit_interval('strategy.beta', self.beta, open_low=True)
        _require(math.isfinite(self.ux_min) and self.ux_min < 0, 'strategy.ux_min',
                 self.ux_min, '< 0 m/s^2')
        _positive('strategy.ux_max', self.ux_max)
        _positive('strategy.uy_max', self.uy_max)
        _positive('strategy.interaction_range', self.interaction_range)
        _positive('strategy.guard_horizon', self.guard_horizon)


# Table 1 of the paper: (length, width) in m of the six dimension classes.
VEHICLE_CLASSES: tuple[tuple[float, float], ...] = (
    (3.20, 1.60), (3.90, 1.70), (4.25, 1.80), (4.55, 1.82), (4.60, 1.77), (5.15, 1.84),
)


@dataclass(frozen=True)
class Placement:
    """Initial placement of Section 4.G (SPEC slip 4 and the open points).

    Attributes:
        zone_width: lateral width of one initial zone ("lane"), m. The number of zones is
            ``max(1, floor(W / zone_width))`` (3 on 10.2 m and on 11.9 m), raised while the
            vehicles of one zone cannot fit longitudinally (see :mod:`tf_core.scenario`).
        jitter: half-width of the uniform lateral jitter phi, m. Paper: 0.5 m. It is shrunk
            when zones are so narrow that neighbouring zones could overlap laterally.
        min_gap: smallest bumper-to-bumper gap at t = 0 inside a zone, m. Left open; 0.5 m
            so that no two vehicles touch at t = 0.
        vd_min: desired speed at y(0) = 0, m/s. Paper: 25.
        vd_max: desired speed at y(0) = W, m/s. Paper: 35. v_d = vd_min + (vd_max - vd_min)
            y(0) / W keeps the paper's [25, 35] m/s range on the widened road too.
        classes: the (length, width) classes drawn uniformly (Table 1).
    """

    zone_width: float = 3.4
    jitter: float = 0.5
    min_gap: float = 0.5
    vd_min: float = 25.0
    vd_max: float = 35.0
    classes: tuple[tuple[float, float], ...] = VEHICLE_CLASSES

    def __post_init__(self) -> None:
        _positive('placement.zone_width', self.zone_width)
        _non_negative('placement.jitter', self.jitter)
        _non_negative('placement.min_gap', self.min_gap)
        _positive('placement.vd_min', self.vd_min)
        _require(math.isfinite(self.vd_max) and self.vd_max >= self.vd_min,
                 'placement.vd_max', self.vd_max, f'>= vd_min ({self.vd_min})')
        _require(len(self.classes) > 0, 'placement.classes', self.classes,
                 'at least one (length, width) class')
        for k, (length, width) in enumerate(self.classes):
            _positive(f'placement.classes[{k}].length', length)
            _positive(f'placement.classes[{k}].width', width)


@dataclass(frozen=True)
class Measurement:
    """Simulation length and the flow detector (Section 4.G).

    Attributes:
        steps: K, number of time steps. Paper: 6000.
        time_step: T, s. Paper: 0.2 s.
        window: flow is averaged over the last ``window`` steps. Paper: 1500.
        detector_x: detector position on the ring, m, or None for L/2 (the authors' code).
    """

    steps: int = 6000
    time_step: float = 0.2
    window: int = 1500
    detector_x: float | None = None

    def __post_init__(self) -> None:
        _require(isinstance(self.steps, int) and self.steps > 0, 'measurement.steps',
                 self.steps, 'an integer > 0')
        _positive('measurement.time_step', self.time_step)
        _require(isinstance(self.window, int) and 0 < self.window <= self.steps,
                 'measurement.window', self.window, f'an integer in [1, steps={self.steps}]')
        if self.detector_x is not None:
            _require(math.isfinite(self.detector_x), 'measurement.detector_x',
                     self.detector_x, 'a finite position in m (taken modulo L)')


@dataclass(frozen=True)
class Scenario:
    """One scenario of the experiment: a named combination of the parameter sets."""

    name: str
    strategy: Strategy = field(default_factory=Strategy)
    road: Road = field(default_factory=Road)
    placement: Placement = field(default_factory=Placement)
    measurement: Measurement = field(default_factory=Measurement)

    def __post_init__(self) -> None:
        _require(self.strategy.interaction_range < 0.5 * self.road.length,
                 'strategy.interaction_range', self.strategy.interaction_range,
                 f'(0, L/2 = {0.5 * self.road.length}) m')
        widest = max(w for _, w in self.placement.classes)
        _require(widest < self.road.width, 'road.width', self.road.width,
                 f'> the widest vehicle class ({widest} m)')

    @property
    def detector_x(self) -> float:
        """Detector position in m, in [0, L)."""
        x = self.measurement.detector_x
        return 0.5 * self.road.length if x is None else x % self.road.length

    def replace(self, **changes: Any) -> 'Scenario':
        """A copy with fields of the nested sets changed, e.g. ``strategy={'c_x_ca': 4}``."""
        kwargs: dict[str, Any] = {}
        for key, value in changes.items():
            if key == 'name':
                kwargs['name'] = value
                continue
            if key not in ('strategy', 'road', 'placement', 'measurement'):
                raise ParameterError(f'unknown parameter group {key!r}: accepted are '
                                     'name, strategy, road, placement, measurement')
            current = getattr(self, key)
            kwargs[key] = _replace_fields(current, key, value)
        return dataclasses.replace(self, **kwargs)


def _replace_fields(obj: Any, group: str, values: Mapping[str, Any]) -> Any:
    known = {f.name for f in dataclasses.fields(obj)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ParameterError(f'unknown parameter {group}.{unknown[0]}: accepted are '
                             + ', '.join(sorted(known)))
    values = dict(values)
    if 'classes' in values:
        values['classes'] = tuple(tuple(float(v) for v in c) for c in values['classes'])
    return dataclasses.replace(obj, **values)


def _presets() -> dict[str, Any]:
    text = resources.files('tf_core').joinpath('presets/scenarios.yaml').read_text()
    return yaml.safe_load(text)


def family_names() -> list[str]:
    """Names of the preset families, in the order of ``presets/scenarios.yaml``."""
    return list(_presets()['families'])


def scenario_names(family: str = 'paper') -> list[str]:
    """Names of the scenarios in one preset family (see :func:`family_names`)."""
    presets = _presets()
    if family not in presets['families']:
        raise ParameterError(f'unknown preset family {family!r}: accepted are '
                             + ', '.join(presets['families']))
    return list(presets['families'][family])


def load_scenario(name: str, family: str = 'paper', **overrides: Any) -> Scenario:
    """The preset scenario ``name`` of ``family``, with optional group overrides."""
    presets = _presets()
    names = scenario_names(family)
    if name not in names:
        raise ParameterError(f'unknown scenario {name!r}: accepted are ' + ', '.join(names))
    base = Scenario(name=name)
    scenario = base.replace(**presets['families'][family][name])
    return scenario.replace(**overrides) if overrides else scenario
