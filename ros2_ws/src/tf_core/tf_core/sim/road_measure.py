"""The measurement of an open road (docs/roads.md): detectors, Edie's cells, queues.

* **Detectors** at x = spacing, 2 spacing, ... < L (``Scenario.detectors``): per
  aggregation interval the vehicles that crossed (x_old < x_d <= x_new, the ring's
  detector rule), the time-mean and the harmonic mean (space-mean) of their speeds over
  the step in which they crossed, and density as flow over the space-mean speed, as a
  loop detector pair would give them.
* **Cells** of ``cell`` m x one interval, the time-space heat map: Edie's generalised
  definitions from the trajectories themselves, flow = distance travelled / area, density
  = time spent / area, speed = their ratio. A step's displacement is shared out among the
  cells it spans, its time in proportion (all of it where the vehicle stood).
* **Queues**: each boundary's point queue length at every step.

Every figure is per interval of ``interval`` s, intervals counted from t = 0; a run
whose length is no whole number of intervals has a shorter last one (its duration is
kept).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..params import Scenario


@numba.njit(cache=True, nogil=True)
def _accumulate(x0, x1, det_x, col, count, speed_sum, slowness_sum, cell, dist, time, t,
                road_length):
    """Add one step (positions x0 -> x1 of the same vehicles, m) into column ``col``."""
    n_cells = dist.shape[0]
    for i in range(x0.size):
        a, b = x0[i], x1[i]
        moved = b - a
        v = moved / t
        for d in range(det_x.size):
            if a < det_x[d] <= b:
                count[d, col] += 1
                speed_sum[d, col] += v
                slowness_sum[d, col] += 1.0 / v if v > 0.0 else np.inf
        if a >= road_length:
            continue
        if moved <= 0.0:
            c = min(int(a / cell), n_cells - 1)
            time[c, col] += t
            continue
        hi = min(b, road_length)
        c = int(a / cell)
        lo = a
        while lo < hi and c < n_cells:
            end = min(hi, (c + 1) * cell)
            share = end - lo
            dist[c, col] += share
            time[c, col] += t * share / moved
            lo = end
            c += 1


def detector_positions(scenario: Scenario) -> np.ndarray:
    """(D,) the detectors of an open road, m: x = spacing, 2 spacing, ... < L."""
    s = scenario.detectors.spacing
    return s * np.arange(1, math.ceil(scenario.road.length / s))


class RoadMeasure:
    """The measurement arrays of an open-road run (see the module doc).

    Attributes:
        detector_x: (D,) detector positions, m.
        interval_s: the aggregation interval, s; duration_s: (I,) each interval's length, s.
        count: (D, I) crossings; speed_sum, slowness_sum: (D, I) sums of v (m/s) and 1/v
            (s/m) of the crossings.
        cell_m: the cells' length, m (``cell_length``: (C,), the last may be shorter);
            dist: (C, I) distance travelled, m; time: (C, I) time spent, s, per cell and
            interval.
        queue: (K + 1, B) each boundary's queue length after each step (row 0: t = 0).
        arrivals, entries: (B, I) the vehicles that arrived at (entered the road from)
            each boundary per interval.
    """

    def __init__(self, scenario: Scenario, steps: int, n_boundaries: int) -> None:
        s = scenario
        det = s.detectors
        t = s.measurement.time_step
        self.time_step = t
        self.road_length = s.road.length
        self.detector_x = detector_positions(s)
        self.interval_steps = max(1, round(det.interval / t))
        self.interval_s = self.interval_steps * t
        n_int = math.ceil(steps / self.interval_steps)
        self.duration_s = np.full(n_int, self.interval_s)
        self.duration_s[-1] = (steps - (n_int - 1) * self.interval_steps) * t
        shape = (self.detector_x.size, n_int)
        self.count = np.zeros(shape, dtype=np.int64)
        self.speed_sum, self.slowness_sum = np.zeros(shape), np.zeros(shape)
        self.cell_m = det.cell
        cells = (math.ceil(s.road.length / det.cell), n_int)
        # (C,) each cell's length, m (the last one may be shorter)
        self.cell_length = np.minimum(det.cell, s.road.length - det.cell * np.arange(cells[0]))
        self.dist, self.time = np.zeros(cells), np.zeros(cells)
        self.queue = np.zeros((steps + 1, n_boundaries), dtype=np.int64)
        self.arrivals = np.zeros((n_boundaries, n_int), dtype=np.int64)
        self.entries = np.zeros((n_boundaries, n_int), dtype=np.int64)

    def to_plain(self) -> dict:
        """The measurement as JSON values (a sweep's journal keeps it so): each array as
        ``[dtype, shape, values]``, each number as it is; :meth:`from_plain` inverts it."""
        return {name: [v.dtype.str, list(v.shape), v.ravel().tolist()]
                if isinstance(v, np.ndarray) else v for name, v in vars(self).items()}

    @classmethod
    def from_plain(cls, plain: dict) -> 'RoadMeasure':
        """The measurement :meth:`to_plain` gave, with its arrays' dtypes and shapes."""
        m = cls.__new__(cls)
        for name, v in plain.items():
            setattr(m, name, np.array(v[2], dtype=v[0]).reshape(v[1])
                    if isinstance(v, list) else v)
        return m

    def on_move(self, k: int, x_old: np.ndarray, x_new: np.ndarray) -> None:
        """The step into k (1-based) of the same vehicles, before any leaves or enters."""
        _accumulate(x_old, x_new, self.detector_x, (k - 1) // self.interval_steps,
                    self.count, self.speed_sum, self.slowness_sum, self.cell_m, self.dist,
                    self.time, self.time_step, self.road_length)

    def outflow_veh_h(self) -> float:
        """The flow at the most downstream detector over the whole run, veh/h (0 without
        detectors)."""
        if not self.count.size:
            return 0.0
        return float(self.count[-1].sum() * 3600.0 / self.duration_s.sum())

    # the detectors' figures per interval, (D, I)
    @property
    def flow_veh_h(self) -> np.ndarray:
        return self.count * 3600.0 / self.duration_s

    @property
    def time_mean_speed(self) -> np.ndarray:
        """m/s; NaN where nobody crossed."""
        with np.errstate(invalid='ignore', divide='ignore'):
            return np.where(self.count > 0, self.speed_sum / self.count, np.nan)

    @property
    def space_mean_speed(self) -> np.ndarray:
        """The harmonic mean of the crossing speeds, m/s; NaN where nobody crossed."""
        with np.errstate(invalid='ignore', divide='ignore'):
            return np.where(self.count > 0, self.count / self.slowness_sum, np.nan)

    @property
    def density_veh_km(self) -> np.ndarray:
        """Flow over the space-mean speed, veh/km; NaN where nobody crossed."""
        return self.flow_veh_h / (3.6 * self.space_mean_speed)

    # Edie's figures per cell and interval, (C, I)
    @property
    def cell_flow_veh_h(self) -> np.ndarray:
        return self.dist / (self.cell_length[:, None] * self.duration_s) * 3600.0

    @property
    def cell_density_veh_km(self) -> np.ndarray:
        return self.time / (self.cell_length[:, None] * self.duration_s) * 1000.0

    @property
    def cell_speed(self) -> np.ndarray:
        """m/s; NaN in a cell nobody was in."""
        with np.errstate(invalid='ignore', divide='ignore'):
            return np.where(self.time > 0.0, self.dist / self.time, np.nan)
