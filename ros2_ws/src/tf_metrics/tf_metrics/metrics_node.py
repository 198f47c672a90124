"""The metrics node: flow, density and speed of a run, measured from its WorldStates.

It measures exactly as the batch engine (:func:`tf_core.sim.engine.run`): a
:class:`tf_core.sim.detector.FlowLog` with the run's T, L, detector position and n (all read
from the WorldState messages, which carry the run's settings) observes the transition into
every step k = 1..K, and gives the FlowWindow of the run's K and window. The n vehicles are
the entries that are not obstacles (STATUS_OBSTACLE, e.g. the lane-drop block: the batch
engine leaves them out of flow, density and speed too). Crashes and road exits are the
world's counters (its SafetyMonitor is the engine's).

While the run goes, every ``publish_every`` steps it publishes a Metrics message over the
last ``window`` steps (fewer at the start: ``complete`` is False until the window is full
and whenever a step of it was not received; ``gap_steps`` counts those). Each is the
FlowLog's window of a run ending at that step, so ``tf_replay`` reproduces it bit for bit;
the one at step K is the run's FD point. After step K it publishes that final Metrics,
writes the FD point as one CSV row (the columns of tf_core.studies.fd_table.FD_COLUMNS, then the
run's lock-step counters) to ``result`` atomically (temporary file + os.replace), and exits
0 on the world's RunEvent FINISHED (as every other node, it does not leave while the
world's end protocol still sends to it and waits for its acknowledgements).

A missing step (a gap) is never interpolated: its transition is not observed, the
run's row gets ``complete`` False and ``gap_steps`` > 0. A node (re)started mid-run
measures from the next WorldState it receives; the steps before count as gaps. A run that
ends before step K (tf_common/run_end.py: the world stopped by a signal, failed, or gone;
this node stopped by SIGINT/SIGTERM) still gets the row of what was measured (atomically;
``complete`` False, the steps never received counted in ``gap_steps``), and the node exits
with the end's status (3 when the world was stopped, 4 when it failed, 1 when it is gone,
130/143 on its own signal). Its Metrics writer asserts liveliness: the world fails a run whose
metrics node is gone.

Parameters (read-only; invalid values: one-line error, exit 2 before spinning):
    result (str): CSV file for the run's FD point; '' = none [''].
    publish_every (int): Metrics period in steps, >= 1 [100].
    gone_after_s (float): the run is over when the world, once alive, showed no
        liveliness this long [4.0].
    executor (str): events | single [events].
"""

from __future__ import annotations

import csv
import math
import os
import sys
import time
from functools import partial

import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from tf_msgs.msg import Metrics, WorldState

from tf_common import qos, topics
from tf_common.node_params import NodeParameterError, declare
from tf_common.run_end import End, Ending, RunEnd
from tf_common.run_watch import RunWatch, declare_gone_after
from tf_common.runtime import EXECUTORS, resolve, run_main
from tf_common.status import EXIT_FAILURE, EXIT_OK, traffic
from tf_core.sim.detector import FlowLog, FlowWindow
from tf_core.studies.fd_table import FD_COLUMNS

# The row: FD_COLUMNS first (the sweep reads them), then the run's own counts.
EXTRA_COLUMNS = ('gap_steps', 'complete', 'fallback_commands', 'rejected_commands',
                 'late_commands', 'frame_resends', 'steps_per_s')
RESULT_COLUMNS = tuple(FD_COLUMNS) + EXTRA_COLUMNS
# The world's end takes effect once no WorldState came for this long (a backlog first).
DRAIN_S = 0.5


class RunMeasurement:
    """The measurement of one run from its WorldStates (pure: no ROS).

    Feed every WorldState in arrival order to :meth:`observe`; its FlowLog gives the
    windows of the periodic messages and the FlowWindow of the run.
    """

    def __init__(self, first: WorldState) -> None:
        self.traffic = traffic(first)       # the vehicles: not the obstacles
        self.n = int(np.count_nonzero(self.traffic))
        self.obstacles = len(first.vehicle_id) - self.n
        self.steps = int(first.steps)
        self.window = int(min(first.window, first.steps)) if first.steps else 0
        self.time_step = float(first.time_step)
        self.road_length = float(first.road_length)
        self.detector_x = float(first.detector_x)
        self.scenario, self.family = first.scenario, first.family
        self.safety, self.seed = str(first.safety), int(first.seed)
        if self.steps < 1 or not 1 <= self.window <= self.steps:
            raise ValueError(f'WorldState carries no run settings (steps={first.steps}, '
                             f'window={first.window}): is the world a TrafficFluid world?')
        self.log = FlowLog(time_step=self.time_step, road_length=self.road_length,
                           detector_x=self.detector_x, n=self.n)
        self.received = np.zeros(self.steps + 1, dtype=bool)   # WorldState of step k
        self.last_step = -1
        self.last_x: np.ndarray | None = None
        self.last: WorldState | None = None
        self.t_first = time.monotonic()
        self.t_last = self.t_first
        self.repeats = 0

    def observe(self, msg: WorldState) -> bool:
        """Take one WorldState in; False if it is a repeat or beyond K (ignored)."""
        k = int(msg.step)
        if k <= self.last_step or k > self.steps:
            self.repeats += 1
            return False
        x = np.frombuffer(msg.x, dtype=np.float64)[self.traffic]
        vx = np.frombuffer(msg.vx, dtype=np.float64)[self.traffic]
        if k == self.last_step + 1 and self.last_x is not None:
            self.log.observe(k, self.last_x, x, vx)
        self.received[k] = True
        self.last_step, self.last_x, self.last = k, x, msg
        self.t_last = time.monotonic()
        return True

    @property
    def finished(self) -> bool:
        return self.last_step >= self.steps

    def window_at(self, step: int) -> tuple[FlowWindow, int, int]:
        """(FlowWindow over the last min(window, step) steps ending at ``step``, steps in
        it, steps of it not observed)."""
        w = min(self.window, step)
        f, gaps = self.log.window(step, w)
        return f, w, gaps

    def gap_steps(self) -> int:
        """Steps 1..last whose transition was not observed (missing or after a gap)."""
        return sum(1 for k in range(1, self.last_step + 1) if k not in self.log.crossings)

    def metrics(self, step: int) -> Metrics:
        """The Metrics message at ``step`` (the run's FD point when step == K)."""
        f, w, gaps = self.window_at(step)
        m = Metrics()
        m.header.frame_id = 'ring'
        if self.last is not None:
            m.header.stamp = self.last.header.stamp
            m.crashes, m.road_exits = self.last.crashes, self.last.road_exits
        m.step = step
        m.density_veh_km = f.density_veh_km
        m.flow_veh_h = f.flow_veh_h if f.samples else math.nan
        m.space_mean_flow_veh_h = f.space_mean_flow_veh_h if f.samples else math.nan
        m.mean_speed_m_s = f.mean_speed_m_s
        m.window_steps = w
        m.detector_crossings = f.crossings
        m.detector_x = self.detector_x
        m.gap_steps = gaps
        m.complete = gaps == 0 and w == self.window
        return m

    def row(self) -> dict:
        """The run's FD point (RESULT_COLUMNS) from the FlowWindow of the whole run."""
        f, last = self.log.window(self.steps, self.window)[0], self.last
        elapsed = max(self.t_last - self.t_first, 1e-9)
        gaps = self.gap_steps() + max(0, self.steps - self.last_step)
        # the CAVs' filter counts over the steps 1..last integrated; unsafe pairs need the
        # true state, which no CAV sees on an imperfect radio: empty there
        share = last.filter_changed_commands / (self.n * max(self.last_step, 1))
        unsafe = last.unsafe_pairs if last.radio in ('', 'perfect') else ''
        return {'scenario': self.scenario, 'family': self.family,
                'safety': self.safety, 'engine': 'ros2', 'n': self.n,
                'seed': self.seed, 'steps': self.steps,
                'density_veh_km': f.density_veh_km, 'flow_veh_h': f.flow_veh_h,
                'space_mean_flow_veh_h': f.space_mean_flow_veh_h,
                'mean_speed_m_s': f.mean_speed_m_s, 'detector_crossings': f.crossings,
                'crashes': last.crashes, 'road_exits': last.road_exits,
                'filter_changed_share': share, 'unsafe_pairs': unsafe,
                'wall_time_s': round(elapsed, 3), 'gap_steps': gaps,
                'complete': gaps == 0, 'fallback_commands': last.fallback_commands,
                'rejected_commands': last.rejected_commands,
                'late_commands': last.late_commands, 'frame_resends': last.frame_resends,
                'steps_per_s': round(max(self.last_step, 0) / elapsed, 2)}


def write_row(path: str, row: dict) -> None:
    """Write one CSV row (with header) atomically: a temporary file renamed into place."""
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    tmp = os.path.join(directory, f'.{os.path.basename(path)}.tmp{os.getpid()}')
    with open(tmp, 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=RESULT_COLUMNS, extrasaction='ignore')
        w.writeheader()
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    os.replace(tmp, path)


class MetricsNode(Node):
    """Subscribes to WorldState; publishes Metrics; writes the run's FD point."""

    def __init__(self, done: Future | None = None, **node_kwargs) -> None:
        super().__init__('metrics', **node_kwargs)
        self.done = done if done is not None else Future()
        p = partial(declare, self)
        self.result = p('result', '', 'a writable CSV file path, or empty for none')
        self.publish_every = p('publish_every', 100, 'an integer >= 1',
                               check=lambda v: v >= 1)
        self.executor_kind = p('executor', 'events', 'one of ' + ', '.join(EXECUTORS),
                               check=lambda v: v in EXECUTORS)
        if self.result:
            d = os.path.dirname(os.path.abspath(self.result))
            if not os.path.isdir(d) or not os.access(d, os.W_OK):
                raise NodeParameterError(f'result={self.result!r} is invalid: accepted '
                                         'range is a file in an existing, writable directory')
        self.run: RunMeasurement | None = None
        self.final_row: dict | None = None
        self.pub = self.create_publisher(Metrics, topics.METRICS, qos.METRICS_WRITER)
        self.sub = self.create_subscription(WorldState, topics.WORLD_STATE, self._on_state,
                                            qos.WORLD_STATE_READER)
        self.watch = RunWatch(self, self.done,
                              RunEnd(declare_gone_after(self), drain_s=DRAIN_S),
                              on_end=self._on_end)

    def _on_state(self, msg: WorldState) -> None:
        if self.done.done() or self.final_row is not None:
            return
        try:
            self._take(msg)
        except Exception as err:  # noqa: BLE001 - callbacks must never raise (runtime.py)
            self.get_logger().error(f'{type(err).__name__}: {err}')
            resolve(self.done, EXIT_FAILURE)

    def _take(self, msg: WorldState) -> None:
        if self.run is None:
            self.run = RunMeasurement(msg)
            r = self.run
            self.get_logger().info(
                f'measuring {r.scenario} n={r.n} seed={r.seed}: K={r.steps}, window '
                f'{r.window}, detector at {r.detector_x:g} m'
                + (f', {r.obstacles} obstacle(s) left out' if r.obstacles else '')
                + (f' (first step received: {msg.step})' if msg.step else ''))
        r = self.run
        if not r.observe(msg):
            return
        k = r.last_step
        self.watch.heard(k)
        if k % self.publish_every == 0 and k > 0 and k < r.steps:
            self.pub.publish(r.metrics(k))
        if r.finished:
            self._finish()

    def _finish(self) -> None:
        r = self.run
        self.pub.publish(r.metrics(r.steps))
        self.final_row = row = r.row()
        if self.result:
            write_row(self.result, row)
        self.get_logger().info(
            f'FD point: flow {row["flow_veh_h"]:.1f} veh/h, density '
            f'{row["density_veh_km"]:.1f} veh/km, speed {row["mean_speed_m_s"]:.2f} m/s, '
            f'crossings {row["detector_crossings"]}, crashes {row["crashes"]}, road exits '
            f'{row["road_exits"]}, gaps {row["gap_steps"]}'
            + (f'; written to {self.result}' if self.result else ''))
        self.pub.wait_for_all_acked(Duration(seconds=2))
        # it leaves on the world's end of the run (the watch), as every other node does,
        # not while the world's end protocol still sends to it and waits for its answers

    def write_partial(self) -> dict | None:
        """Ended before step K: write the row of what was measured (complete False)."""
        r = self.run
        if not self.result or r is None or r.last is None or self.final_row is not None:
            return None
        row = r.row()
        write_row(self.result, row)
        return row

    def _on_end(self, end: End) -> int | None:
        """The run's end: 0 when the world finished it and the row is complete (written at
        step K). Else, if this node never saw step K, its partial row, and the status (a
        run the world finished but whose last steps never came here is a failure)."""
        if self.final_row is not None:
            return EXIT_OK if end.ending is Ending.FINISHED else None
        log = self.get_logger()
        try:
            row = self.write_partial()
        except Exception as err:  # noqa: BLE001 - report, still shut down cleanly
            log.error(f'could not write the partial result: {err}')
            return EXIT_FAILURE
        r = self.run
        if r is None or r.last is None:
            log.warning('no WorldState received: no FD point')
        else:
            where = f'written to {self.result}' if row is not None else 'not written (no result)'
            log.warning(f'partial FD point up to step {r.last_step} of {r.steps} (complete='
                        f'False, gap_steps={r.row()["gap_steps"]}) {where}')
        return EXIT_FAILURE if end.ending is Ending.FINISHED else None


def main(args: list[str] | None = None) -> int:
    return run_main('metrics', lambda done: MetricsNode(done=done),
                    lambda node, signum: node.watch.signal(signum), args)


if __name__ == '__main__':
    sys.exit(main())
