"""``markers_node``: /trafficfluid/world/state -> /trafficfluid/markers (MarkerArray).

Keeps the latest WorldState and publishes its markers (see :mod:`tf_metrics.markers`) at
most ``rate_hz`` times per second, only when a new step arrived. Frame: ``ring``. On an
open road (the WorldState's scenario a road preset) it draws the road from the preset
(edges, on-ramps, detectors; straight layout) and the point queues from the world's
/trafficfluid/world/entry_exit. It ends
with the run (tf_common/run_end.py): 0 when the world finished it, 3 when the world was
stopped, 1 when it failed or the world is gone, 130/143 on its own SIGINT/SIGTERM.

Parameters (read-only; invalid values: one-line error, exit 2 before spinning):
    rate_hz (float): most MarkerArrays per second [10.0].
    layout (str): straight or circle [straight].
    frame_id (str): [ring].
    height (float): vehicle cube height, m [1.5].
    labels (bool): also a speed-% text per vehicle [false].
    style (str): cubes (one CUBE per vehicle) or cube_lists (one CUBE_LIST per vehicle
        size class, ~10x cheaper for hundreds of vehicles; straight layout only) [cubes].
    detector_x (float): detector position, m; < 0: the scenario preset's, else L/2 [-1.0].
    gone_after_s (float): the run is over when the world, once alive, showed no
        liveliness this long [4.0].
    executor (str): events | single [events].
"""

from __future__ import annotations

import sys
from functools import partial
from typing import Any

from rclpy.node import Node
from rclpy.task import Future
from tf_msgs.msg import EntryExit, WorldState
from visualization_msgs.msg import MarkerArray

from tf_common import qos, topics
from tf_common.node_params import declare
from tf_common.run_end import RunEnd
from tf_common.run_watch import RunWatch, declare_gone_after
from tf_common.runtime import EXECUTORS, run_main

from . import markers

STYLES = ('cubes', 'cube_lists')


def preset_detector_x(scenario: str, road_length: float) -> float:
    """The detector of a preset scenario (L/2 when the name is not a preset)."""
    try:
        from tf_core.params import load_scenario
        det = load_scenario(scenario).measurement.detector_x
    except Exception:  # not a preset
        det = None
    return 0.5 * road_length if det is None else det % road_length


class MarkersNode(Node):
    def __init__(self, done: Future | None = None, **kwargs: Any) -> None:
        super().__init__('markers', **kwargs)
        self.done = done if done is not None else Future()
        p = partial(declare, self)
        rate = p('rate_hz', 10.0, '> 0', check=lambda v: v > 0, kind=float)
        self.layout = p('layout', 'straight', 'one of ' + ', '.join(markers.LAYOUTS),
                        check=lambda v: v in markers.LAYOUTS)
        self.frame_id = p('frame_id', markers.FRAME_ID, 'a frame name')
        self.height = p('height', 1.5, '> 0 m', check=lambda v: v > 0, kind=float)
        self.labels = p('labels', False, 'true or false')
        self.style = p('style', 'cubes', 'cubes, and cube_lists with layout straight',
                       check=lambda v: v in STYLES and (v == 'cubes'
                                                        or self.layout == 'straight'))
        self.detector_x = p('detector_x', -1.0, 'a number (< 0: the preset\'s)', kind=float)
        self.executor_kind = p('executor', 'events', 'one of ' + ', '.join(EXECUTORS),
                               check=lambda v: v in EXECUTORS)
        self.latest: WorldState | None = None
        self.sent_step = -1
        self.published = 0
        self._det_cache: dict[tuple[str, float], float] = {}
        self.sub = self.create_subscription(WorldState, topics.WORLD_STATE, self._on_state,
                                            qos.MARKERS_STATE_READER)
        self.queued: list[int] | None = None         # an open road's queues, newest
        self._roads: dict[tuple[str, str, float], Any] = {}
        self.sub_queues = self.create_subscription(EntryExit, topics.ENTRY_EXIT,
                                                   self._on_entry_exit, qos.ENTRY_EXIT)
        self.pub = self.create_publisher(MarkerArray, topics.MARKERS, qos.MARKERS_WRITER)
        self.timer = self.create_timer(1.0 / rate, self._tick)
        self.watch = RunWatch(self, self.done, RunEnd(declare_gone_after(self)))

    def _on_state(self, msg: WorldState) -> None:
        self.latest = msg
        self.watch.heard(int(msg.step))   # the end's line says after which step

    def _on_entry_exit(self, msg: EntryExit) -> None:
        self.queued = list(msg.queued)

    def _open_road(self, msg: WorldState) -> Any:
        """The open-road preset of the WorldState, or None (a ring)."""
        key = (msg.scenario, msg.family, msg.road_length)
        if key not in self._roads:
            from tf_core.params import load_scenario, road_names
            road = (load_scenario(msg.scenario, msg.family or None)
                    if msg.scenario in road_names() else None)
            if road is not None and road.road.length != msg.road_length:
                road = road.replace(road={'length': float(msg.road_length)})  # road_length
            self._roads[key] = road
        return self._roads[key]

    def _detector(self, msg: WorldState) -> float:
        if self.detector_x >= 0:
            return self.detector_x % msg.road_length
        key = (msg.scenario, msg.road_length)
        if key not in self._det_cache:
            self._det_cache[key] = preset_detector_x(msg.scenario, msg.road_length)
        return self._det_cache[key]

    def _tick(self) -> None:
        msg = self.latest
        if msg is None or int(msg.step) == self.sent_step:
            return
        road = self._open_road(msg)
        dicts = markers.world_markers(
            msg, detector_x=self._detector(msg), layout='straight' if road else self.layout,
            height=self.height, labels=self.labels, style=self.style,
            road=None if road is None else markers.open_road_markers(road, self.queued))
        self.pub.publish(markers.to_marker_array(dicts, stamp=msg.header.stamp,
                                                 frame_id=self.frame_id))
        self.sent_step = int(msg.step)
        self.published += 1


def main(args: list[str] | None = None) -> int:
    return run_main('markers_node', lambda done: MarkersNode(done=done),
                    lambda node, signum: node.watch.signal(signum), args)


if __name__ == '__main__':
    sys.exit(main())
