"""Passing (``Strategy.passing``, the family modifier ``+passing``): a lateral target that
seeks the free space ahead, so that the fluid flows around what blocks it.

The forces of Section 4 are local potential fields: a vehicle slowed behind a stopped one
has no term that moves it towards the free space beside it, and eq. (14) keeps a stopped
vehicle from moving sideways at all, so one broken-down vehicle stops a whole ring
(docs/model.md, "Passing"). Passing adds, to each vehicle's strategy and from the frame
alone (so that the batch engine and every CAV compute it bit for bit alike):

* a lateral target (:func:`lateral_target`): over candidate lateral positions every
  ``passing_grid`` m across the road, the speed the vehicle could hold there,
  ``min(sqrt(v_j^2 + 2 b_c g), v_j + g / H)`` over the vehicles j ahead whose body it would
  overlap (gap g, comfortable deceleration b_c, horizon H), capped at v_d, less
  ``passing_lateral_cost`` per metre of lateral travel. The vehicle heads for the best one
  when it beats its own position by ``passing_margin`` (hysteresis: a move already under
  way needs no margin), and only while the next ``passing_path`` m of its way are free of
  vehicles alongside and of vehicles behind that could not stop behind it braking at
  u_x^b- (the safety filter's own condition, so that a move is only started where the
  filter would let it go on);
* the target as a lateral target speed in eq. (4), ``-erf(v_y - v_y*)`` instead of
  ``-erf(v_y)`` (:func:`lateral_speed`), and eq. (14)'s cap ``beta max(v_x, creep)``
  instead of ``beta v_x`` while a target is set, so that a vehicle stopped behind an
  obstacle can steer out of the queue;
* repulsion from a vehicle that does not overlap the ego's band (lateral clearance of at
  least ``passing_clearance``) acting sideways only (in :mod:`tf_core.model.kernel` and
  :func:`tf_core.model.forces.band_limited`): a vehicle beside you does not hold you back.

The safety filter stays the last word: whatever passing asks, the filter's invariant holds.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..params import Road, Strategy
from ..road.neighbours import RingOrder, ring_offset
from ..road.profile import Profile, edge_exit, edge_extreme
from ..state import VehicleState

JIT = dict(cache=True, nogil=True, error_model='numpy')

# The Strategy fields of passing, in the order of the kernel's float vector
# (tf_core.model.kernel.coefficients): the passing functions get that slice of it.
FLOATS = ('passing_horizon', 'passing_decel', 'passing_clearance', 'passing_grid',
          'passing_margin', 'passing_lateral_cost', 'passing_lateral_speed',
          'passing_lateral_accel', 'passing_creep', 'passing_commit', 'passing_path')
(HORIZON, DECEL, CLEARANCE, GRID, MARGIN, LATERAL_COST, LATERAL_SPEED, LATERAL_ACCEL, CREEP,
 COMMIT, PATH) = range(len(FLOATS))


def candidates(width: float, road_width: float, clearance: float, grid: float) -> int:
    """The number of candidate lateral positions of a vehicle ``width`` m wide on a road
    ``road_width`` m wide (their centres lie every ``grid`` m from ``width / 2 +
    clearance`` up to the far edge)."""
    return _grid(width, 0.0, road_width, clearance, grid)[1]


@numba.njit(**JIT)
def _grid(width, right, left, clearance, grid):
    """(lowest candidate centre in m, number of candidates) between the edges ``right``
    and ``left`` (m)."""
    lo = right + 0.5 * width + clearance
    hi = left - 0.5 * width - clearance
    if hi < lo:
        return lo, 0
    return lo, int(math.floor((hi - lo) / grid)) + 1


@numba.njit(**JIT)
def _footprint(x_e, l_e, road_width, px, pr, pl):
    """(right, left) edges, m, the road has along the ego's footprint (x_e, l_e in m):
    where its candidates lie; constant edges (``px`` empty): 0 and W."""
    if px.size == 0:
        return 0.0, road_width
    rear, front = x_e - 0.5 * l_e, x_e + 0.5 * l_e
    return edge_extreme(px, pr, rear, front, -1.0), edge_extreme(px, pl, rear, front, 1.0)


@numba.njit(**JIT)
def _edge_speed(y_c, w_e, rear, front, clear, reach, px, pr, pl, two_b, horizon):
    """The speed, m/s, a candidate at y_c (m) is worth for the road ahead: where its body
    with ``clear`` m on each side leaves the road within ``reach`` m ahead of ``front``,
    that point counts as a stopped vehicle there (inf: it stays on the road)."""
    half = 0.5 * w_e + clear
    out = min(edge_exit(px, pl, rear, y_c + half, 1.0),
              edge_exit(px, pr, rear, y_c - half, -1.0))
    gap = out - front
    if gap > reach:
        return np.inf
    gap = max(gap, 0.0)
    return min(math.sqrt(two_b * gap), gap / horizon)


@numba.njit(**JIT)
def slowest_ahead(x, vx, order, road_length, reach):
    """(n,) for each vehicle, the lowest v_x (m/s) among the vehicles its scan ahead in
    :func:`reachable_speeds` can visit (those within min(reach, L / 2) ahead, 1 m more for
    rounding; inf where there are none): one sliding minimum over the ring order.

    The scan uses it to stop where no farther vehicle could lower a candidate even at
    that speed, which changes nothing it computes (it skips only vehicles it would skip).
    """
    n = x.size
    out = np.full(n, np.inf)
    if n < 2:
        return out
    span = min(reach, 0.5 * road_length) + 1.0
    window = np.empty(2 * n, np.int64)     # ring ranks (doubled), speeds increasing
    head = tail = 0
    end = 0
    for r in range(n):
        i = order[r]
        end = max(end, r + 1)
        while end <= r + n - 1:
            j = order[end % n]
            if ring_offset(x[j] - x[i], road_length) > span:
                break
            while tail > head and vx[order[window[tail - 1] % n]] >= vx[j]:
                tail -= 1
            window[tail] = end
            tail += 1
            end += 1
        while head < tail and window[head] <= r:
            head += 1
        if head < tail:
            out[i] = vx[order[window[head] % n]]
    return out


@numba.njit(**JIT)
def reachable_speeds(i, x, y, vx, length, width, vd, order, rank, road_length, road_width,
                     px, pr, pl, l_max, reach, v_low, p, fwd):
    """The speed, m/s, ego i could hold at each candidate lateral position.

    Args:
        i: the ego's position in the state arrays.
        x, y, vx, length, width, vd: (n,) the state's arrays (m, m/s).
        order, rank: (n,) the state's ring order.
        road_length, road_width: L, W in m. px, pr, pl: the road's edges
            (:class:`tf_core.road.profile.Profile`, empty for constant ones): the
            candidates span the road along the ego's footprint, and where a candidate
            would leave the road ahead, that point lowers it as a stopped vehicle would.
        l_max: the longest vehicle, m.
        reach: m, the look-ahead (Delta: what the V2V frame holds).
        v_low: m/s, at most the speed of any vehicle the scan ahead can visit
            (:func:`slowest_ahead`; 0 always does).
        p: the passing coefficients (:data:`FLOATS`).
        fwd: (>= count + 1,) out: fwd[g] for candidate g < count, fwd[count] at the ego's
            own position.

    Returns:
        count, the number of candidates. Each candidate starts at v_d and is lowered by
        every vehicle j ahead (or alongside) whose body, with ``passing_clearance``, would
        overlap the ego's there: to min(sqrt(v_j^2 + 2 b_c g), v_j + g / H), g >= 0 the
        bumper gap (0 alongside). The scan stops where no farther vehicle can lower any
        candidate (its bound, with v_low for v_j, above the best so far).
    """
    n = x.size
    x_e, y_e, l_e, w_e = x[i], y[i], length[i], width[i]
    clear, step, horizon = p[CLEARANCE], p[GRID], p[HORIZON]
    two_b = 2.0 * p[DECEL]
    right, left = _footprint(x_e, l_e, road_width, px, pr, pl)
    lo, count = _grid(w_e, right, left, clear, step)
    for g in range(count + 1):
        fwd[g] = vd[i]
    top = vd[i]
    if px.size > 0:
        rear, front = x_e - 0.5 * l_e, x_e + 0.5 * l_e
        # candidates whose body stays between the edges' nearest positions ahead are
        # never lowered by the road: only the others are looked at
        r_ahead = edge_extreme(px, pr, rear, front + reach, -1.0)
        l_ahead = edge_extreme(px, pl, rear, front + reach, 1.0)
        half = 0.5 * w_e + clear
        for g in range(count + 1):
            y_c = lo + g * step if g < count else y_e
            if y_c - half < r_ahead or y_c + half > l_ahead:
                fwd[g] = min(fwd[g], _edge_speed(y_c, w_e, rear, front, clear, reach, px, pr,
                                                 pl, two_b, horizon))
        top = fwd[0]
        for g in range(1, count + 1):
            top = max(top, fwd[g])
    half = 0.5 * road_length
    p0 = rank[i]
    for k in range(1, n):
        pos = p0 + k
        if pos >= n:
            pos -= n
        j = order[pos]
        d = ring_offset(x[j] - x_e, road_length)
        if d > reach or d > half:
            break
        nearest = d - 0.5 * (l_e + l_max)
        if nearest > 0.0 and min(math.sqrt(v_low * v_low + two_b * nearest),
                                 v_low + nearest / horizon) >= top:
            break
        gap = max(d - 0.5 * (l_e + length[j]), 0.0)
        s = min(math.sqrt(vx[j] * vx[j] + two_b * gap), vx[j] + gap / horizon)
        if s >= top:
            continue
        band = 0.5 * (w_e + width[j]) + clear
        first = max(int(math.ceil((y[j] - band - lo) / step)), 0)
        last = min(int(math.floor((y[j] + band - lo) / step)), count - 1)
        lowered = False                 # a candidate at the best so far was lowered
        for g in range(first, last + 1):
            if abs(lo + g * step - y[j]) < band and s < fwd[g]:
                lowered = lowered or fwd[g] == top
                fwd[g] = s
        if abs(y_e - y[j]) < band and s < fwd[count]:
            lowered = lowered or fwd[count] == top
            fwd[count] = s
        if lowered:
            top = fwd[0]
            for g in range(1, count + 1):
                top = max(top, fwd[g])
    return count


@numba.njit(**JIT)
def _own_speed(i, x, y, vx, length, width, vd, order, rank, road_length, road_width, px, pr,
               pl, l_max, reach, v_low, p):
    """The speed, m/s, ego i could hold where it is: what :func:`reachable_speeds` gives at
    the ego's own position (its fwd[count]), from the vehicles ahead in its band alone."""
    n = x.size
    x_e, y_e, l_e, w_e = x[i], y[i], length[i], width[i]
    clear, horizon = p[CLEARANCE], p[HORIZON]
    two_b = 2.0 * p[DECEL]
    own = vd[i]
    if px.size > 0:
        rear, front = x_e - 0.5 * l_e, x_e + 0.5 * l_e
        own = min(own, _edge_speed(y_e, w_e, rear, front, clear, reach, px, pr, pl, two_b,
                                   horizon))
    half = 0.5 * road_length
    p0 = rank[i]
    for k in range(1, n):
        pos = p0 + k
        if pos >= n:
            pos -= n
        j = order[pos]
        d = ring_offset(x[j] - x_e, road_length)
        if d > reach or d > half:
            break
        nearest = d - 0.5 * (l_e + l_max)
        if nearest > 0.0 and min(math.sqrt(v_low * v_low + two_b * nearest),
                                 v_low + nearest / horizon) >= own:
            break
        if abs(y_e - y[j]) < 0.5 * (w_e + width[j]) + clear:
            gap = max(d - 0.5 * (l_e + length[j]), 0.0)
            own = min(own, min(math.sqrt(vx[j] * vx[j] + two_b * gap), vx[j] + gap / horizon))
    return own


@numba.njit(**JIT)
def _way_is_free(i, x, y, vx, length, width, order, rank, road_length, l_max, v_top, y_to,
                 brake, p):
    """Whether the next ``passing_path`` m of ego i's way towards ``y_to`` are free: no
    vehicle alongside there, and none behind there that could not stop behind the ego
    braking at ``brake`` (m/s^2; ``v_top``: the fastest vehicle's speed, m/s, bounds the
    look back); vehicles already in the ego's own band do not count."""
    n = x.size
    x_e, y_e, l_e, w_e, v_e = x[i], y[i], length[i], width[i], vx[i]
    clear = p[CLEARANCE]
    sign = 1.0 if y_to > y_e else -1.0
    low = min(y_e, y_e + sign * p[PATH])
    high = max(y_e, y_e + sign * p[PATH])
    two_b = 2.0 * brake
    back = 0.5 * (l_e + l_max) + max(0.0, v_top * v_top - v_e * v_e) / two_b
    half = 0.5 * road_length
    p0 = rank[i]
    for k in range(1, n):
        pos = p0 - k
        if pos < 0:
            pos += n
        j = order[pos]
        d = ring_offset(x_e - x[j], road_length)
        if d > back or d > half:
            break
        band = 0.5 * (w_e + width[j]) + clear
        if abs(y[j] - y_e) < band or y[j] <= low - band or y[j] >= high + band:
            continue
        gap = d - 0.5 * (l_e + length[j])
        if gap < 0.0 or vx[j] * vx[j] > two_b * gap + v_e * v_e:
            return False
    for k in range(1, n):
        pos = p0 + k
        if pos >= n:
            pos -= n
        j = order[pos]
        d = ring_offset(x[j] - x_e, road_length)
        if d > 0.5 * (l_e + l_max) or d > half:
            break
        band = 0.5 * (w_e + width[j]) + clear
        if abs(y[j] - y_e) < band or y[j] <= low - band or y[j] >= high + band:
            continue
        if d < 0.5 * (l_e + length[j]):
            return False
    return True


@numba.njit(**JIT)
def lateral_target(i, x, y, vx, vy, length, width, vd, order, rank, road_length, road_width,
                   px, pr, pl, l_max, v_top, reach, v_low, brake, p, fwd):
    """The lateral position, m, ego i heads for; y[i] itself when it keeps its place.

    The candidate with the best reachable speed (:func:`reachable_speeds`) less
    ``passing_lateral_cost`` per metre away (of equal ones the nearest), if it beats the
    ego's own position by
    ``passing_margin`` (by anything while the ego already moves towards it faster than
    ``passing_commit``), and only while :func:`_way_is_free`. Arrays and ``reach``, ``p``
    as in :func:`reachable_speeds` (and the road's edges ``px``, ``pr``, ``pl``, and
    ``v_low``); ``v_top``: the fastest vehicle's speed, m/s; ``brake``: -u_x^b-, m/s^2;
    ``fwd``: scratch.
    """
    y_e = y[i]
    # no candidate beats v_d: where the ego could hold v_d less the margin it needs, it
    # keeps its place whatever the candidates are (the same answer, without them)
    need = 0.0 if abs(vy[i]) > p[COMMIT] else p[MARGIN]
    if _own_speed(i, x, y, vx, length, width, vd, order, rank, road_length, road_width, px,
                  pr, pl, l_max, reach, v_low, p) + need >= vd[i]:
        return y_e
    count = reachable_speeds(i, x, y, vx, length, width, vd, order, rank, road_length,
                             road_width, px, pr, pl, l_max, reach, v_low, p, fwd)
    if count == 0:
        return y_e
    right, left = _footprint(x[i], length[i], road_width, px, pr, pl)
    lo, _ = _grid(width[i], right, left, p[CLEARANCE], p[GRID])
    best, pick, away = -np.inf, -1, np.inf
    for g in range(count):
        dy = abs(lo + g * p[GRID] - y_e)
        value = fwd[g] - p[LATERAL_COST] * dy
        if value > best or (value == best and dy < away):       # ties: the nearest
            best, pick, away = value, g, dy
    y_to = lo + pick * p[GRID]
    under_way = (y_to - y_e) * vy[i] > 0.0 and abs(vy[i]) > p[COMMIT]
    if best <= fwd[count] + (0.0 if under_way else p[MARGIN]):
        return y_e
    if not _way_is_free(i, x, y, vx, length, width, order, rank, road_length, l_max, v_top,
                        y_to, brake, p):
        return y_e
    return y_to


def coefficients(strategy: Strategy) -> np.ndarray:
    """The passing coefficients of ``strategy`` (:data:`FLOATS`, in order), as the
    kernel's float vector holds them."""
    return np.array([getattr(strategy, name) for name in FLOATS], dtype=np.float64)


def targets(state: VehicleState, ring: RingOrder, ego: np.ndarray, strategy: Strategy,
            road: Road) -> np.ndarray:
    """(E,) the lateral targets (m) of the ego vehicles (:func:`lateral_target`), as the
    numpy reference of the strategy asks for them."""
    p = coefficients(strategy)
    profile = Profile.of(road)
    fwd = np.empty(int(profile.widest / strategy.passing_grid) + 3)
    l_max, v_top = float(state.length.max()), float(state.vx.max())
    slow = slowest_ahead(state.x, state.vx, ring.order, road.ring_length,
                         strategy.interaction_range)
    return np.array([lateral_target(int(i), state.x, state.y, state.vx, state.vy,
                                    state.length, state.width, state.desired_speed,
                                    ring.order, ring.rank, road.ring_length, profile.widest,
                                    profile.x, profile.right, profile.left, l_max, v_top,
                                    strategy.interaction_range, slow[i], -strategy.ux_min,
                                    p, fwd)
                     for i in ego], dtype=np.float64)


@numba.njit(**JIT)
def lateral_speed(y_e, y_to, p):
    """v_y*, m/s: towards ``y_to`` at ``passing_lateral_speed``, slowing so as to arrive at
    rest under ``passing_lateral_accel`` (sqrt(2 a |dy|) near the target)."""
    dy = y_to - y_e
    v = min(p[LATERAL_SPEED], math.sqrt(2.0 * p[LATERAL_ACCEL] * abs(dy)))
    return v if dy > 0.0 else -v
