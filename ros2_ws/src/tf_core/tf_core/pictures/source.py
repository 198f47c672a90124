"""Where the pictures' data come from, as one RunData: a batch run here; a recorded bag
through ``tf_metrics.pictures_bag.from_bag`` (bags are the ROS side's)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class RunData:
    """The states of a run at some steps, as arrays.

    ``steps`` (m,) are the step indices of the rows; x, y, vx, vy are (m, n); vehicle_id,
    length, width, desired_speed are (n,); status is (m, n) or None (batch runs: all live).
    """

    scenario: str
    n: int
    seed: int
    time_step: float
    road_length: float
    road_width: float
    detector_x: float
    steps: np.ndarray
    vehicle_id: np.ndarray
    length: np.ndarray
    width: np.ndarray
    desired_speed: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    status: np.ndarray | None = None
    origin: str = ''

    def row(self, step: int | None) -> int:
        """Row index of ``step`` (None or -1: the last row)."""
        if step is None or step == -1:
            return len(self.steps) - 1
        hit = np.flatnonzero(self.steps == step)
        if hit.size == 0:
            raise ValueError(f'step={step} is invalid: accepted are the recorded steps '
                             f'{int(self.steps[0])}..{int(self.steps[-1])}')
        return int(hit[0])

    def live(self, row: int) -> np.ndarray:
        """(n,) mask of the vehicles not removed at ``row``."""
        if self.status is None:
            return np.ones(self.n, dtype=bool)
        return self.status[row] != 2

    @property
    def t(self) -> np.ndarray:
        """Simulation time of the rows, s."""
        return self.steps * self.time_step


def from_batch(scenario: str = 'nominal_nudging', n: int = 150, seed: int = 1,
               steps: int = 600, family: str = 'paper',
               overrides: dict[str, Any] | None = None) -> RunData:
    """Run the batch engine (record=True) and keep every step."""
    from tf_core import engine
    from tf_core.params import load_scenario
    from tf_core.scenario import initial_state
    sc = load_scenario(scenario, family=family, **(overrides or {}))
    res = engine.run(sc, n, seed, steps=steps, record=True)
    init = initial_state(sc, n, seed)
    tr = res.trajectory
    return RunData(scenario=sc.name, n=n, seed=seed, time_step=sc.measurement.time_step,
                   road_length=sc.road.length, road_width=sc.road.width,
                   detector_x=sc.detector_x, steps=np.arange(res.steps + 1),
                   vehicle_id=init.vehicle_id, length=init.length, width=init.width,
                   desired_speed=init.desired_speed, x=tr['x'], y=tr['y'], vx=tr['vx'],
                   vy=tr['vy'], origin=f'batch run ({family})')

