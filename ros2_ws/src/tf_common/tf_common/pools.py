"""How many CAV nodes a vehicle host's pool makes at the start on an open road
(``vehicle_host -p pool:=N``), from the scenario's demand: the launch script and the
road's launch file size the pools with it. Pure Python (no rclpy)."""

from __future__ import annotations

import math

from tf_core.params import Scenario

# The speed at which the pools' size assumes the vehicles cross the road (m/s): the
# placement's slowest desired speed (Placement.vd_min), so the estimate errs on the large
# side of free flow; a pool grows when all its nodes are taken anyway.
SIZING_SPEED_M_S = 25.0


def pool_size(scenario: Scenario, hosts: int) -> int:
    """CAV nodes per host: the demand's peak (veh/h, all boundaries) times the time to
    cross the road at SIZING_SPEED_M_S, split over ``hosts`` hosts (at least 1)."""
    profiles = (scenario.demand.upstream, *scenario.demand.ramps)
    peak = sum(max((q for _, q in p), default=0.0) for p in profiles)
    crossing_s = scenario.road.length / SIZING_SPEED_M_S
    return max(1, math.ceil(peak / 3600.0 * crossing_s / max(hosts, 1)))
