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
from ..road.neighbours import RingOrder, ring_index, ring_offset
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
    return _exit_speed(out - front, reach, two_b, horizon)


@numba.njit(**JIT)
def _exit_speed(gap, reach, two_b, horizon):
    """:func:`_edge_speed` of a candidate whose body leaves the road ``gap`` m ahead."""
    if gap > reach:
        return np.inf
    gap = max(gap, 0.0)
    return min(math.sqrt(two_b * gap), gap / horizon)


# m: a candidate's exit across the far edge that lies this much beyond the reach stays
# beyond it for every candidate nearer the other edge (:func:`_edge_speeds`); far above the
# rounding of an exit (~1e-12 m), which could otherwise decide.
EXIT_MARGIN = 1e-6


@numba.njit(**JIT)
def _edge_speeds(y_e, w_e, rear, front, lo, count, px, pr, pl, clear, step, reach, two_b,
                 horizon, fwd):
    """fwd[g] lowered to :func:`_edge_speed` for each candidate g < count and, at
    fwd[count], the ego's own position y_e, where the body may leave the road ahead.

    Only candidates whose body crosses an edge's nearest position ahead (within the
    reach) can leave the road there, and only they are looked at. For those near the
    right edge, the exit across the left one is taken at the highest of them alone when
    it lies beyond the reach (it is then beyond it for all: a lower body crosses the left
    edge no sooner), and likewise near the left edge: each of their speeds is then the
    one edge's, exactly what :func:`_edge_speed` gives.
    """
    r_ahead = edge_extreme(px, pr, rear, front + reach, -1.0)
    l_ahead = edge_extreme(px, pl, rear, front + reach, 1.0)
    half = 0.5 * w_e + clear
    if y_e - half < r_ahead or y_e + half > l_ahead:
        fwd[count] = min(fwd[count], _edge_speed(y_e, w_e, rear, front, clear, reach, px,
                                                 pr, pl, two_b, horizon))
    # the candidates crossing the right edge's nearest position ahead: g < g_right
    g_right = 0
    while g_right < count and lo + g_right * step - half < r_ahead:
        g_right += 1
    # those crossing the left edge's: g >= g_left
    g_left = count
    while g_left > 0 and lo + (g_left - 1) * step + half > l_ahead:
        g_left -= 1
    far_l = g_right > 0 and (edge_exit(px, pl, rear, lo + (g_right - 1) * step + half, 1.0)
                             - front > reach + EXIT_MARGIN)
    far_r = g_left < count and (edge_exit(px, pr, rear, lo + g_left * step - half, -1.0)
                                - front > reach + EXIT_MARGIN)
    for g in range(count):
        near_right, near_left = g < g_right, g >= g_left
        if not (near_right or near_left):
            continue
        y_c = lo + g * step
        if near_right and far_l and not near_left:
            v = _exit_speed(edge_exit(px, pr, rear, y_c - half, -1.0) - front, reach, two_b,
                            horizon)
        elif near_left and far_r and not near_right:
            v = _exit_speed(edge_exit(px, pl, rear, y_c + half, 1.0) - front, reach, two_b,
                            horizon)
        else:
            v = _edge_speed(y_c, w_e, rear, front, clear, reach, px, pr, pl, two_b, horizon)
        fwd[g] = min(fwd[g], v)


@numba.njit(**JIT)
def _reachable(v, gap, two_b, horizon):
    """min(sqrt(v^2 + 2 b_c g), v + g / H), m/s: the speed a vehicle at v m/s, ``gap`` m
    ahead, allows; exactly that expression, without the root where the linear term is
    clearly the smaller (a correctly rounded root is monotone, and 1e-14 is far beyond
    the rounding of its square, which neither underflows nor overflows in the range
    taken)."""
    lin = v + gap / horizon
    a = v * v + two_b * gap
    if 1e-100 < lin < 1e100 and a >= lin * lin * (1.0 + 1e-14):
        return lin
    return min(math.sqrt(a), lin)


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
            j = order[ring_index(end, n)]
            if ring_offset(x[j] - x[i], road_length) > span:
                break
            while tail > head and vx[order[ring_index(window[tail - 1], n)]] >= vx[j]:
                tail -= 1
            window[tail] = end
            tail += 1
            end += 1
        while head < tail and window[head] <= r:
            head += 1
        if head < tail:
            out[i] = vx[order[ring_index(window[head], n)]]
    return out


@numba.njit(**JIT)
def ring_arrays(x, y, vx, length, width, order, buffer):
    """(5, n): x, y, v_x, length and width of the vehicles in ring order (``order``), the
    arrays the passing scans walk along, contiguous, written into ``buffer`` (>= 5 n,)."""
    n = x.size
    ring = buffer[:5 * n].reshape((5, n))
    for r in range(n):
        j = order[r]
        ring[0, r], ring[1, r], ring[2, r] = x[j], y[j], vx[j]
        ring[3, r], ring[4, r] = length[j], width[j]
    return ring


@numba.njit(**JIT)
def reachable_speeds(p0, ring, vd_e, road_length, road_width, px, pr, pl, l_max, reach,
                     v_low, p, fwd):
    """The speed, m/s, the ego could hold at each candidate lateral position.

    Args:
        p0: the ego's place in the ring order.
        ring: (5, n) the vehicles' x, y, v_x, length, width in ring order
            (:func:`ring_arrays`; m, m/s).
        vd_e: the ego's desired speed, m/s.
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
        candidate (its bound, with v_low for v_j, above the best so far); the best is
        looked for again only once no candidate holds it any more.
    """
    n = ring.shape[1]
    xs, ys, vxs, ls, ws = ring[0], ring[1], ring[2], ring[3], ring[4]
    x_e, y_e, l_e, w_e = xs[p0], ys[p0], ls[p0], ws[p0]
    clear, step, horizon = p[CLEARANCE], p[GRID], p[HORIZON]
    two_b = 2.0 * p[DECEL]
    right, left = _footprint(x_e, l_e, road_width, px, pr, pl)
    lo, count = _grid(w_e, right, left, clear, step)
    for g in range(count + 1):
        fwd[g] = vd_e
    if px.size > 0:
        _edge_speeds(y_e, w_e, x_e - 0.5 * l_e, x_e + 0.5 * l_e, lo, count, px, pr, pl,
                     clear, step, reach, two_b, horizon, fwd)
    top, at_top = _best(fwd, count)
    half = 0.5 * road_length
    for k in range(1, n):
        pos = ring_index(p0 + k, n)
        d = ring_offset(xs[pos] - x_e, road_length)
        if d > reach or d > half:
            break
        nearest = d - 0.5 * (l_e + l_max)
        if nearest > 0.0 and _reachable(v_low, nearest, two_b, horizon) >= top:
            break
        s = _reachable(vxs[pos], max(d - 0.5 * (l_e + ls[pos]), 0.0), two_b, horizon)
        if s >= top:
            continue
        y_j = ys[pos]
        band = 0.5 * (w_e + ws[pos]) + clear
        first = max(int(math.ceil((y_j - band - lo) / step)), 0)
        last = min(int(math.floor((y_j + band - lo) / step)), count - 1)
        if first <= last:
            # the candidates strictly between the two ends lie a grid step inside the
            # band (far beyond rounding): only the ends need the test
            at_top -= _lower_end(fwd, first, lo + first * step, y_j, band, s, top)
            inner = fwd[first + 1:max(last, first + 1)]
            for g in range(inner.size):
                fv = inner[g]
                lower = s < fv
                at_top -= 1 if lower and fv == top else 0
                inner[g] = s if lower else fv
            if last > first:
                at_top -= _lower_end(fwd, last, lo + last * step, y_j, band, s, top)
        at_top -= _lower_end(fwd, count, y_e, y_j, band, s, top)
        if at_top == 0:
            top, at_top = _best(fwd, count)
    return count


@numba.njit(**JIT)
def _lower_end(fwd, g, y_c, y_j, band, s, top):
    """fwd[g] (a candidate at y_c, m) lowered to s where |y_c - y_j| < band: 1 if it held
    top, else 0."""
    if abs(y_c - y_j) < band and s < fwd[g]:
        held = fwd[g] == top
        fwd[g] = s
        return 1 if held else 0
    return 0


@numba.njit(**JIT)
def _best(fwd, count):
    """(the largest of fwd[0..count], how many hold it)."""
    top = fwd[0]
    at_top = 1
    for g in range(1, count + 1):
        if fwd[g] > top:
            top, at_top = fwd[g], 1
        elif fwd[g] == top:
            at_top += 1
    return top, at_top


@numba.njit(**JIT)
def _own_speed(p0, ring, vd_e, road_length, road_width, px, pr, pl, l_max, reach, v_low, p):
    """The speed, m/s, the ego could hold where it is: what :func:`reachable_speeds` gives at
    the ego's own position (its fwd[count]), from the vehicles ahead in its band alone."""
    n = ring.shape[1]
    xs, ys, vxs, ls, ws = ring[0], ring[1], ring[2], ring[3], ring[4]
    x_e, y_e, l_e, w_e = xs[p0], ys[p0], ls[p0], ws[p0]
    clear, horizon = p[CLEARANCE], p[HORIZON]
    two_b = 2.0 * p[DECEL]
    own = vd_e
    if px.size > 0:
        rear, front = x_e - 0.5 * l_e, x_e + 0.5 * l_e
        own = min(own, _edge_speed(y_e, w_e, rear, front, clear, reach, px, pr, pl, two_b,
                                   horizon))
    half = 0.5 * road_length
    for k in range(1, n):
        pos = ring_index(p0 + k, n)
        d = ring_offset(xs[pos] - x_e, road_length)
        if d > reach or d > half:
            break
        nearest = d - 0.5 * (l_e + l_max)
        if nearest > 0.0 and _reachable(v_low, nearest, two_b, horizon) >= own:
            break
        if abs(y_e - ys[pos]) < 0.5 * (w_e + ws[pos]) + clear:
            own = min(own, _reachable(vxs[pos], max(d - 0.5 * (l_e + ls[pos]), 0.0), two_b,
                                      horizon))
    return own


@numba.njit(**JIT)
def _way_is_free(p0, ring, vx_e, road_length, l_max, v_top, y_to, brake, p):
    """Whether the next ``passing_path`` m of the ego's way towards ``y_to`` are free: no
    vehicle alongside there, and none behind there that could not stop behind the ego
    braking at ``brake`` (m/s^2; ``v_top``: the fastest vehicle's speed, m/s, bounds the
    look back); vehicles already in the ego's own band do not count. ``p0``, ``ring`` as
    in :func:`reachable_speeds`."""
    n = ring.shape[1]
    xs, ys, vxs, ls, ws = ring[0], ring[1], ring[2], ring[3], ring[4]
    x_e, y_e, l_e, w_e, v_e = xs[p0], ys[p0], ls[p0], ws[p0], vx_e
    clear = p[CLEARANCE]
    sign = 1.0 if y_to > y_e else -1.0
    low = min(y_e, y_e + sign * p[PATH])
    high = max(y_e, y_e + sign * p[PATH])
    two_b = 2.0 * brake
    back = 0.5 * (l_e + l_max) + max(0.0, v_top * v_top - v_e * v_e) / two_b
    half = 0.5 * road_length
    for k in range(1, n):
        pos = ring_index(p0 - k, n)
        d = ring_offset(x_e - xs[pos], road_length)
        if d > back or d > half:
            break
        band = 0.5 * (w_e + ws[pos]) + clear
        if abs(ys[pos] - y_e) < band or ys[pos] <= low - band or ys[pos] >= high + band:
            continue
        gap = d - 0.5 * (l_e + ls[pos])
        if gap < 0.0 or vxs[pos] * vxs[pos] > two_b * gap + v_e * v_e:
            return False
    for k in range(1, n):
        pos = ring_index(p0 + k, n)
        d = ring_offset(xs[pos] - x_e, road_length)
        if d > 0.5 * (l_e + l_max) or d > half:
            break
        band = 0.5 * (w_e + ws[pos]) + clear
        if abs(ys[pos] - y_e) < band or ys[pos] <= low - band or ys[pos] >= high + band:
            continue
        if d < 0.5 * (l_e + ls[pos]):
            return False
    return True


@numba.njit(**JIT)
def lateral_target(p0, ring, vy_e, vd_e, road_length, road_width, px, pr, pl, l_max, v_top,
                   reach, v_low, brake, p, fwd):
    """The lateral position, m, the ego heads for; its own y when it keeps its place.

    The candidate with the best reachable speed (:func:`reachable_speeds`) less
    ``passing_lateral_cost`` per metre away (of equal ones the nearest), if it beats the
    ego's own position by
    ``passing_margin`` (by anything while the ego already moves towards it faster than
    ``passing_commit``), and only while :func:`_way_is_free`. ``p0``, ``ring``, ``vd_e``
    and ``reach``, ``p`` as in :func:`reachable_speeds` (and the road's edges ``px``,
    ``pr``, ``pl``, and ``v_low``); ``vy_e``: the ego's lateral speed, m/s; ``v_top``: the
    fastest vehicle's speed, m/s; ``brake``: -u_x^b-, m/s^2; ``fwd``: scratch.
    """
    y_e = ring[1, p0]
    # no candidate beats v_d: where the ego could hold v_d less the margin it needs, it
    # keeps its place whatever the candidates are (the same answer, without them)
    need = 0.0 if abs(vy_e) > p[COMMIT] else p[MARGIN]
    if _own_speed(p0, ring, vd_e, road_length, road_width, px, pr, pl, l_max, reach, v_low,
                  p) + need >= vd_e:
        return y_e
    count = reachable_speeds(p0, ring, vd_e, road_length, road_width, px, pr, pl, l_max,
                             reach, v_low, p, fwd)
    if count == 0:
        return y_e
    right, left = _footprint(ring[0, p0], ring[3, p0], road_width, px, pr, pl)
    lo, _ = _grid(ring[4, p0], right, left, p[CLEARANCE], p[GRID])
    best, pick, away = -np.inf, -1, np.inf
    for g in range(count):
        dy = abs(lo + g * p[GRID] - y_e)
        value = fwd[g] - p[LATERAL_COST] * dy
        if value > best or (value == best and dy < away):       # ties: the nearest
            best, pick, away = value, g, dy
    y_to = lo + pick * p[GRID]
    under_way = (y_to - y_e) * vy_e > 0.0 and abs(vy_e) > p[COMMIT]
    if best <= fwd[count] + (0.0 if under_way else p[MARGIN]):
        return y_e
    if not _way_is_free(p0, ring, ring[2, p0], road_length, l_max, v_top, y_to, brake, p):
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
    arrays = ring_arrays(state.x, state.y, state.vx, state.length, state.width, ring.order,
                         np.empty(5 * state.n))
    return np.array([lateral_target(int(ring.rank[i]), arrays, float(state.vy[i]),
                                    float(state.desired_speed[i]), road.ring_length,
                                    profile.widest, profile.x, profile.right, profile.left,
                                    l_max, v_top, strategy.interaction_range, slow[i],
                                    -strategy.ux_min, p, fwd)
                     for i in ego], dtype=np.float64)


@numba.njit(**JIT)
def lateral_speed(y_e, y_to, p):
    """v_y*, m/s: towards ``y_to`` at ``passing_lateral_speed``, slowing so as to arrive at
    rest under ``passing_lateral_accel`` (sqrt(2 a |dy|) near the target)."""
    dy = y_to - y_e
    v = min(p[LATERAL_SPEED], math.sqrt(2.0 * p[LATERAL_ACCEL] * abs(dy)))
    return v if dy > 0.0 else -v
