"""The human driver (``Traffic``, docs/mixed_traffic.md): a lane-keeping driver on virtual
lanes, IDM car following with the Human Driver Model's reaction time and estimation
errors, and MOBIL lane changes.

A human sees every vehicle in its frame (its own eyes, no radio) as a rectangle: its
leader is the nearest vehicle ahead whose body overlaps its own laterally, a CAV between
two lanes included. It neither nudges nor answers nudging and runs no safety filter; its
commands are bounded as every vehicle's are (u_x^min <= u_x <= u_x^max, no reversing,
|u_y| <= u_y^max, and eq. (14)'s |v_y| <= beta v_x), so it never brakes harder than a CAV's
backup (the safety filter's assumption about the vehicle ahead, docs/safety.md).

Equations (the references are :class:`tf_core.params.Traffic`'s):

* IDM (Treiber, Hennecke & Helbing 2000, eqs. (1)-(2)):
  ``a [1 - (v / v_0)^delta - (s*(v, dv) / s)^2]``, ``s* = s_0 + max(0, v T + v dv /
  (2 sqrt(a b)))``, with ``v_0`` the vehicle's desired speed, ``dv = v - v_leader``;
* HDM (Treiber, Kesting & Helbing 2006): the gap and the approach rate the IDM gets are
  those of ``T'`` ago, estimated as ``s exp(V_s w_s)`` and ``dv + s sigma_r w_r`` with
  w_s, w_r Wiener processes of correlation time tau (unit variance):
  ``w <- exp(-dt / tau) w + sqrt(1 - exp(-2 dt / tau)) N(0, 1)``;
* MOBIL (Kesting, Treiber & Helbing 2007): a change to an adjacent lane when it is safe
  (the new follower's acceleration after it is >= -b_safe and both gaps are positive)
  and ``a~_c - a_c + p [(a~_n - a_n) + (a~_o - a_o)] > Delta a_th -/+ Delta a_bias``
  (towards the right / left lane).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..road.neighbours import ring_index, ring_offset

JIT = dict(cache=True, nogil=True, error_model='numpy')

# The Traffic fields of the human driver, in the order of :func:`coefficients`' vector.
FLOATS = ('idm_accel', 'idm_decel', 'idm_time_gap', 'idm_jam_gap', 'idm_delta',
          'distance_error', 'inverse_ttc_error', 'politeness', 'safe_decel',
          'change_threshold', 'keep_right_bias', 'lane_width', 'lateral_speed')
(ACCEL, DECEL, TIME_GAP, JAM_GAP, DELTA, DIST_ERR, TTC_ERR, POLITE, SAFE, THRESHOLD, BIAS,
 LANE_W, LAT_SPEED) = range(len(FLOATS))
# m/s^2: the lateral deceleration a human ends a lane change with (arriving at rest on the
# lane's centre), and the lateral distance (m) within which it counts as on its lane.
LANE_ACCEL = 0.5
ON_LANE = 0.05
# m: a human this close to the lateral position it heads for does not steer towards it
# (it does not start to move sideways from rest to correct less; the safety filter's worst
# case of a human, who goes on at its lateral speed, then rests on its lane).
LANE_TOL = ON_LANE
# m: the smallest gap the IDM divides by (a body overlap is a gap of 0).
MIN_GAP = 1e-3
# s: a human takes another vehicle to cover the band it is moving across at its lateral
# speed over this time (what its indicator and its drift show): it neither changes into a
# lane another vehicle is changing into nor ignores a vehicle cutting in ahead.
SWEEP = 2.0
# m: the lateral clearance a human wants from a vehicle beside the place it moves to (what it
# saw is its reaction time old: a vehicle beside it may have come closer since).
ROOM_MARGIN = 0.5
# m/s and s: the lateral speed below which a lane change is taken to last MAX_CHANGE_S.
MIN_LATERAL = 0.1
MAX_CHANGE_S = 10.0


def coefficients(traffic) -> np.ndarray:
    """(13,) the human driver's parameters of ``traffic`` (:data:`FLOATS`, in order)."""
    return np.array([getattr(traffic, name) for name in FLOATS], dtype=np.float64)


@numba.njit(**JIT)
def lane_count(road_width, lane_width):
    """The virtual lanes on a road ``road_width`` m wide of ``lane_width`` m (at least
    one)."""
    return max(1, int(math.floor(road_width / lane_width + 1e-9)))


@numba.njit(**JIT)
def lane_centre(lane, lane_width):
    """y, m, of lane ``lane``'s centre (lane 0 at the right edge)."""
    return lane_width * (lane + 0.5)


@numba.njit(**JIT)
def idm(v, v0, gap, dv, p):
    """The IDM's acceleration, m/s^2, at speed v (m/s) and desired speed v0 behind a leader
    ``gap`` m ahead (bumper to bumper; inf: none) approached at dv = v - v_leader (m/s)."""
    a = p[ACCEL]
    free = 1.0 - (v / v0) ** p[DELTA] if v0 > 0.0 else -1.0
    if not gap < np.inf:
        return a * free
    s_star = p[JAM_GAP] + max(0.0, v * p[TIME_GAP] + v * dv / (2.0 * math.sqrt(a * p[DECEL])))
    return a * (free - (s_star / max(gap, MIN_GAP)) ** 2)


@numba.njit(**JIT)
def _across(y_j, vy_j, w_j, y_c, w_e):
    """Whether a vehicle at y_j (m) moving sideways at vy_j (m/s), w_j m wide, covers
    any of the band of a body w_e m wide at y_c within :data:`SWEEP` s."""
    lo = min(y_j, y_j + vy_j * SWEEP) - 0.5 * w_j
    hi = max(y_j, y_j + vy_j * SWEEP) + 0.5 * w_j
    return lo < y_c + 0.5 * w_e and hi > y_c - 0.5 * w_e


@numba.njit(**JIT)
def neighbours(p0, xs, ys, vys, ls, ws, x_e, y_c, l_e, w_e, road_length, reach, l_max):
    """(leader, gap ahead, follower, gap behind) of a body l_e x w_e at (x_e, y_c): the
    vehicles ahead and behind (ring positions in ``xs``.., -1: none within ``reach`` m)
    that cover its band (:func:`_across`) with the smallest bumper gaps to it, and those
    gaps (m, negative where they overlap it; inf: none). The nearest by bumper, not by
    centre: a long truck whose centre lies beyond a car's may reach closer. ``p0``: the
    ego's own ring position, skipped; the arrays are the frame in ring order; ``l_max``:
    m, at least its longest vehicle's length (the scans stop where none farther could be
    nearer by its bumper)."""
    n = xs.size
    half = 0.5 * road_length
    lead, gap_a = -1, np.inf
    for k in range(1, n):
        pos = ring_index(p0 + k, n)
        d = ring_offset(xs[pos] - x_e, road_length)
        if d > reach or d > half or d - 0.5 * (l_e + l_max) >= gap_a:
            break                     # none farther can be nearer by its bumper
        gap = d - 0.5 * (l_e + ls[pos])
        if gap < gap_a and _across(ys[pos], vys[pos], ws[pos], y_c, w_e):
            lead, gap_a = pos, gap
    foll, gap_b = -1, np.inf
    for k in range(1, n):
        pos = ring_index(p0 - k, n)
        d = ring_offset(x_e - xs[pos], road_length)
        if d > reach or d > half or d - 0.5 * (l_e + l_max) >= gap_b:
            break
        gap = d - 0.5 * (l_e + ls[pos])
        if gap < gap_b and _across(ys[pos], vys[pos], ws[pos], y_c, w_e):
            foll, gap_b = pos, gap
    return lead, gap_a, foll, gap_b


@numba.njit(**JIT)
def _follow(v, v0, gap, v_lead, lead, err_s, err_r, p):
    """The IDM behind ring position ``lead`` (-1: none) with the estimation errors."""
    if lead < 0:
        return idm(v, v0, np.inf, 0.0, p)
    seen = max(gap, 0.0) * math.exp(p[DIST_ERR] * err_s)
    return idm(v, v0, seen, v - v_lead + max(gap, 0.0) * p[TTC_ERR] * err_r, p)


@numba.njit(**JIT)
def _room(p0, xs, ys, vxs, vys, ls, ws, vds, y_c, road_length, reach, l_max, beta, p):
    """Whether the vehicle at ring position p0 of the frame may move to (or go on
    moving to) the lateral position y_c (m), with (leader, gap, follower, gap, the
    follower's gap at the move's end) there.

    The vehicles that count are those that cover its band there widened by
    :data:`ROOM_MARGIN` on each side. A move is not instantaneous (it goes sideways at most
    at ``lateral_speed`` and eq. (14)'s beta v_x): its gaps are taken as they will be at its
    end at today's speeds,
    each must keep s_0 (the IDM's jam gap), and the new follower must not need to brake
    harder than b_safe there (MOBIL's safety criterion).
    """
    x_e, y_e, v, l_e, w_e = xs[p0], ys[p0], vxs[p0], ls[p0], ws[p0]
    n_lead, n_gap, n_foll, n_gap_f = neighbours(p0, xs, ys, vys, ls, ws, x_e, y_c, l_e,
                                                w_e + 2.0 * ROOM_MARGIN, road_length, reach,
                                                l_max)
    lat = max(min(p[LAT_SPEED], beta * v), MIN_LATERAL)
    span_t = min(abs(y_c - y_e) / lat, MAX_CHANGE_S)
    ends = np.inf
    ok = True
    if n_lead >= 0 and n_gap - max(0.0, v - vxs[n_lead]) * span_t < p[JAM_GAP]:
        ok = False
    if n_foll >= 0:
        ends = n_gap_f - max(0.0, vxs[n_foll] - v) * span_t
        if ends < p[JAM_GAP] or _follow(vxs[n_foll], vds[n_foll], ends, v, p0, 0.0, 0.0,
                                        p) < -p[SAFE]:
            ok = False
    return ok, n_lead, n_gap, n_foll, n_gap_f, ends


@numba.njit(**JIT)
def _mobil(p0, xs, ys, vxs, vys, ls, ws, vds, v0, lane, lanes, road_length, reach, l_max,
           err_s, err_r, beta, p):
    """The lane (``lane`` or an adjacent one) MOBIL picks for the vehicle at ring position
    p0 of the frame; ``vds``: desired speeds in ring order (m/s).

    Its safety criterion is :func:`_room`'s; the incentive criterion is taken at the
    gaps the change ends with.
    """
    x_e, y_e, v, l_e, w_e = xs[p0], ys[p0], vxs[p0], ls[p0], ws[p0]
    lead, gap, foll, gap_f = neighbours(p0, xs, ys, vys, ls, ws, x_e, y_e, l_e, w_e,
                                        road_length, reach, l_max)
    v_lead = vxs[lead] if lead >= 0 else 0.0
    a_c = _follow(v, v0, gap, v_lead, lead, err_s, err_r, p)
    # the old follower now (behind the ego) and after (behind the ego's leader)
    a_o = a_o2 = 0.0
    if foll >= 0:
        a_o = _follow(vxs[foll], vds[foll], gap_f, v, p0, 0.0, 0.0, p)
        gap_o2 = gap_f + l_e + gap if lead >= 0 else np.inf
        a_o2 = _follow(vxs[foll], vds[foll], gap_o2, v_lead, lead, 0.0, 0.0, p)
    best, pick = 0.0, lane
    for side in (-1, 1):
        target = lane + side
        if target < 0 or target >= lanes:
            continue
        y_c = lane_centre(target, p[LANE_W])
        ok, n_lead, n_gap, n_foll, n_gap_f, ends = _room(p0, xs, ys, vxs, vys, ls, ws,
                                                         vds, y_c, road_length, reach,
                                                         l_max, beta, p)
        if not ok:
            continue
        n_v = vxs[n_lead] if n_lead >= 0 else 0.0
        a_c2 = _follow(v, v0, n_gap, n_v, n_lead, err_s, err_r, p)
        a_n = a_n2 = 0.0
        if n_foll >= 0:
            vf, vdf = vxs[n_foll], vds[n_foll]
            a_n2 = _follow(vf, vdf, ends, v, p0, 0.0, 0.0, p)
            span = n_gap_f + l_e + n_gap if n_lead >= 0 else np.inf
            a_n = _follow(vf, vdf, span, n_v, n_lead, 0.0, 0.0, p)
        gain = a_c2 - a_c + p[POLITE] * ((a_n2 - a_n) + (a_o2 - a_o))
        # towards the right lane (side -1) the bias lowers the threshold, else raises it
        need = p[THRESHOLD] + side * p[BIAS]
        if gain > need and gain - need > best:
            best, pick = gain - need, target
    return pick


@numba.njit(**JIT)
def lateral_speed(y, y_to, p, t):
    """v_y*, m/s: towards ``y_to`` at ``lateral_speed``, arriving at rest
    (sqrt(2 LANE_ACCEL |dy|) near it) and never past it within a step of t s; 0 within
    :data:`LANE_TOL` of it (a human does not start to creep sideways from rest)."""
    dy = y_to - y
    if abs(dy) < LANE_TOL:
        return 0.0
    v = min(p[LAT_SPEED], math.sqrt(2.0 * LANE_ACCEL * abs(dy)), abs(dy) / t)
    return v if dy > 0.0 else -v


@numba.njit(**JIT)
def commands(seen, rank_seen, vds_seen, y, vx, vy, vd, humans, lane, err_s, err_r, p,
             road_length, road_width, reach, limits, uy_max, beta, t, fx, fy):
    """The humans' commands from what they saw (their reaction time ago).

    Args:
        seen: (6, n) x, y, v_x, v_y, length, width of every vehicle in the frame they
            saw, in that frame's ring order (m, m/s): :func:`frame`.
        rank_seen: (n,) each vehicle's place in that order; vds_seen: (n,) desired speeds
            in that order (m/s).
        y, vx, vy, vd: (n,) the vehicles' state now (m, m/s): a human steers on its own
            lateral position and speed now, without delay.
        humans: (H,) the positions of the human-driven vehicles.
        lane: (n,) the lane each human keeps to or changes to (in, out: MOBIL's choice,
            taken only by a human on its lane).
        err_s, err_r: (n,) the humans' estimation errors now (HDM's w_s, w_r).
        p: :data:`FLOATS`' vector; road_length, road_width: m; reach: m, how far a human
            looks; limits: (2, n) each vehicle's braking and acceleration limits (m/s^2:
            :func:`tf_core.sim.kinds.limits`); uy_max: u_y^b, m/s^2; beta: eq. (14)'s; t: T,
            s.
        fx, fy: (n,) out: the humans' commands (m/s^2), at their positions.
    """
    xs, ys, vxs, vys, ls, ws = seen[0], seen[1], seen[2], seen[3], seen[4], seen[5]
    lanes = lane_count(road_width, p[LANE_W])
    l_max = 0.0
    for k in range(ls.size):
        l_max = max(l_max, ls[k])
    for h in range(humans.size):
        i = humans[h]
        p0 = rank_seen[i]
        x_e, y_e, v, l_e, w_e = xs[p0], ys[p0], vxs[p0], ls[p0], ws[p0]
        centre = lane_centre(lane[i], p[LANE_W])
        hold = False
        if abs(y[i] - centre) < ON_LANE:
            lane[i] = _mobil(p0, xs, ys, vxs, vys, ls, ws, vds_seen, vd[i], lane[i], lanes,
                             road_length, reach, l_max, err_s[i], err_r[i], beta, p)
            centre = lane_centre(lane[i], p[LANE_W])
        lead, gap, _, _ = neighbours(p0, xs, ys, vys, ls, ws, x_e, y_e, l_e, w_e,
                                     road_length, reach, l_max)
        acc = _follow(v, vd[i], gap, vxs[lead] if lead >= 0 else 0.0, lead, err_s[i],
                      err_r[i], p)
        if abs(y[i] - centre) >= ON_LANE:
            # changing lanes: where the move lost its room it goes back if the lane it
            # came from has room, else it holds its lateral place; the leader where it
            # moves to counts too
            if not _room(p0, xs, ys, vxs, vys, ls, ws, vds_seen, centre, road_length,
                         reach, l_max, beta, p)[0]:
                back = lane[i] + (1 if y[i] > centre else -1)
                if 0 <= back < lanes and _room(p0, xs, ys, vxs, vys, ls, ws, vds_seen,
                                               lane_centre(back, p[LANE_W]), road_length,
                                               reach, l_max, beta, p)[0]:
                    lane[i], centre = back, lane_centre(back, p[LANE_W])
                else:
                    hold = True
            n_lead, n_gap, _, _ = neighbours(p0, xs, ys, vys, ls, ws, x_e, centre, l_e,
                                             w_e, road_length, reach, l_max)
            acc = min(acc, _follow(v, vd[i], n_gap, vxs[n_lead] if n_lead >= 0 else 0.0,
                                   n_lead, err_s[i], err_r[i], p))
        ux = min(max(acc, -limits[0, i]), limits[1, i])
        fx[i] = max(ux, max(-limits[0, i], -vx[i] / t))                  # no reversing
        uy = ((0.0 if hold else lateral_speed(y[i], centre, p, t)) - vy[i]) / t
        uy = min(max(uy, -uy_max), uy_max)
        cap = beta * vx[i]                                               # eq. (14)
        fy[i] = min(max(uy, -(cap + vy[i]) / t), (cap - vy[i]) / t)


def frame(x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray, length: np.ndarray,
          width: np.ndarray, order: np.ndarray) -> np.ndarray:
    """(6, n) what a human sees of a state: x, y, v_x, v_y, length, width in ring order
    (``order``: the state's :class:`tf_core.road.neighbours.RingOrder`)."""
    return np.stack([x, y, vx, vy, length, width])[:, order]


def advance_errors(err_s: np.ndarray, err_r: np.ndarray, rng: np.random.Generator,
                   t: float, tau: float) -> None:
    """The HDM's Wiener processes one step of t s on (correlation time tau s, unit
    variance), in place; 2 n normal draws from ``rng``."""
    keep = math.exp(-t / tau)
    kick = math.sqrt(1.0 - keep * keep)
    draws = rng.standard_normal((2, err_s.size))
    err_s *= keep
    err_s += kick * draws[0]
    err_r *= keep
    err_r += kick * draws[1]
