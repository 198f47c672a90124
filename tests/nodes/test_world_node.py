"""The world node in-process: lock step with vehicle hosts reproduces the batch engine bit
for bit (incidents and the lane-drop block too; a dead host's vehicles are broken-down
vehicles); bad commands are rejected and counted; the timeout policy resends, then falls
back; startup and duplicate-id failures are clear. Each test has its own rclpy Context and
ROS_DOMAIN_ID (conftest.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from tf_common import qos, status, topics
from tf_core.model.kernel import EMERGENCY, HUMAN
from tf_core.params import Incident, lane_drop, load_scenario
from tf_core.sim import kinds
from tf_core.sim.engine import run
from tf_msgs.msg import AccelCommand, BeaconFrame, RunEvent, WorldState
from tf_vehicle.cav import SoloEvaluator
from tf_vehicle.vehicle_host import VehicleHost
from tf_vehicle.vehicle_node import CavNode
from tf_world.world_node import WorldNode

pytestmark = pytest.mark.nodes


def params(**kw):
    return [Parameter(k, value=v) for k, v in kw.items()]


class Recorder(Node):
    """Keeps a copy of every WorldState (the test's recorder)."""

    def __init__(self, context) -> None:
        super().__init__('test_recorder', context=context, enable_rosout=False,
                         start_parameter_services=False)
        self.states: list[dict] = []
        self.sub = self.create_subscription(WorldState, topics.WORLD_STATE, self._on,
                                            qos.WORLD_STATE_READER)

    def _on(self, m: WorldState) -> None:
        d = {k: np.frombuffer(getattr(m, k), dtype=np.float64).copy()
             for k in ('x', 'y', 'vx', 'vy', 'ax', 'ay')}
        for k in ('status', 'kind', 'truck'):
            d[k] = np.frombuffer(bytes(getattr(m, k)), dtype=np.uint8).copy()
        for k in ('step', 'fallback_commands', 'rejected_commands', 'late_commands',
                  'rejected_wrong_step', 'rejected_duplicate', 'rejected_non_finite',
                  'rejected_unknown_vehicle', 'frame_resends', 'steps', 'window',
                  'detector_x', 'family', 'safety', 'scenario', 'seed', 'radio',
                  'filter_changed_commands', 'unsafe_pairs'):
            d[k] = getattr(m, k)
        self.states.append(d)


class FakeVehicles(Node):
    """Answers BeaconFrames for some ids with the 'coast' command (0, 0), under test control.

    ``script(step, vehicle_id) -> list of (step, vid, ax, ay)`` decides what is sent.
    """

    def __init__(self, context, ids, script=None, sender='fake') -> None:
        super().__init__('fake_vehicles', context=context, enable_rosout=False,
                         start_parameter_services=False)
        self.ids, self.sender = list(ids), sender
        self.script = script or (lambda k, v: [(k, v, 0.0, 0.0)])
        self.frames: list[int] = []
        self.final = False
        self.pub = self.create_publisher(AccelCommand, topics.COMMANDS, qos.command_writer())
        self.sub = self.create_subscription(BeaconFrame, topics.BEACONS, self._on,
                                            qos.beacon_reader())
        self.sub_end = self.create_subscription(RunEvent, topics.RUN_EVENTS, self._on_end,
                                                qos.RUN_EVENTS)

    def _on_end(self, m: RunEvent) -> None:
        self.final = m.event == RunEvent.EVENT_FINISHED

    def _on(self, m: BeaconFrame) -> None:
        self.frames.append(m.step)
        for v in self.ids:
            for step, vid, ax, ay in self.script(m.step, v):
                self.send(step, vid, ax, ay)

    def send(self, step, vid, ax, ay, sender=None) -> None:
        c = AccelCommand()
        c.step, c.vehicle_id, c.ax, c.ay = step, vid, ax, ay
        c.sender = sender or self.sender
        self.pub.publish(c)


def _hosts(harness, host_params):
    """Vehicle hosts vehicle_host_<h> of vehicles 10 h.., with ``host_params[h]``."""
    hosts = [VehicleHost(context=harness.context,
                         cli_args=['--ros-args', '-r', f'__node:=vehicle_host_{h}'],
                         parameter_overrides=params(first_id=10 * h, **extra))
             for h, extra in enumerate(host_params)]
    for h in hosts:
        harness.add(h, *h.cavs)
    return hosts


def _assert_batch_states(states, ref, live=True):
    """Every recorded WorldState is the batch run's state of its step, with the
    accelerations applied into it (0 at step 0: finite, which every reader can plot);
    ``live``: every vehicle live."""
    for s in states:
        k = s['step']
        for a in ('x', 'y', 'vx', 'vy'):
            assert np.array_equal(s[a], ref[a][k]), (a, k)
        if k == 0:
            assert not s['ax'].any() and not s['ay'].any()
        else:
            assert np.array_equal(s['ax'], ref['fx'][k - 1]), k
            assert np.array_equal(s['ay'], ref['fy'][k - 1]), k
        assert not live or not s['status'].any()


@pytest.mark.parametrize('family', ['paper', 'authors2019'])
def test_lock_step_run_equals_the_batch_engine(harness, family):
    n, steps, seed = 20, 60, 5
    done = Future()
    rec = harness.add(Recorder(harness.context))
    world = harness.add(WorldNode(done=done, context=harness.context, parameter_overrides=params(
        vehicles=n, steps=steps, seed=seed, family=family,
        required_state_readers=['test_recorder'])))
    hosts = _hosts(harness, [dict(count=10, family=family)] * 2)
    assert harness.spin_until(lambda: done.done() and len(rec.states) == steps + 1
                              and all(h.done.done() for h in hosts), 60)
    assert done.result() == 0 and world.failure is None
    assert [h.done.result() for h in hosts] == [0, 0]      # ended by the RunEvent
    ref = run(load_scenario('nominal_nudging', family), n, seed, steps=steps,
              record=True).trajectory
    assert [s['step'] for s in rec.states] == list(range(steps + 1))
    _assert_batch_states(rec.states, ref)
    for s in rec.states:
        assert s['fallback_commands'] == s['rejected_commands'] == s['late_commands'] == 0
    last = rec.states[-1]
    det = load_scenario('nominal_nudging', family).detector_x
    assert (last['steps'], last['window'], last['detector_x']) == (steps, steps, det)
    assert (last['family'], last['safety'], last['seed']) == (family, 'filter', seed)
    assert last['radio'] == 'perfect'


def test_status_constants_are_the_messages():
    for name in ('STATUS_LIVE', 'STATUS_FALLBACK', 'STATUS_REMOVED', 'STATUS_BROKEN_DOWN',
                 'STATUS_OBSTACLE'):
        assert getattr(status, name) == getattr(WorldState, name), name


def test_incidents_and_the_lane_drop_block_equal_the_batch_engine(harness):
    """Vehicle 3 breaks down at step 10, 12 and 15 at step 30, and the lane-drop block
    stands on the ring: the world applies them as engine.run does (the same trajectories,
    the block among them, and the same filter count: the broken vehicles' own filters do
    not count), never waits for the block (it has no node), and marks them in WorldState."""
    n, steps, seed, family = 20, 60, 3, 'paper+passing'
    done = Future()
    rec = harness.add(Recorder(harness.context))
    world = harness.add(WorldNode(done=done, context=harness.context, parameter_overrides=params(
        vehicles=n, steps=steps, seed=seed, family=family, incidents=['10:3', '30:12,15'],
        lane_drop=True, required_state_readers=['test_recorder'])))
    hosts = _hosts(harness, [dict(count=10, family=family)] * 2)
    assert harness.spin_until(lambda: done.done() and len(rec.states) == steps + 1
                              and all(h.done.done() for h in hosts), 60)
    assert done.result() == 0 and world.failure is None
    base = load_scenario('nominal_nudging', family)
    sc = base.replace(incidents=[Incident(10, (3,)), Incident(30, (12, 15))],
                      obstacles=[lane_drop(base.road)])
    ref = run(sc, n, seed, steps=steps, record=True)
    _assert_batch_states(rec.states, ref.trajectory, live=False)
    for s in rec.states:
        k, st = s['step'], s['status']
        assert st.size == n + 1 and st[n] == WorldState.STATUS_OBSTACLE
        broken = ([3] if k > 10 else []) + ([12, 15] if k > 30 else [])
        assert np.flatnonzero(st == WorldState.STATUS_BROKEN_DOWN).tolist() == broken, k
        assert s['fallback_commands'] == s['frame_resends'] == 0
    last = rec.states[-1]
    assert last['filter_changed_commands'] / (n * steps) == ref.filter_changed_share > 0
    assert last['unsafe_pairs'] == ref.unsafe_pairs == 0
    assert world.lock.n == n


def test_mixed_traffic_equals_the_batch_engine(harness):
    """Human drivers, trucks and an emergency vehicle: the world drives the humans (the
    batch engine's HumanDrivers), the hosts make nodes for the CAVs of their ids only and
    the barrier waits for those; the trajectories, the filter's counts and the frames'
    kinds are the batch run's."""
    n, steps, seed, family = 20, 60, 2, 'authors2019+passing'
    traffic = dict(cav_share=0.6, truck_share=0.1, emergency=1)
    done = Future()
    rec = harness.add(Recorder(harness.context))
    world = harness.add(WorldNode(done=done, context=harness.context, parameter_overrides=params(
        vehicles=n, steps=steps, seed=seed, family=family,
        required_state_readers=['test_recorder'], **traffic)))
    hosts = _hosts(harness, [dict(count=10, family=family, vehicles=n, seed=seed, **traffic)]
                   * 2)
    assert harness.spin_until(lambda: done.done() and len(rec.states) == steps + 1
                              and all(h.done.done() for h in hosts), 60)
    assert done.result() == 0 and world.failure is None
    sc = load_scenario('nominal_nudging', family, traffic=traffic)
    ref = run(sc, n, seed, steps=steps, record=True)
    kind = kinds.kinds(sc, n, seed)
    cavs = np.flatnonzero(kind != HUMAN)
    assert 0 < cavs.size < n and (kind == EMERGENCY).sum() == 1
    assert sorted(v for h in hosts for v in h.ids) == cavs.tolist() == sorted(world.lock.ids)
    _assert_batch_states(rec.states, ref.trajectory)
    last = rec.states[-1]
    assert np.array_equal(last['kind'], kind)
    assert np.array_equal(last['truck'].astype(bool), kinds.trucks(sc, n, seed)[0])
    assert last['filter_changed_commands'] / (n * steps) == ref.filter_changed_share
    assert last['unsafe_pairs'] == ref.unsafe_pairs
    assert (world.causes.by_cav, world.causes.by_human) == (ref.crashes_by_cav,
                                                            ref.crashes_by_human)


def test_a_dead_hosts_vehicles_are_broken_down_vehicles(harness):
    """Host 1 (vehicles 10-19) is gone from step ~15 on: the world falls back for its
    vehicles, drops them, and brakes them to a stop every step after: the batch engine's
    run in which each of them broke down at the step of its first fallback, bit for bit."""
    n, steps, seed, family = 20, 80, 4, 'authors2019+passing'
    done = Future()
    rec = harness.add(Recorder(harness.context))
    world = harness.add(WorldNode(done=done, context=harness.context, parameter_overrides=params(
        vehicles=n, steps=steps, seed=seed, family=family, step_timeout_s=1.0,
        max_resends=1, drop_after=1, required_state_readers=['test_recorder'])))
    hosts = _hosts(harness, [dict(count=10, family=family)] * 2)
    gone = []

    def kill_host_1() -> bool:
        if not gone and len(rec.states) > 15:
            dead = hosts[1]
            for node in (*dead.cavs, dead):
                harness.executor.remove_node(node)
                harness.nodes.remove(node)
                node.destroy_node()
            gone.append(rec.states[-1]['step'])
        return done.done() and len(rec.states) == steps + 1 and hosts[0].done.done()

    assert harness.spin_until(kill_host_1, 90)
    assert done.result() == 0 and world.failure is None
    fell = np.array([s['status'] for s in rec.states[1:]]) == WorldState.STATUS_FALLBACK
    assert not fell[:, :10].any()                  # the live host answered every step
    first = fell[:, 10:].argmax(axis=0)            # WorldState k + 1: the command of step k
    assert all(fell[k:, 10 + v].all() for v, k in enumerate(first))   # and from then on
    assert world.lock.counters.dropped == 10 and world.lock.counters.rejoined == 0
    by_step: dict[int, list[int]] = {}
    for v, k in enumerate(first):
        by_step.setdefault(int(k), []).append(10 + v)
    sc = load_scenario('nominal_nudging', family,
                       incidents=[Incident(k, tuple(ids)) for k, ids in by_step.items()])
    _assert_batch_states(rec.states, run(sc, n, seed, steps=steps, record=True).trajectory,
                         live=False)
    assert rec.states[-1]['vx'][10:].max() == 0.0  # stopped for good


class Stutter(Node):
    """One CAV (a SoloEvaluator) that ignores the first copy of every 5th frame from step 2
    on, so that the world re-sends it."""

    def __init__(self, context, scenario, vehicle_id) -> None:
        super().__init__('stutter', context=context, enable_rosout=False,
                         start_parameter_services=False)
        self.vehicle_id = vehicle_id
        self.evaluator = SoloEvaluator(scenario)
        self.copies: dict[int, int] = {}
        self.answered: set[int] = set()
        self.pub = self.create_publisher(AccelCommand, topics.COMMANDS, qos.command_writer())
        self.sub = self.create_subscription(BeaconFrame, topics.BEACONS, self._on,
                                            qos.beacon_reader())

    def _on(self, m: BeaconFrame) -> None:
        self.copies[m.step] = self.copies.get(m.step, 0) + 1
        if m.step % 5 == 2 and self.copies[m.step] == 1:
            return
        c = AccelCommand()
        c.step, c.vehicle_id, c.sender = m.step, self.vehicle_id, 'stutter'
        c.ax, c.ay, c.filter_changed, c.unsafe_pairs = self.evaluator.command(
            m, self.vehicle_id)
        self.pub.publish(c)
        self.answered.add(m.step)


@pytest.mark.parametrize('blocked', [False, True], ids=['open', 'lane-drop'])
def test_lock_step_run_on_a_lossy_radio_equals_the_batch_engine(harness, blocked):
    """The world's channel and the CAVs' memories (a host's shared one, per CAV in another
    host) reproduce the batch engine's AgedStrategy, with re-sent frames on the way (the
    beacons of a step go on the air once; every CAV's memory is updated once); with the
    lane-drop block too, whose beacons the radio carries as any vehicle's."""
    n, steps, seed = 20, 40, 3
    radio = dict(v2v_range=100.0, v2v_loss=0.3, v2v_latency=1)
    sc = load_scenario('nominal_nudging', 'authors2019',
                       radio={'range_m': 100.0, 'loss': 0.3, 'latency': 1})
    if blocked:
        sc = sc.replace(obstacles=[lane_drop(sc.road)])
    done = Future()
    rec = harness.add(Recorder(harness.context))
    stutter = harness.add(Stutter(harness.context, sc, n - 1))
    world = harness.add(WorldNode(done=done, context=harness.context, parameter_overrides=params(
        vehicles=n, steps=steps, seed=seed, family='authors2019', step_timeout_s=0.2,
        max_resends=10, required_state_readers=['test_recorder'], lane_drop=blocked,
        **radio)))
    hosts = _hosts(harness, [dict(count=10 - h, family='authors2019',
                                  shared_evaluation=h == 0, **radio) for h in range(2)])
    assert harness.spin_until(lambda: done.done() and len(rec.states) == steps + 1
                              and all(h.done.done() for h in hosts), 60)
    assert done.result() == 0 and world.failure is None
    ref = run(sc, n, seed, steps=steps, record=True).trajectory
    _assert_batch_states(rec.states, ref, live=not blocked)
    assert world.beacons_sent == steps - 1
    assert rec.states[-1]['frame_resends'] >= len(range(2, steps, 5))
    assert len(stutter.answered) == steps and stutter.evaluator.evaluations == steps
    assert rec.states[-1]['radio'] == ('range_m=100 loss=0.3 latency=1 loss_model=bernoulli '
                                       f'hold={sc.radio.hold_steps}')
    assert hosts[0].evaluator.evaluations == steps and hosts[0].evaluator.aged.missed == 0
    assert all(c.evaluator.aged[c.vehicle_id].missed == 0 for c in hosts[1].cavs)


def test_bad_commands_are_rejected_counted_and_not_applied(harness):
    done = Future()
    rec = harness.add(Recorder(harness.context))
    world = harness.add(WorldNode(done=done, context=harness.context, parameter_overrides=params(
        vehicles=3, steps=2, required_state_readers=['test_recorder'], startup_repeat_s=0.2)))

    def script(k, v):
        out = [(k, v, 0.0, 0.0)]
        if k == 1 and v == 0:       # before its good command: garbage of every kind
            out = [(k, 99, 1.0, 1.0), (k, 0, math.nan, 0.0), (k, 0, 0.0, math.inf),
                   (k + 5, 0, 1.0, 1.0)] + out + [(k, 0, 3.0, 3.0)]
        return out
    fake = harness.add(FakeVehicles(harness.context, [0, 1, 2], script))
    assert harness.spin_until(lambda: done.done() and len(rec.states) == 3 and fake.final, 30)
    assert done.result() == 0, world.failure
    s = rec.states[-1]
    assert s['rejected_unknown_vehicle'] == 1 and s['rejected_non_finite'] == 2
    assert s['rejected_wrong_step'] == 1 and s['rejected_duplicate'] == 1
    assert s['rejected_commands'] == 5 and s['fallback_commands'] == 0
    # only the (0, 0) commands were applied
    assert not s['ax'].any() and not s['ay'].any() and not s['status'].any()
    assert fake.final


def test_timeout_resends_the_frame_then_applies_the_fallback(harness):
    done = Future()
    rec = harness.add(Recorder(harness.context))
    world = harness.add(WorldNode(done=done, context=harness.context, parameter_overrides=params(
        vehicles=2, steps=4, required_state_readers=['test_recorder'], startup_repeat_s=0.2,
        step_timeout_s=0.2, max_resends=1, fallback='brake')))
    # vehicle 1 is silent at step 2; vehicle 0 answers every frame (the re-sent one too)
    harness.add(FakeVehicles(harness.context, [0, 1],
                             lambda k, v: [] if (k, v) == (2, 1) else [(k, v, 0.0, 0.0)]))
    assert harness.spin_until(lambda: done.done() and len(rec.states) == 5, 30)
    assert done.result() == 0, world.failure
    s3 = rec.states[3]                       # the state after step 2 -> 3
    assert s3['status'].tolist() == [0, WorldState.STATUS_FALLBACK]
    assert s3['frame_resends'] == 1 and s3['fallback_commands'] == 1
    # vehicle 0 answered the re-sent frame again: the protocol, not a rejected duplicate
    assert s3['rejected_duplicate'] == 0 and s3['rejected_commands'] == 0
    assert world.lock.counters.resend_answers == 1
    assert s3['ax'][0] == 0.0 and s3['ay'][0] == 0.0   # brake at rest: 0
    assert rec.states[4]['status'].tolist() == [0, 0]


def test_startup_timeout_lists_the_missing_vehicles(harness):
    done = Future()
    world = harness.add(WorldNode(done=done, context=harness.context, parameter_overrides=params(
        vehicles=4, steps=5, required_state_readers=[''], startup_repeat_s=0.2,
        startup_timeout_s=1.5)))
    harness.add(FakeVehicles(harness.context, [0, 2]))
    assert harness.spin_until(done.done, 20)
    assert done.result() == 1
    assert 'no command for step 0 from vehicle ids [1, 3]' in world.failure


def test_two_senders_for_one_vehicle_id_fail_the_run(harness):
    done = Future()
    world = harness.add(WorldNode(done=done, context=harness.context, parameter_overrides=params(
        vehicles=2, steps=50, required_state_readers=[''], startup_repeat_s=0.2)))
    fake = harness.add(FakeVehicles(harness.context, [0, 1], sender='/cav@a:1'))
    assert harness.spin_until(lambda: len(fake.frames) >= 2, 20)
    fake.send(fake.frames[-1], 1, 0.0, 0.0, sender='/cav_001@b:2')
    assert harness.spin_until(done.done, 10)
    assert done.result() == 1
    assert "duplicate vehicle id 1: commanded by '/cav@a:1' and by '/cav_001@b:2'" \
        in world.failure


def test_the_world_waits_for_its_readers_by_name_not_by_count(harness):
    done = Future()
    harness.add(Recorder(harness.context))        # a WorldState reader, but not 'metrics'
    world = harness.add(WorldNode(done=done, context=harness.context, parameter_overrides=params(
        vehicles=2, steps=5, startup_timeout_s=1.5)))          # default: [metrics]
    harness.add(FakeVehicles(harness.context, [0, 1]))
    assert harness.spin_until(done.done, 20)
    assert done.result() == 1 and world.k == 0
    assert 'startup: no WorldState reader metrics after 1.5 s' in world.failure


def test_a_cav_without_frames_gives_up_after_its_timeout(harness):
    cav = CavNode('cav_007', context=harness.context, parameter_overrides=params(
        vehicle_id=7, frame_timeout_s=0.5))
    harness.add(cav)
    assert harness.spin_until(cav.done.done, 10)
    assert cav.done.result() == 1 and cav.answered == 0
