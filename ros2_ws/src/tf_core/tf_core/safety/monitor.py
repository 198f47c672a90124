"""Exact safety measurement, every step: overlapping rectangles and vehicles off the road.

Vehicles are axis-aligned rectangles l x w centred at (x, y) on the ring. Two overlap when
|dx| < (l_i + l_j) / 2 and |dy| < (w_i + w_j) / 2 (dx across the wrap); touching is not an
overlap. A vehicle is off the road when y - w/2 < 0 or y + w/2 > W; on a road whose edges
vary (:class:`tf_core.road.profile.Profile`), when anywhere along its length
[x - l/2, x + l/2] the right edge lies above y - w/2 or the left edge below y + w/2.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from ..road.neighbours import RingOrder, ring_offset
from ..road.profile import Profile, footprint_edges
from ..state import VehicleState


@numba.njit(cache=True, nogil=True)
def _overlaps(x, y, length, width, vid, order, rank, road_length):
    """(k, 2) ids (a, b), a < b, of the overlapping pairs, from the state's ring order.

    Each vehicle scans ahead in the ring order while the next one could still overlap it
    (dx < (l + l_max) / 2), up to half the ring; vehicles at the same x are seen once, the
    later one in the order ahead (as :func:`tf_core.road.neighbours.window` does).
    """
    n = x.size
    out = np.empty((0, 2), np.int64)
    if n < 2:
        return out
    l_max = length.max()
    found = []
    for i in range(n):
        p = rank[i]
        reach = 0.5 * (length[i] + l_max)
        for k in range(1, n):
            pos = p + k
            wrapped = pos >= n
            j = order[pos - n] if wrapped else order[pos]
            d = ring_offset(x[j] - x[i], road_length)
            if d > reach or d > 0.5 * road_length:
                break
            if d == 0.0 and wrapped:
                continue
            if (d < 0.5 * (length[i] + length[j])
                    and abs(y[i] - y[j]) < 0.5 * (width[i] + width[j])):
                a, b = vid[i], vid[j]
                found.append((min(a, b), max(a, b)))
    if len(found) == 0:
        return out
    out = np.empty((len(found), 2), np.int64)
    for r in range(len(found)):
        out[r, 0], out[r, 1] = found[r]
    return out


def _pair_rows(state: VehicleState, road_length: float, ring: RingOrder | None) -> np.ndarray:
    """(k, 2) ids (a, b), a < b, of the overlapping pairs, sorted (a, then b)."""
    ring = RingOrder.of(state.x) if ring is None else ring
    return _sorted_rows(_overlaps(state.x, state.y, state.length, state.width,
                                  np.asarray(state.vehicle_id, dtype=np.int64), ring.order,
                                  ring.rank, road_length))


def overlapping_pairs(state: VehicleState, road_length: float,
                      ring: RingOrder | None = None) -> set[tuple[int, int]]:
    """Ids (a, b), a < b, of every pair of overlapping vehicles.

    ``ring``: the state's ring order when the caller has it (one sort per step).
    """
    return {(int(a), int(b)) for a, b in _pair_rows(state, road_length, ring)}


def off_road(state: VehicleState, road_width: float,
             profile: Profile | None = None) -> np.ndarray:
    """(n,) mask of vehicles not fully on the road: of width W, or with ``profile``'s
    edges along each vehicle's length."""
    if profile is None or profile.constant:
        return _off_road(state.y, state.width, road_width)
    half_l = 0.5 * state.length
    right, left = footprint_edges(state.x - half_l, state.x + half_l, profile.x,
                                  profile.right, profile.left)
    half = 0.5 * state.width
    return (state.y - half < right) | (state.y + half > left)


@numba.njit(cache=True, nogil=True)
def _off_road(y, width, road_width):
    off = np.empty(y.size, np.bool_)
    for i in range(y.size):
        half = 0.5 * width[i]
        off[i] = y[i] - half < 0.0 or y[i] + half > road_width
    return off


@numba.njit(cache=True, nogil=True)
def _sorted_rows(rows):
    """The rows of an int (k, 2) array in lexicographic order (a stable sort by b, then a)."""
    by_b = np.argsort(rows[:, 1], kind='mergesort')
    by_a = by_b[np.argsort(rows[by_b, 0], kind='mergesort')]
    out = np.empty_like(rows)
    for r in range(by_a.size):
        out[r] = rows[by_a[r]]
    return out


@numba.njit(cache=True, nogil=True)
def _new_rows(current, previous):
    """How many rows of ``current`` are not in ``previous``; both (k, w) ints, their rows
    unique and in lexicographic order (one merge)."""
    count = 0
    j = 0
    w = current.shape[1]
    for i in range(current.shape[0]):
        while j < previous.shape[0]:
            c = 0
            while c < w and previous[j, c] == current[i, c]:
                c += 1
            if c == w or previous[j, c] > current[i, c]:
                break
            j += 1
        same = j < previous.shape[0]
        for c in range(w):
            same = same and previous[j, c] == current[i, c]
        if not same:
            count += 1
    return count


def _no_rows(width: int) -> np.ndarray:
    return np.empty((0, width), dtype=np.int64)


@dataclass
class SafetyMonitor:
    """Counts crash and road-exit events over a run (an observer of states).

    A crash is the start of an overlap of a pair (a pair that stays overlapping counts
    once); a road exit is the start of a vehicle being off the road (of width W, or of
    ``profile``'s edges).
    """

    road_length: float
    road_width: float
    profile: Profile | None = None
    crashes: int = 0
    road_exits: int = 0
    overlap_steps: int = 0
    _pairs: np.ndarray = field(default_factory=lambda: _no_rows(2))   # sorted (a, b) ids
    _off: np.ndarray = field(default_factory=lambda: _no_rows(1))     # sorted ids

    def observe(self, state: VehicleState, ring: RingOrder | None = None) -> None:
        """Take one step's state (and its ring order, when known) into the counts."""
        pairs = _pair_rows(state, self.road_length, ring)
        self.crashes += int(_new_rows(pairs, self._pairs))
        self.overlap_steps += pairs.shape[0]
        self._pairs = pairs
        mask = off_road(state, self.road_width, self.profile)
        off = np.sort(np.asarray(state.vehicle_id, dtype=np.int64)[mask]).reshape(-1, 1)
        self.road_exits += int(_new_rows(off, self._off))
        self._off = off

    def on_step(self, k: int, old: VehicleState, commands, new: VehicleState,
                ring: RingOrder) -> None:
        """The observer of :mod:`tf_core.sim.engine`: observes the state after each step."""
        self.observe(new, ring)
