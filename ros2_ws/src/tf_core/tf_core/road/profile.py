"""The road's edges as data: piecewise-linear functions of x (docs/roads.md).

A road has a right edge r(x) and a left edge l(x); the width is W(x) = l(x) - r(x), and
y = 0 is the right edge of the main carriageway. The ring has r = 0 and l = W everywhere:
its :class:`Profile` is empty, and every function below then stands for the constants, so
that the ring's code paths and numbers stay what they are. An open motorway has its width
profile W(x) as the left edge (``Road.profile``: a lane drop, a local widening) and each
on-ramp's merge zone on the right (``Road.on_ramps``: r = -width over [x0, x1], back to 0
over a taper).

The edges are given by breakpoints ``x`` (non-decreasing) with values ``right``, ``left``;
between two breakpoints an edge is linear, beyond the ends it keeps the end values, and at
a repeated x it jumps: both values belong to the edge there (a wall across the road, which
a vehicle's footprint covering that x must clear on both sides). The numba functions below
take the arrays; the minimum of a piecewise-linear function over an interval is taken at
the interval's ends or at a breakpoint inside it, so each is exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..params import Road

JIT = dict(cache=True, nogil=True, error_model='numpy')


@dataclass(frozen=True)
class Profile:
    """The edges of a road; arrays (m,), m = 0 for constant edges (r = 0, l = W).

    Attributes:
        x: breakpoints, m, non-decreasing (a repeated x is a jump of an edge).
        right: the right edge r at each breakpoint, m (y of the road's right side).
        left: the left edge l at each breakpoint, m.
        width: W of constant edges (the ring's width; an open road's width at x = 0), m.
    """

    x: np.ndarray
    right: np.ndarray
    left: np.ndarray
    width: float

    @classmethod
    def of(cls, road: Road) -> 'Profile':
        """The profile of ``road``: empty for constant edges; else the left edge's points
        (``Road.profile``, or the constant width) and the right edge's (0, lowered by each
        on-ramp's merge zone) on one grid of breakpoints."""
        if not road.profile and not road.on_ramps:
            empty = np.empty(0)
            return cls(x=empty, right=empty, left=empty, width=road.width)
        left = list(road.profile) or [(0.0, road.width)]
        right = [(0.0, 0.0)]
        for ramp in road.on_ramps:
            right += [(ramp.x0, 0.0), (ramp.x0, -ramp.width), (ramp.x1, -ramp.width),
                      (ramp.x1 + ramp.taper, 0.0)]
        x, (r, lft) = _common_grid([right, left])
        # breakpoints before the first change and after the last one stand for constants
        # the edges keep anyway; without them most queries end at the first comparison
        keep = np.ones(x.size, dtype=bool)
        same = (r[1:] == r[:-1]) & (lft[1:] == lft[:-1])
        for k in range(x.size - 1):
            if not same[k]:
                break
            keep[k] = False
        for k in range(x.size - 2, -1, -1):
            if not same[k]:
                break
            keep[k + 1] = False
        return cls(x=x[keep], right=r[keep], left=lft[keep], width=road.width)

    @property
    def constant(self) -> bool:
        """Constant edges (r = 0, l = W): the ring's."""
        return self.x.size == 0

    @property
    def widest(self) -> float:
        """The largest width W(x) of the road, m."""
        return self.width if self.constant else float(np.max(self.left - self.right))

    @property
    def narrowest(self) -> float:
        """The smallest width W(x) of the road, m."""
        return self.width if self.constant else float(np.min(self.left - self.right))

    def edges_at(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(right, left) edges, m, at positions x (n,): over a jump, the narrower side."""
        x = np.asarray(x, dtype=float)
        if self.constant:
            return np.zeros_like(x), np.full_like(x, self.width)
        right = np.array([edge_extreme(self.x, self.right, v, v, -1.0) for v in x.ravel()])
        left = np.array([edge_extreme(self.x, self.left, v, v, 1.0) for v in x.ravel()])
        return right.reshape(x.shape), left.reshape(x.shape)

    def over(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(highest right edge, lowest left edge), m, over each interval [a, b] (n,): the
        lateral room a vehicle has along that stretch."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if self.constant:
            return np.zeros_like(a), np.full_like(a, self.width)
        return footprint_edges(a, b, self.x, self.right, self.left)


def _common_grid(edges: list[list[tuple[float, float]]]) -> tuple[np.ndarray,
                                                                   list[np.ndarray]]:
    """The edges' points on one grid of breakpoints: the union of their x, each x repeated
    as often as the edge with most points there (its jump); an edge without a point at an
    x takes its value there (linear between its neighbours)."""
    xs = sorted({float(x) for edge in edges for x, _ in edge})
    grid: list[float] = []
    values: list[list[float]] = [[] for _ in edges]
    for x in xs:
        at = []
        for edge in edges:
            ys = [float(y) for xe, y in edge if xe == x]
            if not ys:
                ex = np.array([p[0] for p in edge], dtype=float)
                ey = np.array([p[1] for p in edge], dtype=float)
                ys = [float(np.interp(x, ex, ey))]
            at.append(ys)
        for k in range(max(len(ys) for ys in at)):
            grid.append(x)
            for e, ys in enumerate(at):
                values[e].append(ys[min(k, len(ys) - 1)])
    return np.array(grid), [np.array(v) for v in values]


@numba.njit(**JIT)
def _between(px, py, k, a):
    """The edge at a, m, where px[k - 1] <= a < px[k] (k in 1..m - 1: inside a segment;
    k = 0 or m: beyond an end)."""
    if k == 0:
        return py[0]
    if k == px.size:
        return py[px.size - 1]
    x0, y0 = px[k - 1], py[k - 1]
    return y0 + (py[k] - y0) * (a - x0) / (px[k] - x0)


@numba.njit(**JIT)
def edge_extreme(px, py, a, b, sign):
    """The lowest (sign 1) or highest (sign -1) value of an edge over [a, b], m (a <= b):
    at a, at b, or at a breakpoint between (all values of a jump there)."""
    m = px.size
    if b < px[0]:
        return py[0]
    if a > px[m - 1]:
        return py[m - 1]
    k = 0
    while k < m and px[k] < a:
        k += 1
    best = sign * (py[k] if k < m and px[k] == a else _between(px, py, k, a))
    while k < m and px[k] <= b:
        best = min(best, sign * py[k])
        k += 1
    # k: the first breakpoint beyond b
    if k == 0 or px[k - 1] < b:
        best = min(best, sign * _between(px, py, k, b))
    return sign * best


@numba.njit(**JIT)
def edge_exit(px, py, a, e, sign):
    """The first x >= a at which the left edge (sign 1) falls below ``e`` (the right edge,
    sign -1, rises above it), m; inf if it never does.

    Where the edge crosses ``e`` inside a segment the crossing is interpolated (rounded
    within 1e-12 m, far inside the clearances of the callers); at a jump it is the jump.
    """
    m = px.size
    se = sign * e
    if a > px[m - 1]:
        return a if sign * py[m - 1] < se else np.inf
    k = 0
    while k < m and px[k] < a:
        k += 1
    # the values at a (all of a jump there), the last one the edge's value after a
    while k < m and px[k] == a:
        if sign * py[k] < se:
            return a
        k += 1
    prev_x = a
    prev_y = sign * (py[k - 1] if k > 0 and px[k - 1] == a else _between(px, py, k, a))
    if prev_y < se:
        return a
    while k < m:
        xk, yk = px[k], sign * py[k]
        if yk < se:
            if xk == prev_x:
                return xk
            return prev_x + (prev_y - se) / (prev_y - yk) * (xk - prev_x)
        prev_x, prev_y = xk, yk
        k += 1
    return np.inf


@numba.njit(**JIT)
def footprint_edges(a, b, px, pr, pl):
    """(highest right edge, lowest left edge), m, over each [a[i], b[i]]; arrays (n,)."""
    n = a.size
    right, left = np.empty(n), np.empty(n)
    for i in range(n):
        right[i] = edge_extreme(px, pr, a[i], b[i], -1.0)
        left[i] = edge_extreme(px, pl, a[i], b[i], 1.0)
    return right, left


def widening(width: float, x0: float, x1: float, by: float,
             taper: float) -> tuple[tuple[float, float], ...]:
    """The width profile W(x) of a road ``width`` m wide, widened by ``by`` m (narrowed if
    negative) over [x0, x1], with linear tapers of ``taper`` m before x0 and after x1."""
    return ((0.0, width), (x0 - taper, width), (x0, width + by), (x1, width + by),
            (x1 + taper, width))
