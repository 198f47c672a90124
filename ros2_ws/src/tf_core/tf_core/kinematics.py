"""Vehicle kinematics of Section 4.G on the ring (with slip 1 of docs/model.md fixed)."""

from __future__ import annotations

import numpy as np

from .state import VehicleState


def advance(state: VehicleState, fx: np.ndarray, fy: np.ndarray, time_step: float,
            road_length: float) -> VehicleState:
    """The state one step later under constant accelerations (fx, fy) for T seconds.

    x(t+T) = x + vx T + 0.5 fx T^2 (mod L), y(t+T) = y + vy T + 0.5 fy T^2,
    vx(t+T) = vx + fx T (slip 1 of docs/model.md), vy(t+T) = vy + fy T (Section 4.G).

    Args:
        state: the vehicles at t.
        fx, fy: (n,) accelerations in m/s^2 (already bounded).
        time_step: T, s.
        road_length: L, m.
    """
    t = time_step
    x = np.mod(state.x + state.vx * t + 0.5 * fx * t * t, road_length)
    # x may round to L itself when a tiny negative is taken modulo L.
    x = np.where(x >= road_length, 0.0, x)
    y = state.y + state.vy * t + 0.5 * fy * t * t
    # fx >= -vx/T (eq. 13) makes vx(t+T) >= 0 up to rounding; clamp the rounding only.
    vx = np.maximum(state.vx + fx * t, 0.0)
    vy = state.vy + fy * t
    return state.replace(x=x, y=y, vx=vx, vy=vy)
