"""Who drives each vehicle and which are trucks (``Scenario.traffic``,
docs/mixed_traffic.md), drawn from the run's seed on streams of their own: the placement
of 4.G and everything else the seed draws stay what they are, and with the defaults (every
vehicle a CAV car) nothing is drawn at all."""

from __future__ import annotations

import numpy as np

from ..model.kernel import CAV, EMERGENCY, HUMAN
from ..params import ParameterError, Scenario

# The stream (with the run's seed) of the mixed-traffic draws: [seed, STREAM, k] with k = 0
# who is human, 1 the humans' estimation errors, 2 the trucks, 3 the emergency vehicles.
STREAM = 21


def human_mask(scenario: Scenario, n: int, seed: int) -> np.ndarray:
    """(n,) bool: the vehicles humans drive, round((1 - cav_share) n) of them."""
    count = int(round((1.0 - scenario.traffic.cav_share) * n))
    mask = np.zeros(n, dtype=bool)
    mask[np.random.default_rng([int(seed), STREAM]).permutation(n)[:count]] = True
    return mask


def trucks(scenario: Scenario, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """((n,) bool, the trucks, round(truck_share n) of them; (n,) their lengths in m,
    uniform in [truck_length_min, truck_length_max], NaN for the others)."""
    t = scenario.traffic
    rng = np.random.default_rng([int(seed), STREAM, 2])
    mask = np.zeros(n, dtype=bool)
    mask[rng.permutation(n)[:int(round(t.truck_share * n))]] = True
    length = np.full(n, np.nan)
    length[mask] = rng.uniform(t.truck_length_min, t.truck_length_max, int(mask.sum()))
    return mask, length


def with_trucks(scenario: Scenario, n: int, seed: int, length: np.ndarray,
                width: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (length, width) arrays (m, (n,)) of the placement with the trucks' sizes in
    (the same arrays where there are none), and the trucks' (n,) mask."""
    if scenario.traffic.truck_share == 0.0:
        return length, width, np.zeros(n, dtype=bool)
    mask, truck_length = trucks(scenario, n, seed)
    length, width = length.copy(), width.copy()
    length[mask] = truck_length[mask]
    width[mask] = scenario.traffic.truck_width
    return length, width, mask


def kinds(scenario: Scenario, n: int, seed: int) -> np.ndarray:
    """(n,) uint8 each vehicle's kind for the kernel (:data:`tf_core.model.kernel.HUMAN`,
    ``CAV``, ``EMERGENCY``): the humans of :func:`human_mask`, and ``Traffic.emergency`` of
    the CAV cars (not trucks) drawn as emergency vehicles; ParameterError where there are
    not that many."""
    human = human_mask(scenario, n, seed)
    truck, _ = trucks(scenario, n, seed)
    out = np.where(human, HUMAN, CAV).astype(np.uint8)
    count = scenario.traffic.emergency
    if count:
        cars = np.flatnonzero(~human & ~truck)
        if cars.size < count:
            raise ParameterError(f'traffic.emergency={count} is invalid with n={n}: '
                                 f'accepted range is [0, {cars.size}] (the CAV cars)',
                                 name='traffic.emergency')
        rng = np.random.default_rng([int(seed), STREAM, 3])
        out[rng.choice(cars, size=count, replace=False)] = EMERGENCY
    return out


def cav_ids(scenario: Scenario, n: int, seed: int) -> list[int]:
    """The ids (positions) of the CAVs among the n vehicles from ``seed``, ascending: the
    vehicles CAV nodes drive in the ROS 2 runtime (the world drives the humans)."""
    return np.flatnonzero(kinds(scenario, n, seed) != HUMAN).tolist()


def limits(scenario: Scenario, truck: np.ndarray) -> np.ndarray:
    """(2, n) each vehicle's braking and acceleration limits, m/s^2: the strategy's
    (-u_x^b-, u_x^b+), a truck's (truck_brake, truck_accel)."""
    s, t = scenario.strategy, scenario.traffic
    out = np.empty((2, truck.size))
    out[0] = np.where(truck, t.truck_brake, -s.ux_min)
    out[1] = np.where(truck, t.truck_accel, s.ux_max)
    return out
