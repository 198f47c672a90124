"""The safety filter on aged V2V information: what a CAV does with an imperfect radio.

With a perfect radio every vehicle acts on one frame, the same for all, and
:mod:`tf_core.safety.filter` splits each laterally safe pair's gap between its two
vehicles, each computing the same split. With loss, latency or a short range there is no
common frame: a receiver holds, per sender, the last beacon it got and its age
(:class:`tf_core.radio.channel.Memory`), and never knows what the sender holds of it. This filter
needs no agreement. It keeps the same invariant (every pair longitudinally safe, L, or
laterally safe, Y; docs/safety.md, "Aged information") with what one vehicle can prove
alone, per neighbour j whose beacon is h - 1 steps old at step k:

* j's worst case at k + 1 is propagated from its beacon with its limits: its position
  between braking at u_x^b- and accelerating at u_x^b+ for h steps, its lateral position
  and speed moving towards the ego at u_y^b. Its stopping point x + D(v) never decreases
  under any admissible command, so the beacon's one bounds it from below forever.
* If the pair is L at k + 1 whatever either does, j changes nothing.
* Otherwise, as j's follower the ego keeps L against the *virtual leader*, j braking at
  the limit since its beacon (the stopping-point bound: valid at any age); or it keeps Y
  against j's worst lateral reach (a wall at the lowest edge j could reach); or, if
  neither can be shown, it *freezes* towards j: its lateral stopping edge on j's side does
  not grow, and it brakes by the backup policy where j may be ahead. Every vehicle does
  the same towards every neighbour that might not be L, so a pair that is not L has both
  edges frozen or a worst-case wall between them: Y is kept without either knowing what
  the other heard.
* The range rule: a vehicle not heard within the hold window may be stopped just beyond
  the range, measured from where the ego was at the window's start
  (:meth:`tf_core.radio.channel.Memory.obstacle`); the ego keeps L against it.

The nominal strategy sees each neighbour dead-reckoned (its beacon moved on at its speed
for its age). One compiled function serves the batch engine (every receiver) and a CAV
node (itself): :func:`receivers_kernel`, with the strategy of :mod:`tf_core.model.kernel`.
"""

from __future__ import annotations

import numba
import numpy as np

from ..model.kernel import C_X, FILTER, JIT, MX, OMEGA, RANGE, TGX, UX_MAX, UX_MIN, UY_MAX, \
    LONG_FREE, NO_EDGES, \
    _add_wall, _filter_reach, _stopping_distance, _wall_limit, coefficients, filter_clip, \
    EVERY_ONE, STRATEGY_LIMITS, kernel_work, road_kernel_into
from ..model.potential import aura_reach
from ..params import Radio, Road, Strategy
from ..road.neighbours import REACH_MARGIN, RingOrder, resort_ring_into, ring_index, \
    ring_offset, ring_position, signed_ring_offset
from ..safety.filter import CHECK_TOL, EDGE_MARGIN
from .channel import GONE, UNUSABLE, USABLE, held_status, held_valid

# eq. (9)'s reach (:func:`tf_core.model.potential.aura_reach`), compiled for the kernels
_aura_reach = numba.njit(**JIT)(aura_reach)

# m: a margin far beyond the rounding of the aged filter's tests (~1e-13 m), within which
# their shortcuts leave the decision to the tests themselves.
FAR = 1e-6


@numba.njit(**JIT)
def scan_reach(vxe, le, h_max, v_max, l_max, dev, b, a, t):
    """(ahead, behind), m: how far along the ring :func:`aged_filter` scans for an ego at
    ``vxe`` (m/s) of length ``le`` (m); no pair beyond can fail L at k + 1 (the bounds of
    its tests with a view's largest h, beacon speed (m/s), length (m) and dead-reckoning
    ``dev`` = max (h - 1) T v_x (m); larger arguments give larger reaches)."""
    adv_max = vxe * t + 0.5 * a * t * t
    half_max = 0.5 * (le + l_max) + EDGE_MARGIN
    fwd = adv_max + _stopping_distance(vxe + a * t, b, t) + half_max + dev + 1.0
    bwd = (t * v_max + 0.5 * a * t * t * h_max * h_max
           + _stopping_distance(v_max + h_max * a * t, b, t) + half_max + 1.0)
    return fwd, bwd


@numba.njit(inline='always', **JIT)
def _strategy_reach(v, l_max, f):
    """m: how far the strategy of a vehicle at ``v`` (m/s) reaches (eq. (9)'s support
    against the slowest and longest other, capped at Delta, plus the windows' margin)."""
    return min(_aura_reach(v, 0.0, l_max, l_max, f[TGX], f[OMEGA], f[C_X], f[MX]),
               f[RANGE]) + REACH_MARGIN


@numba.njit(inline='always', **JIT)
def _need_ahead(own_a, dev, reach_own):
    """m: how far ahead of the ego a beacon dead-reckoned by ``dev`` m can matter: the
    filter's reach (``own_a``, :func:`scan_reach` without dead reckoning) or the ego's
    strategy's (``reach_own``)."""
    return max(own_a + dev, reach_own)


@numba.njit(inline='always', **JIT)
def _need_behind(back, stop, d_own, reach_j, reach_own):
    """m: how far behind the ego a follower can matter, from :func:`_behind_parts`'s
    (``back``, ``stop``), the ego's stopping distance ``d_own`` and both strategies'
    reaches."""
    return max(back + max(stop - d_own, 0.0), reach_j, reach_own)


@numba.njit(inline='always', **JIT)
def _behind_parts(v, h, l_max, a, b, t):
    """:func:`scan_reach`'s reach behind for a beacon of speed ``v`` (m/s) and ``h`` (steps
    to k + 1) as (its follower's advance with the lengths and margins, its stopping
    distance), m, whose sum it is (``l_max`` for both vehicles' lengths)."""
    return (t * v + 0.5 * a * t * t * h * h + l_max + EDGE_MARGIN + 1.0,
            _stopping_distance(v + h * a * t, b, t))


@numba.njit(inline='always', **JIT)
def aged_filter(xe, ye, vxe, vye, le, we, fx, fy, bx, by, bvx, bvy, bl, bw, h, order, rank,
                sx, p, obstacle, l_long, road_length, road_width, b, a, u, t, free):
    """The safe command of one ego from aged beacons (see the module docstring).

    Args:
        xe, ye, vxe, vye, le, we: the ego's own state now (m, m/s).
        fx, fy: its nominal command, m/s^2.
        bx, by, bvx, bvy, bl, bw: (m,) the view: each known vehicle's beacon (the ego's
            own entry is its state), m and m/s.
        h: (m,) int, steps from each beacon's sending to step k + 1 (age + 1).
        order, rank, sx: the view's ring order of its dead-reckoned positions; p: the
            ego's position in the view.
        obstacle: m, the range rule's distance ahead (inf: none).
        l_long: m, the longest vehicle a receiver may not hear of.
        road_length, road_width: L, W, m. b, a, u: -u_x^b-, u_x^b+, u_y^b, m/s^2.
        t: T, s. free: ``filter_long_accel``, m/s^2.

    Returns (fx, fy, changed, fallbacks): the safe command, whether it differs from the
    nominal one, and the neighbours towards which the ego froze.
    """
    m = bx.size
    lo_x = max(-b, -vxe / t)
    a_y = min(max(-vye / t, -u), u)
    hi_x = a
    lo_y, hi_y = -u, u
    adv_min = 0.5 * t * (vxe + max(vxe - b * t, 0.0))     # the ego's travel to k + 1
    adv_max = vxe * t + 0.5 * a * t * t
    d_e = _stopping_distance(vxe, b, t)
    d_e_max = _stopping_distance(vxe + a * t, b, t)
    ye_lo = ye + vye * t - 0.5 * u * t * t
    ye_hi = ye + vye * t + 0.5 * u * t * t
    freeze_left = freeze_right = False
    fallbacks = 0
    if obstacle < np.inf:
        # the range rule: L against a stopped vehicle ``obstacle`` m ahead
        hi_x = min(hi_x, _wall_limit(obstacle - 0.5 * (le + l_long) - EDGE_MARGIN, vxe, b,
                                     t))
    h_max, v_max, l_max, dev = 1, 0.0, 0.0, 0.0
    for j in range(m):
        h_max = max(h_max, h[j])
        v_max = max(v_max, bvx[j])
        l_max = max(l_max, bl[j])
        dev = max(dev, (h[j] - 1) * t * bvx[j])
    fwd, bwd = scan_reach(vxe, le, h_max, v_max, l_max, dev, b, a, t)
    start = rank[p]
    for direction in (1, -1):
        for k in range(1, m):
            q = start + direction * k
            qm = ring_index(q, m)
            d_dr = sx[qm] - sx[start]
            if q >= m:
                d_dr += road_length
            elif q < 0:
                d_dr -= road_length
            if direction * d_dr > (fwd if direction > 0 else bwd):
                break
            j = order[qm]
            hj = h[j]
            vj = bvx[j]
            d0 = signed_ring_offset(bx[j] - xe, road_length)
            half = 0.5 * (le + bl[j]) + EDGE_MARGIN
            # the two tests of L at k + 1 whatever either does, first without D where they
            # hold beyond rounding (far ahead: j's lowest position and its stopping point
            # are at least d0; far behind: D(v) <= v^2 / (2b) + b T^2 / 8)
            if d0 - half - adv_max - d_e_max >= FAR:
                continue
            j_hi = d0 + hj * t * vj + 0.5 * a * t * t * hj * hj
            behind = adv_min - j_hi - half >= 0.0
            v_hi = vj + hj * a * t
            if behind and j_hi + v_hi * v_hi / (2.0 * b) + 0.125 * b * t * t + FAR <= (
                    d_e - half):
                continue
            stop_j = d0 + _stopping_distance(vj, b, t)    # j's stopping point, a lower bound
            if (adv_max + d_e_max <= stop_j - half and stop_j
                    - _stopping_distance(max(vj - hj * b * t, 0.0), b, t) - adv_max - half
                    >= 0.0):
                continue              # j ahead, L at k + 1 whatever either does
            if behind and j_hi + _stopping_distance(v_hi, b, t) <= d_e - half:
                continue              # j behind, L at k + 1 whatever either does
            # L against the virtual leader: j braking at the limit since its beacon
            vt = max(vj - (hj - 1) * b * t, 0.0)
            budget = stop_j - half
            long_ok = (stop_j - _stopping_distance(vt, b, t) - half >= -CHECK_TOL
                       and d_e <= budget + CHECK_TOL)
            long_limit = _wall_limit(budget, vxe, b, t) if long_ok else -np.inf
            # Y against j's worst lateral reach at k + 1 (its near stopping edge)
            drift = by[j] + hj * t * bvy[j]
            spread = 0.5 * u * t * t * hj * hj
            vy_dn, vy_up = bvy[j] - hj * u * t, bvy[j] + hj * u * t
            low_edge = max(drift - spread - 0.5 * bw[j] - _stopping_distance(-vy_dn, u, t),
                           EDGE_MARGIN)
            high_edge = min(drift + spread + 0.5 * bw[j] + _stopping_distance(vy_up, u, t),
                            road_width - EDGE_MARGIN)
            wall_up = _wall_limit(low_edge - (ye + 0.5 * we) - 2.0 * EDGE_MARGIN, vye, u, t)
            wall_dn = -_wall_limit((ye - 0.5 * we) - high_edge - 2.0 * EDGE_MARGIN, -vye, u, t)
            y_left, y_right = wall_up >= a_y, wall_dn <= a_y
            if long_ok and (long_limit >= free or not (y_left or y_right)):
                hi_x = min(hi_x, long_limit)
            elif y_left:
                hi_y = min(hi_y, wall_up)
            elif y_right:
                lo_y = max(lo_y, wall_dn)
            else:
                # nothing shown: freeze towards j's possible sides, and brake by the backup
                # if the pair may be L now with the ego behind (braking keeps it L)
                if not drift + spread < ye_lo:
                    freeze_left = True
                if not drift - spread > ye_hi:
                    freeze_right = True
                g = hj - 1                # the beacon's age: j's largest position and speed now
                x_now = d0 + g * t * vj + 0.5 * a * t * t * g * g
                if (x_now - half >= -CHECK_TOL and d_e <= x_now - half + CHECK_TOL
                        + _stopping_distance(vj + g * a * t, b, t)):
                    hi_x = lo_x
                fallbacks += 1
    if freeze_left:
        lo_y, hi_y = _add_wall(_stopping_distance(vye, u, t), vye, True, u, t, lo_y, hi_y)
    if freeze_right:
        lo_y, hi_y = _add_wall(_stopping_distance(-vye, u, t), vye, False, u, t, lo_y, hi_y)
    out_x, out_y, changed = filter_clip(fx, fy, hi_x, lo_y, hi_y, ye, vxe, vye, we,
                                        road_width, b, u, t)
    return out_x, out_y, changed, fallbacks


@numba.njit(inline='always', **JIT)
def _order_ties(order, rank, sx, idx):
    """Vehicles at the very same x in the frame's order (``idx``: their positions in it),
    as a view built in that order sorts them, whatever order the view was built in."""
    moved = False
    for c in range(1, order.size):
        q = c
        while q > 0 and sx[q] == sx[q - 1] and idx[order[q]] < idx[order[q - 1]]:
            order[q], order[q - 1] = order[q - 1], order[q]
            q -= 1
            moved = True
    if moved:
        for c in range(order.size):
            rank[order[c]] = c


@numba.njit(**JIT)
def _scratch(n, vid, f, o, road_width):
    """Arrays for one view of up to n vehicles (:func:`_view_command` fills them): the
    view, its ring order, and the strategy's work for one ego (coefficients and W as
    :func:`receivers_kernel`'s)."""
    return np.empty((9, n)), np.empty(n, np.int64), np.empty(n, vid.dtype), \
        np.empty(1, np.int64), np.empty((2, n), np.int64), np.empty(n), \
        kernel_work(n, 1, f, o, road_width)


@numba.njit(**JIT)
def _view_command(r, i, idx, m, first, msent, frames, length, width, vd, vid, ox, oy, ovx,
                  ovy, k, obstacle, l_long, filt, f, o, road_length, road_width, t, nominal_x,
                  nominal_y, scratch):
    """(fx, fy, changed, fallbacks) of receiver r (frame position i) from the view of the
    vehicles ``idx[:m]`` (i among them); ``first``: (m,) a permutation of the view, a
    start for its ring order (the result is the same for any); ``scratch``: from
    :func:`_scratch`. Arguments as :func:`receivers_kernel`'s.

    Compiled on its own, not inlined: both kernels call this one compiled function (each
    inlining it compiled its own copy of the strategy, about 30 s each on a cold cache)."""
    floats, hs, vvid, one, ring_ints, ring_x, work = scratch
    x_dr, y_dr, bx, by = floats[0, :m], floats[1, :m], floats[2, :m], floats[3, :m]
    bvx, bvy, vl, vw, vvd = floats[4, :m], floats[5, :m], floats[6, :m], floats[7, :m], \
        floats[8, :m]
    hs, vvid = hs[:m], vvid[:m]
    p = 0
    for c in range(m):
        j = idx[c]
        vl[c], vw[c], vvd[c], vvid[c] = length[j], width[j], vd[j], vid[j]
        if j == i:
            p = c
            bx[c], by[c], bvx[c], bvy[c] = ox[r], oy[r], ovx[r], ovy[r]
            x_dr[c], y_dr[c] = ox[r], oy[r]
            hs[c] = 1
        else:
            age = k - msent[r, j]
            slot = msent[r, j] & (frames.shape[0] - 1)
            bx[c], by[c] = frames[slot, j, 0], frames[slot, j, 1]
            bvx[c], bvy[c] = frames[slot, j, 2], frames[slot, j, 3]
            x_dr[c] = ring_position(bx[c] + bvx[c] * age * t, road_length)
            y_dr[c] = by[c] + bvy[c] * age * t
            hs[c] = age + 1
    order, rank, sx = resort_ring_into(x_dr, first, ring_ints[0, :m], ring_ints[1, :m],
                                       ring_x[:m])
    _order_ties(order, rank, sx, idx[:m])
    one[0] = p
    if nominal_x.size:
        fx, fy = nominal_x[r:r + 1], nominal_y[r:r + 1]
    else:
        fx, fy, _, _ = road_kernel_into(x_dr, y_dr, bvx, bvy, vl, vw, vvd, vvid, EVERY_ONE,
                                        STRATEGY_LIMITS, order, rank, sx, one, False, f, o,
                                        road_length, road_width, NO_EDGES, NO_EDGES, NO_EDGES,
                                        t, work)
    if not filt:
        return fx[0], fy[0], False, 0
    return aged_filter(ox[r], oy[r], ovx[r], ovy[r], length[i], width[i], fx[0], fy[0], bx,
                       by, bvx, bvy, vl, vw, hs, order, rank, sx, p, obstacle[r], l_long,
                       road_length, road_width, -f[UX_MIN], f[UX_MAX], f[UY_MAX], t,
                       f[LONG_FREE])


@numba.njit(**JIT)
def _full_view(r, i, msent, frames, ox, ovx, k, latency, anchor, range_m, road_length, a,
               b, t, start, idx, in_view, first):
    """Receiver r's whole view: every vehicle it holds a valid beacon of, and itself, in
    the frame's order into ``idx``, and the order ``start`` restricted to them into
    ``first`` (both (n,) scratch); returns their number."""
    n = msent.shape[1]
    m = 0
    for j in range(n):
        in_view[j] = -1
        if j == i or held_valid(r, j, i, msent, frames, ox[r], ovx[r], k, latency, anchor,
                                range_m, road_length, a, b, t):
            idx[m] = j
            in_view[j] = m
            m += 1
    c = 0
    for j in start:
        if in_view[j] >= 0:
            first[c] = in_view[j]
            c += 1
    return m


@numba.njit(**JIT)
def receivers_kernel(msent, frames, length, width, vd, vid, ego, ox, oy, ovx, ovy, k,
                     latency, anchor, range_m, obstacle, l_long, filt, f, o, road_length,
                     road_width, t, start, nominal_x, nominal_y):
    """The commands of E receivers, each from its whole view of its memory (the
    reference: what a CAV node runs; :func:`local_receivers_kernel` gives the same).

    Args:
        msent: (E, n) int, the step of each receiver's last beacon of each vehicle;
            frames: (S, n, 4) the beacons (x, y, vx, vy, m and m/s) sent at step s in slot
            s & (S - 1) (:class:`tf_core.radio.channel.Memory`; which entries are used:
            :func:`tf_core.radio.channel.entry_status`).
        length, width, vd, vid: (n,) the vehicles' sizes, desired speeds and ids.
        ego: (E,) the receivers' positions in the frame.
        ox, oy, ovx, ovy: (E,) the receivers' own states at step k.
        k: the step. latency: K, steps. anchor: the hold window's first sending step.
        range_m: the range, m.
        obstacle: (E,) m, the range rule's distance ahead of each receiver (inf: none).
        l_long: m, the longest vehicle class. filt: apply :func:`aged_filter`.
        f, o: the strategy's coefficients and options (safety filter off: the nominal
            strategy). road_length, road_width: L, W, m. t: T, s.
        start: (n,) a permutation of the frame, a start for each view's ring order.
        nominal_x, nominal_y: (E,) commands to filter instead of the strategy's, m/s^2
            (size 0: the strategy's).

    Returns (fx, fy, changed, fallbacks), each (E,).
    """
    e_n = ego.size
    n = length.size
    fx_out, fy_out = np.empty(e_n), np.empty(e_n)
    changed, fallbacks = np.zeros(e_n, np.bool_), np.zeros(e_n, np.int64)
    idx, in_view, first = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    scratch = _scratch(n, vid, f, o, road_width)
    for r in range(e_n):
        i = ego[r]
        m = _full_view(r, i, msent, frames, ox, ovx, k, latency, anchor, range_m,
                       road_length, f[UX_MAX], -f[UX_MIN], t, start, idx, in_view, first)
        fx_out[r], fy_out[r], changed[r], fallbacks[r] = _view_command(
            r, i, idx, m, first[:m], msent, frames, length, width, vd, vid, ox, oy, ovx, ovy,
            k, obstacle, l_long, filt, f, o, road_length, road_width, t, nominal_x,
            nominal_y, scratch)
    return fx_out, fy_out, changed, fallbacks


@numba.njit(**JIT)
def recent_speeds(frames, steps, recent, k, x, cells, t, road_length):
    """(drift, cell_v, vehicle_v) of :func:`local_receivers_kernel` from a memory's frames
    (S, n, 4) and the step each slot holds ((S,), -1: none): over the beacons sent at step
    ``recent`` or later, the largest distance between one dead-reckoned to k as the views
    do it and its sender's position x ((n,), m), the largest v_x (m/s) of the vehicles in
    each of ``cells`` equal cells of the ring from x = 0, and that of each vehicle's."""
    drift = 0.0
    cell_v = np.zeros(cells)
    vehicle_v = np.zeros(x.size)
    width = road_length / cells
    for slot in range(steps.size):
        if steps[slot] < recent:
            continue
        age = k - steps[slot]
        for j in range(x.size):
            x_dr = ring_position(frames[slot, j, 0] + frames[slot, j, 2] * age * t,
                                 road_length)
            drift = max(drift, abs(signed_ring_offset(x_dr - x[j], road_length)))
            c = min(int(x[j] / width), cells - 1)
            cell_v[c] = max(cell_v[c], frames[slot, j, 2])
            vehicle_v[j] = max(vehicle_v[j], frames[slot, j, 2])
    return drift, cell_v, vehicle_v


@numba.njit(**JIT)
def local_receivers_kernel(msent, frames, length, width, vd, vid, ego, ox, oy, ovx, ovy, k,
                           latency, anchor, range_m, obstacle, l_long, filt, f, o,
                           road_length, road_width, t, nominal_x, nominal_y, index_x,
                           index_order, index_rank, recent, drift, cell_v, vehicle_v):
    """:func:`receivers_kernel`'s commands, bit for bit, each receiver from the part of its
    view that can change its command: the vehicles near it, found in one ring order of
    the frame shared by all receivers, and those it holds old beacons of.

    A receiver's command reads only the vehicles its strategy sees (the aura of eq. (9))
    and those :func:`aged_filter` cannot show L at k + 1 (within :func:`scan_reach` of
    their age and speed); every other vehicle of its view changes nothing. How far that
    is depends on the speeds: the ring is cut into cells, each with the largest speed of
    a recent beacon of a vehicle in it, and a receiver looks as far as a cell could hold
    a vehicle that matters, and takes there the vehicles that can matter at the largest
    speed of their own recent beacons (behind, with the ego's own stopping distance: a
    follower matters by what its exceeds), and the old beacons that can matter where the
    view dead-reckons them, at their own age and speed. The reaches only bound the scans,
    so a smaller view gives the same command as long as no scan could reach a vehicle the
    short way round and again the long way (ahead + behind < L); where that is not shown,
    the receiver takes its whole view.

    The entries it finds unusable for good (:data:`tf_core.radio.channel.GONE`) it drops
    from ``msent`` (-1), as the memory drops those beyond its horizon: no later step could
    use them, so every command stays the same, and they are not checked again.

    Args (besides :func:`receivers_kernel`'s):
        index_x: (n,) the frame's true positions at k, m; index_order, index_rank: their
            :class:`tf_core.road.neighbours.RingOrder` (the one search structure).
        recent: the first sending step of the recent beacons (>= the hold window's
            anchor); the others, older, are checked one by one.
        drift: m, the largest distance between a recent beacon dead-reckoned to k and its
            sender's true position.
        cell_v: (C,) m/s, the largest v_x of a recent beacon of a vehicle in each of C
            equal cells of the ring (:func:`recent_speeds`).
        vehicle_v: (n,) m/s, the largest v_x of each vehicle's recent beacons
            (:func:`recent_speeds`).
    """
    e_n = ego.size
    n = length.size
    a, b = f[UX_MAX], -f[UX_MIN]
    l_max = length.max()
    fx_out, fy_out = np.empty(e_n), np.empty(e_n)
    changed, fallbacks = np.zeros(e_n, np.bool_), np.zeros(e_n, np.int64)
    idx, in_view, first = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    scratch = _scratch(n, vid, f, o, road_width)
    old, walk = np.empty(n, np.int64), np.empty(n, np.int64)
    h_recent = k - recent + 1
    cells = cell_v.size
    cell_w = road_length / cells
    v_cells = cell_v.max()
    # behind a receiver, per cell and per vehicle (at the largest speed of its own recent
    # beacons), scan_reach's reach in two parts: a follower's advance (with the lengths
    # and margins) and its stopping distance, of which it matters only by what exceeds the
    # ego's own (aged_filter's last test of L behind: its stopping point before the ego's)
    # (and the strategy's reach at that speed: no pair farther apart than the larger of
    # its two vehicles' reaches interacts)
    back_c, stop_c, reach_c = np.empty(cells), np.empty(cells), np.empty(cells)
    back_far = 0.0
    for c in range(cells):
        back_c[c], stop_c[c] = _behind_parts(cell_v[c], h_recent, l_max, a, b, t)
        reach_c[c] = _strategy_reach(cell_v[c], l_max, f)
        back_far = max(back_far, back_c[c] + stop_c[c], reach_c[c])
    back_v, stop_v, reach_v = np.empty(n), np.empty(n), np.empty(n)
    for j in range(n):
        back_v[j], stop_v[j] = _behind_parts(vehicle_v[j], h_recent, l_max, a, b, t)
        reach_v[j] = _strategy_reach(vehicle_v[j], l_max, f)
    for r in range(e_n):
        i = ego[r]
        # the older beacons it may use, one by one: the view's largest age and speed
        # (the entries older than the recent ones first, without a branch: few are)
        m_old = 0
        for j in range(n):
            old[m_old] = j
            m_old += 1 if np.uint64(msent[r, j]) < np.uint64(recent) else 0  # -1: none
        h_max, v_max = h_recent, max(v_cells, ovx[r])
        own_a = scan_reach(ovx[r], length[i], h_recent, 0.0, l_max, 0.0, b, a, t)[0]
        d_own = _stopping_distance(ovx[r], b, t)
        reach_own = _strategy_reach(ovx[r], l_max, f)
        found, m_old = m_old, 0
        for c in range(found):
            j = old[c]
            status = held_status(r, j, i, msent, frames, ox[r], ovx[r], k, latency,
                                 anchor, range_m, road_length, a, b, t) if j != i else UNUSABLE
            if status == GONE:
                msent[r, j] = -1          # unusable for good: dropped, as beyond the horizon
            elif status == USABLE:
                sent = msent[r, j]
                slot, age = sent & (frames.shape[0] - 1), k - sent
                v_j = frames[slot, j, 2]
                h_max = max(h_max, age + 1)
                v_max = max(v_max, v_j)
                # taken where it can matter, as the view dead-reckons it (the reaches of
                # the recent beacons below, with its own age and speed)
                d = signed_ring_offset(ring_position(frames[slot, j, 0] + v_j * age * t,
                                                     road_length) - ox[r], road_length)
                if d >= 0.0:
                    keep = d <= _need_ahead(own_a, age * t * v_j, reach_own) + 1.0
                else:
                    back_j, stop_j = _behind_parts(v_j, age + 1, l_max, a, b, t)
                    keep = -d <= _need_behind(back_j, stop_j, d_own,
                                              _strategy_reach(v_j, l_max, f),
                                              reach_own) + 1.0
                if keep:
                    old[m_old] = j
                    m_old += 1
        whole_a, whole_b = scan_reach(ovx[r], length[i], h_max, v_max, l_max,
                                      (h_max - 1) * t * v_max, b, a, t)
        # how far a recent beacon can matter: the farthest cell that could hold one. Ahead,
        # the filter's reach grows with a beacon's dead reckoning alone, and the strategy's
        # with the ego's speed alone (repulsion: a faster leader only shortens D_x)
        x_e, c_e = index_x[i], min(int(index_x[i] / cell_w), cells - 1)
        ahead = behind = 0.0
        farthest_a = _need_ahead(own_a, (h_recent - 1) * t * v_cells, reach_own) + drift + 1.0
        farthest_b = max(back_far, reach_own) + drift + 1.0
        for direction in (1, -1):
            reach = 0.0
            farthest = farthest_a if direction > 0 else farthest_b
            for step in range(cells):
                c = ring_index(c_e + direction * step, cells)
                if direction > 0:
                    near = ring_offset(c * cell_w - x_e, road_length) if step else 0.0
                    need = _need_ahead(own_a, (h_recent - 1) * t * cell_v[c], reach_own)
                else:
                    near = ring_offset(x_e - (c + 1) * cell_w, road_length) if step else 0.0
                    need = _need_behind(back_c[c], stop_c[c], d_own, reach_c[c], reach_own)
                need += drift + 1.0
                if near > farthest:
                    break
                if near <= need:
                    reach = max(reach, need)
            if direction > 0:
                ahead = reach
            else:
                behind = reach
        if whole_a + whole_b >= road_length or ahead + behind >= road_length:
            m = _full_view(r, i, msent, frames, ox, ovx, k, latency, anchor, range_m,
                           road_length, a, b, t, index_order, idx, in_view, first)
        else:
            # the recent beacons near it that can matter, in ring order from `behind` to
            # `ahead` (each vehicle within the cells' reach as its own speed gives it)
            p = index_rank[i]
            slack = drift + 1.0
            w = 0
            for q in range(p - 1, p - n, -1):
                j = index_order[ring_index(q, n)]
                d = ring_offset(index_x[i] - index_x[j], road_length)
                if d > behind:
                    break
                if msent[r, j] >= recent and d <= _need_behind(
                        back_v[j], stop_v[j], d_own, reach_v[j], reach_own) + slack:
                    walk[w] = j
                    w += 1
            m = 0
            for c in range(w - 1, -1, -1):
                idx[m] = walk[c]
                m += 1
            idx[m] = i
            m += 1
            for q in range(p + 1, p + n):
                j = index_order[ring_index(q, n)]
                d = ring_offset(index_x[j] - index_x[i], road_length)
                if d > ahead:
                    break
                if msent[r, j] >= recent and d <= _need_ahead(
                        own_a, (h_recent - 1) * t * vehicle_v[j], reach_own) + slack:
                    idx[m] = j
                    m += 1
            # start the ring order at the smallest x (where the window wraps past L)
            wrap = 0
            for c in range(1, m):
                if index_x[idx[c]] < index_x[idx[c - 1]]:
                    wrap = c
                    break
            for c in range(m):
                first[c] = ring_index(c + wrap, m)
            for c in range(m_old):
                idx[m], first[m] = old[c], m
                m += 1
        fx_out[r], fy_out[r], changed[r], fallbacks[r] = _view_command(
            r, i, idx, m, first[:m], msent, frames, length, width, vd, vid, ox, oy, ovx, ovy,
            k, obstacle, l_long, filt, f, o, road_length, road_width, t, nominal_x,
            nominal_y, scratch)
    return fx_out, fy_out, changed, fallbacks


@numba.njit(**JIT)
def blind_pairs(x, vx, length, msent, frames, k, latency, anchor, range_m, order, rank,
                road_length, b, a, t):
    """Pairs of the true state that are not longitudinally safe while one of the two holds
    no valid beacon of the other (assumption H of docs/safety.md fails for them).

    Args: the true x, vx, length (n,); msent (n, n) and frames (S, n, 4), the memory of
    every receiver in the frame's order (:class:`tf_core.radio.channel.Memory`); the step,
    the latency, the hold window's first sending step, the range (m); the true ring order;
    L, m; b, a: -u_x^b-, u_x^b+, m/s^2; T, s.
    """
    n = x.size
    l_max = length.max()
    count = 0
    for i in range(n):
        reach = _filter_reach(vx[i], length[i], l_max, b, a, t) + 1.0
        d_i = _stopping_distance(vx[i], b, t)
        for step in range(1, n):
            j = order[ring_index(rank[i] + step, n)]
            d = ring_offset(x[j] - x[i], road_length)
            if d > reach or d >= 0.5 * road_length:
                break
            gap = d - 0.5 * (length[i] + length[j]) - EDGE_MARGIN
            safe = gap >= -CHECK_TOL and d_i <= gap + _stopping_distance(vx[j], b, t) + CHECK_TOL
            if not safe and not (
                    held_valid(i, j, i, msent, frames, x[i], vx[i], k, latency, anchor,
                               range_m, road_length, a, b, t)
                    and held_valid(j, i, j, msent, frames, x[j], vx[j], k, latency, anchor,
                                   range_m, road_length, a, b, t)):
                count += 1
    return count


# Beacons at most this many steps older than the latency are the recent ones of
# local_receivers_kernel, found near each receiver in the frame's ring order; at loss 0.3
# 99 % of a receiver's beacons are, and the older ones it checks one by one.
RECENT_AGES = 4
# m: the cells of local_receivers_kernel's speed map; a receiver looks as far as the fastest
# vehicle that matters in a cell of this length.
CELL = 20.0


class Receivers:
    """The compiled strategy of E receivers on an imperfect radio, for one scenario.

    Args:
        strategy: the strategy (``safety`` 'filter' applies :func:`aged_filter`; 'none'
            gives the nominal strategy on the aged view).
        road: the ring road.
        radio: the radio (its range, for the range rule).
        time_step: T, s.
        l_long: m, the longest vehicle class of the scenario.
    """

    def __init__(self, strategy: Strategy, road: Road, radio: Radio, time_step: float,
                 l_long: float) -> None:
        self.strategy = strategy
        self.floats, options = coefficients(strategy)
        self.options = options.copy()
        self.options[FILTER] = 0
        self.filt = strategy.safety == 'filter'
        self.road, self.time_step, self.l_long = road, time_step, float(l_long)
        self.range_m = radio.reach(strategy)

    def commands(self, memory, k: int, own: dict[str, np.ndarray], length: np.ndarray,
                 width: np.ndarray, desired_speed: np.ndarray, vehicle_id: np.ndarray,
                 start: np.ndarray | None = None,
                 nominal: tuple[np.ndarray, np.ndarray] | None = None,
                 index: tuple[np.ndarray, RingOrder] | None = None,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(fx, fy, changed, fallbacks), each (E,), of the receivers of ``memory``
        (:class:`tf_core.radio.channel.Memory`) at step k; ``own``: their own x, y, vx, vy (E,).

        ``start``: (n,) the ring order of the frame (any permutation gives the same
        result; a nearly sorted one is faster); None: the order of the vehicles' last
        beacons as the first receiver holds them. ``nominal``: (fx, fy), each (E,) m/s^2,
        commands of another strategy to filter instead of this one's. ``index``: the
        frame's true positions at k, (n,) m, and their ring order: each receiver then
        takes its view from its neighbourhood in them (:func:`local_receivers_kernel`; the
        same commands, far faster for many receivers; ``start`` is not used)."""
        road = self.road
        obstacle = memory.obstacle(k, own['x'], self.range_m, road.length)
        f64 = np.float64
        common = (
            memory.sent, memory.frames, length, width, desired_speed, vehicle_id,
            memory.receivers,
            *(np.ascontiguousarray(own[name], dtype=f64) for name in ('x', 'y', 'vx', 'vy')),
            k, memory.latency, memory.anchor(k), self.range_m,
            np.ascontiguousarray(obstacle, dtype=f64), self.l_long,
            self.filt, self.floats, self.options, road.length, road.width, self.time_step)
        nominal = tuple(np.ascontiguousarray(a, dtype=f64)
                        for a in (nominal or (np.empty(0),) * 2))
        if index is None:
            if start is None:
                start = np.argsort(memory.x[0], kind='stable')
            return receivers_kernel(*common, np.ascontiguousarray(start, dtype=np.int64),
                                    *nominal)
        x, ring = index
        recent = max(memory.anchor(k), k - memory.latency - RECENT_AGES)
        x = np.ascontiguousarray(x, dtype=f64)
        drift, cell_v, vehicle_v = recent_speeds(memory.frames, memory.steps, recent, k, x,
                                                 max(1, int(road.length // CELL)),
                                                 self.time_step, road.length)
        return local_receivers_kernel(*common, *nominal, x, ring.order, ring.rank, recent,
                                      drift, cell_v, vehicle_v)
