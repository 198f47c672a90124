"""The 2-D safety filter (``Strategy.safety='filter'``): nominal accelerations in, safe out.

It wraps any strategy. Every pair of vehicles must, at every step, be *longitudinally
safe* (L) or *laterally safe* (Y), in the sense of Responsibility-Sensitive Safety: a pair
is dangerous only when both distances are unsafe. The argument is in docs/safety.md; in
short, with D(v) the distance a vehicle covers braking by the backup policy below:

* L for a follower f behind a leader l (bumper gap g): g >= 0 and D(v_f) <= g + D(v_l).
  If l brakes as hard as it can, f can still stop behind it.
* Y for two vehicles with lateral gap h: S(c_a) + S(c_b) <= h, where c is each one's
  lateral speed towards the other and S its lateral stopping distance. Both can stop
  laterally before touching.

Which of the two a pair keeps for the next step follows from the frame alone, so both
vehicles of a pair decide the same without talking: a pair that is Y and would constrain
the follower's longitudinal command if kept L (the follower could not accelerate at
``Strategy.filter_long_accel`` and stay L) keeps Y; every other pair keeps L. Keeping L
bounds the follower's f_x; keeping Y splits the lateral gap in proportion to the two
stopping distances, and each vehicle treats its share as a wall. The road edges are walls
too. Each bound is an interval on one axis, so the least change to the nominal command
(the CBF quadratic program's solution, here in closed form) is a clip to the intervals.

The backup policy, a = max(-b, -v/T) longitudinally and a = clip(-v_y/T, -u, u)
laterally (brake, and stop exactly within the last step), satisfies every one of these
bounds from a safe state; so the intervals are never empty, and the invariant holds at
every step for every admissible nominal command. Intervals are widened to contain the
backup command, which only matters where a pair is already unsafe (at a fault) or at a
rounding error: the backup then keeps the vehicle braking and the pair is counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import Road, Strategy
from ..road.neighbours import RingOrder, window
from ..road.profile import Profile, edge_exit
from ..state import VehicleState
from .stopping import (backup_lateral, backup_longitudinal, max_next_speed,
                       stopping_distance)

# Every bound keeps this clearance (m) from the road edges and from the other vehicles (eq.
# (10)'s road bounds, the filters' walls and gaps, the safety layer's), so that the rounding
# of the kinematics (about 1e-15 m) can never carry a vehicle that drives along the edge over
# it. Without it, exits of 1e-16 m were counted in 6000-step runs.
EDGE_MARGIN = 1e-6
# Tolerance (m) of the invariant's checks: rounding of the kinematics (about 1e-14 m) must
# not flip a pair that is safe in exact arithmetic. EDGE_MARGIN (1e-6 m) is the physical
# clearance every bound keeps on top, so that the tolerance can never become an overlap.
CHECK_TOL = 1e-9
# A command counts as changed by the filter when a component moved by more than this
# (m/s^2): a vehicle riding a bound gets it back recomputed within rounding (1e-16).
CHANGE_TOL = 1e-9


def wall_accel_limit(distance: np.ndarray, speed: np.ndarray, decel: float,
                     time_step: float) -> np.ndarray:
    """Largest acceleration towards a wall (m/s^2) that keeps S(v') <= distance' at t + T.

    Args:
        distance: (...) free distance to the wall at t, m.
        speed: (...) speed towards the wall at t, m/s (negative: moving away).
        decel: the braking capability on this axis, m/s^2.
        time_step: T, s.

    The condition at t + T is travel + S(v') <= distance with travel = T (v + v') / 2; for
    the longitudinal bound the "wall" budget is g + D(v_leader) (see :func:`pair_terms`).
    """
    t = time_step
    return (max_next_speed(distance - 0.5 * t * speed, decel, t) - speed) / t


@dataclass(frozen=True)
class PairTerms:
    """What a pair (follower f, leader l) keeps and the bounds it implies; arrays (E, m).

    Attributes:
        keep_long: the pair keeps L (bound on the follower's f_x).
        keep_lat: the pair keeps Y (a wall for each); never both.
        unsafe: the pair is neither L nor Y (t = 0 of a bad start, or after a fault).
        long_limit: the follower's largest f_x keeping L, m/s^2 (-inf if L cannot hold).
        wall_follower, wall_leader: the share of the lateral gap, m, each treats as a wall.
        leader_left: the leader is on the follower's left (+y).
    """

    keep_long: np.ndarray
    keep_lat: np.ndarray
    unsafe: np.ndarray
    long_limit: np.ndarray
    wall_follower: np.ndarray
    wall_leader: np.ndarray
    leader_left: np.ndarray


def pair_terms(distance: np.ndarray, f: dict[str, np.ndarray], lead: dict[str, np.ndarray],
               strategy: Strategy, time_step: float) -> PairTerms:
    """The decision and the bounds of pairs, from the frame alone.

    Both vehicles of a pair call this with the same arguments (the follower from its
    forward window, the leader from its backward one), so both get the same result bit
    for bit: one computation, never two that must agree.

    Args:
        distance: (E, m) ring distance from the follower's centre to the leader's, m.
        f, lead: the follower's and leader's arrays y, vx, vy, length, width,
            broadcastable to (E, m) (x enters through ``distance``).
        strategy: the limits b = -u_x^b-, u_x^b+, u = u_y^b and ``filter_long_accel``.
        time_step: T, s.
    """
    s = strategy
    t = time_step
    b, u = -s.ux_min, s.uy_max
    gap = distance - 0.5 * (f['length'] + lead['length']) - EDGE_MARGIN
    budget = gap + stopping_distance(lead['vx'], b, t)
    long_ok = (gap >= -CHECK_TOL) & (stopping_distance(f['vx'], b, t) <= budget + CHECK_TOL)
    long_limit = np.where(long_ok | (gap >= 0.0),
                          wall_accel_limit(budget, f['vx'], b, t), -np.inf)
    dy = lead['y'] - f['y']
    leader_left = dy > 0.0
    toward = np.where(leader_left, 1.0, -1.0)
    h = np.abs(dy) - 0.5 * (f['width'] + lead['width']) - 2.0 * EDGE_MARGIN
    c_f = f['vy'] * toward                       # closing speeds, towards each other
    c_l = -lead['vy'] * toward
    s_f = stopping_distance(c_f, u, t)
    s_l = stopping_distance(c_l, u, t)
    total = s_f + s_l
    lat_ok = (h >= -CHECK_TOL) & (total <= h + CHECK_TOL)
    share = np.where(total > 0.0, s_f / np.where(total > 0.0, total, 1.0), 0.5)
    room = np.maximum(h, 0.0)
    wall_f = share * room
    wall_l = room - wall_f
    long_free = long_ok & (long_limit >= s.long_accel_threshold)
    keep_lat = lat_ok & ~long_free
    keep_long = ~keep_lat & long_ok
    unsafe = ~long_ok & ~lat_ok
    return PairTerms(keep_long=keep_long, keep_lat=keep_lat, unsafe=unsafe,
                     long_limit=long_limit, wall_follower=wall_f, wall_leader=wall_l,
                     leader_left=leader_left)


@dataclass(frozen=True)
class Filtered:
    """The filter's output for E ego vehicles; arrays (E,).

    Attributes:
        fx, fy: the safe accelerations, m/s^2.
        changed: the filter changed the nominal command (either component, by more
            than ``CHANGE_TOL``).
        unsafe_pairs: pairs of this ego found neither L nor Y (0 from a safe start).
    """

    fx: np.ndarray
    fy: np.ndarray
    changed: np.ndarray
    unsafe_pairs: np.ndarray


_FIELDS = ('y', 'vx', 'vy', 'length', 'width')


def _arrays(state: VehicleState, index: np.ndarray) -> dict[str, np.ndarray]:
    return {name: getattr(state, name)[index] for name in _FIELDS}


def forward_reach(vx: np.ndarray, length: np.ndarray, max_length: float,
                  strategy: Strategy, time_step: float) -> np.ndarray:
    """Ring distance (m) beyond which no leader can bound a follower at speed vx.

    A leader farther away leaves the follower free (L at full acceleration u_x^b+: the
    step's travel v T + u_x^b+ T^2 / 2 and D(v + u_x^b+ T) fit into the gap), so its pair
    keeps L at no cost.
    """
    t = time_step
    a = strategy.ux_max
    return (vx * t + 0.5 * a * t * t + stopping_distance(vx + a * t, -strategy.ux_min, t)
            + 0.5 * (length + max_length) + EDGE_MARGIN)


def apply(state: VehicleState, ring: RingOrder, ego: np.ndarray, fx: np.ndarray,
          fy: np.ndarray, strategy: Strategy, road: Road, time_step: float) -> Filtered:
    """The safe accelerations of the ego vehicles, closest to the nominal (fx, fy).

    Each pair is decided once by :func:`pair_terms`. When the ego vehicles are all the
    vehicles (the batch engine), the leaders' walls are taken from the followers' forward
    windows; for a subset (a CAV host), each ego vehicle also looks back for the followers
    it leads. Bounds are minima (maxima) over the same pairs either way, so both give the
    same commands bit for bit.

    Args:
        state: the frame: every vehicle the ego vehicles know of (n,).
        ring: the ring order of ``state.x``.
        ego: (E,) positions in ``state`` of the vehicles to filter.
        fx, fy: (E,) nominal accelerations, m/s^2 (any values; clipped to the technical
            range here too).
        strategy: limits and ``filter_long_accel``.
        road: the road (its edges are walls: :func:`road_walls`).
        time_step: T, s.
    """
    s = strategy
    t = time_step
    b, u = -s.ux_min, s.uy_max
    e = np.asarray(ego, dtype=np.int64)
    every = e.size == state.n and np.array_equal(e, np.arange(state.n))
    # only vehicles within half the ring are ahead (behind): one orientation per pair
    max_distance = np.nextafter(0.5 * road.ring_length, 0.0)
    l_max = float(state.length.max())
    hi_x = np.full(e.size, s.ux_max)
    bounds = _Walls(e.size, u, t)
    unsafe = np.zeros(e.size, dtype=np.int64)

    # the ego as follower: its leaders ahead
    reach = forward_reach(state.vx[e], state.length[e], l_max, s, t)
    win = window(ring, state.x, road.ring_length, e, reach, max_distance, forward=True)
    p = pair_terms(win.distance, _arrays(state, e[:, None]), _arrays(state, win.index), s, t)
    bound = np.where(win.valid & (p.keep_long | p.unsafe), p.long_limit, np.inf)
    hi_x = np.minimum(hi_x, bound.min(axis=1, initial=np.inf))
    rows, cols = np.nonzero(win.valid & (p.keep_lat | p.unsafe))
    left = p.leader_left[rows, cols]
    bounds.add(rows, p.wall_follower[rows, cols], state.vy[e[rows]], left)
    unsafe += (win.valid & p.unsafe).sum(axis=1)
    if every:
        # the same pairs seen by their leaders
        lead = win.index[rows, cols]
        bounds.add(lead, p.wall_leader[rows, cols], state.vy[lead], ~left)
        np.add.at(unsafe, win.index[win.valid & p.unsafe], 1)
    else:
        # the ego as leader: followers behind it that could reach it (the fastest)
        reach = forward_reach(np.full(e.size, state.vx.max()), np.full(e.size, l_max),
                              l_max, s, t)
        win = window(ring, state.x, road.ring_length, e, reach, max_distance, forward=False)
        p = pair_terms(win.distance, _arrays(state, win.index), _arrays(state, e[:, None]),
                       s, t)
        rows, cols = np.nonzero(win.valid & (p.keep_lat | p.unsafe))
        bounds.add(rows, p.wall_leader[rows, cols], state.vy[e[rows]],
                   ~p.leader_left[rows, cols])
        unsafe += (win.valid & p.unsafe).sum(axis=1)
    # the road edges
    y, vy = state.y[e], state.vy[e]
    every_row = np.arange(e.size)
    room_left, room_right, hi_road = road_walls(state, e, s, road, t)
    hi_x = np.minimum(hi_x, hi_road)
    bounds.add(every_row, room_left, vy, np.ones(e.size, bool))
    bounds.add(every_row, room_right, vy, np.zeros(e.size, bool))
    # widen to the backup command (a no-op from a safe state, up to rounding)
    lo_x = backup_longitudinal(state.vx[e], b, t)
    hi_x = np.maximum(hi_x, lo_x)
    a_y = backup_lateral(vy, u, t)
    lo_y, hi_y = np.minimum(bounds.lower, a_y), np.maximum(bounds.upper, a_y)
    out_x = np.clip(fx, lo_x, hi_x)
    out_y = np.clip(fy, lo_y, hi_y)
    changed = (np.abs(out_x - fx) > CHANGE_TOL) | (np.abs(out_y - fy) > CHANGE_TOL)
    return Filtered(fx=out_x, fy=out_y, changed=changed, unsafe_pairs=unsafe)


def road_walls(state: VehicleState, ego: np.ndarray, strategy: Strategy, road: Road,
               time_step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The road condition of the ego vehicles: (room to the left wall, room to the right
    wall, m; bound on f_x, m/s^2, inf for none), arrays (E,) (docs/safety.md, "A road
    whose width varies").

    Each edge is a wall at its nearest position over the stretch the vehicle could need
    to stop from full acceleration (footprint, this step's travel at u_x^b+, the stopping
    distance after it). Where the edge comes closer within it than along the footprint
    and the vehicle's lateral stopping edge does not fit under it, the vehicle keeps that
    stopping edge (a wall at S(v_y)) and keeps able to stop before the first point where
    the edge would cut it (a stopped leader there). Constant edges: the ring's walls.
    """
    s, t = strategy, time_step
    b, u, a = -s.ux_min, s.uy_max, s.ux_max
    x, y = state.x[ego], state.y[ego]
    vx, vy = state.vx[ego], state.vy[ego]
    half, half_l = 0.5 * state.width[ego], 0.5 * state.length[ego]
    profile = Profile.of(road)
    hi_x = np.full(ego.size, np.inf)
    if profile.constant:
        return road.width - (y + half) - EDGE_MARGIN, y - half - EDGE_MARGIN, hi_x
    rear, front = x - half_l, x + half_l
    reach = front + vx * t + 0.5 * a * t * t + stopping_distance(vx + a * t, b, t)
    right_here, left_here = profile.over(rear, front)
    right_full, left_full = profile.over(rear, reach)
    rooms = []
    for sign, here, full, room, stop, edge in (
            (1.0, left_here, left_full, left_full - (y + half) - EDGE_MARGIN,
             stopping_distance(vy, u, t), profile.left),
            (-1.0, right_here, right_full, (y - half - right_full) - EDGE_MARGIN,
             stopping_distance(-vy, u, t), profile.right)):
        narrows = (sign * full < sign * here) & (stop > room)
        for k in np.flatnonzero(narrows):
            reach_y = (y[k] + half[k] + EDGE_MARGIN + stop[k] if sign > 0
                       else y[k] - half[k] - EDGE_MARGIN - stop[k])   # its stopping edge
            out = edge_exit(profile.x, edge, rear[k], reach_y, sign)
            if out < np.inf:          # (inf: its stopping edge touches the edge, rounded)
                hi_x[k] = min(hi_x[k], wall_accel_limit(out - front[k] - EDGE_MARGIN,
                                                        vx[k], b, t))
        rooms.append(np.where(narrows, stop, room))
    return rooms[0], rooms[1], hi_x


class _Walls:
    """The lateral interval [lower, upper] of E vehicles, narrowed wall by wall."""

    def __init__(self, size: int, u: float, time_step: float) -> None:
        self.u, self.t = u, time_step
        self.upper = np.full(size, u)
        self.lower = np.full(size, -u)

    def add(self, row: np.ndarray, room: np.ndarray, vy: np.ndarray,
            left: np.ndarray) -> None:
        """Walls at ``room`` m on the left (``left``) or right of vehicles ``row``, which
        move at ``vy``: f_y at most (left) or at least (right) the wall's limit."""
        closing = np.where(left, vy, -vy)
        limit = wall_accel_limit(room, closing, self.u, self.t)
        np.minimum.at(self.upper, row[left], limit[left])
        np.maximum.at(self.lower, row[~left], -limit[~left])
