"""The boundaries of an open road (docs/roads.md): demand, arrivals, point queues, entry.

Each boundary (the upstream end x = 0, and each on-ramp's end) has a demand profile
(``Scenario.demand``, veh/h over time) and a point queue. Arrivals are a Poisson process
of that rate: the count of each step is drawn with the profile's mean over the step, then
each vehicle its class and desired speed as the placement of 4.G does
(:func:`tf_core.sim.placement.desired_speeds`), all at the start of a run from the
boundary's own ``numpy.random.Generator`` seeded by (run seed, ``ARRIVALS_STREAM``,
boundary), so that a boundary's arrivals depend neither on the others nor on the traffic.

A queued vehicle enters when a place is free for it: a lateral position across the
entry (every ``passing_grid`` m across the road at x = 0; the ramp's centre line at an
on-ramp), at rest laterally, with its rear on the boundary, at the largest speed at which

* the safety filter's invariant holds with it placed (docs/safety.md: every pair it makes
  is longitudinally or laterally safe, and it can stop laterally inside, or longitudinally
  before the end of, the road it will meet), so the theorem of the filter goes on from
  the new state;
* it keeps, to every vehicle ahead in its band, the gap of the aura's time gap
  (``L_x = v T^x`` of 4.D: what the strategy treats as the space a vehicle at v claims);
* it does not exceed its desired speed (nor the ramp's speed at an on-ramp);

and only where that speed is free flow: at least the slowest desired speed of 4.G
(``Placement.vd_min``, 25 m/s; or its own limit, if lower). A vehicle arrives from
upstream in free flow; one that could only enter at a crawl waits instead, so the
boundary never starts a jam of its own (entering at the speed of a slow leader, measured,
kept the entry's first metres in a standing queue that halved its throughput), and a
queue that spills back to the boundary closes it until it has cleared.

Of the positions, the fastest wins; of equal ones the one with the most room ahead in
its band (so that the entering stream spreads over the width the strategy can use, not
only over the three zones of 4.G), and of equal ones the nearest to where the vehicle's
zone of 4.G would put it. Queues are first in, first out: the head waits until it enters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..model.kernel import JIT, _safe_speed, _stopping_distance
from ..params import Scenario
from ..road.profile import Profile, edge_exit, edge_extreme
from ..safety.filter import EDGE_MARGIN
from ..state import VehicleState
from .placement import desired_speeds, zone_layout

# The arrivals' random streams: seeded by (run seed, ARRIVALS_STREAM, boundary index).
ARRIVALS_STREAM = 7


def cumulative_demand(profile: tuple[tuple[float, float], ...], t: float) -> float:
    """The demand's integral from 0 to t (s): the mean number of arrivals by then, exact
    for the piecewise-linear profile of :class:`tf_core.params.Demand` (steps included)."""
    if not profile:
        return 0.0
    ts = [p[0] for p in profile]
    qs = [p[1] for p in profile]
    total = qs[0] * min(t, ts[0])                          # before the first point
    for k in range(len(ts) - 1):
        a, b = ts[k], ts[k + 1]
        if t <= a:
            break
        if b > a:
            hi = min(t, b)
            q_hi = qs[k] + (qs[k + 1] - qs[k]) * (hi - a) / (b - a)
            total += 0.5 * (hi - a) * (qs[k] + q_hi)
    if t > ts[-1]:
        total += qs[-1] * (t - ts[-1])                     # after the last one
    return total / 3600.0


def demand_rate(profile: tuple[tuple[float, float], ...], t: float) -> float:
    """The demand at t (s), veh/h (at a step, the value after it)."""
    if not profile:
        return 0.0
    ts = np.array([p[0] for p in profile])
    qs = np.array([p[1] for p in profile])
    k = int(np.searchsorted(ts, t, side='right'))
    if k == 0:
        return float(qs[0])
    if k == ts.size:
        return float(qs[-1])
    return float(qs[k - 1] + (qs[k] - qs[k - 1]) * (t - ts[k - 1]) / (ts[k] - ts[k - 1]))


@dataclass(frozen=True)
class Entry:
    """Where a boundary's vehicles enter: the rear at ``x`` m, lateral candidates ``y``
    (m, (c,)), at most ``speed`` m/s (inf: their desired speed alone)."""

    x: float
    y: np.ndarray
    speed: float


@dataclass
class Boundary:
    """One boundary: its arrivals over a run, and its point queue.

    Arrays (N,), one entry per vehicle that arrives in the run, in order of arrival: the
    step it arrives in (1-based), its length and width (m), desired speed (m/s) and the
    lateral position its zone of 4.G would give it (m). The queue is the arrivals
    ``entered .. arrived - 1`` (first in, first out).
    """

    name: str
    entry: Entry
    step: np.ndarray
    length: np.ndarray
    width: np.ndarray
    desired_speed: np.ndarray
    y_pref: np.ndarray
    arrived: int = 0
    entered: int = 0

    @property
    def queued(self) -> int:
        """Vehicles waiting in the point queue."""
        return self.arrived - self.entered

    def add(self, step: int, length: float, width: float, desired_speed: float,
            y_pref: float) -> int:
        """One more arrival, in step ``step`` (> the steps already arrived): after the
        drawn arrivals of that step. Returns its index in the arrays."""
        i = int(np.searchsorted(self.step, step, side='right'))
        if i < self.arrived:
            raise ValueError(f'step={step} is invalid: accepted range is a step after the '
                             'arrivals that have joined the queue')
        for name, value in (('step', step), ('length', length), ('width', width),
                            ('desired_speed', desired_speed), ('y_pref', y_pref)):
            setattr(self, name, np.insert(getattr(self, name), i, value))
        return i

    def arrive(self, step: int) -> int:
        """Let the arrivals of the step into ``step`` join the queue; how many arrived."""
        end = int(np.searchsorted(self.step, step, side='right'))
        count = end - self.arrived
        self.arrived = end
        return count


def arrivals(scenario: Scenario, demand: tuple[tuple[float, float], ...], steps: int,
             rng: np.random.Generator) -> dict[str, np.ndarray]:
    """The arrivals of a demand profile over ``steps`` steps (see the module doc): the
    count of each step ((step - 1) T, step T], Poisson with the profile's mean over it,
    then per vehicle its class (Table 1, uniform), its zone of 4.G (uniform), the lateral
    position there (zone centre and jitter) and the desired speed it implies."""
    s = scenario
    t = s.measurement.time_step
    cum = np.array([cumulative_demand(demand, k * t) for k in range(steps + 1)])
    count = rng.poisson(np.maximum(np.diff(cum), 0.0))
    step = np.repeat(np.arange(1, steps + 1), count)
    m = step.size
    classes = np.asarray(s.placement.classes, dtype=float)
    kind = rng.integers(0, classes.shape[0], size=m)
    z, jitter = zone_layout(s, 1)
    zone = rng.integers(0, z, size=m)
    y0 = s.road.width * (zone + 0.5) / z + rng.uniform(-jitter, jitter, size=m)
    return {'step': step, 'length': classes[kind, 0], 'width': classes[kind, 1],
            'desired_speed': desired_speeds(s, y0, zone, z, rng), 'y_pref': y0}


def boundaries(scenario: Scenario, seed: int, steps: int) -> list[Boundary]:
    """The boundaries of an open road over a run of ``steps`` steps: upstream (index 0),
    then its on-ramps in order, each with its arrivals drawn from its own generator."""
    s = scenario
    profile = Profile.of(s.road)
    clear, grid = s.strategy.passing_clearance, s.strategy.passing_grid
    widest = max(w for _, w in s.placement.classes)
    right, left = profile.over(np.zeros(1), np.zeros(1))
    # centres from the right edge to the left one at x = 0 (each vehicle checks its own
    # width against the edges)
    lo, hi = right[0] + 0.5 * widest + clear, left[0] - 0.5 * widest - clear
    across = lo + grid * np.arange(int(math.floor((hi - lo) / grid)) + 1)
    entries = [('upstream', Entry(0.0, across, math.inf), s.demand.upstream)]
    for k, (ramp, demand) in enumerate(zip(s.road.on_ramps, s.demand.ramps)):
        entries.append((f'ramp{k + 1}', Entry(ramp.x0, np.array([-0.5 * ramp.width]),
                                              ramp.speed), demand))
    return [Boundary(name, entry, **arrivals(
                s, demand, steps, np.random.default_rng([int(seed), ARRIVALS_STREAM, k])))
            for k, (name, entry, demand) in enumerate(entries)]


@numba.njit(**JIT)
def entry_speed(x_e, y_e, l_e, w_e, cap, floor, x, y, vx, vy, length, width, near, px, pr,
                pl, road_width, b, u, t, time_gap, clearance):
    """(the largest speed, m/s (<= cap), at which a vehicle may enter at (x_e, y_e), at
    rest laterally, -1 where none may (see the module doc); the bumper gap to the nearest
    vehicle ahead in its band, m, inf for none).

    Args:
        x_e, y_e, l_e, w_e: the entering vehicle's centre, length and width, m.
        cap: m/s, its desired speed (or the ramp's speed); floor: m/s, the least speed it
            enters at (``Placement.vd_min``; its own cap if lower).
        x, y, vx, vy, length, width: (n,) the road's vehicles (m, m/s).
        near: positions of the vehicles that may form a pair with it (within reach).
        px, pr, pl: the road's edges (empty: constant, 0 and ``road_width``).
        b, u: -u_x^b-, u_y^b, m/s^2; t: T, s; time_gap: T^x, s; clearance: m, the
        lateral clearance of a vehicle's band (``passing_clearance``).
    """
    rear, front = x_e - 0.5 * l_e, x_e + 0.5 * l_e
    low, high = y_e - 0.5 * w_e - EDGE_MARGIN, y_e + 0.5 * w_e + EDGE_MARGIN
    if px.size == 0:
        if low < 0.0 or high > road_width:
            return -1.0, 0.0
        v_hi = cap
    else:
        # the footprint on the road, and the road condition: it can stop before the first
        # point at which the road would no longer hold it where it is
        if (low < edge_extreme(px, pr, rear, front, -1.0)
                or high > edge_extreme(px, pl, rear, front, 1.0)):
            return -1.0, 0.0
        out = min(edge_exit(px, pl, rear, high, 1.0), edge_exit(px, pr, rear, low, -1.0))
        v_hi = cap
        if out < np.inf:
            v_hi = min(cap, _safe_speed(out - front - EDGE_MARGIN, b, t))
    v_lo = 0.0
    lead_gap = np.inf
    for j in near:
        d = x[j] - x_e
        toward = -vy[j] if y[j] > y_e else vy[j]             # j's lateral speed towards it
        h = abs(y[j] - y_e) - 0.5 * (w_e + width[j]) - 2.0 * EDGE_MARGIN
        gap = abs(d) - 0.5 * (l_e + length[j]) - EDGE_MARGIN
        if d > 0.0 and gap >= 0.0 and h < clearance:
            v_hi = min(v_hi, gap / time_gap)                 # the aura's space ahead
            lead_gap = min(lead_gap, gap)
        if h >= 0.0 and _stopping_distance(toward, u, t) <= h:
            continue                                         # laterally safe
        if gap < 0.0:
            return -1.0, 0.0                                 # alongside, not laterally safe
        if d > 0.0:                                          # j leads: it can stop behind j
            v_hi = min(v_hi, _safe_speed(gap + _stopping_distance(vx[j], b, t), b, t))
        else:                                                # j follows: j can stop behind it
            need = _stopping_distance(vx[j], b, t) - gap
            if need > 0.0:
                v_lo = max(v_lo, _safe_speed(need, b, t))
                while _stopping_distance(v_lo, b, t) < need:    # the inverse's rounding
                    v_lo = np.nextafter(v_lo, np.inf)
    # at the fastest it may, if that is free flow (floor)
    return (v_hi if v_hi >= max(v_lo, min(cap, floor)) else -1.0), lead_gap


@numba.njit(**JIT)
def best_place(x_e, ys, y_pref, l_e, w_e, cap, floor, x, y, vx, vy, length, width, px, pr,
               pl, road_width, b, u, t, time_gap, clearance, l_max, v_max):
    """(lateral position m, speed m/s) of the best place for a vehicle entering with its
    centre at x_e among the lateral candidates ``ys``: the fastest, of equal ones the one
    with the most room ahead in its band, of equal ones the nearest to ``y_pref``; speed
    -1 where there is none. Arguments as :func:`entry_speed`; l_max, v_max:
    the longest vehicle (m) and the fastest speed (m/s) on the road, which bound the pairs
    it can form."""
    ahead = cap * time_gap + 0.5 * cap * cap / b + 0.5 * (l_e + l_max) + 1.0
    behind = 0.5 * v_max * v_max / b + v_max * t + 0.5 * (l_e + l_max) + 1.0
    count = 0
    near = np.empty(x.size, np.int64)
    for j in range(x.size):
        if x_e - behind <= x[j] <= x_e + ahead:
            near[count] = j
            count += 1
    near = near[:count]
    best_y, best_v, best_room = np.nan, -1.0, -1.0
    for k in range(ys.size):
        v, room = entry_speed(x_e, ys[k], l_e, w_e, cap, floor, x, y, vx, vy, length, width,
                              near, px, pr, pl, road_width, b, u, t, time_gap, clearance)
        if v < 0.0:
            continue
        if v > best_v or (v == best_v and (room > best_room or (
                room == best_room and abs(ys[k] - y_pref) < abs(best_y - y_pref)))):
            best_y, best_v, best_room = ys[k], v, room
    return best_y, best_v


def admit(state: VehicleState, boundary: Boundary, scenario: Scenario, profile: Profile,
          next_id: int) -> tuple[VehicleState, int]:
    """Let the boundary's queue enter the road, head first, while its head finds a place
    (:func:`best_place`) in the state with those before it placed.

    Returns the new state (entered vehicles appended, ids from ``next_id`` on) and how
    many entered (the queue's arrivals ``boundary.entered`` before the call on).
    """
    if boundary.queued == 0:
        return state, 0
    s = scenario
    st = s.strategy
    t = s.measurement.time_step
    l_max = max(length for length, _ in s.placement.classes)
    b = boundary
    first = b.entered
    x, y, vx, vy = state.x, state.y, state.vx, state.vy
    length, width = state.length, state.width
    while b.entered < b.arrived:
        q = b.entered
        l_e, w_e, vd = b.length[q], b.width[q], b.desired_speed[q]
        # the rear just past the boundary: an on-ramp's start is a step of the right edge,
        # which belongs to the road's edge there
        x_e = b.entry.x + 0.5 * l_e + EDGE_MARGIN
        v_max = float(vx.max()) if vx.size else 0.0
        cap = min(vd, b.entry.speed)
        y_e, v_e = best_place(x_e, b.entry.y, b.y_pref[q], l_e, w_e, cap,
                              s.placement.vd_min, x, y, vx, vy, length, width, profile.x,
                              profile.right, profile.left, profile.width, -st.ux_min,
                              st.uy_max, t, st.time_gap_x, st.passing_clearance, l_max,
                              v_max)
        if v_e < 0.0:
            break
        b.entered += 1
        x, y = np.append(x, x_e), np.append(y, y_e)
        vx, vy = np.append(vx, v_e), np.append(vy, 0.0)
        length, width = np.append(length, l_e), np.append(width, w_e)
    m = b.entered - first
    if m == 0:
        return state, 0
    ids = np.arange(next_id, next_id + m, dtype=np.int64)
    return VehicleState(vehicle_id=np.concatenate([state.vehicle_id, ids]), x=x, y=y, vx=vx,
                        vy=vy, length=length, width=width,
                        desired_speed=np.concatenate([state.desired_speed,
                                                      b.desired_speed[first:b.entered]])), m
