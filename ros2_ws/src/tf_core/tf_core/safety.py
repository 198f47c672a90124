"""Exact safety measurement, every step: overlapping rectangles and vehicles off the road.

Vehicles are axis-aligned rectangles l x w centred at (x, y) on the ring. Two overlap when
|dx| < (l_i + l_j) / 2 and |dy| < (w_i + w_j) / 2 (dx across the wrap); touching is not an
overlap. A vehicle is off the road when y - w/2 < 0 or y + w/2 > W.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .neighbours import RingOrder, window
from .state import VehicleState


def overlapping_pairs(state: VehicleState, road_length: float) -> set[tuple[int, int]]:
    """Ids (a, b), a < b, of every pair of overlapping vehicles."""
    ring = RingOrder.of(state.x)
    e = np.arange(state.n)
    reach = 0.5 * (state.length + state.length.max())
    win = window(ring, state.x, road_length, e, reach, 0.5 * road_length, forward=True)
    j = win.index
    dx_ok = win.distance < 0.5 * (state.length[:, None] + state.length[j])
    dy_ok = (np.abs(state.y[:, None] - state.y[j])
             < 0.5 * (state.width[:, None] + state.width[j]))
    rows, cols = np.nonzero(win.valid & dx_ok & dy_ok)
    ids = state.vehicle_id
    a, b = ids[rows], ids[j[rows, cols]]
    return {(int(min(p, q)), int(max(p, q))) for p, q in zip(a, b)}


def off_road(state: VehicleState, road_width: float) -> np.ndarray:
    """(n,) mask of vehicles not fully on the road."""
    half = 0.5 * state.width
    return (state.y - half < 0.0) | (state.y + half > road_width)


@dataclass
class SafetyMonitor:
    """Counts crash and road-exit events over a run.

    A crash is the start of an overlap of a pair (a pair that stays overlapping counts
    once); a road exit is the start of a vehicle being off the road.
    """

    road_length: float
    road_width: float
    crashes: int = 0
    road_exits: int = 0
    overlap_steps: int = 0
    _pairs: set = field(default_factory=set)
    _off: set = field(default_factory=set)

    def observe(self, state: VehicleState) -> None:
        """Take one step's state into the counts."""
        pairs = overlapping_pairs(state, self.road_length)
        self.crashes += len(pairs - self._pairs)
        self.overlap_steps += len(pairs)
        self._pairs = pairs
        off = {int(i) for i in state.vehicle_id[off_road(state, self.road_width)]}
        self.road_exits += len(off - self._off)
        self._off = off
