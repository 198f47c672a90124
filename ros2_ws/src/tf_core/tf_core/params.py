"""Parameter sets of the TrafficFluid model, as frozen dataclasses (data, not code).

Every value the paper gives (Section 4.F-4.G) is a default here; every value it leaves open
is a named field with a documented default and the reason for it. Presets live in
``presets/scenarios.yaml``; :func:`load_scenario` turns a preset name into a validated
:class:`Scenario`. Invalid values raise :class:`ParameterError` naming the parameter and the
accepted range.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Mapping

import yaml


class ParameterError(ValueError):
    """A parameter is outside its accepted range; the message names both. ``name``, where
    the raiser gives it, is the parameter's dotted name (``traffic.emergency``; ``n`` for
    the number of vehicles), for a caller that reports it under its own name (a node's
    parameter)."""

    def __init__(self, message: str, name: str | None = None) -> None:
        super().__init__(message)
        self.name = name


def _require(ok: bool, name: str, value: Any, accepted: str) -> None:
    if not ok:
        raise ParameterError(f'{name}={value!r} is invalid: accepted range is {accepted}',
                             name=name)


def _positive(name: str, value: float) -> None:
    _require(math.isfinite(value) and value > 0, name, value, '> 0 (finite)')


def _non_negative(name: str, value: float) -> None:
    _require(math.isfinite(value) and value >= 0, name, value, '>= 0 (finite)')


def _unit_interval(name: str, value: float, open_low: bool = False) -> None:
    low = '(0' if open_low else '[0'
    ok = math.isfinite(value) and (value > 0 if open_low else value >= 0) and value <= 1
    _require(ok, name, value, f'{low}, 1]')


def _one_of(name: str, value: Any, accepted: tuple[str, ...]) -> None:
    _require(value in accepted, name, value, 'one of ' + ', '.join(accepted))


NUDGING_AURAS = ('text', 'authors2019')
LEADER_RULES = ('tightest', 'largest_lambda')
BOUND_ORDERS = ('safety_first', 'authors2019')
SAFETY_MODES = ('none', 'layer', 'filter')
EQ12_SPEEDS = ('time_gap', 'safe_distance')
LAYOUTS = ('uniform', 'authors2019')
DESIRED_SPEED_RULES = ('linear_y', 'zone_quadratic')
LOSS_MODELS = ('bernoulli', 'gilbert_elliott')
# The hold H of an imperfect radio (Radio.hold) defaults to the smallest H whose chance of
# H beacons in a row lost on one link is at most this (docs/safety.md, assumption H).
HOLD_RISK = 1e-9


ROAD_KINDS = ('ring', 'open')
# An open road is simulated on a ring this many times its length (docs/roads.md): with the
# vehicles on [0, L] and Delta < L, no two of them ever interact across the seam.
OPEN_RING_FACTOR = 4.0


def _points(name: str, value: Any) -> tuple[tuple[float, float], ...]:
    """A profile of (a, b) points as a tuple of float pairs, the first coordinate
    non-decreasing; ParameterError naming ``name`` otherwise."""
    try:
        out = tuple((float(a), float(b)) for a, b in value)
    except (TypeError, ValueError):
        raise ParameterError(f'{name}={value!r} is invalid: accepted is a list of '
                             '[x, value] pairs') from None
    _require(all(math.isfinite(a) and math.isfinite(b) for a, b in out)
             and all(p[0] <= q[0] for p, q in zip(out, out[1:])), name, value,
             'finite [x, value] pairs, x non-decreasing')
    return out


@dataclass(frozen=True)
class OnRamp:
    """An on-ramp of an open road: a merge zone on the right edge, fed by a ramp whose
    vehicles enter at its end (docs/roads.md).

    Attributes:
        x0: m, the ramp's end and the merge zone's start: ramp vehicles enter here.
        x1: m, the merge zone's end; the right edge tapers back to y = 0 from x1 on.
        width: m, the merge zone beside the carriageway, y in [-width, 0]. 3.4 m, a lane.
        taper: m, the length over which the right edge returns to y = 0 after x1.
        speed: m/s, the ramp vehicles' entry speed at most (the ramp's design speed).
    """

    x0: float
    x1: float
    width: float = 3.4
    taper: float = 50.0
    speed: float = 25.0

    def __post_init__(self) -> None:
        _non_negative('on_ramp.x0', self.x0)
        _require(math.isfinite(self.x1) and self.x1 > self.x0, 'on_ramp.x1', self.x1,
                 f'> x0 = {self.x0} m (finite)')
        _positive('on_ramp.width', self.width)
        _positive('on_ramp.taper', self.taper)
        _positive('on_ramp.speed', self.speed)


@dataclass(frozen=True)
class Road:
    """The road: the ring of Section 4.G, or an open motorway (docs/roads.md).

    Attributes:
        length: L in m. A ring: its length, x wraps modulo L. Paper: 1000 m. An open road:
            vehicles enter at x = 0 and leave at x = L.
        width: road width W in m; y = 0 is the right boundary, y = W the left one.
            Paper: 10.2 m (11.9 m in the widened scenario). With a ``profile``: W(0).
        kind: ``ring`` (Section 4.G) or ``open`` (a motorway with demand at its ends).
        profile: open roads: the width profile W(x) as [x, W] points in m (the left edge;
            linear between points, a repeated x a step, constant beyond the ends), e.g. a
            lane drop or a local widening; empty: W everywhere.
        on_ramps: open roads: the on-ramps (:class:`OnRamp`), their merge zones apart.
    """

    length: float = 1000.0
    width: float = 10.2
    kind: str = 'ring'
    profile: tuple[tuple[float, float], ...] = ()
    on_ramps: tuple[OnRamp, ...] = ()

    def __post_init__(self) -> None:
        _positive('road.length', self.length)
        _positive('road.width', self.width)
        _one_of('road.kind', self.kind, ROAD_KINDS)
        object.__setattr__(self, 'profile', _points('road.profile', self.profile))
        object.__setattr__(self, 'on_ramps', tuple(
            r if isinstance(r, OnRamp) else OnRamp(**dict(r)) for r in self.on_ramps))
        if self.kind == 'ring':
            _require(not self.profile and not self.on_ramps, 'road.kind', self.kind,
                     'open for a width profile or on-ramps (the ring has constant edges)')
            return
        if self.profile:
            _require(self.profile[0][1] == self.width, 'road.width', self.width,
                     f'the profile\'s first width ({self.profile[0][1]} m)')
            _require(all(w > 0 for _, w in self.profile), 'road.profile', self.profile,
                     'widths > 0')
        ramps = sorted(self.on_ramps, key=lambda r: r.x0)
        for r in ramps:
            _require(r.x1 + r.taper <= self.length, 'on_ramp.x1', r.x1,
                     f'<= L - taper = {self.length - r.taper} m (on the road)')
        for a, b in zip(ramps, ramps[1:]):
            _require(b.x0 > a.x1 + a.taper, 'on_ramp.x0', b.x0,
                     f'> {a.x1 + a.taper} m (after the merge zone before it)')

    @property
    def ring_length(self) -> float:
        """m: the ring the vehicles move on: L itself, or for an open road
        ``OPEN_RING_FACTOR`` L (vehicles on [0, L], the rest empty)."""
        return self.length if self.kind == 'ring' else OPEN_RING_FACTOR * self.length


@dataclass(frozen=True)
class Strategy:
    """The vehicle movement strategy of Section 4 (forces, potential, bounds).

    Attributes:
        c_x_ca: c_x^ca of eq. (1), m/s^2; also the deceleration in D_x (4.D). Left open by
            the paper; default 5.0, the authors' 2019 code for the nudging runs.
        c_y_ca: c_y^ca of eq. (2), m/s^2. Left open; default 1.0 as in the authors' code.
        gamma_x: nudging weight gamma_x of eq. (1), in [0, 1].
        gamma_y: nudging weight gamma_y of eq. (2), in [0, 1].
        n_rp: at most this many downstream vehicles repel (4.E). Paper: 6.
        n_ng: at most this many upstream vehicles nudge (4.E). Paper: 3 (0 = no nudging).
        time_gap_x: T^x of L_x = v_x T^x (4.D), s. Paper: 0.65 s.
        time_gap_y: T^y of L_y = |dv_y| T^y (4.D), s. Paper: 0.25 s.
        omega: omega of D_x (4.D), in [0, 1]. Paper: 0.3.
        eta: exponent of lambda = |f_x^rp|^eta (4.F, slip 5 of docs/model.md). Paper: 0.25.
        alpha: speed cap (1 + alpha) v_d of eq. (13). Paper: 0.2.
        beta: lateral speed cap |v_y| <= beta v_x of eq. (14), in (0, 1]. Paper: 0.3.
        ux_min: u_x^b-, most negative longitudinal acceleration, m/s^2. Paper: -4.5.
        ux_max: u_x^b+, largest longitudinal acceleration, m/s^2. Paper: 2.0.
        uy_max: u_y^b, largest lateral acceleration magnitude, m/s^2. Paper: 1.5.
        interaction_range: Delta of 4.C/4.E, m: only vehicles within this forward
            (backward) ring distance repel (nudge). Left open; default 450 m as in the
            authors' code. Must be < L/2 so that no vehicle is both ahead and behind.
        safety: what keeps the vehicles apart on top of the strategy (README, "Safety").
            ``none``: nothing (the strategy exactly as the paper writes it, with the slips
            of docs/model.md resolved, or as the authors' code does). ``layer``: the
            first safety layer, :mod:`tf_core.model.safety_layer` (bounds inside the
            strategy's; the road bound is then always the text's, ``boundary_speed_factor``
            1 and ``bound_order`` ``safety_first``, which its argument needs). ``filter``:
            the 2-D safety filter of :mod:`tf_core.safety.filter` on the strategy's
            output (docs/safety.md), crash-free by construction.
        guard_horizon: s; the layer guards pairs that could come to overlap laterally
            (longitudinally) within this time. Ours; 1.0 s (README, "Safety").
        filter_long_accel: m/s^2; the filter keeps a pair that is safe both ways
            longitudinally safe while the follower could still accelerate at this much,
            and laterally safe otherwise. None: u_x^b+ (a pair keeps L only where that
            costs the follower nothing).
        filter_human_reaction: s; the filter's reasonable worst case of a human driver
            (docs/mixed_traffic.md): it may go on this long at u_x^b+ and at its lateral
            speed before it brakes as a CAV's backup does. Ours: 1.0 s, above the human
            model's reaction time (``Traffic.reaction_time``, 0.6 s) and a step.
        sensing_range: m; how far a CAV's own sensors see a human driver (mixed traffic,
            docs/safety.md "Sensing range"); the CAVs share what they see, so a human is
            seen where some CAV's range reaches it, and the filter keeps the CAV safe
            against one in a stretch no CAV sees. Ours: 200 m, the reach of a long-range
            automotive radar (76-77 GHz LRR: up to 200 m).
        The fields below mirror what the authors' 2019 code does where it differs from
        the text (docs/model.md, "The authors' 2019 code"); each default is the text's.
        aura_margin_x: m added to the aura's flat longitudinal half-length
            (0.5 L_x + D_x). Text 0; the code 2.5 m.
        aura_margin_y: m added to the aura's flat lateral half-width D_y. Text 0; code 0.5.
        aura_ramp_margin_y: m added to the lateral ramp L_y. Text 0; code 0.5.
        nudging_aura: the aura that sizes the nudging force on a downstream ego from an
            upstream vehicle. ``text``: the upstream vehicle's repulsion aura (4.C);
            ``authors2019``: L_x from the nudged ego's own speed, D_x from the upstream
            speed alone (as if omega = 0 and the ego stood still), no lateral ramp but the
            margins.
        leader_rule: the leader j* of eq. (11). ``tightest``: the j in S^rp with the
            smallest zeta_j (the text); ``largest_lambda``: the j with the largest lambda,
            ties to the stronger repulsion (the code; no leader when every lambda is 0).
        leader_time_gap: s, the time gap of v_hat = min(dx / gap, v_j) in eq. (12); None
            means T^x (the text); the code 0.25 s.
        leader_speed_margin: m/s taken off v_j in eq. (12). Text 0; code 0.1 m/s.
        eq12_speed: the target speed v_hat of eq. (12). ``time_gap``: the text's
            min(dx / gap, v_j), with the gap and margin above. ``safe_distance`` (ours, the
            safety-aware strategy): the largest speed at which the vehicle could still stop
            behind j if j braked at the limit, the safety filter's longitudinal condition
            (docs/safety.md), so that car following works with the filter, not against it.
        boundary_speed_factor: the road-boundary bound of eq. (10) is computed for this
            multiple of the lateral speed towards the boundary. Text 1; code 1.05.
        bound_order: ``safety_first`` (ours: the road bound of eq. (10) wins over the
            technical range and eq. (14)) or ``authors2019`` (the code's order: road
            bound, then the technical range, then the lateral-speed cap of eq. (14), each
            overriding the one before). Only without the safety layer.
        The fields below are passing (ours, :mod:`tf_core.model.passing`, docs/model.md
        "Passing"; the family modifier ``+passing``), off by default.
        passing: seek the free space ahead (a lateral target), band-limited repulsion,
            the creep of eq. (14).
        passing_horizon: H, s: a candidate lateral position with a vehicle g m ahead at
            v_j is worth at most v_j + g / H (so a stopped vehicle far ahead counts).
        passing_decel: b_c, m/s^2: ... and at most sqrt(v_j^2 + 2 b_c g), the speed from
            which the ego could brake comfortably to v_j by then.
        passing_clearance: m, the lateral clearance that makes a vehicle's band: bodies
            closer than this laterally block each other's candidates and repel along x.
        passing_grid: m, the spacing of the candidate lateral positions.
        passing_margin: m/s, the gain in reachable speed a lateral move must promise
            before it starts (hysteresis).
        passing_lateral_cost: (m/s) per m of lateral travel taken off a candidate's speed.
        passing_lateral_speed: m/s, the lateral target speed towards a target.
        passing_lateral_accel: m/s^2, the lateral target speed is at most
            sqrt(2 a |dy|), so that a vehicle arrives at rest.
        passing_creep: m/s; while a target is set, eq. (14) caps |v_y| at
            beta max(v_x, creep): a stopped vehicle can steer out of a queue.
        passing_commit: m/s; a move under way faster than this laterally goes on without
            the margin.
        passing_path: m, the stretch of the lateral way ahead that must be free before
            the vehicle moves on.
        yield_range: m; a CAV up to this far ahead of an emergency vehicle whose band
            its own overlaps (with ``passing_clearance``) makes way: it heads for the
            nearer side of that band, as passing heads for its target (docs/mixed_traffic.md;
            ours; 0: no CAV makes way).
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
    safety: str = 'filter'
    guard_horizon: float = 1.0
    filter_long_accel: float | None = None
    filter_human_reaction: float = 1.0
    sensing_range: float = 200.0
    aura_margin_x: float = 0.0
    aura_margin_y: float = 0.0
    aura_ramp_margin_y: float = 0.0
    nudging_aura: str = 'text'
    leader_rule: str = 'tightest'
    leader_time_gap: float | None = None
    leader_speed_margin: float = 0.0
    eq12_speed: str = 'time_gap'
    boundary_speed_factor: float = 1.0
    bound_order: str = 'safety_first'
    passing: bool = False
    passing_horizon: float = 20.0
    passing_decel: float = 2.0
    passing_clearance: float = 0.15
    passing_grid: float = 0.2
    passing_margin: float = 5.0
    passing_lateral_cost: float = 2.0
    passing_lateral_speed: float = 1.0
    passing_lateral_accel: float = 0.3
    passing_creep: float = 1.0
    passing_commit: float = 0.2
    passing_path: float = 0.5
    yield_range: float = 150.0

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
        _one_of('strategy.safety', self.safety, SAFETY_MODES)
        _positive('strategy.guard_horizon', self.guard_horizon)
        _non_negative('strategy.filter_human_reaction', self.filter_human_reaction)
        _positive('strategy.sensing_range', self.sensing_range)
        if self.filter_long_accel is not None:
            _require(math.isfinite(self.filter_long_accel), 'strategy.filter_long_accel',
                     self.filter_long_accel, 'a finite number (m/s^2) or None')
        _non_negative('strategy.aura_margin_x', self.aura_margin_x)
        _non_negative('strategy.aura_margin_y', self.aura_margin_y)
        _non_negative('strategy.aura_ramp_margin_y', self.aura_ramp_margin_y)
        _one_of('strategy.nudging_aura', self.nudging_aura, NUDGING_AURAS)
        _one_of('strategy.leader_rule', self.leader_rule, LEADER_RULES)
        if self.leader_time_gap is not None:
            _positive('strategy.leader_time_gap', self.leader_time_gap)
        _non_negative('strategy.leader_speed_margin', self.leader_speed_margin)
        _one_of('strategy.eq12_speed', self.eq12_speed, EQ12_SPEEDS)
        _require(math.isfinite(self.boundary_speed_factor) and self.boundary_speed_factor >= 1,
                 'strategy.boundary_speed_factor', self.boundary_speed_factor, '>= 1 (finite)')
        _one_of('strategy.bound_order', self.bound_order, BOUND_ORDERS)
        _require(isinstance(self.passing, bool), 'strategy.passing', self.passing,
                 'true or false')
        for name in ('passing_horizon', 'passing_decel', 'passing_grid',
                     'passing_lateral_speed', 'passing_lateral_accel', 'passing_path'):
            _positive(f'strategy.{name}', getattr(self, name))
        for name in ('passing_clearance', 'passing_margin', 'passing_lateral_cost',
                     'passing_creep', 'passing_commit', 'yield_range'):
            _non_negative(f'strategy.{name}', getattr(self, name))

    @property
    def long_accel_threshold(self) -> float:
        """``filter_long_accel`` in m/s^2, u_x^b+ when it is None."""
        return self.ux_max if self.filter_long_accel is None else self.filter_long_accel

    @property
    def eq12_time_gap(self) -> float:
        """The time gap of eq. (12) in s: ``leader_time_gap``, or T^x when it is None."""
        return self.time_gap_x if self.leader_time_gap is None else self.leader_time_gap


@dataclass(frozen=True)
class Radio:
    """The V2V channel: who hears whose beacon, and when (docs/safety.md, "The radio").

    Every vehicle broadcasts its beacon (its state) every step. A receiver gets the beacon
    of a sender within ``range_m`` (ring distance at the sending step) unless the link
    loses it, ``latency`` steps after it was sent. The defaults are a perfect radio: every
    beacon of every vehicle within Delta, at once, which is what the vehicles knew before
    the radio existed (bit for bit).

    Attributes:
        range_m: m, the ring distance a beacon reaches; None: Delta
            (``Strategy.interaction_range``).
        loss: the chance that a beacon is lost on a link, in [0, 1). ``bernoulli``: each
            beacon on each link independently; ``gilbert_elliott``: the stationary loss of
            a two-state chain per link that loses every beacon in its bad state and none in
            its good one, with bad runs of ``burst`` steps on average.
        latency: steps between a beacon's sending and its delivery (an integer >= 0).
        loss_model: ``bernoulli`` or ``gilbert_elliott``.
        burst: mean length of a loss burst of ``gilbert_elliott``, steps (>= 1).
        hold: H, steps: the filter assumes a sender within range of a receiver for H
            sending steps in a row is heard at least once among them (assumption H of
            docs/safety.md). None: 1 for a loss-free radio (exact: a beacon not received
            was out of range), else the smallest H whose chance of H losses in a row on
            a link is at most ``HOLD_RISK`` (1e-9).
    """

    range_m: float | None = None
    loss: float = 0.0
    latency: int = 0
    loss_model: str = 'bernoulli'
    burst: float = 4.0
    hold: int | None = None

    def __post_init__(self) -> None:
        if self.range_m is not None:
            _positive('radio.range_m', self.range_m)
        _require(math.isfinite(self.loss) and 0.0 <= self.loss < 1.0, 'radio.loss', self.loss,
                 '[0, 1)')
        _require(isinstance(self.latency, int) and not isinstance(self.latency, bool)
                 and self.latency >= 0, 'radio.latency', self.latency, 'an integer >= 0')
        _one_of('radio.loss_model', self.loss_model, LOSS_MODELS)
        _require(math.isfinite(self.burst) and self.burst >= 1.0, 'radio.burst', self.burst,
                 '>= 1 (steps)')
        if self.hold is not None:
            _require(isinstance(self.hold, int) and not isinstance(self.hold, bool)
                     and self.hold >= 1, 'radio.hold', self.hold, 'an integer >= 1 (steps)')

    def reach(self, strategy: Strategy) -> float:
        """The range in m (Delta when ``range_m`` is None)."""
        return strategy.interaction_range if self.range_m is None else self.range_m

    def perfect(self, strategy: Strategy) -> bool:
        """Every vehicle gets every beacon within Delta at once (the frame is common
        knowledge: the safety filter's cooperative split of docs/safety.md applies)."""
        return (self.loss == 0.0 and self.latency == 0
                and self.reach(strategy) >= strategy.interaction_range)

    @property
    def hold_steps(self) -> int:
        """H in steps (see ``hold``)."""
        if self.hold is not None:
            return self.hold
        if self.loss == 0.0:
            return 1
        if self.loss_model == 'bernoulli':
            # loss^H <= risk
            return max(1, math.ceil(math.log(HOLD_RISK) / math.log(self.loss) - 1e-9))
        # a bad run of H or more steps starts with chance loss (1 - 1/burst)^(H - 1)
        stay = 1.0 - 1.0 / self.burst
        if stay <= 0.0:
            return 2 if self.loss > HOLD_RISK else 1
        return max(1, 1 + math.ceil(math.log(HOLD_RISK / self.loss) / math.log(stay) - 1e-9))


@dataclass(frozen=True)
class Traffic:
    """Who drives the vehicles (docs/mixed_traffic.md): the CAVs' share, and the human
    driver the others have.

    A human keeps to virtual lanes ``lane_width`` m wide, follows by the Intelligent
    Driver Model (IDM, Treiber, Hennecke & Helbing 2000, Phys. Rev. E 62, 1805; its
    Table I calibration: ``idm_*``) with the reaction time and the estimation errors of
    the Human Driver Model (HDM, Treiber, Kesting & Helbing 2006, Physica A 360, 71:
    ``reaction_time``, ``distance_error``, ``inverse_ttc_error``, ``error_time``), and
    changes lanes by MOBIL (Kesting, Treiber & Helbing 2007, Transp. Res. Rec. 1999, 86:
    ``politeness``, ``safe_decel``, ``change_threshold``, ``keep_right_bias``). It
    neither nudges nor answers nudging, runs no safety filter and sends no beacon.

    Attributes:
        cav_share: the CAVs' share of the vehicles, in [0, 1]; the others are human
            (round((1 - share) n) of them, drawn from the run's seed).
        idm_accel: a, m/s^2, the IDM's maximum acceleration.
        idm_decel: b, m/s^2, its comfortable deceleration.
        idm_time_gap: T, s, its desired time gap.
        idm_jam_gap: s_0, m, its minimum gap.
        idm_delta: delta, its acceleration exponent.
        reaction_time: T', s: a human's command is the IDM's on what it saw T' ago
            (the HDM's delay, rounded to whole steps).
        distance_error: V_s, the relative error of the gaps it estimates (HDM).
        inverse_ttc_error: sigma_r, 1/s, the error of the inverse time to collision it
            estimates (HDM).
        error_time: tau, s, the correlation time of both errors (Wiener processes).
        politeness: p of MOBIL.
        safe_decel: b_safe, m/s^2: no lane change that makes the new follower brake
            harder (MOBIL's safety criterion).
        change_threshold: Delta a_th, m/s^2, MOBIL's threshold.
        keep_right_bias: Delta a_bias, m/s^2, MOBIL's bias towards the right lane.
        lane_width: m, the virtual lanes' width (centres at lane_width (l + 1/2)).
        lateral_speed: m/s, the lateral speed of a lane change and of keeping the lane.
        truck_share: the share of the vehicles that are trucks, in [0, 1), drawn from the
            run's seed apart from who drives them (a CAV or a human).
        truck_length_min, truck_length_max: m; a truck's length is uniform between them,
            its width ``truck_width`` m: the authors' code's buses (12-17 m x 2.5 m,
            its ``BUS_RATIO``).
        truck_accel, truck_brake: m/s^2, a truck's acceleration and braking limits
            (ours: a loaded truck's, below a car's u_x^b+ and -u_x^b-); the IDM's a and b
            lie below them, so a human truck drives by the same IDM within them.
        truck_speed: m/s, a truck's desired speed at most (90 km/h, the speed limiter of
            heavy vehicles in the EU).
        emergency: how many of the CAV cars are emergency vehicles (an integer >= 0): a
            desired speed of ``emergency_speed`` m/s (ours: 144 km/h), and the CAVs ahead
            of one make way (``Strategy.yield_range``).
    """

    cav_share: float = 1.0
    idm_accel: float = 0.73
    idm_decel: float = 1.67
    idm_time_gap: float = 1.6
    idm_jam_gap: float = 2.0
    idm_delta: float = 4.0
    reaction_time: float = 0.6
    distance_error: float = 0.1
    inverse_ttc_error: float = 0.01
    error_time: float = 20.0
    politeness: float = 0.5
    safe_decel: float = 4.0
    change_threshold: float = 0.1
    keep_right_bias: float = 0.3
    lane_width: float = 3.4
    lateral_speed: float = 1.0
    truck_share: float = 0.0
    truck_length_min: float = 12.0
    truck_length_max: float = 17.0
    truck_width: float = 2.5
    truck_accel: float = 1.0
    truck_brake: float = 3.5
    truck_speed: float = 25.0
    emergency: int = 0
    emergency_speed: float = 40.0

    def __post_init__(self) -> None:
        _unit_interval('traffic.cav_share', self.cav_share)
        _require(math.isfinite(self.truck_share) and 0.0 <= self.truck_share < 1.0,
                 'traffic.truck_share', self.truck_share, '[0, 1)')
        for name in ('truck_length_min', 'truck_width', 'truck_accel', 'truck_brake',
                     'truck_speed'):
            _positive(f'traffic.{name}', getattr(self, name))
        _require(isinstance(self.emergency, int) and not isinstance(self.emergency, bool)
                 and self.emergency >= 0, 'traffic.emergency', self.emergency,
                 'an integer >= 0')
        _positive('traffic.emergency_speed', self.emergency_speed)
        _require(self.truck_length_max >= self.truck_length_min, 'traffic.truck_length_max',
                 self.truck_length_max, f'>= truck_length_min ({self.truck_length_min} m)')
        for name in ('idm_accel', 'idm_decel', 'idm_time_gap', 'idm_delta', 'error_time',
                     'safe_decel', 'lane_width', 'lateral_speed'):
            _positive(f'traffic.{name}', getattr(self, name))
        for name in ('idm_jam_gap', 'reaction_time', 'distance_error', 'inverse_ttc_error',
                     'change_threshold', 'keep_right_bias'):
            _non_negative(f'traffic.{name}', getattr(self, name))
        _unit_interval('traffic.politeness', self.politeness)

    @property
    def mixed(self) -> bool:
        """Some vehicles are human-driven, trucks or emergency vehicles."""
        return self.cav_share < 1.0 or self.truck_share > 0.0 or self.emergency > 0


# Table 1 of the paper: (length, width) in m of the six dimension classes.
VEHICLE_CLASSES: tuple[tuple[float, float], ...] = (
    (3.20, 1.60), (3.90, 1.70), (4.25, 1.80), (4.55, 1.82), (4.60, 1.77), (5.15, 1.84),
)


@dataclass(frozen=True)
class Placement:
    """Initial placement of Section 4.G (slip 4 and the decisions of docs/model.md).

    Attributes:
        zone_width: lateral width of one initial zone ("lane"), m. The number of zones is
            ``max(1, floor(W / zone_width))`` (3 on 10.2 m and on 11.9 m), raised while the
            vehicles of one zone cannot fit longitudinally (see :mod:`tf_core.sim.placement`).
        jitter: half-width of the uniform lateral jitter phi, m. Paper: 0.5 m. It is shrunk
            when zones are so narrow that neighbouring zones could overlap laterally.
        min_gap: smallest bumper-to-bumper gap at t = 0 inside a zone, m. Left open; 0.5 m
            so that no two vehicles touch at t = 0.
        vd_min: desired speed at y(0) = 0, m/s. Paper: 25.
        vd_max: desired speed at y(0) = W, m/s. Paper: 35. v_d = vd_min + (vd_max - vd_min)
            y(0) / W keeps the paper's [25, 35] m/s range on the widened road too.
        classes: the (length, width) classes drawn uniformly (Table 1).
        layout: ``uniform`` (ours, above: uniform placement without overlaps, lateral
            jitter) or ``authors2019`` (the authors' code: round(W / zone_width) zones,
            vehicle i in zone i mod z at y = zone_edge_offset + zone_width l + w / 2 without
            jitter, packed along its zone behind ``min_gap`` buffers and the rest of the
            ring shared out in normalised uniform weights); see :mod:`tf_core.sim.placement`.
        zone_edge_offset: m, the authors' layout: gap between a zone's lower edge and its
            vehicles' right sides. The code: 0.5 m.
        desired_speed_rule: ``linear_y`` (the text, above) or ``zone_quadratic`` (the code:
            v_d = ceil(vd_min + (vd_max - vd_min) ((l + 1) / z)^2) + U[0, vd_spread] for
            zone l = 0..z-1 of z).
        vd_spread: m/s, the width of the uniform draw of ``zone_quadratic``. The code: 2.
    """

    zone_width: float = 3.4
    jitter: float = 0.5
    min_gap: float = 0.5
    vd_min: float = 25.0
    vd_max: float = 35.0
    classes: tuple[tuple[float, float], ...] = VEHICLE_CLASSES
    layout: str = 'uniform'
    zone_edge_offset: float = 0.5
    desired_speed_rule: str = 'linear_y'
    vd_spread: float = 2.0

    def __post_init__(self) -> None:
        _one_of('placement.layout', self.layout, LAYOUTS)
        _non_negative('placement.zone_edge_offset', self.zone_edge_offset)
        _one_of('placement.desired_speed_rule', self.desired_speed_rule, DESIRED_SPEED_RULES)
        _non_negative('placement.vd_spread', self.vd_spread)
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
class Incident:
    """Vehicles that break down (docs/model.md, "Incidents").

    From the state at step ``step`` on, each of ``vehicles`` takes the backup command of
    docs/safety.md (brake at u_x^b- to a stop, bring v_y to 0) and stays stopped; the
    others see it in the frame like any vehicle.

    Attributes:
        step: the step of the breakdown, an integer >= 0 (0: stopped from the start).
        vehicles: the vehicle ids that break down, integers >= 0, at least one.
    """

    step: int
    vehicles: tuple[int, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, 'vehicles', tuple(self.vehicles))
        _require(isinstance(self.step, int) and not isinstance(self.step, bool)
                 and self.step >= 0, 'incident.step', self.step, 'an integer >= 0')
        _require(len(self.vehicles) > 0 and all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0
            for v in self.vehicles), 'incident.vehicles', self.vehicles,
            'one or more vehicle ids, integers >= 0')


def parse_incident(text: str) -> Incident:
    """The Incident of ``STEP:ID[,ID...]`` (the command lines' ``--incident``), e.g.
    ``500:0`` or ``500:0,7,31``; ParameterError naming the accepted form otherwise."""
    match = re.fullmatch(r'\s*(\d+)\s*:\s*(\d+(?:\s*,\s*\d+)*)\s*', text)
    if match is None:
        raise ParameterError(f'incident={text!r} is invalid: accepted form is '
                             'STEP:ID[,ID...], e.g. 500:0 or 500:0,7')
    return Incident(step=int(match.group(1)),
                    vehicles=tuple(int(v) for v in match.group(2).split(',')))


@dataclass(frozen=True)
class Obstacle:
    """A stationary rectangle on the road, e.g. the authors' lane-drop block.

    In the state it is one more vehicle, after the n vehicles of the run, at rest with a
    zero desired speed and always the backup command (docs/model.md, "Incidents"); the
    vehicles are placed around it at t = 0. It is not counted as a vehicle in densities,
    speeds or flows.

    Attributes:
        x: the centre along the ring, m (taken modulo L).
        y: the centre across the road, m (0 = the right edge).
        length, width: m, > 0.
    """

    x: float
    y: float
    length: float
    width: float

    def __post_init__(self) -> None:
        _require(math.isfinite(self.x), 'obstacle.x', self.x, 'a finite position in m')
        _require(math.isfinite(self.y), 'obstacle.y', self.y, 'a finite position in m')
        _positive('obstacle.length', self.length)
        _positive('obstacle.width', self.width)


def lane_drop(road: Road) -> Obstacle:
    """The authors' lane-drop block on ``road``: 0.25 L long and 3.0 m wide, standing
    still (their ``lanedrop`` option; docs/model.md). Ours puts it against the right edge,
    from x = 0 to 0.25 L, ahead of the detector at L / 2."""
    return Obstacle(x=0.125 * road.length, y=1.5, length=0.25 * road.length, width=3.0)


@dataclass(frozen=True)
class Demand:
    """What arrives at an open road's boundaries, veh/h, as time profiles (docs/roads.md).

    A profile is a list of [t, q] points, t in s from the start, q in veh/h: linear
    between points (a linear ramp), a repeated t a step, constant beyond the ends (one
    point: a constant demand). Arrivals are a Poisson process of that rate, drawn from the
    run's seed; each vehicle draws its class and desired speed as the placement of 4.G
    does (``Scenario.placement``).

    Attributes:
        upstream: the demand at the upstream end x = 0; empty: none.
        ramps: one profile per on-ramp, in the order of ``Road.on_ramps``.
    """

    upstream: tuple[tuple[float, float], ...] = ()
    ramps: tuple[tuple[tuple[float, float], ...], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, 'upstream', _points('demand.upstream', self.upstream))
        object.__setattr__(self, 'ramps', tuple(
            _points(f'demand.ramps[{k}]', r) for k, r in enumerate(self.ramps)))
        for name, profile in [('demand.upstream', self.upstream)] + [
                (f'demand.ramps[{k}]', r) for k, r in enumerate(self.ramps)]:
            _require(all(t >= 0 and q >= 0 for t, q in profile), name, profile,
                     '[t, q] points with t >= 0 s and q >= 0 veh/h')

    @property
    def empty(self) -> bool:
        """No demand anywhere (the ring's)."""
        return not self.upstream and not self.ramps


@dataclass(frozen=True)
class Detectors:
    """The measurement of an open road (docs/roads.md): detectors and the heat map's cells.

    Attributes:
        spacing: m; detectors stand at x = spacing, 2 spacing, ... < L.
        interval: s; the aggregation interval of the detectors and of the heat map.
        cell: m; the heat map's cells along the road (Edie's flow, density and speed over
            cell x interval).
    """

    spacing: float = 250.0
    interval: float = 60.0
    cell: float = 100.0

    def __post_init__(self) -> None:
        _positive('detectors.spacing', self.spacing)
        _positive('detectors.interval', self.interval)
        _positive('detectors.cell', self.cell)


@dataclass(frozen=True)
class Scenario:
    """One scenario of the experiment: a named combination of the parameter sets, and
    what happens on the road besides the strategy (incidents, obstacles)."""

    name: str
    strategy: Strategy = field(default_factory=Strategy)
    road: Road = field(default_factory=Road)
    placement: Placement = field(default_factory=Placement)
    measurement: Measurement = field(default_factory=Measurement)
    radio: Radio = field(default_factory=Radio)
    incidents: tuple[Incident, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    demand: Demand = field(default_factory=Demand)
    detectors: Detectors = field(default_factory=Detectors)
    traffic: Traffic = field(default_factory=Traffic)

    def __post_init__(self) -> None:
        if self.road.kind == 'open':
            self._check_open()
        else:
            _require(self.demand.empty, 'demand', self.demand,
                     'none on a ring (road.kind open for a demand)')
        for ob in self.obstacles:
            _require(0.0 <= ob.y - 0.5 * ob.width and ob.y + 0.5 * ob.width <= self.road.width,
                     'obstacle.y', ob.y, f'[width / 2, W - width / 2] = [{0.5 * ob.width}, '
                     f'{self.road.width - 0.5 * ob.width}] m (on the road)')
            _require(ob.length < self.road.length, 'obstacle.length', ob.length,
                     f'(0, L = {self.road.length}) m')
        _require(self.radio.perfect(self.strategy) or self.strategy.safety != 'layer',
                 'strategy.safety', self.strategy.safety,
                 "none or filter with an imperfect radio (the safety layer assumes every "
                 "vehicle sees the same frame)")
        _require(self.strategy.interaction_range < 0.5 * self.road.ring_length,
                 'strategy.interaction_range', self.strategy.interaction_range,
                 f'(0, L/2 = {0.5 * self.road.ring_length}) m')
        widest = max(w for _, w in self.placement.classes)
        _require(widest < self.road.width, 'road.width', self.road.width,
                 f'> the widest vehicle class ({widest} m)')
        if self.traffic.mixed:
            t = self.traffic
            name, value = (('traffic.cav_share', t.cav_share) if t.cav_share < 1.0
                           else ('traffic.truck_share', t.truck_share) if t.truck_share
                           else ('traffic.emergency', t.emergency))
            _require(self.road.kind == 'ring' and self.radio.perfect(self.strategy)
                     and not self.incidents and not self.obstacles
                     and self.strategy.safety != 'layer', name, value,
                     'its default except on a ring with the perfect radio, no incidents or '
                     'obstacles and safety none or filter (human drivers and trucks are not '
                     'on open roads, imperfect radios, incidents or the safety layer yet)')
            _require(t.lane_width >= max(widest, t.truck_width), 'traffic.lane_width',
                     t.lane_width, f'>= the widest vehicle ({max(widest, t.truck_width)} m)')
            _require(t.truck_brake <= -self.strategy.ux_min and t.truck_accel
                     <= self.strategy.ux_max, 'traffic.truck_brake', t.truck_brake,
                     f'<= -u_x^b- ({-self.strategy.ux_min}), with truck_accel <= u_x^b+ '
                     f'({self.strategy.ux_max})')

    def _check_open(self) -> None:
        """The conditions of an open road (docs/roads.md)."""
        road = self.road
        _require(self.radio.perfect(self.strategy), 'radio', self.radio,
                 'the perfect radio on an open road')
        _require(not self.incidents and not self.obstacles, 'incidents', self.incidents,
                 'none on an open road (nor obstacles)')
        # vehicles live on [0, L] of a ring of OPEN_RING_FACTOR L: the seam is out of reach
        _require(self.strategy.interaction_range < road.length, 'strategy.interaction_range',
                 self.strategy.interaction_range, f'(0, L = {road.length}) m on an open road')
        _require(len(self.demand.ramps) == len(road.on_ramps), 'demand.ramps',
                 self.demand.ramps, f'one profile per on-ramp ({len(road.on_ramps)})')
        narrowest = min([w for _, w in road.profile] or [road.width])
        widest = max(w for _, w in self.placement.classes)
        _require(widest < narrowest, 'road.profile', road.profile,
                 f'widths > the widest vehicle class ({widest} m) everywhere')
        for ramp in road.on_ramps:
            _require(widest < ramp.width, 'on_ramp.width', ramp.width,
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
            if key in ('incidents', 'obstacles'):
                kind = Incident if key == 'incidents' else Obstacle
                kwargs[key] = tuple(v if isinstance(v, kind) else kind(**dict(v))
                                    for v in value)
                continue
            if key not in ('strategy', 'road', 'placement', 'measurement', 'radio', 'demand',
                           'detectors', 'traffic'):
                raise ParameterError(f'unknown parameter group {key!r}: accepted are '
                                     'name, strategy, road, placement, measurement, radio, '
                                     'incidents, obstacles, demand, detectors, traffic')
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


@functools.lru_cache(maxsize=1)
def _presets() -> dict[str, Any]:
    text = resources.files('tf_core').joinpath('presets/scenarios.yaml').read_text()
    return yaml.safe_load(text)


def family_names() -> list[str]:
    """Names of the preset families, in the order of ``presets/scenarios.yaml``.

    Variant families (``F+D``, ``F-D_text``; :func:`family_overrides`) are accepted too.
    """
    return list(_presets()['families'])


def difference_names() -> list[str]:
    """The known differences between the authors' 2019 code and the text, in order."""
    return list(_presets()['differences'])


_VARIANT = re.compile(r'([+-])([a-z0-9_]+)')


def family_overrides(family: str) -> dict[str, dict[str, Any]]:
    """Scenario name -> group overrides of the defaults that make up ``family``.

    A family is a preset family, optionally followed by variants: ``+D`` adds difference
    (or modifier) D, ``-D_text`` sets the fields of difference D back to the text's values
    (those of family ``paper``), applied left to right, e.g. ``authors2019-omega_text`` or
    ``paper+omega+aura_margins``.
    """
    presets = _presets()
    families, diffs = presets['families'], presets['differences']
    changes = {**diffs, **presets['modifiers']}
    head = re.match(r'[a-z0-9_]+', family)
    base = head.group(0) if head else ''
    rest = family[len(base):]
    if base not in families or _VARIANT.sub('', rest):
        raise ParameterError(
            f'unknown preset family {family!r}: accepted are ' + ', '.join(families)
            + ', each optionally followed by +D or -D_text with D one of '
            + ', '.join(changes))
    entry = families[base]
    if 'from' in entry:
        out = family_overrides(entry['from'] + ''.join(f'+{d}' for d in entry['with']))
    else:
        out = {name: _merge({}, groups) for name, groups in entry.items()}
    for sign, name in _VARIANT.findall(rest):
        key = name[:-len('_text')] if sign == '-' else name
        if key not in (changes if sign == '+' else diffs) or (
                sign == '-' and not name.endswith('_text')):
            raise ParameterError(f'unknown variant {sign}{name} of family {base!r}: accepted '
                                 'are ' + ', '.join([f'+{d}' for d in changes]
                                                    + [f'-{d}_text' for d in diffs]))
        for scenario in out:
            groups = changes[key].get(scenario, changes[key].get('*', {}))
            if sign == '-':
                groups = _text_values(scenario, groups)
            out[scenario] = _merge(out[scenario], groups)
    return out


def _merge(into: dict[str, Any], groups: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    out = {g: dict(v) for g, v in into.items()}
    for group, values in groups.items():
        out.setdefault(group, {}).update(values)
    return out


def _text_values(scenario: str, groups: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The text's (family paper's) values of the fields named in ``groups``."""
    text = load_scenario(scenario, 'paper')
    return {group: {f: getattr(getattr(text, group), f) for f in values}
            for group, values in groups.items()}


def scenario_names(family: str = 'paper') -> list[str]:
    """Names of the scenarios in one preset family (see :func:`family_overrides`): the
    ring's four."""
    return list(family_overrides(family))


def road_names() -> list[str]:
    """Names of the open-road presets (section ``roads`` of ``presets/scenarios.yaml``);
    each takes its strategy from a family's ring scenario (:func:`load_scenario`)."""
    return list(_presets()['roads'])


def road_family(name: str) -> str:
    """The family an open-road preset runs with unless another is named."""
    return _presets()['roads'][name]['family']


def load_scenario(name: str, family: str | None = None, **overrides: Any) -> Scenario:
    """The preset scenario ``name`` of ``family``, with optional group overrides.

    ``name`` is a ring scenario of the family (:func:`scenario_names`; family None:
    ``paper``) or an open road (:func:`road_names`): the family's scenario the road names
    under ``strategy_of`` gives the strategy and the vehicles (placement), the road its
    geometry, demand, measurement and detectors (family None: the road's own ``family``).
    """
    roads = _presets()['roads']
    if name in roads:
        entry = roads[name]
        groups = family_overrides(family or entry['family'])[entry['strategy_of']]
        groups = _merge(groups, {g: v for g, v in entry.items()
                                 if g not in ('family', 'strategy_of')})
    else:
        known = family_overrides(family or 'paper')
        if name not in known:
            raise ParameterError(f'unknown scenario {name!r}: accepted are '
                                 + ', '.join(list(known) + list(roads)))
        groups = known[name]
    scenario = Scenario(name=name).replace(**groups)
    return scenario.replace(**overrides) if overrides else scenario
