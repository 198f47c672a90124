"""Initial state of Section 4.G: zones, jitter, uniform placement without overlaps, v_d.

Every draw comes from one ``numpy.random.Generator`` seeded with the run's seed, in a fixed
order, so a (scenario, n, seed) triple always yields the same vehicles.

Zones (SPEC slip 4 and the open points): z zones of equal width W / z, centred at
W (l - 1/2) / z, l = 1..z (1.7, 5.1, 8.5 m on the 10.2 m road). z starts at
floor(W / zone_width), the whole "lanes" the road holds (3 on 10.2 m and on 11.9 m), and grows while one zone's vehicles (longest class plus the minimum
gap each) cannot fit in the ring length. The lateral jitter is shrunk to
(W / z - w_max) / 2 when zones get so narrow that neighbours could overlap, so vehicles of
different zones never overlap and every vehicle is fully on the road. If even the largest
number of zones that keeps that true cannot hold n vehicles, the scenario is refused.
"""

from __future__ import annotations

import math

import numpy as np

from .params import ParameterError, Scenario
from .state import VehicleState


def zone_layout(scenario: Scenario, n: int) -> tuple[int, float]:
    """(number of zones, lateral jitter half-width in m) for n vehicles; see module doc."""
    road, place = scenario.road, scenario.placement
    longest = max(length for length, _ in place.classes)
    widest = max(width for _, width in place.classes)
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

    Args:
        scenario: the scenario (road, placement).
        n: number of vehicles, >= 1.
        seed: the run's seed (any non-negative integer).
    """
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError(f'n={n!r} is invalid: accepted range is an integer >= 1')
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f'seed={seed!r} is invalid: accepted range is an integer >= 0')
    road, place = scenario.road, scenario.placement
    z, jitter = zone_layout(scenario, int(n))
    rng = np.random.default_rng(int(seed))
    classes = np.asarray(place.classes, dtype=float)
    kind = rng.integers(0, classes.shape[0], size=n)                 # Table 1, uniform
    length, width = classes[kind, 0], classes[kind, 1]
    zone = rng.permutation(n) % z                                    # equal division
    centre = road.width * (zone + 0.5) / z
    y = centre + rng.uniform(-jitter, jitter, size=n)                # y_l + phi
    x = np.empty(n)
    for lane in range(z):
        members = np.flatnonzero(zone == lane)
        x[members] = _place_on_ring(rng, length[members], road.length, place.min_gap)
    vd = place.vd_min + (place.vd_max - place.vd_min) * y / road.width
    return VehicleState(vehicle_id=np.arange(n, dtype=np.int64), x=x, y=y,
                        vx=np.zeros(n), vy=np.zeros(n), length=length, width=width,
                        desired_speed=vd)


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
