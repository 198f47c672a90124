"""The safety layer added on top of the paper's strategy (``Strategy.safety_layer``).

The strategy exactly as the paper writes it lets vehicles overlap (README, "Safety"): the
car-following bound of eqs. (11)-(12) shapes speed, but nothing in it keeps the gap to a
leader non-negative once the braking limit u_x^b- binds, and no bound at all keeps
side-by-side vehicles apart. This layer adds one more upper bound on f_x, a
stopping-distance bound: for every downstream vehicle j that overlaps the ego vehicle
laterally, or could within the guard horizon (``Strategy.guard_horizon``), the ego keeps

    gap(t+T) >= v_i(t+T)^2 / (2 b) + b T^2 / 8 - v_j(t+T)^2 / (2 b),    b = -u_x^b-,

assuming the worst case for j, full braking at b during the step. b T^2 / 8 is the most by
which stopping in whole steps (the last one at -v/T, eq. 13) overshoots the continuous
stopping distance. If this holds at one step and j brakes at most at b, then i can always
stop behind j (a property test checks this).

Side-by-side vehicles need a lateral counterpart, which the paper's bounds lack too: for
every pair that overlaps longitudinally, or could within the guard horizon, the lateral gap
between them is split in proportion to the two vehicles' lateral stopping distances
v^2 / (2 u_y^b) (the same split seen from both sides), and each vehicle treats its share as
a road boundary, with the road-boundary bound of eq. (10) (slip 3 of docs/model.md). While the pair
keeps sum of stopping distances <= gap, both can always stop laterally before touching.
"""

from __future__ import annotations

import numpy as np

from ..params import Road, Strategy
from ..road.neighbours import RingOrder, window
from ..safety.filter import EDGE_MARGIN
from ..state import VehicleState
from .bounds import boundary_accel_limit


def stopping_accel_limit(gap: np.ndarray, v_ego: np.ndarray, v_lead: np.ndarray, b: float,
                         time_step: float) -> np.ndarray:
    """Largest f_x (m/s^2) keeping the stopping-distance condition at t + T.

    Args:
        gap: (...) bumper-to-bumper gap to the leader at t, m.
        v_ego, v_lead: (...) longitudinal speeds at t, m/s.
        b: braking capability, m/s^2 (> 0).
        time_step: T, s.

    Returns the bound; -inf where no acceleration can keep it (then the braking limit wins).
    """
    t = time_step
    v_lead_next = np.maximum(v_lead - b * t, 0.0)
    # distance the leader covers braking at b for T (stopping within the step if slow)
    s_lead = np.where(v_lead > b * t, v_lead * t - 0.5 * b * t * t,
                      v_lead * v_lead / (2.0 * b))
    g0 = (gap + s_lead - v_ego * t + v_lead_next * v_lead_next / (2.0 * b)
          - 0.125 * b * t * t)
    # v' = v + a T must satisfy v'^2 / (2b) + 0.5 T (v' - v) <= g0
    disc = 0.25 * b * b * t * t + b * t * v_ego + 2.0 * b * g0
    v_next = -0.5 * b * t + np.sqrt(np.maximum(disc, 0.0))
    return np.where(disc >= 0.0, (v_next - v_ego) / t, -np.inf)


def gap_bound(state: VehicleState, ring: RingOrder, ego: np.ndarray, strategy: Strategy,
              road: Road, time_step: float) -> np.ndarray:
    """Tightest stopping-distance bound of each ego vehicle over its possible leaders.

    Returns (E,) bounds in m/s^2, +inf where no vehicle ahead can matter.
    """
    s = strategy
    t = time_step
    b = -s.ux_min
    e = ego
    v = state.vx[e]
    # Farthest gap at which the condition can bind: the ego's stopping distance after one
    # step at full acceleration, plus the longest vehicles.
    v_top = v + s.ux_max * t
    reach = (v * t + 0.5 * s.ux_max * t * t + v_top * v_top / (2.0 * b)
             + 0.5 * (state.length[e] + state.length.max()))
    win = window(ring, state.x, road.ring_length, e, reach, s.interaction_range,
                 forward=True)
    j = win.index
    ei = e[:, None]
    # pairs that could come to overlap laterally within the guard horizon
    h = s.guard_horizon
    lateral_room = (0.5 * (state.width[ei] + state.width[j])
                    + (np.abs(state.vy[ei]) + np.abs(state.vy[j])) * h + s.uy_max * h * h)
    relevant = win.valid & (np.abs(state.y[ei] - state.y[j]) < lateral_room)
    # EDGE_MARGIN: rounding of the kinematics must not turn a zero gap into an overlap
    gap = win.distance - 0.5 * (state.length[ei] + state.length[j]) - EDGE_MARGIN
    limit = stopping_accel_limit(gap, state.vx[ei], state.vx[j], b, t)
    limit = np.where(relevant, limit, np.inf)
    return limit.min(axis=1) if limit.shape[1] else np.full(e.size, np.inf)


def lateral_bounds(state: VehicleState, ring: RingOrder, ego: np.ndarray, strategy: Strategy,
                   road: Road, time_step: float) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) bounds on f_y (m/s^2) from the side-by-side neighbours; see module doc.

    Returns (E,) arrays, -inf / +inf where no neighbour constrains the ego vehicle.
    """
    s = strategy
    t = time_step
    u = s.uy_max
    e = ego
    ei = e[:, None]
    h = s.guard_horizon
    v_span = state.vx.max() - state.vx.min()
    reach = (0.5 * (state.length[e] + state.length.max()) + v_span * h
             + 0.5 * (s.ux_max - s.ux_min) * h * h)
    lower = np.full(e.size, -np.inf)
    upper = np.full(e.size, np.inf)
    for forward in (True, False):
        win = window(ring, state.x, road.ring_length, e, reach, s.interaction_range, forward)
        j = win.index
        long_room = (0.5 * (state.length[ei] + state.length[j])
                     + np.abs(state.vx[ei] - state.vx[j]) * h
                     + 0.5 * (s.ux_max - s.ux_min) * h * h)
        dy = state.y[j] - state.y[ei]
        gap = np.abs(dy) - 0.5 * (state.width[ei] + state.width[j])
        side = win.valid & (win.distance < long_room) & (gap >= 0.0)
        gap = np.maximum(gap - 2.0 * EDGE_MARGIN, 0.0)
        toward = np.sign(dy)                       # +1: j is on the ego's left
        v_ego = state.vy[ei] * toward              # closing speeds, towards each other
        v_other = -state.vy[j] * toward
        stop_ego = np.maximum(v_ego, 0.0) ** 2 / (2.0 * u)
        stop_other = np.maximum(v_other, 0.0) ** 2 / (2.0 * u)
        total = stop_ego + stop_other
        share = np.where(total > 0.0, stop_ego / np.where(total > 0.0, total, 1.0), 0.5)
        limit = boundary_accel_limit(gap * share, v_ego, u, t)
        limit = np.where(side, limit, np.inf)
        left = np.where(toward > 0, limit, np.inf)
        right = np.where(toward < 0, -limit, -np.inf)
        upper = np.minimum(upper, left.min(axis=1, initial=np.inf))
        lower = np.maximum(lower, right.max(axis=1, initial=-np.inf))
    return lower, upper
