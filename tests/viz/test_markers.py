"""Markers: one CUBE per live vehicle to scale, road edges, detector; the node throttles."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from tf_core.pictures import colors
from tf_common.status import STATUS_REMOVED
from tf_metrics import bag_io, markers


@pytest.fixture(scope='module')
def frame(tmp_path_factory):
    """A recorded WorldFrame of 50 vehicles at step 40, two of them marked removed."""
    path = tmp_path_factory.mktemp('mk') / 'b'
    bag_io.write_batch_bag(path, 'moderate_nudging', 50, 3, clock=False,
                           overrides={'measurement': {'steps': 40, 'window': 10}})
    with bag_io.BagReader(path) as r:
        fr = [f for f in r.world_frames()][-1]
    fr.status = fr.status.copy()
    fr.status[[4, 17]] = STATUS_REMOVED
    return fr


def _by(ms, ns, action='ADD'):
    return [m for m in ms if m['ns'] == ns and m['action'] == action]


def test_cubes_to_scale_coloured_like_the_pictures(frame):
    ms = markers.world_markers(frame, detector_x=500.0)
    cubes = _by(ms, 'vehicles')
    assert len(cubes) == frame.n - 2 and all(m['type'] == 'CUBE' for m in cubes)
    assert sorted(m['id'] for m in _by(ms, 'vehicles', 'DELETE')) == [4, 17]
    pct = colors.speed_pct(frame.vx, frame.desired_speed)
    for m in cubes:
        i = m['id']
        assert m['position'][:2] == (float(frame.x[i]), float(frame.y[i]))
        assert m['scale'][:2] == (float(frame.length[i]), float(frame.width[i]))
        assert np.allclose(m['color'][:3], colors.speed_rgb(pct[i]))
        assert m['orientation'] == (0.0, 0.0, 0.0, 1.0)
    road = _by(ms, 'road')
    assert [m['type'] for m in road] == ['LINE_STRIP'] * 2
    assert road[0]['points'] == [(0.0, 0.0, 0.0), (1000.0, 0.0, 0.0)]
    assert road[1]['points'][1] == (1000.0, frame.road_width, 0.0)
    (det,) = _by(ms, 'detector')
    assert [p[:2] for p in det['points']] == [(500.0, 0.0), (500.0, frame.road_width)]


def test_circle_layout_and_labels(frame):
    ms = markers.world_markers(frame, layout='circle', labels=True)
    radius = frame.road_length / (2 * math.pi)
    for m in _by(ms, 'vehicles'):
        i = m['id']
        r = math.hypot(*m['position'][:2])
        assert r == pytest.approx(radius + 0.5 * frame.road_width - frame.y[i])
        theta = 2 * math.pi * frame.x[i] / frame.road_length
        yaw = 2 * math.atan2(m['orientation'][2], m['orientation'][3])
        assert math.cos(yaw - theta - math.pi / 2) == pytest.approx(1.0)
    assert len(_by(ms, 'labels')) == frame.n - 2
    assert len(_by(ms, 'road')[0]['points']) == 721
    with pytest.raises(ValueError, match='accepted are straight, circle'):
        markers.world_markers(frame, layout='spiral')


def test_cube_lists_hold_every_live_vehicle_to_scale(frame):
    ms = markers.world_markers(frame, style='cube_lists')
    lists = _by(ms, 'vehicle_classes')
    assert all(m['type'] == 'CUBE_LIST' for m in lists)
    live = frame.status != STATUS_REMOVED
    assert sum(len(m['points']) for m in lists) == int(live.sum())
    classes = set(zip(frame.length[live].tolist(), frame.width[live].tolist()))
    assert {m['scale'][:2] for m in lists} == classes
    for m in lists:
        assert len(m['colors']) == len(m['points'])
        for (px, py, _), col in zip(m['points'], m['colors']):
            i = int(np.flatnonzero((frame.x == px) & (frame.y == py))[0])
            assert (frame.length[i], frame.width[i]) == m['scale'][:2]
            pct = colors.speed_pct(frame.vx[i], frame.desired_speed[i])
            assert np.allclose(col[:3], colors.speed_rgb(pct))
    with pytest.raises(ValueError, match="accepted is layout 'straight'"):
        markers.world_markers(frame, layout='circle', style='cube_lists')


def test_the_lane_drop_block_is_a_grey_cube_of_its_size(tmp_path):
    """An obstacle (STATUS_OBSTACLE, no desired speed) is drawn to scale in OBSTACLE_RGB,
    as a CUBE and in the cube lists; every colour is finite."""
    from tf_core.params import lane_drop, load_scenario
    block = lane_drop(load_scenario('nominal_nudging').road)
    bag_io.write_batch_bag(tmp_path / 'b', 'nominal_nudging', 30, 1, clock=False,
                           overrides={'obstacles': [block],
                                      'measurement': {'steps': 5, 'window': 5}})
    with bag_io.BagReader(tmp_path / 'b') as r:
        fr = list(r.world_frames())[-1]
    for style in ('cubes', 'cube_lists'):
        ms = markers.world_markers(fr, style=style)
        grey = [m for m in ms if m['ns'] in ('vehicles', 'vehicle_classes')
                and m['action'] == 'ADD' and m['scale'][:2] == (block.length, block.width)]
        assert len(grey) == 1, style
        if style == 'cubes':
            assert grey[0]['id'] == 30 and grey[0]['color'][:3] == markers.OBSTACLE_RGB
            assert grey[0]['position'][:2] == (block.x, block.y)
        else:
            assert grey[0]['points'] == [(block.x, block.y, 0.0)]
            assert grey[0]['colors'] == [(*markers.OBSTACLE_RGB, 1.0)]
        cols = [c for m in ms for c in [m.get('color', ())] + list(m.get('colors', []))]
        assert np.isfinite(np.array([x for c in cols for x in c])).all(), style


@pytest.mark.nodes
def test_marker_array_message(frame):
    from visualization_msgs.msg import Marker
    arr = markers.to_marker_array(markers.world_markers(frame, detector_x=500.0))
    cubes = [m for m in arr.markers if m.type == Marker.CUBE and m.action == Marker.ADD]
    assert len(cubes) == frame.n - 2
    assert {m.header.frame_id for m in arr.markers} == {'ring'}
    assert sum(m.action == Marker.DELETE for m in arr.markers) == 2
    strips = [m for m in arr.markers if m.type == Marker.LINE_STRIP]
    assert len(strips) == 3 and all(len(m.points) == 2 for m in strips)
    arr = markers.to_marker_array(markers.world_markers(frame, style='cube_lists'))
    lists = [m for m in arr.markers if m.type == Marker.CUBE_LIST]
    assert sum(len(m.points) for m in lists) == frame.n - 2
    assert all(len(m.colors) == len(m.points) for m in lists)


@pytest.mark.nodes
def test_markers_node_publishes_throttled(frame, monkeypatch):
    """In process: 40 WorldStates in 1 s at rate_hz 5 give about 5 MarkerArrays, the last
    one with every live vehicle."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from tf_msgs.msg import WorldState
    from visualization_msgs.msg import Marker, MarkerArray

    from tf_metrics.markers_node import MarkersNode
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=81)          # this area's range: 60-99
    try:
        node = MarkersNode(context=ctx, parameter_overrides=[
            Parameter('rate_hz', value=5.0)])
        peer = rclpy.create_node('peer', context=ctx)
        got: list = []
        peer.create_subscription(MarkerArray, '/trafficfluid/markers', got.append,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        pub = peer.create_publisher(WorldState, '/trafficfluid/world/state', 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(peer)
        th = threading.Thread(target=ex.spin, daemon=True)
        th.start()
        end = time.monotonic() + 10
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.3)
        msg = WorldState()
        msg.road_length, msg.road_width = frame.road_length, frame.road_width
        msg.scenario = frame.scenario
        msg.vehicle_id = frame.vehicle_id.astype(np.uint32).tolist()
        for name in ('x', 'y', 'vx', 'vy', 'length', 'width', 'desired_speed'):
            setattr(msg, name, getattr(frame, name).tolist())
        msg.status = frame.status.astype(np.uint8).tolist()
        for k in range(40):
            msg.step = k
            pub.publish(msg)
            time.sleep(0.025)
        time.sleep(0.6)
        ex.shutdown()
        th.join(timeout=5)
    finally:
        rclpy.shutdown(context=ctx)
    assert 2 <= len(got) <= 9, len(got)
    cubes = [m for m in got[-1].markers if m.ns == 'vehicles' and m.action == Marker.ADD]
    assert len(cubes) == frame.n - 2
    (det,) = [m for m in got[-1].markers if m.ns == 'detector']
    assert det.points[0].x == 500.0                  # the moderate_nudging preset: L/2


def test_an_open_road_is_drawn_from_its_profile_ramps_detectors_and_queues():
    from tf_core.params import load_scenario
    from tf_core.sim.road_measure import detector_positions
    s = load_scenario('motorway_onramp_widened', 'authors2019+passing')
    ramp = s.road.on_ramps[0]
    ms = markers.open_road_markers(s, queued=[3, 0])
    right, left = (np.array(m['points']) for m in _by(ms, 'road'))
    assert right[0, 0] == left[0, 0] == 0.0 and right[-1, 0] == left[-1, 0] == s.road.length
    # the right edge dips by the ramp's merge zone, the left follows the widening
    assert right[:, 1].min() == -ramp.width
    assert set(right[right[:, 1] == -ramp.width, 0]) == {ramp.x0, ramp.x1}
    assert left[:, 1].max() == max(w for _, w in s.road.profile) > s.road.width
    dets = _by(ms, 'detector')
    assert [m['points'][0][0] for m in dets] == detector_positions(s).tolist()
    assert [m['id'] for m in _by(ms, 'ramps')] == [0, 1]
    assert all(m['points'][-1][0] == ramp.x0 for m in _by(ms, 'ramps'))
    texts = [m['text'] for m in _by(ms, 'queues') if m['type'] == 'TEXT_VIEW_FACING']
    assert texts == ['upstream: 3 queued', 'ramp1: 0 queued']
    bar = [m for m in _by(ms, 'queues') if m['type'] == 'LINE_STRIP'][0]
    assert bar['points'][0][0] - bar['points'][1][0] == 3.0     # a metre per vehicle
    assert not _by(markers.open_road_markers(s), 'queues')      # no queues known yet


def test_humans_and_emergency_vehicles_get_a_roof_of_their_kind(frame):
    """Mixed traffic: a white roof on each human driver, a blue one on each emergency
    vehicle (namespace kinds, one CUBE_LIST per kind), in both styles; none without kinds."""
    from types import SimpleNamespace
    n = len(frame.x)
    kind = np.ones(n, dtype=np.uint8)
    kind[[1, 5, 9]], kind[7] = 0, 2
    mixed = SimpleNamespace(**{k: getattr(frame, k) for k in (
        'vehicle_id', 'x', 'y', 'vx', 'length', 'width', 'desired_speed', 'status',
        'road_length', 'road_width')}, kind=kind.tobytes())
    for style in ('cubes', 'cube_lists'):
        roofs = {m['id']: m for m in _by(markers.world_markers(mixed, style=style), 'kinds')}
        assert sorted(roofs) == [0, 2]
        assert roofs[0]['color'][:3] == colors.HUMAN_RGB and len(roofs[0]['points']) == 3
        assert roofs[2]['color'][:3] == colors.EMERGENCY_RGB and len(roofs[2]['points']) == 1
        px, py, _ = markers.place(frame.x, frame.y, frame.road_length, frame.road_width)
        assert roofs[2]['points'][0][:2] == (float(px[7]), float(py[7]))
    assert not _by(markers.world_markers(frame), 'kinds')
