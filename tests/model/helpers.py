"""Small builders shared by the model tests (no ROS, numpy only)."""

from __future__ import annotations

import numpy as np

from tf_core.state import VehicleState

ROAD_LENGTH = 1000.0
T = 0.2


def make_state(x, y, vx=0.0, vy=0.0, length=4.5, width=1.8, vd=30.0,
               ids=None) -> VehicleState:
    """A VehicleState from per-vehicle lists (scalars are broadcast)."""
    x = np.asarray(x, dtype=float)
    n = x.size

    def arr(v):
        return np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()

    vehicle_id = np.arange(n, dtype=np.int64) if ids is None else np.asarray(ids, np.int64)
    state = VehicleState(vehicle_id=vehicle_id, x=x, y=arr(y), vx=arr(vx), vy=arr(vy),
                         length=arr(length), width=arr(width), desired_speed=arr(vd))
    state.check()
    return state


def random_state(rng: np.random.Generator, n: int, span: float = 120.0,
                 road_length: float = ROAD_LENGTH, road_width: float = 10.2) -> VehicleState:
    """n vehicles packed into ``span`` metres that straddle the wrap at x = 0, so that most
    of them interact; random speeds, sizes from Table 1, shuffled ids."""
    from tf_core.params import VEHICLE_CLASSES
    classes = np.asarray(VEHICLE_CLASSES)
    kind = rng.integers(0, len(classes), size=n)
    length, width = classes[kind, 0], classes[kind, 1]
    x = np.mod(rng.uniform(-0.5 * span, 0.5 * span, size=n), road_length)
    x = np.where(x >= road_length, 0.0, x)          # mod of a tiny negative can give L
    y = rng.uniform(0.5 * width, road_width - 0.5 * width)
    vx = rng.uniform(0.0, 38.0, size=n)
    vy = rng.uniform(-2.0, 2.0, size=n)
    vd = rng.uniform(25.0, 35.0, size=n)
    ids = rng.permutation(n) * 3 + 7
    state = VehicleState(vehicle_id=ids.astype(np.int64), x=x, y=y, vx=vx, vy=vy,
                         length=length, width=width, desired_speed=vd)
    state.check()
    return state
