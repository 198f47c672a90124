"""The vehicle movement strategy of Section 4: accelerations from a snapshot of all vehicles.

This is the one function both engines call: the batch engine for every vehicle at once,
a CAV node for itself only (``ego``), from the V2V beacons it received. Same inputs give
bit-for-bit the same accelerations either way.
"""

from __future__ import annotations

import numpy as np

from ..params import Road, Strategy
from ..road.neighbours import RingOrder
from ..road.profile import Profile
from ..safety import filter as safety_filter
from ..safety.stopping import stopping_distance
from ..state import Commands, VehicleState
from . import bounds, forces, passing, safety_layer


def accelerations(state: VehicleState, strategy: Strategy, road: Road, time_step: float,
                  ego: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Bounded accelerations (f_x, f_y) in m/s^2 of the ego vehicles; see :func:`evaluate`."""
    out = evaluate(state, strategy, road, time_step, ego)
    return out.fx, out.fy


def evaluate(state: VehicleState, strategy: Strategy, road: Road, time_step: float,
             ego: np.ndarray | None = None) -> Commands:
    """The commands of the ego vehicles, eqs. (1)-(2) + 4.F, then ``Strategy.safety``.

    Args:
        state: all vehicles the ego vehicles know of (n,).
        strategy: the strategy parameters.
        road: the road (the ring, or an open road on its ``ring_length``).
        time_step: T, s.
        ego: (E,) positions in ``state`` of the vehicles to compute; None for all.
    """
    s = strategy
    e = np.arange(state.n) if ego is None else np.asarray(ego, dtype=np.int64)
    ring = RingOrder.of(state.x)
    vx, vy, vd = state.vx[e], state.vy[e], state.desired_speed[e]

    v_cap, vy_target = vx, np.zeros(e.size)
    if s.passing:
        y_to = passing.targets(state, ring, e, s, road)
        heads = y_to != state.y[e]
        p = passing.coefficients(s)
        vy_target = np.array([passing.lateral_speed(y0, y1, p) if h else 0.0
                              for y0, y1, h in zip(state.y[e], y_to, heads)])
        v_cap = np.where(heads, np.maximum(vx, s.passing_creep), vx)       # creep of (14)
    fts_x, fts_y = forces.target_speed_force(vx, vy - vy_target, vd)     # eqs. (3)-(4)
    rep = forces.repulsion(state, ring, e, s, road.ring_length)           # 4.C-4.E
    if s.passing:
        rep = forces.band_limited(rep, state, e, s.passing_clearance)
    frp_x, frp_y = rep.total()
    if s.n_ng > 0:
        fng_x, fng_y = forces.nudging(state, ring, e, s, road.ring_length).total()
    else:
        fng_x = fng_y = np.zeros(e.size)
    fx = fts_x + s.c_x_ca * (frp_x + s.gamma_x * fng_x)                   # eq. (1)
    fy = fts_y + s.c_y_ca * (frp_y + s.gamma_y * fng_y)                   # eq. (2)

    leader, _ = forces.leader_bound(state, e, rep, s, time_step)          # eqs. (11)-(12)
    side_lower = side_upper = None
    layer = s.safety == 'layer'
    if layer:
        leader = np.minimum(leader, safety_layer.gap_bound(state, ring, e, s, road,
                                                           time_step))
        side_lower, side_upper = safety_layer.lateral_bounds(state, ring, e, s, road,
                                                             time_step)
    fx = bounds.bound_longitudinal(fx, vx, vd, leader, s.ux_min, s.ux_max, s.alpha,
                                   time_step)
    # The safety layer's argument needs the exact road bound of eq. (10) winning over the
    # rest: the code's 1.05 v_y loosens the bound for a vehicle moving away from the edge
    # (vehicles then graze it by up to 76 um, measured), and its order lets eq. (14) win.
    if layer:
        speed_factor, order = 1.0, 'safety_first'
    else:
        speed_factor, order = s.boundary_speed_factor, s.bound_order
    # eq. (10) against the edges the vehicle meets before it could stop
    profile = Profile.of(road)
    right, left = profile.over(state.x[e] - 0.5 * state.length[e],
                               state.x[e] + 0.5 * state.length[e]
                               + stopping_distance(vx, -s.ux_min, time_step))
    if profile.constant:
        right, left = 0.0, road.width
    fy = bounds.bound_lateral(fy, state.y[e], vy, v_cap, state.width[e], left,
                              s.uy_max, s.beta, time_step, side_lower, side_upper,
                              speed_factor, order, right)
    if s.safety != 'filter':
        return Commands(fx=fx, fy=fy, changed=np.zeros(e.size, dtype=bool),
                        unsafe_pairs=np.zeros(e.size, dtype=np.int64))
    out = safety_filter.apply(state, ring, e, fx, fy, s, road, time_step)
    return Commands(fx=out.fx, fy=out.fy, changed=out.changed, unsafe_pairs=out.unsafe_pairs)
