"""The in-process batch engine: one run of a scenario, every vehicle stepped at once."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .detector import FlowWindow
from .kinematics import advance
from .params import Scenario
from .safety import SafetyMonitor
from .scenario import initial_state
from .state import VehicleState
from .strategy import accelerations


@dataclass(frozen=True)
class RunResult:
    """One run's fundamental-diagram point and safety counts."""

    scenario: str
    n: int
    seed: int
    steps: int
    density_veh_km: float
    flow_veh_h: float
    space_mean_flow_veh_h: float
    mean_speed_m_s: float
    detector_crossings: int
    crashes: int
    road_exits: int
    wall_time_s: float
    safety_layer: bool
    trajectory: dict[str, np.ndarray] | None = field(default=None, repr=False)


def step_once(state: VehicleState, scenario: Scenario) -> tuple[VehicleState, np.ndarray,
                                                               np.ndarray]:
    """One integration step of all vehicles: (next state, fx, fy)."""
    t = scenario.measurement.time_step
    fx, fy = accelerations(state, scenario.strategy, scenario.road, t)
    return advance(state, fx, fy, t, scenario.road.length), fx, fy


def run(scenario: Scenario, n: int, seed: int, steps: int | None = None,
        record: bool = False,
        progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Simulate ``steps`` steps (default: the scenario's K) of n vehicles from ``seed``.

    Args:
        scenario: the scenario.
        n: number of vehicles.
        seed: the seed of the initial state.
        steps: number of steps, overriding the scenario's K (the window shrinks to fit).
        record: keep every step's x, y, vx, vy, fx, fy (arrays (steps + 1, n)).
        progress: called as progress(step, steps) every 100 steps.
    """
    meas = scenario.measurement
    k_steps = meas.steps if steps is None else int(steps)
    if k_steps <= 0:
        raise ValueError(f'steps={k_steps} is invalid: accepted range is an integer > 0')
    window = min(meas.window, k_steps)
    road = scenario.road
    start = time.perf_counter()
    state = initial_state(scenario, n, seed)
    flow = FlowWindow(steps=k_steps, window=window, time_step=meas.time_step,
                      road_length=road.length, detector_x=scenario.detector_x, n=n)
    monitor = SafetyMonitor(road.length, road.width)
    monitor.observe(state)
    traj = _Recorder(k_steps, n) if record else None
    for k in range(1, k_steps + 1):
        new, fx, fy = step_once(state, scenario)
        flow.observe(k, state.x, new.x, new.vx)
        monitor.observe(new)
        if traj is not None:
            traj.put(k - 1, state, fx, fy)
        state = new
        if progress is not None and k % 100 == 0:
            progress(k, k_steps)
    if traj is not None:
        traj.put(k_steps, state, np.full(n, np.nan), np.full(n, np.nan))
    return RunResult(
        scenario=scenario.name, n=n, seed=seed, steps=k_steps,
        density_veh_km=flow.density_veh_km, flow_veh_h=flow.flow_veh_h,
        space_mean_flow_veh_h=flow.space_mean_flow_veh_h,
        mean_speed_m_s=flow.mean_speed_m_s, detector_crossings=flow.crossings,
        crashes=monitor.crashes, road_exits=monitor.road_exits,
        wall_time_s=time.perf_counter() - start,
        safety_layer=scenario.strategy.safety_layer,
        trajectory=None if traj is None else traj.arrays)


class _Recorder:
    """Per-step arrays of a run: row k is the state at step k and the accelerations of k."""

    def __init__(self, steps: int, n: int) -> None:
        self.arrays = {name: np.empty((steps + 1, n))
                       for name in ('x', 'y', 'vx', 'vy', 'fx', 'fy')}

    def put(self, k: int, state: VehicleState, fx: np.ndarray, fy: np.ndarray) -> None:
        a = self.arrays
        a['x'][k], a['y'][k], a['vx'][k], a['vy'][k] = state.x, state.y, state.vx, state.vy
        a['fx'][k], a['fy'][k] = fx, fy
