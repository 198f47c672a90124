"""WorldState -> RViz2/Foxglove markers (pure function; ROS types only in to_marker_array).

Fixed frame ``ring`` (FRAME_ID): metres, z up. Two layouts:

* ``straight`` (default): the ring cut open at x = 0 and laid along the frame's x axis:
  a marker's (x, y) is the vehicle's model position (x along the road in [0, L), y = 0 the
  right road edge, y = W the left one). Vehicles are axis-aligned, as in the model's
  overlap test.
* ``circle``: the ring as a circle of circumference L centred at the origin, driven
  counter-clockwise (angle 2 pi x / L); the right road edge (y = 0) is the outer circle.
  Vehicles are turned tangent to the ring.

Markers: namespace ``vehicles`` (one CUBE per live vehicle, id = vehicle_id, scale =
length x width x height, coloured by 100 vx / v_d like the pictures; removed vehicles get a
DELETE; an obstacle of the scenario, e.g. the lane-drop block, is a CUBE of its size in
OBSTACLE_RGB), ``road`` (LINE_STRIP right edge id 0, left edge id 1), ``detector`` (LINE_STRIP
across the road at the detector, id 0), and optionally ``labels`` (TEXT_VIEW_FACING with the
speed %, id = vehicle_id). Mixed traffic (the state's ``kind``, docs/mixed_traffic.md):
namespace ``kinds``, a roof on each human driver (HUMAN_RGB, white) and emergency vehicle
(EMERGENCY_RGB, blue), one CUBE_LIST per kind (id = the kind, 0 or 2), in either style.

An open road (docs/roads.md; straight layout, x along the road in [0, L]):
:func:`open_road_markers` draws its edges as its width profile has them (``road``: the
right edge dips by each on-ramp's merge zone, the left one follows a widening or a lane
drop), its on-ramps (``ramps``: the ramp's lane joining at its merge zone, drawn over
RAMP_DRAWN_M, ids 2k and 2k + 1), its
detectors (``detector``, one line each, id = index) and the boundaries' point queues
(``queues``: a TEXT at each entry, "upstream: 3 queued", and a bar upstream of it, one
metre per queued vehicle).

Cost: a MarkerArray of 450 CUBEs takes ~130 ms to build and serialise in rclpy (nested
messages are slow), so markers_node throttles. ``cube_lists`` is the cheap alternative for
the straight layout: one CUBE_LIST per vehicle size class (namespace ``vehicle_classes``,
points and per-point colours; ~10x cheaper), vehicles still to scale.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tf_common.status import STATUS_REMOVED, traffic
from tf_core.model.kernel import EMERGENCY, HUMAN
from tf_core.pictures.colors import DETECTOR_RGB, EMERGENCY_RGB, HUMAN_RGB, OBSTACLE_RGB, \
    ROAD_EDGE_RGB, speed_pct, speed_rgb

FRAME_ID = 'ring'
LAYOUTS = ('straight', 'circle')
RAMP_DRAWN_M = 150.0     # how much of an on-ramp's lane the markers draw, m
ROOF_M = (1.2, 1.0, 0.3)  # the roof that marks a vehicle's kind: length, width, height, m
KIND_RGB = {HUMAN: HUMAN_RGB, EMERGENCY: EMERGENCY_RGB}

# visualization_msgs/Marker constants (numbers as in Marker.msg).
TYPES = {'CUBE': 1, 'LINE_STRIP': 4, 'CUBE_LIST': 6, 'TEXT_VIEW_FACING': 9}
ACTIONS = {'ADD': 0, 'DELETE': 2, 'DELETEALL': 3}


def speed_colours(state: Any) -> tuple[np.ndarray, np.ndarray]:
    """((m,) speed in % of the desired speed, (m, 3) RGB): the pictures' colours of the
    vehicles; the obstacles (no desired speed) 0 % and OBSTACLE_RGB."""
    vehicles = traffic(state)
    vd = np.where(vehicles, np.asarray(state.desired_speed, dtype=float), 1.0)
    pct = np.where(vehicles, speed_pct(state.vx, vd), 0.0)
    rgb = speed_rgb(pct)
    rgb[~vehicles] = OBSTACLE_RGB
    return pct, rgb


def _yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """(n, 4) quaternions (x, y, z, w) of rotations by yaw about z."""
    yaw = np.asarray(yaw, dtype=float)
    z = np.zeros_like(yaw)
    return np.stack([z, z, np.sin(0.5 * yaw), np.cos(0.5 * yaw)], axis=-1)


def place(x: np.ndarray, y: np.ndarray, road_length: float, road_width: float,
          layout: str = 'straight') -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frame coordinates (px, py) and yaw of model positions (x along the ring, y lateral)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if layout == 'straight':
        return np.mod(x, road_length), y.copy(), np.zeros_like(x)
    if layout == 'circle':
        radius = road_length / (2.0 * math.pi)
        theta = 2.0 * math.pi * np.mod(x, road_length) / road_length
        r = radius + 0.5 * road_width - y
        return r * np.cos(theta), r * np.sin(theta), theta + 0.5 * math.pi
    raise ValueError(f'layout={layout!r} is invalid: accepted are ' + ', '.join(LAYOUTS))


def _line(ns: str, mid: int, pts: np.ndarray, rgb: tuple, width: float) -> dict[str, Any]:
    return {'ns': ns, 'id': mid, 'type': 'LINE_STRIP', 'action': 'ADD',
            'position': (0.0, 0.0, 0.0), 'orientation': (0.0, 0.0, 0.0, 1.0),
            'scale': (width, 0.0, 0.0), 'color': (*rgb, 1.0),
            'points': [tuple(map(float, p)) for p in pts], 'text': ''}


def road_markers(road_length: float, road_width: float, detector_x: float | None = None,
                 layout: str = 'straight', line_width: float = 0.3) -> list[dict[str, Any]]:
    """The two road edges (ns 'road', ids 0 right, 1 left) and the detector line."""
    out = []
    m = 721 if layout == 'circle' else 2
    xs = np.linspace(0.0, road_length, m)
    for mid, y_edge in ((0, 0.0), (1, road_width)):
        px, py, _ = place(xs, np.full(m, y_edge), road_length, road_width, layout)
        if layout == 'straight':
            px[-1] = road_length
        out.append(_line('road', mid, np.stack([px, py, np.zeros(m)], axis=-1),
                         ROAD_EDGE_RGB, line_width))
    if detector_x is not None:
        px, py, _ = place(np.full(2, detector_x), np.array([0.0, road_width]),
                          road_length, road_width, layout)
        out.append(_line('detector', 0, np.stack([px, py, np.full(2, 0.05)], axis=-1),
                         DETECTOR_RGB, line_width))
    return out


def open_road_markers(scenario: Any, queued: list[int] | None = None,
                      line_width: float = 0.3) -> list[dict[str, Any]]:
    """The markers of an open road ``scenario`` (tf_core.params.Scenario; see the module
    doc); ``queued``: each boundary's queue (upstream, then the on-ramps), None: none."""
    from tf_core.road.profile import Profile
    from tf_core.sim.road_measure import detector_positions
    road = scenario.road
    prof = Profile.of(road)
    xs = np.concatenate([[0.0], prof.x, [road.length]])
    out = []
    for mid, edge, end in ((0, prof.right, 0.0), (1, prof.left, road.width)):
        ys = np.concatenate([[edge[0] if edge.size else end], edge,
                             [edge[-1] if edge.size else end]])
        out.append(_line('road', mid, np.stack([xs, ys, np.zeros(xs.size)], axis=-1),
                         ROAD_EDGE_RGB, line_width))
    entries = [('upstream', 0.0, 0.5 * road.width)]
    for k, ramp in enumerate(road.on_ramps):
        for side, y in ((0, -ramp.width), (1, 0.0)):    # the ramp's lane, drawn joining
            pts = np.array([[ramp.x0 - RAMP_DRAWN_M, y - RAMP_DRAWN_M / 10, 0.0],
                            [ramp.x0, y, 0.0]])
            out.append(_line('ramps', 2 * k + side, pts, ROAD_EDGE_RGB, line_width))
        entries.append((f'ramp{k + 1}', ramp.x0, -0.5 * ramp.width))
    for k, x in enumerate(detector_positions(scenario)):
        right, left = prof.edges_at(np.array([x]))
        out.append(_line('detector', k, np.array([[x, right[0], 0.05], [x, left[0], 0.05]]),
                         DETECTOR_RGB, line_width))
    for k, ((name, x, y), q) in enumerate(zip(entries, queued or [])):
        out.append({'ns': 'queues', 'id': 2 * k, 'type': 'TEXT_VIEW_FACING', 'action': 'ADD',
                    'position': (float(x), float(y), 3.0),
                    'orientation': (0.0, 0.0, 0.0, 1.0), 'scale': (0.0, 0.0, 2.0),
                    'color': (1.0, 1.0, 1.0, 1.0), 'points': [],
                    'text': f'{name}: {int(q)} queued'})
        out.append(_line('queues', 2 * k + 1, np.array([[x, y, 0.1], [x - max(q, 0.01), y,
                                                                     0.1]]),
                         OBSTACLE_RGB, 1.0))
    return out


def vehicle_markers(state: Any, layout: str = 'straight', height: float = 1.5,
                    labels: bool = False, alpha: float = 1.0) -> list[dict[str, Any]]:
    """One CUBE per live vehicle (DELETE for removed ones), plus optional speed labels.

    ``state``: anything with arrays vehicle_id, x, y, vx, length, width, desired_speed
    (optionally status) and floats road_length, road_width (a WorldState message, a
    bag_io.WorldFrame, ...).
    """
    L, W = float(state.road_length), float(state.road_width)
    ids = np.asarray(state.vehicle_id, dtype=np.int64)
    status = np.asarray(getattr(state, 'status', np.zeros(ids.size)), dtype=np.int64)
    if status.size != ids.size:
        status = np.zeros(ids.size, dtype=np.int64)
    pct, rgb = speed_colours(state)
    px, py, yaw = place(state.x, state.y, L, W, layout)
    quat = _yaw_quat(yaw)
    length = np.asarray(state.length, dtype=float)
    width = np.asarray(state.width, dtype=float)
    out: list[dict[str, Any]] = []
    for i in range(ids.size):
        vid = int(ids[i])
        if status[i] == STATUS_REMOVED:
            out.append({'ns': 'vehicles', 'id': vid, 'type': 'CUBE', 'action': 'DELETE'})
            if labels:
                out.append({'ns': 'labels', 'id': vid, 'type': 'TEXT_VIEW_FACING',
                            'action': 'DELETE'})
            continue
        out.append({'ns': 'vehicles', 'id': vid, 'type': 'CUBE', 'action': 'ADD',
                    'position': (float(px[i]), float(py[i]), 0.5 * height),
                    'orientation': tuple(float(q) for q in quat[i]),
                    'scale': (float(length[i]), float(width[i]), float(height)),
                    'color': (*(float(c) for c in rgb[i]), float(alpha)), 'points': [],
                    'text': ''})
        if labels:
            out.append({'ns': 'labels', 'id': vid, 'type': 'TEXT_VIEW_FACING',
                        'action': 'ADD',
                        'position': (float(px[i]), float(py[i]), height + 0.8),
                        'orientation': (0.0, 0.0, 0.0, 1.0), 'scale': (0.0, 0.0, 1.0),
                        'color': (1.0, 1.0, 1.0, 1.0), 'points': [],
                        'text': f'{pct[i]:.0f}%'})
    return out


def cube_lists(state: Any, height: float = 1.5, max_classes: int = 64) -> list[dict[str, Any]]:
    """Live vehicles as one CUBE_LIST per (length, width) class, straight layout only.

    Ids are 0, 1, ... in the order of the sorted classes; each has ``points`` (centres)
    and ``colors`` (speed colours). Raises ValueError past ``max_classes`` classes.
    """
    status = np.asarray(getattr(state, 'status', np.zeros(len(state.x))), dtype=np.int64)
    if status.size != len(state.x):
        status = np.zeros(len(state.x), dtype=np.int64)
    live = status != STATUS_REMOVED
    length = np.asarray(state.length, dtype=float)
    width = np.asarray(state.width, dtype=float)
    rgb = speed_colours(state)[1]
    px, py, _ = place(state.x, state.y, float(state.road_length), float(state.road_width))
    classes = sorted(set(zip(length[live].tolist(), width[live].tolist())))
    if len(classes) > max_classes:
        raise ValueError(f'{len(classes)} vehicle size classes: more than max_classes='
                         f'{max_classes}; use CUBE markers')
    out = []
    for cid, (ln, wd) in enumerate(classes):
        idx = np.flatnonzero(live & (length == ln) & (width == wd))
        out.append({'ns': 'vehicle_classes', 'id': cid, 'type': 'CUBE_LIST', 'action': 'ADD',
                    'position': (0.0, 0.0, 0.5 * height),
                    'orientation': (0.0, 0.0, 0.0, 1.0), 'scale': (ln, wd, float(height)),
                    'color': (1.0, 1.0, 1.0, 1.0),
                    'points': [(float(px[i]), float(py[i]), 0.0) for i in idx],
                    'colors': [(*(float(c) for c in rgb[i]), 1.0) for i in idx], 'text': ''})
    return out


def kind_markers(state: Any, layout: str = 'straight', height: float = 1.5
                 ) -> list[dict[str, Any]]:
    """A roof on each human driver and emergency vehicle of ``state`` (its ``kind`` array;
    none where it has no such array or it is empty: every vehicle a CAV car)."""
    kind = np.frombuffer(bytes(getattr(state, 'kind', b'')), dtype=np.uint8)
    if kind.size != len(state.x):
        return []
    px, py, _ = place(state.x, state.y, float(state.road_length), float(state.road_width),
                      layout)
    out = []
    for code, rgb in KIND_RGB.items():
        idx = np.flatnonzero(kind == code)
        if idx.size:
            out.append({'ns': 'kinds', 'id': int(code), 'type': 'CUBE_LIST', 'action': 'ADD',
                        'position': (0.0, 0.0, height + 0.5 * ROOF_M[2]),
                        'orientation': (0.0, 0.0, 0.0, 1.0), 'scale': ROOF_M,
                        'color': (*rgb, 1.0),
                        'points': [(float(px[i]), float(py[i]), 0.0) for i in idx],
                        'colors': [], 'text': ''})
    return out


def world_markers(state: Any, detector_x: float | None = None, layout: str = 'straight',
                  height: float = 1.5, labels: bool = False,
                  style: str = 'cubes', road: list[dict[str, Any]] | None = None
                  ) -> list[dict[str, Any]]:
    """Road, detector and vehicle markers of one state (see the module doc).

    ``style``: 'cubes' (one CUBE per vehicle) or 'cube_lists' (straight layout only).
    ``road``: the road's markers (an open road's, :func:`open_road_markers`); None: the
    ring's, with the detector at ``detector_x``.
    """
    if road is None:
        road = road_markers(float(state.road_length), float(state.road_width), detector_x,
                            layout)
    if style == 'cube_lists':
        if layout != 'straight':
            raise ValueError("style='cube_lists' is invalid with layout "
                             f"{layout!r}: accepted is layout 'straight'")
        return road + cube_lists(state, height=height) + kind_markers(state, layout, height)
    if style != 'cubes':
        raise ValueError(f'style={style!r} is invalid: accepted are cubes, cube_lists')
    return (road + vehicle_markers(state, layout=layout, height=height, labels=labels)
            + kind_markers(state, layout, height))


def to_marker_array(markers: list[dict[str, Any]], stamp: Any = None,
                    frame_id: str = FRAME_ID) -> Any:
    """A visualization_msgs/MarkerArray (rclpy message) of marker dicts."""
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray
    arr = MarkerArray()
    for d in markers:
        m = Marker()
        m.header.frame_id = frame_id
        if stamp is not None:
            m.header.stamp = stamp
        m.ns, m.id = d['ns'], int(d['id'])
        m.type, m.action = TYPES[d['type']], ACTIONS[d['action']]
        if d['action'] == 'ADD':
            p, q, s, c = d['position'], d['orientation'], d['scale'], d['color']
            m.pose.position.x, m.pose.position.y, m.pose.position.z = p
            (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
             m.pose.orientation.w) = q
            m.scale.x, m.scale.y, m.scale.z = s
            m.color = ColorRGBA(r=c[0], g=c[1], b=c[2], a=c[3])
            if d.get('points'):
                m.points = [Point(x=a, y=b, z=z) for a, b, z in d['points']]
            if d.get('colors'):
                m.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in d['colors']]
            m.text = d.get('text', '')
        arr.markers.append(m)
    return arr
