"""Initial state of Section 4.G: zones, jitter, uniform placement without overlaps, v_d.

Every draw comes from one ``numpy.random.Generator`` seeded with the run's seed, in a fixed
order, so a (scenario, n, seed) triple always yields the same vehicles.

Zones (slip 4 and the decisions of docs/model.md): z zones of equal width W / z, centred
at W (l - 1/2) / z, l = 1..z (1.7, 5.1, 8.5 m on the 10.2 m road). z starts at
floor(W / zone_width), the whole "lanes" the road holds (3 on 10.2 m and on 11.9 m), and
grows while one zone's vehicles (longest class plus the minimum gap each) cannot fit in
the ring length. The lateral jitter is shrunk to
(W / z - w_max) / 2 when zones get so narrow that neighbours could overlap, so vehicles of
different zones never overlap and every vehicle is fully on the road. If even the largest
number of zones that keeps that true cannot hold n vehicles, the scenario is refused.

Obstacles (``Scenario.obstacles``): a zone whose vehicles could come within
``OBSTACLE_CLEARANCE`` of an obstacle laterally is filled along the arc of the ring the
obstacle leaves free (``min_gap`` from each of its ends) instead of the whole ring; the
obstacles follow the n vehicles in the state, as vehicles n, n + 1, ... at rest.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import ParameterError, Scenario
from ..state import VehicleState
from .kinds import with_trucks

# m: vehicles of a zone that could come closer than this to an obstacle laterally are placed
# beside it only along the free arc (the safety filter needs a positive lateral gap for a
# pair side by side to be laterally safe).
OBSTACLE_CLEARANCE = 0.1


def zone_layout(scenario: Scenario, n: int) -> tuple[int, float]:
    """(number of zones, lateral jitter half-width in m) for n vehicles; see module doc."""
    road, place, traffic = scenario.road, scenario.placement, scenario.traffic
    longest = max(length for length, _ in place.classes)
    widest = max(width for _, width in place.classes)
    if traffic.truck_share > 0.0:
        longest = max(longest, traffic.truck_length_max)
        widest = max(widest, traffic.truck_width)
    z_max = max(1, math.floor(road.width / widest))
    z = min(max(1, math.floor(road.width / place.zone_width + 1e-9)), z_max)
    while z < z_max and math.ceil(n / z) * (longest + place.min_gap) > road.length:
        z += 1
    if math.ceil(n / z) * (longest + place.min_gap) > road.length:
        capacity = z * math.floor(road.length / (longest + place.min_gap))
        raise ParameterError(f'n={n} is invalid: accepted range is [1, {capacity}] vehicles '
                             f'on a {road.length} m x {road.width} m road')
    jitter = min(place.jitter, max(0.0, 0.5 * (road.width / z - widest)))
    return z, jitter


def initial_state(scenario: Scenario, n: int, seed: int) -> VehicleState:
    """The n vehicles at t = 0 (all at rest), drawn from ``seed``.

    ``Placement.layout`` picks the rule: ``uniform`` (module doc) or ``authors2019``
    (:func:`_authors2019_state`).

    Args:
        scenario: the scenario (road, placement).
        n: number of vehicles, >= 1.
        seed: the run's seed (any non-negative integer).
    """
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError(f'n={n!r} is invalid: accepted range is an integer >= 1')
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f'seed={seed!r} is invalid: accepted range is an integer >= 0')
    if scenario.placement.layout == 'authors2019':
        state = _authors2019_state(scenario, int(n), int(seed))
        return with_obstacles(scenario, state)
    road, place = scenario.road, scenario.placement
    z, jitter = zone_layout(scenario, int(n))
    rng = np.random.default_rng(int(seed))
    classes = np.asarray(place.classes, dtype=float)
    kind = rng.integers(0, classes.shape[0], size=n)                 # Table 1, uniform
    length, width, truck = with_trucks(scenario, n, seed, classes[kind, 0],
                                       classes[kind, 1])
    zone = rng.permutation(n) % z                                    # equal division
    centre = road.width * (zone + 0.5) / z
    y = centre + rng.uniform(-jitter, jitter, size=n)                # y_l + phi
    x = np.empty(n)
    widest = max(w for _, w in place.classes)
    for lane in range(z):
        members = np.flatnonzero(zone == lane)
        centre_l = road.width * (lane + 0.5) / z
        arc = free_arc(scenario, centre_l - jitter - 0.5 * widest,
                       centre_l + jitter + 0.5 * widest)
        if arc is None:
            x[members] = _place_on_ring(rng, length[members], road.length, place.min_gap)
        else:
            x[members] = _place_on_arc(rng, length[members], *arc, road.length,
                                       place.min_gap)
    vd = truck_speeds(scenario, truck, desired_speeds(scenario, y, zone, z, rng))
    state = VehicleState(vehicle_id=np.arange(n, dtype=np.int64), x=x, y=y,
                         vx=np.zeros(n), vy=np.zeros(n), length=length, width=width,
                         desired_speed=vd)
    return with_obstacles(scenario, state)


def free_arc(scenario: Scenario, y_low: float, y_high: float) -> tuple[float, float] | None:
    """(start, length) in m of the ring arc free for vehicles spanning [y_low, y_high]
    laterally: from ``min_gap`` past the front of the one obstacle in their way to
    ``min_gap`` before its back; None when no obstacle is in their way. ParameterError
    if two are."""
    road, gap = scenario.road, scenario.placement.min_gap
    hit = [ob for ob in scenario.obstacles
           if ob.y - 0.5 * ob.width < y_high + OBSTACLE_CLEARANCE
           and ob.y + 0.5 * ob.width > y_low - OBSTACLE_CLEARANCE]
    if not hit:
        return None
    if len(hit) > 1:
        raise ParameterError(f'obstacles={scenario.obstacles!r} are invalid: at most one '
                             'obstacle may lie across one initial zone')
    ob = hit[0]
    start = (ob.x + 0.5 * ob.length + gap) % road.length
    return start, road.length - ob.length - 2.0 * gap


def _place_on_arc(rng: np.random.Generator, lengths: np.ndarray, start: float, arc: float,
                  ring: float, min_gap: float) -> np.ndarray:
    """Centres of vehicles placed uniformly at random without overlaps along the arc
    [start, start + arc) of a ring of length ``ring`` (as :func:`_place_on_ring`, with the
    arc's ends as fixed walls)."""
    m = lengths.size
    if m == 0:
        return np.empty(0)
    free = arc - lengths.sum() - (m - 1) * min_gap
    if free < 0.0:
        raise ParameterError(f'n={m} vehicles in one zone is invalid: the {arc:g} m an '
                             'obstacle leaves free cannot hold them')
    order = rng.permutation(m)
    cuts = np.sort(rng.uniform(0.0, free, size=m))
    extra = np.diff(np.concatenate([[0.0], cuts]))
    ordered_len = lengths[order]
    rear = (start + np.cumsum(extra) + min_gap * np.arange(m)
            + np.concatenate([[0.0], np.cumsum(ordered_len)[:-1]]))
    centres = np.empty(m)
    centres[order] = np.mod(rear + 0.5 * ordered_len, ring)
    return centres


def with_obstacles(scenario: Scenario, state: VehicleState) -> VehicleState:
    """The state with the scenario's obstacles appended as vehicles n, n + 1, ...: at
    rest, zero desired speed (the same state when there are none)."""
    obs = scenario.obstacles
    if not obs:
        return state
    n, m = state.n, len(obs)
    extra = {'vehicle_id': np.arange(n, n + m, dtype=np.int64),
             'x': np.array([ob.x % scenario.road.length for ob in obs]),
             'y': np.array([ob.y for ob in obs]), 'vx': np.zeros(m), 'vy': np.zeros(m),
             'length': np.array([ob.length for ob in obs]),
             'width': np.array([ob.width for ob in obs]), 'desired_speed': np.zeros(m)}
    return VehicleState(**{name: np.concatenate([getattr(state, name), extra[name]])
                           for name in extra})


def _place_on_ring(rng: np.random.Generator, lengths: np.ndarray, ring: float,
                   min_gap: float) -> np.ndarray:
    """Centres of vehicles placed uniformly at random on a ring without overlaps.

    The free length F = ring - sum(l) - m * min_gap is cut at m sorted uniform points; the
    pieces become the extra gaps, in a random order of vehicles, from a uniform offset.
    This is the uniform distribution over non-overlapping arrangements in that order.
    """
    m = lengths.size
    if m == 0:
        return np.empty(0)
    free = ring - lengths.sum() - m * min_gap
    if free < 0.0:
        raise ParameterError(f'n={m} vehicles in one zone is invalid: their lengths and gaps '
                             f'({ring - free:g} m) exceed the {ring:g} m ring')
    order = rng.permutation(m)
    cuts = np.sort(rng.uniform(0.0, free, size=m))
    extra = np.diff(np.concatenate([[0.0], cuts]))                  # gaps before each car
    offset = rng.uniform(0.0, ring)
    ordered_len = lengths[order]
    rear = offset + np.cumsum(extra + min_gap) + np.concatenate([[0.0],
                                                                 np.cumsum(ordered_len)[:-1]])
    centres = np.empty(m)
    centres[order] = np.mod(rear + 0.5 * ordered_len, ring)
    return centres


def _c_round(value: float) -> int:
    """C's round(): halves away from zero (Python's round() takes halves to even)."""
    return math.floor(value + 0.5)


def authors2019_zones(scenario: Scenario, length: np.ndarray) -> tuple[int, float]:
    """(number of zones z, lateral pitch in m) of the authors' layout for these lengths.

    The code takes z = round(W / zone_width) zones of pitch zone_width. Where the top zone
    would not lie fully on the road (on 11.9 m, 3.5 rounds to 4 and the code's fourth zone
    reaches 12.5 m), we keep the z zones but spread them evenly: pitch
    (W - 2 offset - w_max) / (z - 1), every vehicle on the road. Where a zone cannot hold
    its vehicles (i mod z) with their ``min_gap`` buffers, the code overfills the ring; we
    raise z instead, spread evenly too. The pitch is never below w_max, so zones never
    overlap laterally; ParameterError if even the most zones cannot hold the vehicles.
    """
    road, place = scenario.road, scenario.placement
    widest = max(width for _, width in place.classes)
    room = road.width - place.zone_edge_offset - widest      # top zone's highest lower edge
    spread = room - place.zone_edge_offset                   # the same, offset on both sides
    z_max = 1 + math.floor(spread / widest + 1e-9)
    z = min(max(1, _c_round(road.width / place.zone_width)), z_max)
    fits_pitch = z == 1 or place.zone_width * (z - 1) <= room
    pitch = place.zone_width if fits_pitch else spread / (z - 1)
    while not _zones_hold(length, z, place.min_gap, road.length):
        if z >= z_max:
            raise ParameterError(f'n={length.size} is invalid: the authors\' layout cannot '
                                 f'hold these vehicles on a {road.length} m x {road.width} m '
                                 f'road in at most {z_max} zones')
        z += 1
        pitch = spread / (z - 1)
    return z, pitch


def _zones_hold(length: np.ndarray, z: int, min_gap: float, ring: float) -> bool:
    return all(length[lane::z].sum() + length[lane::z].size * min_gap <= ring
               for lane in range(z))


def _authors2019_state(scenario: Scenario, n: int, seed: int) -> VehicleState:
    """The initial state as the authors' code draws it (``Placement.layout='authors2019'``).

    Vehicle i goes to zone l = i mod z (:func:`authors2019_zones`) at
    y = zone_edge_offset + l pitch + w / 2, no jitter. Along its zone, vehicles are packed
    in index order, each ``min_gap`` behind the one before, from x = 0; the rest of the
    ring (up to the last one's front) is shared out with weights u_k / sum(u), u_k ~ U[0, 1]
    drawn per vehicle, vehicle k moving by the cumulative share up to and including its
    own. Desired speeds follow ``Placement.desired_speed_rule``.
    """
    road, place = scenario.road, scenario.placement
    rng = np.random.default_rng(seed)
    classes = np.asarray(place.classes, dtype=float)
    kind = rng.integers(0, classes.shape[0], size=n)
    length, width, truck = with_trucks(scenario, n, seed, classes[kind, 0],
                                       classes[kind, 1])
    z, pitch = authors2019_zones(scenario, length)
    zone = np.arange(n) % z
    y = place.zone_edge_offset + pitch * zone + 0.5 * width
    x = np.empty(n)
    widest = max(w for _, w in place.classes)
    for lane in range(z):
        members = np.flatnonzero(zone == lane)
        lengths = length[members]
        front = np.cumsum(place.min_gap + lengths)               # packed fronts
        weights = rng.uniform(0.0, 1.0, size=members.size)
        low = place.zone_edge_offset + pitch * lane
        arc = free_arc(scenario, low, low + widest)
        start, span = (0.0, road.length) if arc is None else arc
        if front[-1] > span:
            raise ParameterError(f'n={n} is invalid: the {span:g} m an obstacle leaves free '
                                 'cannot hold one zone of the authors\' layout')
        share = np.cumsum(weights / weights.sum()) * (span - front[-1])
        x[members] = np.mod(start + front - 0.5 * lengths + share, road.length)
    vd = truck_speeds(scenario, truck, desired_speeds(scenario, y, zone, z, rng))
    return VehicleState(vehicle_id=np.arange(n, dtype=np.int64), x=x, y=y,
                        vx=np.zeros(n), vy=np.zeros(n), length=length, width=width,
                        desired_speed=vd)


def truck_speeds(scenario: Scenario, truck: np.ndarray, vd: np.ndarray) -> np.ndarray:
    """The desired speeds ``vd`` (m/s, (n,)) with the trucks' (``truck``, (n,) bool)
    capped at ``truck_speed`` (the same array where there are none)."""
    if not truck.any():
        return vd
    return np.where(truck, np.minimum(vd, scenario.traffic.truck_speed), vd)


def desired_speeds(scenario: Scenario, y: np.ndarray, zone: np.ndarray, zones: int,
                   rng: np.random.Generator) -> np.ndarray:
    """(n,) desired speeds v_d in m/s by ``Placement.desired_speed_rule``.

    ``linear_y`` (the text): vd_min + (vd_max - vd_min) y / W. ``zone_quadratic`` (the
    authors' code): ceil(vd_min + (vd_max - vd_min) ((l + 1) / z)^2) + U[0, vd_spread] for
    zone l of z (27-29, 30-32 and 35-37 m/s on three zones).
    """
    place = scenario.placement
    span = place.vd_max - place.vd_min
    if place.desired_speed_rule == 'linear_y':
        return place.vd_min + span * y / scenario.road.width
    base = np.ceil(place.vd_min + span * ((zone + 1.0) / zones) ** 2)
    return base + rng.uniform(0.0, place.vd_spread, size=y.size)
