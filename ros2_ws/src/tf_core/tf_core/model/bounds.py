"""The bounds of Section 4.F, and the order in which they win when they conflict.

Precedence (ours, the paper leaves it open: safety wins over comfort):

* longitudinal: the force is clipped to the technical range [u_x^b-, u_x^b+]; then the
  upper bounds apply (car-following leader bound zeta_j* of eqs. (11)-(12), speed cap
  (1 + alpha) v_d of eq. (13)); last the lower bounds win over all of them: the technical
  braking limit u_x^b- and no reversing, -v_x / T of eq. (13). A leader bound tighter than
  the braking limit therefore brakes at the limit (the safety layer exists for that case).
* lateral: the lateral-speed cap of eq. (14) first (comfort), then the technical range
  |f_y| <= u_y^b (it wins over (14)), last the road-boundary bounds of eq. (10) (derived
  form, slip 3 of docs/model.md), which win over everything. From any safe state the road
  bounds lie in [-u_y^b, u_y^b] (property-tested), so the result is technically feasible
  too. The safety layer's side-by-side bounds rank just below the road bounds. The
  authors' code's order (``bound_order='authors2019'``) is in :func:`bound_lateral`.

Eq. (14) as printed has a sign slip in its lower bound, -(beta v_x - v_y)/T; the text says
the lateral speed must stay within beta v_x "in either direction", which is
-(beta v_x + v_y)/T <= f_y <= (beta v_x - v_y)/T, used here.
"""

from __future__ import annotations

import numpy as np

from ..safety.filter import EDGE_MARGIN


def boundary_accel_limit(distance: np.ndarray, speed: np.ndarray, u: float,
                         time_step: float) -> np.ndarray:
    """Largest acceleration towards a boundary that keeps the next state safe, m/s^2.

    Derived form of eq. (10) (slip 3 of docs/model.md): a state (d, v) with v the speed towards the
    boundary is safe iff v <= sqrt(2 u d); requiring it at t + T gives
    a <= 0.5 (-(u + 2v/T) + sqrt(u^2 - 4 u v / T + 8 u d / T^2)).
    Where the root's argument is negative, or the limit is below -u (unsafe states, never
    reached from a safe one; the 1 um EDGE_MARGIN can make a state on the edge look so),
    the limit is -u: brake away at the technical maximum. Never NaN or inf.

    Args:
        distance: (n,) distance d >= 0 between the vehicle's edge and the boundary, m.
        speed: (n,) speed v towards the boundary, m/s (negative: moving away).
        u: u_y^b > 0, m/s^2.
        time_step: T, s.
    """
    d = np.maximum(distance, 0.0)
    t = time_step
    disc = u * u - 4.0 * u * speed / t + 8.0 * u * d / (t * t)
    root = np.sqrt(np.maximum(disc, 0.0))
    limit = 0.5 * (-(u + 2.0 * speed / t) + root)
    return np.where(disc >= 0.0, np.maximum(limit, -u), -u)


def bound_longitudinal(fx: np.ndarray, vx: np.ndarray, vd: np.ndarray, leader: np.ndarray,
                       ux_min: float, ux_max: float, alpha: float,
                       time_step: float) -> np.ndarray:
    """Longitudinal acceleration after the bounds of 4.F, m/s^2.

    Args:
        fx: (n,) unbounded f_x of eq. (1).
        vx: (n,) longitudinal speeds, m/s. vd: (n,) desired speeds, m/s.
        leader: (n,) car-following bound zeta_j* (eq. 11), +inf where there is no leader.
        ux_min, ux_max: technical range u_x^b-, u_x^b+. alpha: eq. (13). time_step: T.
    """
    t = time_step
    f = np.clip(fx, ux_min, ux_max)                                   # technical
    f = np.minimum(f, leader)                                         # eqs. (11)-(12)
    f = np.minimum(f, ((1.0 + alpha) * vd - vx) / t)                  # eq. (13), upper
    return np.maximum(f, np.maximum(ux_min, -vx / t))                 # braking limit, (13)


def bound_lateral(fy: np.ndarray, y: np.ndarray, vy: np.ndarray, vx: np.ndarray,
                  width: np.ndarray, road_width: float, uy_max: float, beta: float,
                  time_step: float, side_lower: np.ndarray | None = None,
                  side_upper: np.ndarray | None = None, speed_factor: float = 1.0,
                  order: str = 'safety_first',
                  right_edge: float | np.ndarray = 0.0) -> np.ndarray:
    """Lateral acceleration after the bounds of 4.F, m/s^2.

    Args:
        fy: (n,) unbounded f_y of eq. (2).
        y, vy: (n,) lateral positions (m) and speeds (m/s); vx: (n,) the longitudinal
            speeds that eq. (14) caps |v_y| by (with passing, max(v_x, creep) where a
            lateral target is set: :mod:`tf_core.model.passing`).
        width: (n,) vehicle widths, m. road_width: W, m, the left edge; on a road whose
            width varies, (n,) the left edge each vehicle meets ahead (the nearest over its
            footprint and stopping distance, :func:`tf_core.model.kernel.edges_ahead`).
        uy_max: u_y^b. beta: eq. (14). time_step: T.
        side_lower, side_upper: (n,) optional safety bounds from side-by-side neighbours
            (the safety layer); they rank below the road bounds, above all others.
        speed_factor: the road bounds of eq. (10) take this multiple of the speed towards
            the boundary (1 in the text; 1.05 in the authors' code).
        order: ``safety_first`` (module doc) or ``authors2019``: the road bounds first,
            then the technical range, then eq. (14), each overriding the one before (the
            authors' code; no side bounds).
        right_edge: the right edge, m: 0, or (n,) the right edge each vehicle meets ahead.
    """
    t = time_step
    half = 0.5 * width
    d_left = road_width - (y + half) - EDGE_MARGIN
    d_right = y - half - right_edge - EDGE_MARGIN
    upper = boundary_accel_limit(d_left, speed_factor * vy, uy_max, t)    # left, eq. (10)
    lower = -boundary_accel_limit(d_right, -speed_factor * vy, uy_max, t)  # right, (10)
    if order == 'authors2019':
        f = np.clip(fy, lower, upper)
        f = np.clip(f, -uy_max, uy_max)
        return np.clip(f, -(beta * vx + vy) / t, (beta * vx - vy) / t)  # eq. (14)
    f = np.clip(fy, -(beta * vx + vy) / t, (beta * vx - vy) / t)      # eq. (14), fixed sign
    f = np.clip(f, -uy_max, uy_max)                                   # technical
    side_lower = np.full_like(f, -np.inf) if side_lower is None else side_lower
    side_upper = np.full_like(f, np.inf) if side_upper is None else side_upper
    # The road wins over the side bounds: clip them into the road's interval first.
    lo = np.maximum(lower, np.minimum(side_lower, upper))
    hi = np.minimum(upper, np.maximum(side_upper, lower))
    # Should the lower and upper bounds still cross (squeezed from both sides), the side
    # being approached wins.
    return np.where(lo <= hi, np.clip(f, lo, hi), np.where(vy >= 0, hi, lo))
