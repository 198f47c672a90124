"""The strategy of Section 4 compiled: one kernel over all vehicles or a set of ego vehicles.

:func:`accelerations_fn` gives the function that every engine calls (the batch engine for
all vehicles, a CAV host for its own); it computes what the readable numpy reference
:func:`tf_core.model.strategy.evaluate` computes, kept for the tests. One neighbour structure
serves every term: the vehicles are sorted along the ring once per step, and each ego
vehicle scans once downstream and once upstream in that order. Each term (repulsion and the
leader bound, nudging, the safety layer's gap and side bounds, the safety filter's pairs)
keeps exactly the candidates of the reference's window for that term (the same reach and
the same comparisons, see :func:`tf_core.road.neighbours.window`), so the two differ only where
libm and numpy round differently: erf here is libm's (scipy's cephes erf there) and
lambda = |f_x|^eta libm's pow (numpy's SIMD pow there), each within 1 ulp
(tests/model/test_kernel.py states the tolerance).

The sums over neighbours run strongest first, as in the reference, and one ego vehicle's
result never depends on which others are computed with it: a CAV host computing its own
vehicles gets bit for bit what the batch engine gets for them, by construction (the safety
filter's bounds are minima and maxima over the same pairs either way). Compiled
once per machine and cached on disk (numba ``cache=True``).
"""

from __future__ import annotations

import functools
import math
from typing import Callable

import numba
import numpy as np

from ..params import Road, Strategy
from ..road.neighbours import REACH_MARGIN, RingOrder, ring_index, ring_offset
from ..road.profile import Profile, edge_exit, edge_extreme
from ..safety.filter import CHANGE_TOL, CHECK_TOL, EDGE_MARGIN
from ..state import Commands, VehicleState
from . import passing as pas
from .potential import MIN_RAMP

# error_model='numpy': a division by zero gives inf as in numpy (the reference) and costs
# no check; nothing here divides by zero from a valid state.
JIT = dict(cache=True, nogil=True, error_model='numpy')

# The float coefficients of a strategy, in this order (see :func:`coefficients`).
_FLOATS = ('c_x_ca', 'c_y_ca', 'gamma_x', 'gamma_y', 'time_gap_x', 'time_gap_y', 'omega',
           'eta', 'alpha', 'beta', 'ux_min', 'ux_max', 'uy_max', 'interaction_range',
           'guard_horizon', 'aura_margin_x', 'aura_margin_y', 'aura_ramp_margin_y',
           'eq12_time_gap', 'leader_speed_margin', 'speed_factor',
           'long_accel_threshold', 'filter_human_reaction', 'yield_range',
           'sensing_range') + pas.FLOATS
(C_X, C_Y, GAMMA_X, GAMMA_Y, TGX, TGY, OMEGA, ETA, ALPHA, BETA, UX_MIN, UX_MAX, UY_MAX,
 RANGE, HORIZON, MX, MY, RMY, EQ12, SPEED_MARGIN, SPEED_FACTOR,
 LONG_FREE, HUMAN_REACTION, YIELD_RANGE, SENSE) = range(len(_FLOATS) - len(pas.FLOATS))
PASSING_FIRST = SENSE + 1           # the passing coefficients are f[PASSING_FIRST:]
# m: a follower whose budget (gap + the leader's D) exceeds that of full acceleration by
# this much is free (L, and its bound above u_x^b+ and the filter's threshold): its pair
# changes no bound, so the kernel skips it. 1e-6 m is ~1e-7 m/s of speed, far above the
# rounding of the bound (~1e-14) that would otherwise decide.
FREE_MARGIN = 1e-6
# The integer options, in this order.
(N_RP, N_NG, NUDGE_AUTHORS, LEADER_LAMBDA, ORDER_AUTHORS, LAYER, SAFE_SPEED, FILTER,
 PASSING) = range(9)


def coefficients(strategy: Strategy) -> tuple[np.ndarray, np.ndarray]:
    """(floats, options): the strategy as the kernel's two parameter vectors.

    The safety layer fixes the road bound to the text's (speed factor 1, order
    ``safety_first``), as in :func:`tf_core.model.strategy.evaluate`.
    """
    s = strategy
    layer = s.safety == 'layer'
    values = {f: getattr(s, f) for f in _FLOATS if f != 'speed_factor'}
    values['speed_factor'] = 1.0 if layer else s.boundary_speed_factor
    floats = np.array([values[f] for f in _FLOATS], dtype=np.float64)
    options = np.array([s.n_rp, s.n_ng, s.nudging_aura == 'authors2019',
                        s.leader_rule == 'largest_lambda',
                        not layer and s.bound_order == 'authors2019', layer,
                        s.eq12_speed == 'safe_distance', s.safety == 'filter', s.passing],
                       dtype=np.int64)
    return floats, options


@numba.njit(**JIT)
def _ramp_hat(delta, d_rise, d_flat, d_fall):
    """H of eq. (8); see :func:`tf_core.model.potential.ramp_hat`.

    Outside the support the result is 0 without a division (the same 0: the quotient
    would be <= 0, or >= 1 on the fall).
    """
    if d_rise > MIN_RAMP:
        rise = d_flat + delta + d_rise
        if rise <= 0.0:
            return 0.0
        rise = rise / d_rise
    else:
        rise = 1.0 if delta >= -d_flat else 0.0
    if d_fall > MIN_RAMP:
        fall = delta - d_flat
        if fall >= d_fall:
            return 0.0
        fall = 1.0 - fall / d_fall
    else:
        fall = 1.0 if delta <= d_flat else 0.0
    return max(0.0, min(1.0, min(fall, rise)))


@numba.njit(**JIT)
def _box_aura(dx, dy, l_x, d_x, l_y, d_y, margin_x, margin_y, ramp_margin_y):
    """Pi of eq. (9) from L_x, D_x, L_y, D_y (m); see :func:`tf_core.model.potential.box_aura`."""
    half = 0.5 * l_x
    h_x = _ramp_hat(dx, half, half + d_x + margin_x, half)
    if h_x == 0.0:
        return 0.0
    ramp_y = l_y + ramp_margin_y
    return h_x * _ramp_hat(dy, ramp_y, d_y + margin_y, ramp_y)


@numba.njit(inline='always', **JIT)
def _aura(dx, dy, vx_up, vx_down, vy_up, vy_down, l_up, l_down, w_up, w_down, f):
    """Pi of eq. (9) of downstream j on upstream i; see :func:`tf_core.model.potential.aura`."""
    l_x = vx_up * f[TGX]                                                # L_x (4.D)
    d_x = (0.5 * max(0.0, vx_up - f[OMEGA] * vx_down) ** 2 / f[C_X]
           + 0.5 * (l_up + l_down))                                     # D_x (4.D)
    l_y = abs(vy_up - vy_down) * f[TGY]                                 # L_y (4.D)
    d_y = 0.5 * (w_up + w_down)                                         # D_y (4.D)
    return _box_aura(dx, dy, l_x, d_x, l_y, d_y, f[MX], f[MY], f[RMY])


@numba.njit(**JIT)
def _boundary_limit(distance, speed, u, t):
    """Eq. (10), derived form; see :func:`tf_core.model.bounds.boundary_accel_limit`."""
    d = max(distance, 0.0)
    disc = u * u - 4.0 * u * speed / t + 8.0 * u * d / (t * t)
    if disc < 0.0:
        return -u
    return max(0.5 * (-(u + 2.0 * speed / t) + math.sqrt(disc)), -u)


@numba.njit(**JIT)
def _stopping_distance(v, decel, t):
    """D(v) of the backup policy, m; see :func:`tf_core.safety.stopping.stopping_distance`."""
    v = max(v, 0.0)
    bt = decel * t
    k = math.floor(v / bt)
    return 0.5 * k * k * bt * t + (k + 0.5) * t * (v - k * bt)


@numba.njit(**JIT)
def _safe_speed(budget, decel, t):
    """Largest v with D(v) <= budget, m/s; see :func:`tf_core.safety.stopping.safe_speed`."""
    dt2 = decel * t * t
    b = max(budget, 0.0)
    k = math.floor(math.sqrt(2.0 * b / dt2))
    if 0.5 * dt2 * (k + 1.0) ** 2 <= b:
        k = k + 1.0
    if k > 0.0 and 0.5 * dt2 * k * k > b:
        k = k - 1.0
    return k * decel * t + (b - 0.5 * dt2 * k * k) / ((k + 0.5) * t)


@numba.njit(**JIT)
def _max_next_speed(budget, decel, t):
    """Largest v' with T v' / 2 + D(v') <= budget.

    See :func:`tf_core.safety.stopping.max_next_speed`.
    """
    bt2 = decel * t * t
    pos = max(budget, 0.0)
    k = np.floor(0.5 * (math.sqrt(1.0 + 8.0 * pos / bt2) - 1.0))
    # one correction either way for the rounding of the root
    if 0.5 * bt2 * (k + 1.0) * (k + 2.0) <= pos:
        k = k + 1.0
    if k > 0.0 and 0.5 * bt2 * k * (k + 1.0) > pos:
        k = k - 1.0
    if budget < 0.0:
        return 2.0 * budget / t
    return k * decel * t + (pos - 0.5 * bt2 * (k * k + k)) / ((k + 1.0) * t)


@numba.njit(**JIT)
def _wall_limit(distance, speed, decel, t):
    """Largest acceleration towards a wall, m/s^2; see safety.filter.wall_accel_limit."""
    return (_max_next_speed(distance - 0.5 * t * speed, decel, t) - speed) / t


@numba.njit(**JIT)
def _filter_pair(gap, budget, vx_f, stop_f, dy, w_f, w_l, left_f, right_f, left_l, right_l,
                 b, u, t, free):
    """What a pair (follower f, leader l) keeps for the next step.

    See :func:`tf_core.safety.filter.pair_terms`. Args: the bumper gap and the budget (gap
    + the leader's D), m; the follower's v_x, m/s, and D(v_x), m; dy = y_l - y_f and the
    widths, m; each one's lateral stopping distance towards a vehicle on its left (D(v_y))
    and right (D(-v_y)), m. Returns (bounds the follower's f_x, its limit in m/s^2, walls
    each, the follower's wall and the leader's wall in m, the leader is on the follower's
    left, the pair is unsafe).
    """
    long_ok = gap >= -CHECK_TOL and stop_f <= budget + CHECK_TOL
    long_limit = _wall_limit(budget, vx_f, b, t) if long_ok or gap >= 0.0 else -np.inf
    left = dy > 0.0
    h = abs(dy) - 0.5 * (w_f + w_l) - 2.0 * EDGE_MARGIN
    s_f, s_l = (left_f, right_l) if left else (right_f, left_l)
    total = s_f + s_l
    lat_ok = h >= -CHECK_TOL and total <= h + CHECK_TOL
    share = s_f / total if total > 0.0 else 0.5
    room = max(h, 0.0)
    wall_f = share * room
    keep_lat = lat_ok and not (long_ok and long_limit >= free)
    unsafe = not long_ok and not lat_ok
    return ((not keep_lat and long_ok) or unsafe, long_limit, keep_lat or unsafe, wall_f,
            room - wall_f, left, unsafe)


@numba.njit(**JIT)
def _yield_target(p, x, y, width, kind, order, road_length, road_width, reach, clear):
    """The lateral position (m) a CAV at ring place p heads for to make way for the nearest
    emergency vehicle behind it within ``reach`` m whose band its own overlaps (with
    ``clear`` m): the nearer side of that band that keeps it on the road; NaN where there is
    none to make way for or no room beside it."""
    n = x.size
    i = order[p]
    for k in range(1, n):
        j = order[ring_index(p - k, n)]
        d = ring_offset(x[i] - x[j], road_length)
        if d > reach or d > 0.5 * road_length:
            break
        band = 0.5 * (width[i] + width[j]) + clear
        if kind[j] != EMERGENCY or abs(y[i] - y[j]) >= band:
            continue
        low, high = y[j] - band, y[j] + band
        half = 0.5 * width[i] + EDGE_MARGIN
        best = np.nan
        if low >= half:
            best = low
        if high <= road_width - half and not abs(high - y[i]) >= abs(best - y[i]):
            best = high
        return best
    return np.nan


@numba.njit(**JIT)
def _human_stop(v, a, b, tr, t):
    """m: how far a human at v m/s goes at its reasonable worst case: ``tr`` s more at
    a m/s^2 (its reaction), then braking as a CAV's backup does (b m/s^2)."""
    return v * tr + 0.5 * a * tr * tr + _stopping_distance(v + a * tr, b, t)


@numba.njit(**JIT)
def _human_follow(v, a, b, tr, c, u, t):
    """m: D_h of a human follower at v m/s whose leader moves sideways towards it at c m/s.

    Its worst case lasts its reaction ``tr`` s plus the time the leader may still take to
    enter its band once committed: this step at up to u m/s^2 sideways, then its lateral
    stop, (max(c, 0) + u T) / u + T s in all (docs/safety.md, Lemma 6)."""
    return _human_stop(v, a, b, tr + max(c, 0.0) / u + 2.0 * t, t)


@numba.njit(**JIT)
def coverage(x, kind, order, road_length, sense):
    """What the CAVs' sensors cover of the ring, shared over V2V (collective perception):
    every CAV sees the humans within ``sense`` m of it, and tells the others.

    Args: x (n,) m; kind (n,) (:data:`HUMAN` ...); order: the ring order; L and the
    sensing range, m.

    Returns (covered, ahead, behind): (n,) bool, the humans some CAV sees; (n,) m, for each
    CAV how far ahead (behind) of it the nearest stretch of the ring that no CAV sees
    begins (inf: none; at least ``sense``).
    """
    n = x.size
    covered = np.zeros(n, np.bool_)
    ahead = np.full(n, np.inf)
    behind = np.full(n, np.inf)
    cavs = np.empty(n, np.int64)
    m = 0
    for p in range(n):
        if kind[order[p]] != HUMAN:
            cavs[m] = order[p]
            m += 1
    if m == 0:
        return covered, ahead, behind
    gap = np.empty(m)                     # from CAV k to the next one ahead, m
    anchor = -1
    for k in range(m):
        gap[k] = (ring_offset(x[cavs[ring_index(k + 1, m)]] - x[cavs[k]], road_length) if m > 1
                  else road_length)
        if gap[k] > 2.0 * sense and anchor < 0:
            anchor = k
    if anchor >= 0:
        for s in range(m):                # backwards from the last CAV before a stretch
            k = ring_index(anchor - s, m)
            ahead[cavs[k]] = (sense if gap[k] > 2.0 * sense
                              else gap[k] + ahead[cavs[ring_index(k + 1, m)]])
        first = ring_index(anchor + 1, m)  # forwards from the first CAV after it
        for s in range(m):
            k = ring_index(first + s, m)
            before = ring_index(k - 1, m)
            behind[cavs[k]] = (sense if gap[before] > 2.0 * sense
                               else gap[before] + behind[cavs[before]])
    last = -1
    for p in range(2 * n):                # the nearest CAV behind each human
        j = order[ring_index(p, n)]
        if kind[j] != HUMAN:
            last = j
        elif last >= 0 and ring_offset(x[j] - x[last], road_length) <= sense:
            covered[j] = True
    last = -1
    for p in range(2 * n - 1, -1, -1):    # and ahead
        j = order[ring_index(p, n)]
        if kind[j] != HUMAN:
            last = j
        elif last >= 0 and ring_offset(x[last] - x[j], road_length) <= sense:
            covered[j] = True
    return covered, ahead, behind


@numba.njit(**JIT)
def _filter_reach(vx, length, l_max, b, a, t):
    """safety.filter.forward_reach, m: no leader farther ahead bounds a follower at vx."""
    return (vx * t + 0.5 * a * t * t + _stopping_distance(vx + a * t, b, t)
            + 0.5 * (length + l_max) + EDGE_MARGIN)


@numba.njit(**JIT)
def _add_wall(room, vy_e, left, u, t, lower, upper):
    """A wall ``room`` m to the ego's left (right) narrows f_y's interval from above (below)."""
    if left:
        return lower, min(upper, _wall_limit(room, vy_e, u, t))
    return max(lower, -_wall_limit(room, -vy_e, u, t)), upper


@numba.njit(**JIT)
def filter_clip(fx, fy, hi_x, lo_y, hi_y, y, vx, vy, w, road_width, b, u, t):
    """The end of a safety filter, for one vehicle: the road edges as walls, every
    interval widened to the backup command (a no-op from a safe state), the clip.

    Args: the nominal command, m/s^2; the filter's bound on f_x and interval on f_y,
    m/s^2; the vehicle's y, v_x, v_y and width (m, m/s); W, m; b = -u_x^b-, u = u_y^b,
    m/s^2; T, s. Returns (fx, fy, changed): see :func:`tf_core.safety.filter.apply`.
    """
    half = 0.5 * w
    return clip_walls(fx, fy, hi_x, lo_y, hi_y, road_width - (y + half) - EDGE_MARGIN,
                      y - half - EDGE_MARGIN, vx, vy, b, u, t)


@numba.njit(**JIT)
def clip_walls(fx, fy, hi_x, lo_y, hi_y, room_left, room_right, vx, vy, b, u, t):
    """:func:`filter_clip` with the road's walls given: ``room_left`` (``room_right``) m
    between the vehicle's side and the wall on its left (right)."""
    lo, hi = _add_wall(room_left, vy, True, u, t, lo_y, hi_y)
    lo, hi = _add_wall(room_right, vy, False, u, t, lo, hi)
    lo_x = max(-b, -vx / t)
    a_y = min(max(-vy / t, -u), u)
    out_x = min(max(fx, lo_x), max(hi_x, lo_x))
    out_y = min(max(fy, min(lo, a_y)), max(hi, a_y))
    return out_x, out_y, abs(out_x - fx) > CHANGE_TOL or abs(out_y - fy) > CHANGE_TOL


@numba.njit(**JIT)
def road_walls(x, y, vx, vy, length, width, road_width, px, pr, pl, b, u, a, t):
    """The safety filter's road condition for one vehicle on edges that vary with x
    (docs/safety.md, "A road whose width varies").

    Per edge: the wall is the edge's nearest position over the stretch the vehicle could
    need to stop from full acceleration (its footprint, this step's travel at u_x^b+ and
    the stopping distance after it). Where the edge comes closer within that stretch than
    at the footprint and the vehicle's lateral stopping edge does not fit under it, the
    vehicle instead keeps that stopping edge where it is (a wall at S(v_y)) and keeps able
    to stop before the point where it would leave the road (a bound on f_x, as behind a
    stopped leader there). Constant edges (``px`` empty) are the ring's walls.

    Args: the vehicle's x, y (m), v_x, v_y (m/s), length and width (m); W, m (constant
    edges); the profile's breakpoints and edges (:class:`tf_core.road.profile.Profile`);
    b = -u_x^b-, u = u_y^b, a = u_x^b+, m/s^2; T, s.

    Returns (room_left, room_right, hi_x): m to each wall, and the bound on f_x, m/s^2
    (inf: none).
    """
    half = 0.5 * width
    if px.size == 0:
        return road_width - (y + half) - EDGE_MARGIN, y - half - EDGE_MARGIN, np.inf
    rear, front = x - 0.5 * length, x + 0.5 * length
    reach = front + vx * t + 0.5 * a * t * t + _stopping_distance(vx + a * t, b, t)
    hi_x = np.inf
    here = edge_extreme(px, pl, rear, front, 1.0)
    full = edge_extreme(px, pl, rear, reach, 1.0)
    room_left = full - (y + half) - EDGE_MARGIN
    stop = _stopping_distance(vy, u, t)
    if full < here and stop > room_left:
        out = edge_exit(px, pl, rear, y + half + EDGE_MARGIN + stop, 1.0)
        if out < np.inf:              # (inf: its stopping edge touches the edge, rounded)
            hi_x = min(hi_x, _wall_limit(out - front - EDGE_MARGIN, vx, b, t))
        room_left = stop
    here = edge_extreme(px, pr, rear, front, -1.0)
    full = edge_extreme(px, pr, rear, reach, -1.0)
    room_right = (y - half - full) - EDGE_MARGIN
    stop = _stopping_distance(-vy, u, t)
    if full > here and stop > room_right:
        out = edge_exit(px, pr, rear, y - half - EDGE_MARGIN - stop, -1.0)
        if out < np.inf:
            hi_x = min(hi_x, _wall_limit(out - front - EDGE_MARGIN, vx, b, t))
        room_right = stop
    return room_left, room_right, hi_x


@numba.njit(inline='always', **JIT)
def edges_ahead(x, vx, length, road_width, px, pr, pl, b, t):
    """(right, left) edges, m, that eq. (10) bounds a vehicle by: the nearest positions of
    each edge over its footprint and its stopping distance ahead (the edge it meets before
    it could stop); constant edges (``px`` empty): 0 and W."""
    if px.size == 0:
        return 0.0, road_width
    rear = x - 0.5 * length
    end = x + 0.5 * length + _stopping_distance(vx, b, t)
    return edge_extreme(px, pr, rear, end, -1.0), edge_extreme(px, pl, rear, end, 1.0)


@numba.njit(**JIT)
def _stopping_limit(gap, v_ego, v_lead, b, t):
    """The gap bound; see :func:`tf_core.model.safety_layer.stopping_accel_limit`."""
    v_lead_next = max(v_lead - b * t, 0.0)
    if v_lead > b * t:
        s_lead = v_lead * t - 0.5 * b * t * t
    else:
        s_lead = v_lead * v_lead / (2.0 * b)
    g0 = (gap + s_lead - v_ego * t + v_lead_next * v_lead_next / (2.0 * b)
          - 0.125 * b * t * t)
    disc = 0.25 * b * b * t * t + b * t * v_ego + 2.0 * b * g0
    if disc < 0.0:
        return -np.inf
    return (-0.5 * b * t + math.sqrt(disc) - v_ego) / t


@numba.njit(**JIT)
def _side_limit(dy, long_gap_ok, w_e, w_j, vy_e, vy_j, u, t, lower, upper):
    """The side-by-side bound of one neighbour (safety layer), folded into (lower, upper).

    See :func:`tf_core.model.safety_layer.lateral_bounds`; ``dy`` = y_j - y_ego, m.
    """
    gap = abs(dy) - 0.5 * (w_e + w_j)
    if not (long_gap_ok and gap >= 0.0):
        return lower, upper
    gap = max(gap - 2.0 * EDGE_MARGIN, 0.0)
    toward = 1.0 if dy > 0.0 else -1.0
    v_ego = vy_e * toward
    v_other = -vy_j * toward
    stop_ego = max(v_ego, 0.0) ** 2 / (2.0 * u)
    stop_other = max(v_other, 0.0) ** 2 / (2.0 * u)
    total = stop_ego + stop_other
    share = stop_ego / total if total > 0.0 else 0.5
    limit = _boundary_limit(gap * share, v_ego, u, t)
    if toward > 0.0:
        return lower, min(upper, limit)
    return max(lower, -limit), upper


@numba.njit(inline='always', **JIT)
def _keep_strongest(mag, vid, j, dist, dy, count, k, b_mag, b_id, b_j, b_dist, b_dy):
    """Insert a candidate into the (at most) k strongest so far, strongest first.

    Ties go to the smaller vehicle id (:func:`tf_core.road.neighbours.strongest`). Returns the
    new count.
    """
    if count == k:
        last = k - 1
        if not (mag > b_mag[last] or (mag == b_mag[last] and vid < b_id[last])):
            return count
        pos = last
    else:
        pos = count
        count += 1
    while pos > 0 and (mag > b_mag[pos - 1] or (mag == b_mag[pos - 1] and vid < b_id[pos - 1])):
        b_mag[pos], b_id[pos], b_j[pos] = b_mag[pos - 1], b_id[pos - 1], b_j[pos - 1]
        b_dist[pos], b_dy[pos] = b_dist[pos - 1], b_dy[pos - 1]
        pos -= 1
    b_mag[pos], b_id[pos], b_j[pos], b_dist[pos], b_dy[pos] = mag, vid, j, dist, dy
    return count


@numba.njit(inline='always', **JIT)
def _extremes(vx, length):
    """(min v_x, max v_x, max length) of n >= 1 vehicles in one pass: numpy's min and max
    of the same arrays (no NaN here)."""
    vx_min = vx_max = vx[0]
    l_max = length[0]
    for j in range(1, vx.size):
        vx_min = min(vx_min, vx[j])
        vx_max = max(vx_max, vx[j])
        l_max = max(l_max, length[j])
    return vx_min, vx_max, l_max


# The edges of a ring (constant): an empty profile (tf_core.road.profile.Profile).
NO_EDGES = np.empty(0)
# The kernel's vehicle kinds (docs/mixed_traffic.md); its ``kind`` when every vehicle is a
# CAV, and its ``limits`` when every vehicle has the strategy's
HUMAN, CAV, EMERGENCY = 0, 1, 2
EVERY_ONE = np.empty(0, np.uint8)
STRATEGY_LIMITS = np.empty((2, 0))


@numba.njit(**JIT)
def strategy_kernel(x, y, vx, vy, length, width, vd, vid, kind, limits, order, rank, sx, ego,
                    every, f, o, road_length, road_width, t):
    """Commands, m/s^2, of the ego vehicles on the ring (constant edges): see
    :func:`road_kernel`."""
    return road_kernel(x, y, vx, vy, length, width, vd, vid, kind, limits, order, rank, sx, ego,
                       every, f, o, road_length, road_width, NO_EDGES, NO_EDGES, NO_EDGES, t)


@numba.njit(**JIT)
def kernel_work(n, e_n, f, o, road_width):
    """The arrays one call of :func:`road_kernel_into` writes, for up to n vehicles and
    e_n ego vehicles (coefficients and W as its own): a caller that evaluates many small
    views in a row (the radio's receivers) allocates them once.

    (floats (5, e_n): the commands and the filter's intervals; changed (e_n,);
    unsafe (e_n,); strongest (3, k) and (2, k): the candidates kept of S^rp / S^ng;
    fwd: passing's candidates; per vehicle (6, n): the filter's stopping distances
    (n = 0 without the filter); (5 n,): passing's vehicles in ring order (n = 0 without
    passing)).
    """
    kb = max(o[N_RP], o[N_NG], 1)
    n_fwd = int(road_width / f[PASSING_FIRST + pas.GRID]) + 3 if o[PASSING] != 0 else 1
    return (np.empty((5, e_n)), np.zeros(e_n, np.bool_), np.zeros(e_n, np.int64),
            np.empty((3, kb)), np.empty((2, kb), np.int64), np.empty(n_fwd),
            np.empty((6, n if o[FILTER] != 0 else 0)),
            np.empty(5 * n if o[PASSING] != 0 else 0))


@numba.njit(**JIT)
def road_kernel(x, y, vx, vy, length, width, vd, vid, kind, limits, order, rank, sx, ego, every,
                f, o, road_length, road_width, px, pr, pl, t):
    """Commands, m/s^2, of the ego vehicles: eqs. (1)-(2) + 4.F, then the safety filter.

    Args:
        x, y, vx, vy, length, width, vd, vid: (n,) the state's arrays (m, m/s, ids).
        limits: (2, n) each vehicle's braking limit b_j > 0 and acceleration limit (m/s^2;
            a truck's are lower, docs/mixed_traffic.md), or (2, 0) (:data:`STRATEGY_LIMITS`):
            the strategy's, -u_x^b- and u_x^b+, for all.
        kind: (n,) uint8, each vehicle's kind (:data:`HUMAN`, :data:`CAV`,
            :data:`EMERGENCY`), or empty (:data:`EVERY_ONE`): all are CAVs. A human driver
            (docs/mixed_traffic.md) does not nudge, and the filter takes it at its
            reasonable worst case: it may go on for ``filter_human_reaction`` s at u_x^b+
            and at its lateral speed before it brakes as a CAV's backup does
            (:func:`_human_stop`; as a follower of a CAV moving sideways towards it, for
            as long as that CAV may still take to enter its band: :func:`_human_follow`).
            A CAV sees a human within ``sensing_range`` m only and keeps the range rule
            against one it cannot see (docs/safety.md, "Sensing range").
            A CAV up to ``yield_range`` m ahead of an emergency
            vehicle whose band its own overlaps makes way (:func:`_yield_target`).
        order, rank, sx: (n,) the state's :class:`tf_core.road.neighbours.RingOrder`.
        ego: (E,) positions of the ego vehicles.
        every: ``ego`` is arange(n): the safety filter then decides each pair once, as its
            follower sees it, for both (as :func:`tf_core.safety.filter.apply`); otherwise
            each ego also looks back for the followers it leads, with their own windows.
        f, o: the strategy's coefficients and options (:func:`coefficients`).
        road_length: L, m (an open road: the ring it is simulated on, ``Road.ring_length``).
        road_width: W, m (with a profile: its widest section, which sizes passing's
            candidates).
        px, pr, pl: the road's edges (:class:`tf_core.road.profile.Profile`; empty: constant,
            0 and W): eq. (10), passing's candidates and the filter's road walls take the
            edges ahead.
        t: T in s.

    Returns:
        (fx, fy, changed, unsafe_pairs), each (E,): as :class:`tf_core.state.Commands`.
    """
    return road_kernel_into(x, y, vx, vy, length, width, vd, vid, kind, limits, order, rank, sx,
                            ego, every, f, o, road_length, road_width, px, pr, pl, t,
                            kernel_work(x.size, ego.size, f, o, road_width))


@numba.njit(inline='always', **JIT)
def road_kernel_into(x, y, vx, vy, length, width, vd, vid, kind, limits, order, rank, sx, ego,
                     every, f, o, road_length, road_width, px, pr, pl, t, work):
    """:func:`road_kernel` into ``work`` (:func:`kernel_work` for at least n vehicles and
    exactly E egos); the arrays it returns are views of ``work``."""
    n = x.size
    vx_min, vx_max, l_max = _extremes(vx, length)
    n_rp, n_ng = o[N_RP], o[N_NG]
    layer = o[LAYER] != 0
    filt = o[FILTER] != 0
    rng = f[RANGE]
    # the filter's windows: one orientation per pair, within half the ring
    half_ring = np.nextafter(0.5 * road_length, 0.0)
    b = -f[UX_MIN]
    h = f[HORIZON]
    u = f[UY_MAX]
    ux_max = f[UX_MAX]
    long_room_acc = 0.5 * (f[UX_MAX] - f[UX_MIN]) * h * h
    lat_reach_v = (vx_max - vx_min) * h
    floats, changed, unsafe, b_float, b_int, fwd, per_vehicle, passing_ring = work
    b_mag, b_dist, b_dy = b_float[0], b_float[1], b_float[2]
    b_id, b_j = b_int[0], b_int[1]
    fx_out, fy_out = floats[0], floats[1]
    for a in range(ego.size):
        changed[a] = False
        unsafe[a] = 0
    passing = o[PASSING] != 0
    pf = f[PASSING_FIRST:]
    has_ev = False
    if f[YIELD_RANGE] > 0.0:
        for j in range(kind.size):
            has_ev = has_ev or kind[j] == EMERGENCY
    # the humans the CAVs' sensors see, shared over V2V: those within the sensing range
    # of some CAV (docs/safety.md, "Sensing range"); with any human on the road the filter
    # keeps the range rule against those in the stretches no CAV sees
    sense = f[SENSE]
    sensing = False
    for j in range(kind.size):
        sensing = sensing or kind[j] == HUMAN
    if sensing:
        covered, unseen_ahead, unseen_behind = coverage(x, kind, order, road_length, sense)
    else:
        # none needed: empty views of the work arrays (no allocation per call)
        covered, unseen_ahead, unseen_behind = changed[:0], fwd[:0], fwd[:0]
    slow = pas.slowest_ahead(x, vx, order, road_length, rng) if passing else fwd
    ring = pas.ring_arrays(x, y, vx, length, width, order, passing_ring) if passing \
        else passing_ring.reshape((5, 0))
    # the safety filter's interval of each ego: [lo_fx, hi_fx] x [flt_lo, flt_hi]
    hi_fx, flt_hi, flt_lo = floats[2], floats[3], floats[4]
    own = limits.shape[1] > 0
    for a in range(ego.size):
        hi_fx[a], flt_hi[a], flt_lo[a] = limits[1, ego[a]] if own else ux_max, u, -u
    if filt:
        stop_x, stop_left, stop_right = per_vehicle[0], per_vehicle[1], per_vehicle[2]
        free_budget, stop_follow, reach_follow = per_vehicle[3], per_vehicle[4], per_vehicle[5]
        tr = f[HUMAN_REACTION]
        b_low, a_top = b, ux_max
        # a human's longest worst case: its leader the fastest one sideways (_human_follow)
        tr_top = tr
        if kind.size > 0:
            tr_top = tr + np.max(np.abs(vy)) / u + 2.0 * t
        # the unseen human of the range rule: no human goes faster than its desired speed
        # (the IDM's), so none covers more than the top one in its reaction nor needs
        # longer to stop than the longest stop from its own
        v_ph = d_ph = 0.0
        for j in range(n):
            # as a leader j may brake at b (a truck's lower limit only lengthens its stop);
            # as a follower it brakes at its own brake_j and accelerates at up to its own accel_j
            brake_j, accel_j = (limits[0, j], limits[1, j]) if own else (b, ux_max)
            b_low, a_top = min(b_low, brake_j), max(a_top, accel_j)
            stop_x[j] = _stopping_distance(vx[j], b, t)
            stop_left[j] = _stopping_distance(vy[j], u, t)
            stop_right[j] = _stopping_distance(-vy[j], u, t)
            # what the follower covers this step at full acceleration, then braking
            v_free = vx[j] + max(f[LONG_FREE], accel_j) * t
            free_budget[j] = (0.5 * t * (vx[j] + v_free) + _stopping_distance(v_free, brake_j, t)
                              + FREE_MARGIN)
            # j as a follower: D(v_x), and how far ahead a leader can bound it
            stop_follow[j] = _stopping_distance(vx[j], brake_j, t)
            reach_follow[j] = _filter_reach(vx[j], length[j], l_max, brake_j, accel_j, t)
            if kind.size > 0 and kind[j] == HUMAN:
                v_ph = max(v_ph, vd[j])
                d_ph = max(d_ph, _stopping_distance(vd[j], brake_j, t))
                # a human at its reasonable worst case (docs/mixed_traffic.md); as a follower
                # its D_h is the pair's (_human_follow), bounded here by the longest
                free_budget[j] = (0.5 * t * (vx[j] + v_free)
                                  + _human_stop(v_free, accel_j, brake_j, tr_top, t)
                                  + FREE_MARGIN)
                reach_follow[j] = (vx[j] * t + 0.5 * accel_j * t * t
                                   + _human_stop(vx[j] + accel_j * t, accel_j, brake_j, tr_top,
                                                 t)
                                   + 0.5 * (length[j] + l_max) + EDGE_MARGIN)
                stop_left[j] = max(vy[j], 0.0) * tr + stop_left[j]
                stop_right[j] = max(-vy[j], 0.0) * tr + stop_right[j]
        # the farthest any follower can be bound (the fastest, longest one), plus 1 m for
        # rounding: the scan back only bounds the search, each follower's window decides
        flt_back = _filter_reach(vx_max, l_max, l_max, b_low, a_top, t) + REACH_MARGIN
        if kind.size > 0:
            flt_back = max(flt_back, vx_max * t + 0.5 * a_top * t * t
                           + _human_stop(vx_max + a_top * t, a_top, b_low, tr_top, t) + l_max
                           + EDGE_MARGIN + REACH_MARGIN)
    for a in range(ego.size):
        i = ego[a]
        x_e, y_e, vx_e, vy_e = x[i], y[i], vx[i], vy[i]
        l_e, w_e, vd_e = length[i], width[i], vd[i]
        b_e, a_e = (limits[0, i], limits[1, i]) if own else (b, ux_max)
        p = rank[i]
        # the reaches of the reference's windows (neighbours.window: min(reach, Delta) + 1)
        rep_reach = (vx_e * f[TGX] + 0.5 * max(0.0, vx_e - f[OMEGA] * vx_min) ** 2 / f[C_X]
                     + 0.5 * (l_e + l_max) + f[MX])
        fwd_rep = x_e + (min(rep_reach, rng) + REACH_MARGIN)
        fwd_end = fwd_rep
        fwd_gap = fwd_lat = bwd_lat = 0.0
        lat_reach = 0.5 * (l_e + l_max) + lat_reach_v + long_room_acc
        if layer:
            v_top = vx_e + ux_max * t
            gap_reach = (vx_e * t + 0.5 * ux_max * t * t + v_top * v_top / (2.0 * b)
                         + 0.5 * (l_e + l_max))
            fwd_gap = x_e + (min(gap_reach, rng) + REACH_MARGIN)
            fwd_lat = x_e + (min(lat_reach, rng) + REACH_MARGIN)
            fwd_end = max(fwd_end, max(fwd_gap, fwd_lat))
        fwd_flt = bwd_flt = 0.0
        if filt:
            fwd_flt = x_e + (min(_filter_reach(vx_e, l_e, l_max, b_e, a_e, t), half_ring)
                             + REACH_MARGIN)
            fwd_end = max(fwd_end, fwd_flt)
            if sensing:
                # the range rule (as the radio's, tf_core.radio.aged_filter): a human may be
                # stopped where the stretch no CAV sees begins ahead (the CAV keeps L
                # against it), or come from the one behind at the humans' top speed: where
                # the CAV could not keep L against that one, it freezes sideways (its
                # lateral stopping edges do not grow: it enters no band such a human may be
                # in)
                half_ph = 0.5 * (l_e + l_max) + EDGE_MARGIN
                if unseen_ahead[i] < np.inf:
                    hi_fx[a] = min(hi_fx[a], _wall_limit(unseen_ahead[i] - half_ph, vx_e,
                                                         b_e, t))
                if (unseen_behind[i] < np.inf
                        and v_ph * (tr + abs(vy_e) / u + 2.0 * t) + d_ph   # _human_follow
                        > unseen_behind[i] - half_ph + stop_x[i]):
                    flt_lo[a], flt_hi[a] = _add_wall(stop_left[i], vy_e, True, u, t,
                                                     flt_lo[a], flt_hi[a])
                    flt_lo[a], flt_hi[a] = _add_wall(stop_right[i], vy_e, False, u, t,
                                                     flt_lo[a], flt_hi[a])
        # downstream: repulsion (4.C, 4.E), the gap bound, the side bounds ahead
        count = 0
        gap_limit = np.inf
        side_lo, side_hi = -np.inf, np.inf
        for k in range(1, n):
            pos = p + k
            wrapped = pos >= n
            ext = sx[pos - n] + road_length if wrapped else sx[pos]
            if ext > fwd_end:
                break
            j = order[pos - n] if wrapped else order[pos]
            d = ring_offset(x[j] - x_e, road_length)
            if wrapped and not d > 0.0:
                continue
            if sensing and kind[j] == HUMAN and not covered[j]:
                continue                                # not seen
            # the ego as the follower of j (and, for every vehicle, j as its leader); a
            # free pair (FREE_MARGIN) changes no bound
            gap = d - 0.5 * (l_e + length[j]) - EDGE_MARGIN
            if (filt and ext <= fwd_flt and d <= half_ring
                    and not (gap >= 0.0 and gap + stop_x[j] >= free_budget[i])):
                stop_e = stop_follow[i]
                if kind.size > 0 and kind[i] == HUMAN:
                    stop_e = _human_follow(vx_e, a_e, b_e, tr,
                                           vy[j] if y[j] < y_e else -vy[j], u, t)
                bound_x, limit, walls, wall, wall_j, left, bad = _filter_pair(
                    gap, gap + stop_x[j], vx_e, stop_e, y[j] - y_e, w_e, width[j],
                    stop_left[i], stop_right[i], stop_left[j], stop_right[j], b_e, u, t,
                    f[LONG_FREE])
                if bound_x:
                    hi_fx[a] = min(hi_fx[a], limit)
                if walls:
                    flt_lo[a], flt_hi[a] = _add_wall(wall, vy_e, left, u, t, flt_lo[a],
                                                     flt_hi[a])
                    if every:
                        flt_lo[j], flt_hi[j] = _add_wall(wall_j, vy[j], not left, u, t,
                                                         flt_lo[j], flt_hi[j])
                if bad:
                    unsafe[a] += 1
                    if every:
                        unsafe[j] += 1
            if d > rng:
                continue
            dy = y_e - y[j]
            if ext <= fwd_rep and n_rp > 0:
                mag = _aura(-d, dy, vx_e, vx[j], vy_e, vy[j], l_e, length[j], w_e, width[j],
                            f)
                if mag > 0.0:
                    count = _keep_strongest(mag, vid[j], j, d, dy, count, n_rp, b_mag, b_id,
                                            b_j, b_dist, b_dy)
            if layer:
                if ext <= fwd_gap:
                    lateral_room = (0.5 * (w_e + width[j]) + (abs(vy_e) + abs(vy[j])) * h
                                    + u * h * h)
                    if abs(y_e - y[j]) < lateral_room:
                        gap = d - 0.5 * (l_e + length[j]) - EDGE_MARGIN
                        gap_limit = min(gap_limit, _stopping_limit(gap, vx_e, vx[j], b, t))
                if ext <= fwd_lat:
                    long_room = (0.5 * (l_e + length[j]) + abs(vx_e - vx[j]) * h
                                 + long_room_acc)
                    side_lo, side_hi = _side_limit(-dy, d < long_room, w_e, width[j], vy_e,
                                                   vy[j], u, t, side_lo, side_hi)
        # the repulsion and the leader bound of eqs. (11)-(12) over S^rp, strongest first
        frp_x = frp_y = 0.0
        leader = np.inf
        best_lam = -1.0
        for c in range(count):
            j = b_j[c]
            m, d, dy = b_mag[c], b_dist[c], b_dy[c]
            norm = math.hypot(d, dy)
            cx = m * (-d) / norm if norm > 0.0 else 0.0
            if passing and abs(dy) - 0.5 * (w_e + width[j]) >= pf[pas.CLEARANCE]:
                cx = 0.0                                # beside the ego's band: sideways
            frp_x = frp_x + cx
            frp_y = frp_y + (m * dy / norm if norm > 0.0 else 0.0)
            lam = abs(min(max(cx, -1.0), 1.0)) ** f[ETA]
            gap = d - 0.5 * (l_e + length[j])
            if o[SAFE_SPEED] != 0:
                v_hat = _safe_speed(gap + _stopping_distance(vx[j], -f[UX_MIN], t), b_e, t)
            else:
                v_hat = min(gap / f[EQ12], vx[j] - f[SPEED_MARGIN])              # eq. (12)
            zeta = (1.0 - lam) * (vd_e - vx_e) / t + lam * (v_hat - vx_e) / t     # eq. (11)
            if o[LEADER_LAMBDA] != 0:
                if lam > 0.0 and math.isfinite(zeta) and lam > best_lam:
                    best_lam, leader = lam, zeta
            else:
                leader = min(leader, zeta)
        # upstream: nudging (4.C, 4.E), the side bounds behind
        fng_x = fng_y = 0.0
        if n_ng > 0 or layer or (filt and not every):
            authors = o[NUDGE_AUTHORS] != 0
            if authors:
                # the support |dx| < L_x + D_x + margin_x, with the fastest nudger's D_x
                ng_reach = (vx_e * f[TGX] + 0.5 * vx_max ** 2 / f[C_X]
                            + 0.5 * (l_e + l_max) + f[MX])
            else:
                ng_reach = (vx_max * f[TGX]
                            + 0.5 * max(0.0, vx_max - f[OMEGA] * vx_e) ** 2 / f[C_X]
                            + 0.5 * (l_max + l_e) + f[MX])
            bwd_ng = x_e - (min(ng_reach, rng) + REACH_MARGIN)
            bwd_end = bwd_ng if n_ng > 0 else np.inf
            if layer:
                bwd_lat = x_e - (min(lat_reach, rng) + REACH_MARGIN)
                bwd_end = min(bwd_end, bwd_lat)
            if filt and not every:
                bwd_flt = x_e - (min(flt_back, half_ring) + REACH_MARGIN)
                bwd_end = min(bwd_end, bwd_flt)
            count = 0
            for k in range(1, n):
                pos = p - k
                wrapped = pos < 0
                ext = sx[pos + n] - road_length if wrapped else sx[pos]
                if ext < bwd_end:
                    break
                j = order[pos + n] if wrapped else order[pos]
                d = ring_offset(x_e - x[j], road_length)
                if wrapped and not d > 0.0:
                    continue
                if sensing and kind[j] == HUMAN and not covered[j]:
                    continue                            # not seen
                # the ego as the leader of j, in j's own window; its wall is away from j
                gap = d - 0.5 * (length[j] + l_e) - EDGE_MARGIN
                if (filt and not every and ext >= bwd_flt and d <= half_ring
                        and not (gap >= 0.0 and gap + stop_x[i] >= free_budget[j])
                        and (x_e + road_length if wrapped else x_e)
                        <= x[j] + (min(reach_follow[j], half_ring) + REACH_MARGIN)):
                    stop_j = stop_follow[j]
                    if kind.size > 0 and kind[j] == HUMAN:
                        stop_j = _human_follow(vx[j], limits[1, j] if own else ux_max,
                                               limits[0, j] if own else b, tr,
                                               vy_e if y_e < y[j] else -vy_e, u, t)
                    _, _, walls, _, wall, left, bad = _filter_pair(
                        gap, gap + stop_x[i], vx[j], stop_j, y_e - y[j], width[j], w_e,
                        stop_left[j], stop_right[j], stop_left[i], stop_right[i],
                        limits[0, j] if own else b, u, t, f[LONG_FREE])
                    if walls:
                        flt_lo[a], flt_hi[a] = _add_wall(wall, vy_e, not left, u, t,
                                                         flt_lo[a], flt_hi[a])
                    if bad:
                        unsafe[a] += 1
                if d > rng:
                    continue
                dy = y_e - y[j]
                if n_ng > 0 and ext >= bwd_ng:
                    if authors:
                        l_x = vx_e * f[TGX]
                        d_x = 0.5 * vx[j] ** 2 / f[C_X] + 0.5 * (l_e + length[j])
                        mag = _box_aura(d, dy, l_x, d_x, 0.0, 0.5 * (w_e + width[j]), f[MX],
                                        f[MY], f[RMY])
                    else:
                        mag = _aura(-d, -dy, vx[j], vx_e, vy[j], vy_e, length[j], l_e,
                                    width[j], w_e, f)
                    if mag > 0.0 and (kind.size == 0 or kind[j] != HUMAN):
                        count = _keep_strongest(mag, vid[j], j, d, dy, count, n_ng, b_mag,
                                                b_id, b_j, b_dist, b_dy)
                if layer and ext >= bwd_lat:
                    long_room = (0.5 * (l_e + length[j]) + abs(vx_e - vx[j]) * h
                                 + long_room_acc)
                    side_lo, side_hi = _side_limit(-dy, d < long_room, w_e, width[j], vy_e,
                                                   vy[j], u, t, side_lo, side_hi)
            for c in range(count):
                m, d, dy = b_mag[c], b_dist[c], b_dy[c]
                norm = math.hypot(d, dy)
                fng_x = fng_x + (m * d / norm if norm > 0.0 else 0.0)
                fng_y = fng_y + (m * dy / norm if norm > 0.0 else 0.0)
        fx = -math.erf(vx_e - vd_e) + f[C_X] * (frp_x + f[GAMMA_X] * fng_x)     # eq. (1)
        fy = -math.erf(vy_e) + f[C_Y] * (frp_y + f[GAMMA_Y] * fng_y)            # eq. (2)
        v_cap = vx_e
        if passing:
            y_to = pas.lateral_target(p, ring, vy_e, vd_e, road_length, road_width, px, pr,
                                      pl, l_max, vx_max, rng, slow[i], b, pf, fwd)
            if y_to != y_e:
                # eq. (4) with a lateral target speed, and the creep of eq. (14)
                fy = (-math.erf(vy_e - pas.lateral_speed(y_e, y_to, pf))
                      + f[C_Y] * (frp_y + f[GAMMA_Y] * fng_y))
                v_cap = max(vx_e, pf[pas.CREEP])
        if has_ev and kind[i] == CAV:
            y_to = _yield_target(p, x, y, width, kind, order, road_length, road_width,
                                 f[YIELD_RANGE], pf[pas.CLEARANCE])
            if y_to == y_to:
                # eq. (4) with a lateral target speed away from the emergency vehicle
                fy = (-math.erf(vy_e - pas.lateral_speed(y_e, y_to, pf))
                      + f[C_Y] * (frp_y + f[GAMMA_Y] * fng_y))
                v_cap = max(vx_e, pf[pas.CREEP])
        if layer:
            leader = min(leader, gap_limit)
        # the longitudinal bounds of 4.F (bounds.bound_longitudinal)
        fx = min(max(fx, -b_e), a_e)
        fx = min(fx, leader)                                                    # (11)-(12)
        fx = min(fx, ((1.0 + f[ALPHA]) * vd_e - vx_e) / t)                      # (13)
        fx = max(fx, max(-b_e, -vx_e / t))                                      # (13)
        # the lateral bounds of 4.F (bounds.bound_lateral)
        half = 0.5 * w_e
        sf = f[SPEED_FACTOR]
        right, left = edges_ahead(x_e, vx_e, l_e, road_width, px, pr, pl, b_e, t)
        upper = _boundary_limit(left - (y_e + half) - EDGE_MARGIN, sf * vy_e, u, t)
        lower = -_boundary_limit(y_e - half - right - EDGE_MARGIN, -sf * vy_e, u, t)  # (10)
        cap_lo, cap_hi = -(f[BETA] * v_cap + vy_e) / t, (f[BETA] * v_cap - vy_e) / t  # (14)
        if o[ORDER_AUTHORS] != 0:
            fy = min(max(fy, lower), upper)
            fy = min(max(fy, -u), u)
            fy = min(max(fy, cap_lo), cap_hi)
        else:
            fy = min(max(fy, cap_lo), cap_hi)
            fy = min(max(fy, -u), u)
            lo = max(lower, min(side_lo, upper))
            hi = min(upper, max(side_hi, lower))
            if lo <= hi:
                fy = min(max(fy, lo), hi)
            else:
                fy = hi if vy_e >= 0.0 else lo
        fx_out[a], fy_out[a] = fx, fy
    if not filt:
        return fx_out, fy_out, changed, unsafe
    for a in range(ego.size):
        i = ego[a]
        b_e, a_e = (limits[0, i], limits[1, i]) if own else (b, ux_max)
        room_left, room_right, hi_road = road_walls(x[i], y[i], vx[i], vy[i], length[i],
                                                    width[i], road_width, px, pr, pl, b_e, u,
                                                    a_e, t)
        fx_out[a], fy_out[a], changed[a] = clip_walls(
            fx_out[a], fy_out[a], min(hi_fx[a], hi_road), flt_lo[a], flt_hi[a], room_left,
            room_right, vx[i], vy[i], b_e, u, t)
    return fx_out, fy_out, changed, unsafe


def accelerations_fn(strategy: Strategy, road: Road,
                     time_step: float) -> Callable[..., Commands]:
    """The strategy as one function ``fn(state, ego=None, ring=None) -> Commands``.

    ``ego``: (E,) positions in ``state`` of the vehicles to compute, None for all;
    ``ring``: the state's :class:`tf_core.road.neighbours.RingOrder` when the caller has it;
    ``kind``: (n,) each vehicle's kind, :data:`HUMAN`, :data:`CAV` or :data:`EMERGENCY`
    (None: all CAVs; docs/mixed_traffic.md); ``limits``: (2, n) each vehicle's braking and
    acceleration limits, m/s^2 (None: the strategy's). The safety filter
    (``safety='filter'``) is compiled in too. On the ring the kernel is
    :func:`strategy_kernel`; on an open road :func:`road_kernel` with the road's edges, on
    the ring it is simulated on (``Road.ring_length``).
    """
    floats, options = coefficients(strategy)
    profile = Profile.of(road)

    def fn(state: VehicleState, ego: np.ndarray | None = None,
           ring: RingOrder | None = None, kind: np.ndarray | None = None,
           limits: np.ndarray | None = None) -> Commands:
        e = (np.arange(state.n, dtype=np.int64) if ego is None
             else np.asarray(ego, dtype=np.int64))
        who = EVERY_ONE if kind is None else np.asarray(kind, dtype=np.uint8)
        lim = STRATEGY_LIMITS if limits is None else np.asarray(limits, dtype=np.float64)
        ring = RingOrder.of(state.x) if ring is None else ring
        if profile.constant:
            fx, fy, changed, unsafe = strategy_kernel(
                state.x, state.y, state.vx, state.vy, state.length, state.width,
                state.desired_speed, state.vehicle_id, who, lim, ring.order, ring.rank,
                ring.sorted_x, e, ego is None, floats, options, road.ring_length,
                road.width, time_step)
        else:
            fx, fy, changed, unsafe = road_kernel(
                state.x, state.y, state.vx, state.vy, state.length, state.width,
                state.desired_speed, state.vehicle_id, who, lim, ring.order, ring.rank,
                ring.sorted_x, e, ego is None, floats, options, road.ring_length,
                profile.widest, profile.x, profile.right, profile.left, time_step)
        return Commands(fx=fx, fy=fy, changed=changed, unsafe_pairs=unsafe)

    return fn


@functools.lru_cache(maxsize=32)
def cached_fn(strategy: Strategy, road: Road, time_step: float) -> Callable[..., Commands]:
    """:func:`accelerations_fn`, made once per (strategy, road, T)."""
    return accelerations_fn(strategy, road, time_step)


def evaluate(state: VehicleState, strategy: Strategy, road: Road, time_step: float,
             ego: np.ndarray | None = None, ring: RingOrder | None = None) -> Commands:
    """The commands of the ego vehicles; the compiled :func:`tf_core.model.strategy.evaluate`."""
    return cached_fn(strategy, road, time_step)(state, ego, ring)
