"""Neighbour windows on the ring: who is ahead of (behind) each ego vehicle, and how far.

Vehicles are sorted along the ring once; each ego vehicle's candidates are the next (the
previous) vehicles in that order up to a reach in metres, across the wrap at x = L. The
window only bounds the search: every candidate's true ring distance is computed and masked
(0 < d <= Delta), so a wider window never changes a result. This keeps the per-step cost
O(n m), m = vehicles within reach, instead of O(n^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

# Extra metres added to every reach so that rounding at the window's edge can never drop a
# vehicle that interacts (its potential is exactly 0 beyond the reach anyway).
REACH_MARGIN = 1.0


@dataclass(frozen=True)
class Window:
    """Candidates of E ego vehicles; arrays have shape (E, m).

    Attributes:
        index: positions of the candidates in the full state arrays (valid where ``valid``).
        distance: ring distance from the ego vehicle to the candidate, m, > 0 where valid.
        valid: candidate is within [0, max_distance] in the window's direction (0 only
            for vehicles at exactly the same x, see :func:`window`).
    """

    index: np.ndarray
    distance: np.ndarray
    valid: np.ndarray


@dataclass(frozen=True)
class RingOrder:
    """The vehicles sorted along the ring: the one neighbour structure of a step.

    Built once per state and shared by every term of the strategy (compiled or not), the
    safety filter and the safety monitor.
    """

    order: np.ndarray     # (n,) positions sorted by x
    rank: np.ndarray      # (n,) rank[order] = arange(n)
    sorted_x: np.ndarray  # (n,) x[order]

    @classmethod
    def of(cls, x: np.ndarray, previous: 'RingOrder | None' = None) -> 'RingOrder':
        """The ring order of positions x (n,), m; ties keep their array order (stable).

        ``previous``: the order of the same vehicles a step earlier, as the start of an
        insertion sort (nearly sorted already: O(n) instead of a full sort); the same
        order either way.
        """
        x = np.ascontiguousarray(x, dtype=np.float64)
        if previous is None or previous.order.size != x.size:
            order, rank, sorted_x = _sort_ring(x)
        else:
            order, rank, sorted_x = _resort_ring(x, previous.order)
        return cls(order=order, rank=rank, sorted_x=sorted_x)


@numba.njit(cache=True, nogil=True)
def ring_position(v, road_length):
    """v mod L in [0, L), m, for v >= 0: exactly numpy's v % L, without fmod where v is
    below 2 L (v itself, or v - L, exact by subtraction); a position moved on along the
    ring."""
    if v < road_length:
        return v
    return v - road_length if v < 2.0 * road_length else v % road_length


@numba.njit(cache=True, nogil=True)
def ring_offset(a, road_length):
    """a mod L in [0, L), m, for a in (-L, L): a difference of two positions on the ring.

    Exactly np.mod's result there (fmod(a, L) is a itself, then L is added to a negative
    one), without fmod's cost; compiled code calls it once per pair.
    """
    if a < 0.0:
        return a + road_length
    return a if a != 0.0 else 0.0


@numba.njit(cache=True, nogil=True)
def ring_index(q, n):
    """q mod n in [0, n) for an integer q in (-n, 2 n): a place in a ring order of n reached
    by stepping from one; exactly q % n, without the integer division."""
    if q >= n:
        return q - n
    return q + n if q < 0 else q


@numba.njit(cache=True, nogil=True)
def signed_ring_offset(a, road_length):
    """a as a ring offset in [-L/2, L/2), m, for a in (-L, L): how far ahead (> 0) or
    behind (< 0) one position is of another, the shorter way round."""
    d = ring_offset(a, road_length)
    return d - road_length if d >= 0.5 * road_length else d


@numba.njit(cache=True, nogil=True)
def _sort_ring(x):
    """(order, rank, sorted x) of positions x; a stable sort (numba's mergesort)."""
    order = np.argsort(x, kind='mergesort')
    rank = np.empty(x.size, np.int64)
    for r in range(x.size):
        rank[order[r]] = r
    return order, rank, x[order]


@numba.njit(cache=True, nogil=True)
def _resort_ring(x, start):
    """:func:`_sort_ring` by insertion from the permutation ``start``: the stable order is
    the one order of the keys (x, position), whatever the start."""
    n = x.size
    return resort_ring_into(x, start, np.empty(n, np.int64), np.empty(n, np.int64),
                            np.empty(n))


@numba.njit(cache=True, nogil=True, inline='always')
def resort_ring_into(x, start, order, rank, sorted_x):
    """:func:`_resort_ring` into the arrays ``order``, ``rank``, ``sorted_x`` (each of
    x's size), which it returns."""
    order[:] = start
    for r in range(1, order.size):
        q = order[r]
        xq = x[q]
        s = r - 1
        while s >= 0 and (x[order[s]] > xq or (x[order[s]] == xq and order[s] > q)):
            order[s + 1] = order[s]
            s -= 1
        order[s + 1] = q
    for r in range(x.size):
        rank[order[r]] = r
        sorted_x[r] = x[order[r]]
    return order, rank, sorted_x


def window(ring: RingOrder, x: np.ndarray, road_length: float, ego: np.ndarray,
           reach: np.ndarray, max_distance: float, forward: bool) -> Window:
    """Candidates within ``min(reach, max_distance)`` ahead of (forward) or behind each ego.

    Args:
        ring: the ring order of ``x``.
        x: (n,) positions, m, in [0, L).
        road_length: L, m.
        ego: (E,) positions of the ego vehicles in the state arrays.
        reach: (E,) search distance, m (a bound on where interactions can be non-zero).
        max_distance: Delta, m; candidates farther away are masked out.
        forward: True for downstream (ahead, +x) candidates, False for upstream ones.
    """
    n = x.size
    x_ego = x[ego]
    span = np.minimum(reach, max_distance) + REACH_MARGIN
    p = ring.rank[ego]
    if forward:
        ext = np.concatenate([ring.sorted_x, ring.sorted_x + road_length])
        count = np.searchsorted(ext, x_ego + span, side='right') - (p + 1)
    else:
        ext = np.concatenate([ring.sorted_x - road_length, ring.sorted_x])
        count = (p + n) - np.searchsorted(ext, x_ego - span, side='left')
    count = np.clip(count, 0, n - 1)
    m = int(count.max()) if count.size else 0
    cols = np.arange(m)
    step = 1 + cols if forward else -1 - cols
    pos = p[:, None] + step[None, :]
    index = ring.order[pos % n]
    if forward:
        distance = np.mod(x[index] - x_ego[:, None], road_length)
    else:
        distance = np.mod(x_ego[:, None] - x[index], road_length)
    # Vehicles at exactly the same x are ordered by their place in the sort (stable: by
    # array position): the later one is ahead at distance 0. A candidate reached across the
    # wrap at distance 0 is that same pair seen a lap away, and is dropped.
    wrapped = (pos >= n) if forward else (pos < 0)
    valid = ((cols[None, :] < count[:, None]) & (distance <= max_distance)
             & ((distance > 0.0) | ~wrapped))
    return Window(index=index, distance=distance, valid=valid)


def strongest(strength: np.ndarray, ids: np.ndarray, valid: np.ndarray,
              k: int) -> tuple[np.ndarray, np.ndarray]:
    """Columns of the (at most) k strongest candidates per row, strongest first.

    Only candidates with strength > 0 are chosen. Ties are broken by the smaller vehicle id,
    so the choice depends on the candidates alone, never on the window's layout (the paper
    leaves the tie-breaking of "the strongest influence" open).

    Args:
        strength: (E, m) potential magnitudes in [0, 1].
        ids: (E, m) vehicle ids of the candidates.
        valid: (E, m) mask.
        k: how many to choose.

    Returns:
        cols: (E, k') column indices, k' = min(k, m); chosen: (E, k') mask of real choices.
    """
    key = np.where(valid & (strength > 0.0), -strength, 1.0)
    kk = min(k, key.shape[1])
    cols = np.lexsort((ids, key), axis=1)[:, :kk]
    chosen = np.take_along_axis(key, cols, axis=1) < 0.0
    return cols, chosen
