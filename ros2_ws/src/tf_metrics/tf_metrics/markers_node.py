"""``markers_node``: /trafficfluid/world/state -> /trafficfluid/markers (MarkerArray).

Keeps the latest WorldState and publishes its markers (see :mod:`tf_metrics.markers`) at
most ``rate_hz`` times per second, only when a new step arrived. Frame: ``ring``.

Parameters (``--ros-args -p name:=value``):
    rate_hz (double): most MarkerArrays per second (default 10).
    layout (string): straight (default) or circle.
    frame_id (string): default ring.
    height (double): vehicle cube height, m (default 1.5).
    labels (bool): also a speed-% text per vehicle (default false).
    style (string): cubes (default: one CUBE per vehicle) or cube_lists (one CUBE_LIST per
        vehicle size class, ~10x cheaper for hundreds of vehicles; straight layout only).
    detector_x (double): detector position, m; < 0 (default): the scenario preset's, else
        L/2.
"""

from __future__ import annotations

import sys
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from tf_msgs.msg import WorldState
from visualization_msgs.msg import MarkerArray

from . import markers

WORLD_STATE = '/trafficfluid/world/state'
MARKERS = '/trafficfluid/markers'


def preset_detector_x(scenario: str, road_length: float) -> float:
    """The detector of a preset scenario (L/2 when the name is not a preset)."""
    try:
        from tf_core.params import load_scenario
        det = load_scenario(scenario).measurement.detector_x
    except Exception:  # not a preset
        det = None
    return 0.5 * road_length if det is None else det % road_length


class MarkersNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__('markers', **kwargs)
        p = self.declare_parameter
        rate = float(p('rate_hz', 10.0).value)
        self.layout = str(p('layout', 'straight').value)
        self.frame_id = str(p('frame_id', markers.FRAME_ID).value)
        self.height = float(p('height', 1.5).value)
        self.labels = bool(p('labels', False).value)
        self.style = str(p('style', 'cubes').value)
        self.detector_x = float(p('detector_x', -1.0).value)
        if self.layout not in markers.LAYOUTS:
            raise ValueError(f'layout={self.layout!r} is invalid: accepted are '
                             + ', '.join(markers.LAYOUTS))
        if self.style not in ('cubes', 'cube_lists') or (
                self.style == 'cube_lists' and self.layout != 'straight'):
            raise ValueError(f'style={self.style!r} is invalid: accepted are cubes, and '
                             'cube_lists with layout straight')
        if not rate > 0:
            raise ValueError(f'rate_hz={rate} is invalid: accepted range is > 0')
        self.latest: WorldState | None = None
        self.sent_step = -1
        self.published = 0
        self._det_cache: dict[tuple[str, float], float] = {}
        # Only the latest state matters: best effort (matches any publisher), depth 1.
        self.sub = self.create_subscription(
            WorldState, WORLD_STATE, self._on_state,
            QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.BEST_EFFORT))
        self.pub = self.create_publisher(
            MarkerArray, MARKERS,
            QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE))
        self.timer = self.create_timer(1.0 / rate, self._tick)

    def _on_state(self, msg: WorldState) -> None:
        self.latest = msg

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
        dicts = markers.world_markers(msg, detector_x=self._detector(msg),
                                      layout=self.layout, height=self.height,
                                      labels=self.labels, style=self.style)
        self.pub.publish(markers.to_marker_array(dicts, stamp=msg.header.stamp,
                                                 frame_id=self.frame_id))
        self.sent_step = int(msg.step)
        self.published += 1


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = MarkersNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
