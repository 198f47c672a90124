"""The world node: the ring road, stepped in lock step with the CAV nodes.

Each step k it publishes the V2V BeaconFrame of step k (all vehicles' beacons, one
structure-of-arrays message: the world stands in for the radio), waits for one
AccelCommand per vehicle for step k (the barrier and its timeout policy are
:mod:`tf_world.lockstep`), integrates k -> k+1 with :func:`tf_core.sim.engine.step`,
and publishes /clock and the WorldState of step k+1. The order of operations is the batch
engine's (:func:`tf_core.sim.engine.run`): same initial state, same accelerations (each CAV
calls the engine's compiled strategy, :mod:`tf_core.model.kernel`, for itself from the same
snapshot), the same step and observers (SafetyMonitor, Recorder), so a distributed run
reproduces the batch trajectories bit for bit.

An open road (``scenario`` one of tf_core.params.road_names, docs/ros2_runtime.md "Open
roads"): the world steps :class:`tf_core.sim.open_road.OpenRoad`, the batch engine's loop,
with the commands of the vehicles on the road; the barrier waits for those only
(``LockStep.change_vehicles``), the entries and exits of each step go out on the reliable
/trafficfluid/world/entry_exit (EntryExit), the frames and WorldState carry the vehicles
on the road, and the end logs the batch run's result line (last: ``flow_veh_h=``). Before
step 0 it waits for the vehicle hosts named in ``required_hosts``.

The V2V radio: with the default, perfect radio the frame of step k is the one snapshot every
vehicle acts on. With an imperfect one (``v2v_*`` parameters: loss, latency or a range below
Delta) the world runs the radio's channel (:class:`tf_core.radio.channel.Channel`, seeded by the
run's seed, as the batch engine's :class:`tf_core.sim.engine.AgedStrategy`): the beacons of step
k go on the air exactly once, when the frame of step k is first published, and the frame
also carries the beacons delivered at step k and who received them (``beacon_*``,
``delivered``; a re-sent or repeated frame carries the same). Each vehicle keeps its own
memory of them (:mod:`tf_vehicle.cav`) and reads only its own entry of x, y, vx, vy.

Mixed traffic (``cav_share`` < 1, ``truck_share``, ``emergency``; docs/mixed_traffic.md): the
world drives the human drivers itself, with the batch engine's
:class:`tf_core.sim.humans.HumanDrivers` (each from the frame of its reaction time ago), and
waits for the CAVs only; the vehicle hosts make nodes for the CAVs of their ids. Every frame
and WorldState carries each vehicle's ``kind`` and ``truck``, from which the CAVs take the
humans at their worst case and the trucks at their own limits, as the batch kernel does.
The end logs the crashes by who caused them (:mod:`tf_core.safety.blame`).

Lock-step policy (declared; counters in every WorldState):

- Startup: the world waits (``startup_timeout_s``) for the WorldState readers it was told
  to wait for, by node name (``required_state_readers``, e.g. ``[metrics, recorder]``,
  checked in the ROS graph: each named node must have a WorldState subscription, and the
  world's writer must have matched at least that many readers; any other reader, a
  ``ros2 topic echo`` say, cannot stand in for them), publishes the WorldState of step 0,
  then the frame of step 0
  once the V2V endpoints of all vehicles are discovered (or after ``startup_repeat_s``),
  repeating it every ``startup_repeat_s`` until every vehicle answered. After
  ``startup_timeout_s`` it fails, listing the missing vehicle ids.
- Step k > 0: no integration before every vehicle's command for step k is accepted; after
  ``step_timeout_s`` without them the frame is re-sent (``frame_resends``), up to
  ``max_resends`` times; then the missing vehicles get the ``fallback`` command ('brake':
  ax = max(ux_min, -vx/T), ay = clip(-vy/T, +-uy_max); 'coast': zero), are counted in
  ``fallback_commands`` and marked STATUS_FALLBACK, and the ids are logged. A vehicle
  that fell back ``drop_after`` steps in a row is dropped from the barrier (no more
  waiting; fallback every step; logged) until a command of it for the current step
  re-admits it (lockstep.py, rule 4).
- Commands for an earlier step are late (``late_commands``); for a later step, duplicates,
  NaN/inf and unknown vehicle ids are rejected (``rejected_commands`` and the per-reason
  counters); none is ever applied. Two senders commanding one vehicle id (duplicate ids
  across hosts) stop the run with an error naming both; so do two command writers of
  nodes of one name ``cav_<id>`` in the ROS graph (checked every second, so a duplicate
  is found even before it commands).
- Incidents (tf_core.sim.incidents, as engine.run applies them): from its step on, a
  broken-down vehicle's command is replaced by the backup command (brake to a stop, stay;
  STATUS_BROKEN_DOWN), whatever its CAV sent; the obstacles (the lane-drop block) follow
  the n vehicles in the state and in every frame, have no node, are never waited for and
  take the backup command every step (STATUS_OBSTACLE). The fallback 'brake' is that same
  backup command, so a vehicle whose host died is a stopped obstacle too.
- End (tf_common/run_end.py): after step ``steps`` it publishes the final WorldState and
  a RunEvent FINISHED on the reliable /trafficfluid/world/events (vehicles exit 0 on it),
  waits for every reader's acknowledgement of both and exits 0. A failed run publishes
  RunEvent FAILED (vehicles exit 1) and exits 1; SIGINT/SIGTERM publishes RunEvent STOPPED
  (vehicles exit 3, the metrics node writes its partial row) and exits 130/143. With the
  node named metrics among the required readers the world watches the liveliness of its
  Metrics writer: a metrics node gone for ``gone_after_s`` (killed, crashed; a new one
  started meanwhile keeps the run going) fails the run. The V2V channel is best effort, so
  the end of a run never travels on it; a world gone without a word is noticed by the
  others through the liveliness of its RunEvent writer.

Parameters (read-only; invalid values: one-line error, exit 2 before spinning):
    scenario (str): preset scenario name [nominal_nudging].
    family (str): preset family [paper].
    vehicles (int): n, number of vehicles [150].
    seed (int): seed of the initial state [1].
    steps (int): K, steps of the run; 0 = the scenario's [0].
    window (int): flow window in steps; 0 = the scenario's, capped at K [0].
    safety (str): none, layer or filter: what keeps the vehicles apart [filter].
    step_timeout_s, max_resends, fallback, startup_timeout_s, startup_repeat_s,
        drop_after: the policy above [2.0, 3, brake, 60.0, 1.0, 3].
    required_state_readers (str[]): node names (or /ns/name) of the WorldState readers
        to wait for before step 0; [''] = none [[metrics]].
    required_hosts (str[]): open roads: node names (or /ns/name) of the vehicle hosts to
        wait for before step 0 [['']: none].
    upstream (str), ramps (str[]): open roads: the demands, Q or T:Q,... (s, veh/h), as
        python -m tf_core.run's --upstream and --ramp ['' and ['']: the preset's].
    result (str): open roads: a one-row CSV of the run's result (the batch run's counts
        and flow_veh_h) written at the end; '' = none [''].
    gone_after_s (float): a metrics node (a required reader named metrics) without
        liveliness this long fails the run [4.0].
    v2v_reliability (str): best_effort | reliable, QoS of beacons and commands
        [best_effort]; must match the vehicles'.
    v2v_range (float, m; 0 = Delta), v2v_loss (float, [0, 1)), v2v_latency (int, steps),
        v2v_loss_model (str: bernoulli | gilbert_elliott), v2v_burst (float, steps),
        v2v_hold (int, steps; 0 = the default): the V2V radio (tf_core.params.Radio)
        [0.0, 0.0, 0, bernoulli, 4.0, 0: a perfect radio]; must match the vehicles'.
    cav_share (float, [0, 1]), truck_share (float, [0, 1)), emergency (int): mixed traffic
        (tf_core.params.Traffic) [1.0, 0.0, 0: every vehicle a CAV car]; must match the
        vehicles'.
    incidents (str[]): vehicles that break down, STEP:ID[,ID...] each (the command lines'
        --incident, parsed by tf_core.params.parse_incident) [['']: none].
    lane_drop (bool): the authors' lane-drop block, an obstacle after the n vehicles
        (tf_core.params.lane_drop; the command lines' --lane-drop) [false].
    dump_npz (str): write the trajectories (x, y, vx, vy, fx, fy; arrays (K+1, n) and a
        column per obstacle, row k = state at step k and the accelerations applied from
        it, as engine.run(record=True)) to this .npz file at the end; on an open road x, y,
        vx, vy (K+1, N) over the N vehicles that entered, NaN off the road, as
        tf_core.sim.open_road.RoadRecorder; '' = none [''].
    log_every (int): progress log period in steps; 0 = every K/10 [0].
    executor (str): events | single [events].
    profile (bool): time the barrier wait, command callbacks, integration and publishing;
        logged at the end as ``profile {json}`` [false].
"""

from __future__ import annotations

import argparse
import csv
import os
import re
import sys
import time
from functools import partial

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import QoSLivelinessChangedInfo, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from tf_msgs.msg import AccelCommand, BeaconFrame, EntryExit, Metrics, RunEvent, WorldState
from tf_msgs.srv import RequestEntry

from tf_core.model.kernel import HUMAN
from tf_core.params import ParameterError, Scenario
from tf_core.radio.channel import Channel, pack
from tf_core.road.neighbours import RingOrder
from tf_core.safety.monitor import SafetyMonitor
from tf_core.sim import engine, humans, incidents
from tf_core.sim.open_road import OpenRoad, RoadRecorder
from tf_core.sim.options import demand_of, incidents_of
from tf_core.state import Commands

from tf_common import cdr, qos, topics
from tf_common.arrays import f64, u8, u32
from tf_common.node_params import NodeParameterError, accepted_after, declare, \
    declare_run, given_overrides, radio_text, scenario_of
from tf_common.profile import Profile
from tf_common.run_end import Liveliness, signal_name
from tf_common.run_watch import declare_gone_after
from tf_common.runtime import EXECUTORS, resolve, run_main
from tf_common.status import EXIT_FAILURE, EXIT_OK, exit_on_signal, world_status

from .lockstep import FALLBACKS, Action, DuplicateVehicleError, LockStep, Policy, \
    Verdict, fallback_command

FRAME_ID = 'ring'
TICK_S = 0.05            # period of the policy timer (steady clock)
DISCOVERY_SETTLE_S = 0.3  # all V2V endpoints matched for this long: send frame 0
GRAPH_CHECK_S = 1.0      # period of the duplicate-name check of the command writers
CAV_NAME = re.compile(r'cav_(\d+)')
END_ACK_S = 10.0         # the longest wait for the readers' acknowledgement of the end
STOP_ACK_S = 1.5         # the same for a failed or stopped run: a dead reader (the metrics
                         # node killed) never acknowledges, a live one does within ms
METRICS_NODE = 'metrics'  # the required reader whose liveliness the world watches
HAND_ACK_S = 0.5         # the longest wait for the EntryExit that names a hand-started
                         # CAV's vehicle, before the frame of its first step


def stamp(step: int, time_step_ns: int) -> Time:
    ns = step * time_step_ns
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class WorldNode(Node):
    """The ring road and the lock-step barrier (see the module docstring)."""

    def __init__(self, done: Future | None = None, **node_kwargs) -> None:
        super().__init__('world', **node_kwargs)
        self.done = done if done is not None else Future()
        p = partial(declare, self)
        run = declare_run(self)
        n = p('vehicles', 150, 'an integer >= 1 that fits the road', check=lambda v: v >= 1)
        seed = p('seed', 1, 'an integer >= 0', check=lambda v: v >= 0)
        steps = p('steps', 0, 'an integer >= 0 (0 = the scenario\'s K)',
                  check=lambda v: v >= 0)
        window = p('window', 0, 'an integer >= 0 (0 = the scenario\'s)',
                   check=lambda v: v >= 0)
        pos = (lambda v: v > 0)
        policy = dict(
            step_timeout_s=p('step_timeout_s', 2.0, '> 0 s', check=pos, kind=float),
            max_resends=p('max_resends', 3, 'an integer >= 0', check=lambda v: v >= 0),
            fallback=p('fallback', 'brake', 'one of ' + ', '.join(FALLBACKS),
                       check=lambda v: v in FALLBACKS),
            startup_timeout_s=p('startup_timeout_s', 60.0, '> 0 s', check=pos, kind=float),
            startup_repeat_s=p('startup_repeat_s', 1.0, '> 0 s', check=pos, kind=float),
            drop_after=p('drop_after', 3, 'an integer >= 0 (0 = never)',
                         check=lambda v: v >= 0))
        self.required_readers = p(
            'required_state_readers', ['metrics'], "node names, e.g. [metrics, recorder] "
            "([''] = none)", 'WorldState readers to wait for before step 0, by node name.',
            kind=tuple)
        self.required_hosts = p(
            'required_hosts', [''], "node names, e.g. [vehicle_host_0, vehicle_host_1] "
            "([''] = none)", 'Open roads: the vehicle hosts to wait for before step 0 (the '
            'road starts empty: no vehicle answers to show that they are there).',
            kind=tuple)
        gone_after_s = declare_gone_after(self)
        self.dump_npz = p('dump_npz', '', 'a writable file path, or empty for none')
        self.result = p('result', '', 'a writable file path, or empty for none',
                        "Open roads: the run's result as a one-row CSV (the batch run's "
                        'counts and flow_veh_h), written at the end.')
        log_every = p('log_every', 0, 'an integer >= 0 (0 = every K/10 steps)',
                      check=lambda v: v >= 0)
        self.executor_kind = p('executor', 'events', 'one of ' + ', '.join(EXECUTORS),
                               check=lambda v: v in EXECUTORS)
        self.prof = Profile() if p('profile', False, 'true or false') else None
        self.incidents = p('incidents', [''], "STEP:ID[,ID...] each, e.g. ['300:0', '500:3,7'] "
                           "([''] = none)", 'Vehicles that break down: from step STEP on, '
                           'vehicles ID... take the backup command (brake to a stop, stay).',
                           kind=tuple)
        upstream = p('upstream', '', "Q or T:Q,T:Q,... (s, veh/h), or '' for the preset's",
                     "Open roads: the upstream demand (python -m tf_core.run's --upstream).")
        ramps = p('ramps', [''], "Q or T:Q,... each, one per on-ramp ([''] = the preset's)",
                  "Open roads: the on-ramps' demands (python -m tf_core.run's --ramp).",
                  kind=tuple)
        self.lane_drop = p('lane_drop', False, 'true or false', "The authors' lane-drop "
                           'block: a stationary 0.25 L x 3 m obstacle against the right edge.')
        scenario, self.steps, self.window = scenario_of(run, steps, window)
        self.open = scenario.road.kind == 'open'
        if not self.open and (upstream or ramps):
            raise NodeParameterError('upstream and ramps are invalid on a ring (scenario='
                                     f'{scenario.name!r}): accepted only on an open road '
                                     '(tf_core.params.road_names)')
        self.road_run: OpenRoad | None = None    # an open road's stepper
        if self.open:
            self.scenario = open_road_scenario(scenario, self, self.incidents, self.lane_drop,
                                               upstream, ramps)
            self.road_run = OpenRoad(self.scenario, seed, self.steps)
            self.state, n = self.road_run.state, 0
        else:
            self.scenario = with_incidents(scenario, n, self.incidents, self.lane_drop)
            try:
                self.state = engine.init(self.scenario, n, seed)
            except ParameterError as err:
                raise NodeParameterError(f'vehicles={n} is invalid: '
                                         + accepted_after(err)) from None
        # mixed traffic: the world drives the humans (the batch engine's HumanDrivers), the
        # CAV nodes the rest; kind and truck go out in every frame and WorldState
        self.kind = self.truck = self.drivers = self.causes = None
        self.driven = np.arange(n)          # the positions the CAV nodes command
        if self.scenario.traffic.mixed:
            self._mixed(n, seed)
        self.family, self.seed, self.n = run.family, seed, n
        self.log_every = log_every or max(1, self.steps // 10)
        sc = self.scenario
        self.time_step = sc.measurement.time_step
        self.time_step_ns = round(self.time_step * 1e9)
        self.road = sc.road
        if self.road_run is not None:
            self.monitor = self.road_run.monitor
        else:
            self.monitor = SafetyMonitor(self.road.length, self.road.width)
            self.monitor.observe(self.state)
        # the radio's channel (None: a perfect radio, the frame is everyone's view)
        self.channel = (None if sc.radio.perfect(sc.strategy)
                        else Channel(sc.radio, sc.strategy, self.road, self.state.n, seed))
        self.radio_text = radio_text(sc.radio, sc.strategy)
        self.beacons_sent = -1       # the last step whose beacons went on the air
        # the n vehicles; the obstacles after them have no node: never waited for
        self.lock = LockStep(self.state.vehicle_id[self.driven], Policy(**policy))
        # open roads: the pools that drive the vehicles (one per required host, in order)
        self.pools = Pools(len(self.required_hosts)) if self.open else None
        self.stops = incidents.any_stopped(sc)
        self.k = 0
        self.phase = 'readers'   # -> startup -> running -> finished | failed | stopped
        self.readers_seen = 0.0
        self.failure: str | None = None
        self.signal: int | None = None     # SIGINT/SIGTERM noted by the handler
        self.frame0_sent = False
        self.graph_checked = 0.0
        self.frame_sent_at = 0.0
        self.discovery_counts = (-1, -1)
        self.discovery_changed = time.monotonic()
        self.t_start = time.monotonic()
        self.t_step1: float | None = None
        # the observers of the batch engine's step loop (tf_core.sim.engine.run)
        if not self.dump_npz:
            self.recorder = None
        elif self.open:
            self.recorder = RoadRecorder()
        else:
            self.recorder = engine.Recorder(self.state, self.steps)
        self.observers = [self.monitor] + [o for o in (self.recorder, self.causes)
                                           if o is not None]

        self.pub_frame = self.create_publisher(BeaconFrame, topics.BEACONS,
                                               qos.beacon_writer(run.v2v_reliability))
        self.pub_event = self.create_publisher(RunEvent, topics.RUN_EVENTS, qos.RUN_EVENTS)
        self.pub_state = self.create_publisher(WorldState, topics.WORLD_STATE,
                                               qos.WORLD_STATE_WRITER)
        self.pub_entry_exit = (self.create_publisher(EntryExit, topics.ENTRY_EXIT,
                                                     qos.ENTRY_EXIT) if self.open else None)
        # CAVs started by hand: (boundary, arrival index) -> sender, until it enters; and
        # every sender that was let into a queue (each asks once)
        self.hand: dict[tuple[int, int], str] = {}
        self.asked: set[str] = set()
        self.srv_entry = (self.create_service(RequestEntry, topics.REQUEST_ENTRY,
                                              self._on_request_entry) if self.open else None)
        self.pub_clock = self.create_publisher(ClockMsg, topics.CLOCK, qos.CLOCK_WRITER)
        # raw=True: commands are read from their bytes (tf_common.cdr, ~1 us instead of
        # ~18 us each), or by rclpy's deserialize_message when the decoder's self-check fails.
        self.fast_decode = cdr.self_check()
        self.sub_cmd = self.create_subscription(AccelCommand, topics.COMMANDS,
                                                self._on_command,
                                                qos.command_reader(run.v2v_reliability),
                                                raw=True)
        # the metrics node's liveliness (its Metrics writer), when it is a required reader
        self.metrics_live = (Liveliness(gone_after_s)
                             if any(r.rsplit('/', 1)[-1] == METRICS_NODE
                                    for r in self.required_readers) else None)
        if self.metrics_live is not None:
            self.sub_metrics = self.create_subscription(
                Metrics, topics.METRICS, lambda _msg: None, qos.METRICS_READER,
                event_callbacks=SubscriptionEventCallbacks(liveliness=self._on_metrics_live))
        self.timer = self.create_timer(TICK_S, self._tick,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._frame = self._frame_template()
        self._world = self._state_template()
        self._clock = ClockMsg()
        readers = ', '.join(self.required_readers) or 'none'
        on_road = ['; incidents ' + ' '.join(self.incidents)] if self.incidents else []
        on_road += ['; the lane-drop block'] if self.lane_drop else []
        who = (f'the vehicle hosts [{", ".join(self.required_hosts) or "none"}] (an open '
               f'road, {len(self.road_run.bounds)} boundaries)' if self.open
               else f'{self.lock.n} CAVs (and {n - self.lock.n} human drivers, driven here)'
               if self.drivers is not None else f'{n} vehicles')
        self.get_logger().info(
            f'{sc.name} ({run.family}, safety={run.safety}): n={n} seed={seed} '
            f'K={self.steps} window={self.window}; V2V {run.v2v_reliability}, radio '
            f'{self.radio_text}{"".join(on_road)}; waiting for '
            f'the WorldState readers [{readers}] and {who}')
        if self.open and not self.required_hosts:
            self.get_logger().warning('an open road without required_hosts: vehicles that '
                                      'enter before their host is up fall back (brake)')

    def _mixed(self, n: int, seed: int) -> None:
        """The first state of a mixed run (tf_core.sim.humans.start, as engine.run), its
        human drivers, and who caused each crash (tf_core.safety.blame)."""
        sc = self.scenario
        try:
            self.state, self.kind, self.truck = humans.start(self.state, sc, n, seed)
        except ParameterError as err:
            # the world's own parameter for the scenario's (traffic.emergency or n)
            name, value = (('emergency', sc.traffic.emergency)
                           if err.name == 'traffic.emergency' else ('vehicles', n))
            raise NodeParameterError(f'{name}={value} is invalid: '
                                     + accepted_after(err)) from None
        self.drivers = humans.HumanDrivers(sc, self.kind, self.truck, seed)
        self.driven = np.flatnonzero(self.kind != HUMAN)
        self.causes = humans.crash_causes(self.state, self.kind, self.truck, sc)

    # --- messages ------------------------------------------------------------------------
    def _frame_template(self) -> BeaconFrame:
        m = BeaconFrame()
        m.header.frame_id = FRAME_ID
        m.road_length, m.road_width = float(self.road.length), float(self.road.width)
        _vehicles(m, self.state)
        self._kinds(m)
        return m

    def _kinds(self, m: BeaconFrame | WorldState) -> None:
        """Who drives each vehicle and which are trucks (empty: all CAV cars)."""
        if self.kind is not None:
            m.kind, m.truck = u8(self.kind), u8(self.truck)

    def _state_template(self) -> WorldState:
        m = WorldState()
        m.header.frame_id = FRAME_ID
        m.time_step = float(self.time_step)
        m.road_length, m.road_width = float(self.road.length), float(self.road.width)
        m.scenario, m.seed = self.scenario.name, int(self.seed)
        _vehicles(m, self.state)
        self._kinds(m)
        m.family, m.safety = self.family, self.scenario.strategy.safety
        m.steps, m.window = int(self.steps), int(self.window)
        m.detector_x = float(self.scenario.detector_x)
        m.radio = self.radio_text
        return m

    def _publish_frame(self) -> None:
        m, s = self._frame, self.state
        m.header.stamp = stamp(self.k, self.time_step_ns)
        m.step = self.k
        if self.open:
            _vehicles(m, s)
            m.pool = u8(self.pools.of(s.vehicle_id))
        m.x, m.y, m.vx, m.vy = f64(s.x), f64(s.y), f64(s.vx), f64(s.vy)
        if self.channel is not None and self.beacons_sent != self.k:
            self._transmit(m)
        self.pub_frame.publish(m)

    def _transmit(self, m: BeaconFrame) -> None:
        """The beacons of step k on the air (once per step: a re-sent or repeated frame
        carries the same delivery); the frame gets those delivered at step k."""
        self.beacons_sent = self.k
        d = self.channel.transmit(self.k, self.state)
        if d is None:                # nothing due yet (the latency's first steps)
            m.beacon_step = 0
            none = np.empty(0)
            m.beacon_x, m.beacon_y, m.beacon_vx, m.beacon_vy = (f64(none) for _ in range(4))
            m.delivered = u8(np.empty(0))
            return
        m.beacon_step = int(d.sent)
        m.beacon_x, m.beacon_y, m.beacon_vx, m.beacon_vy = f64(d.x), f64(d.y), f64(d.vx), \
            f64(d.vy)
        m.delivered = u8(pack(d.mask))

    def _publish_event(self, event: int, reason: str = '') -> None:
        m = RunEvent()
        m.header.frame_id = FRAME_ID
        m.header.stamp = stamp(self.k, self.time_step_ns)
        m.event, m.step, m.reason = event, self.k, reason
        self.pub_event.publish(m)

    def _publish_state(self, ax: np.ndarray, ay: np.ndarray, status: np.ndarray) -> None:
        t = stamp(self.k, self.time_step_ns)
        self._clock.clock = t
        self.pub_clock.publish(self._clock)
        m, s, c = self._world, self.state, self.lock.counters
        m.header.stamp = t
        m.step = self.k
        if self.open:
            _vehicles(m, s)
        m.x, m.y, m.vx, m.vy = f64(s.x), f64(s.y), f64(s.vx), f64(s.vy)
        m.ax, m.ay, m.status = f64(ax), f64(ay), u8(status)
        m.crashes, m.road_exits = self.monitor.crashes, self.monitor.road_exits
        m.fallback_commands, m.late_commands = c.fallback, c.late
        m.rejected_commands = c.rejected
        m.rejected_wrong_step, m.rejected_duplicate = c.rejected_wrong_step, \
            c.rejected_duplicate
        m.rejected_non_finite = c.rejected_non_finite
        m.rejected_unknown_vehicle = c.rejected_unknown_vehicle
        m.frame_resends = c.frame_resends
        m.filter_changed_commands, m.unsafe_pairs = c.filter_changed, c.unsafe_pairs
        self.pub_state.publish(m)

    # --- the loop ------------------------------------------------------------------------
    def _decode(self, raw: bytes) -> tuple[int, int, float, float, str, bool, int] | None:
        if self.fast_decode:
            try:
                return cdr.decode_accel_command(raw)
            except cdr.DecodeError:
                pass
        try:
            m = deserialize_message(raw, AccelCommand)
        except Exception as err:  # noqa: BLE001 - a malformed sample: dropped, logged
            self.get_logger().warning(f'dropped an undecodable AccelCommand: {err}',
                                      throttle_duration_sec=5.0)
            return None
        return m.step, m.vehicle_id, m.ax, m.ay, m.sender, m.filter_changed, m.unsafe_pairs

    def _on_command(self, raw: bytes) -> None:
        if self.phase not in ('startup', 'running'):
            return
        t0 = time.thread_time() if self.prof is not None else 0.0
        cmd = self._decode(raw)
        if cmd is None:
            return
        try:
            verdict = self.lock.offer(*cmd)
        except DuplicateVehicleError as err:
            self._fail(str(err))
            return
        if verdict not in (Verdict.ACCEPTED, Verdict.RESEND_ANSWER) and not (
                cmd[0] == 0 and verdict in (Verdict.LATE, Verdict.DUPLICATE)):  # repeats
            self.get_logger().warning(
                f'step {self.k}: command rejected ({verdict.value}): step {cmd[0]}, vehicle '
                f'{cmd[1]}, ax {cmd[2]!r}, ay {cmd[3]!r}, from {cmd[4]!r} (counted; logged '
                'at most every 2 s)', throttle_duration_sec=2.0)
        if self.prof is not None:
            self.prof.add('command_callbacks', time.thread_time() - t0)
        if self.lock.complete and self.frame0_sent:
            self._guarded(self._integrate)

    def _tick(self) -> None:
        if self.phase in ('finished', 'failed', 'stopped'):
            return
        if self.signal is not None:
            self._guarded(self._stop, self.signal)
            return
        live = self.metrics_live
        if live is not None and live.gone():
            self._fail(f'the metrics node is gone: its Metrics writer showed no liveliness '
                       f'for {live.silent_s():.1f} s (gone_after_s {live.gone_after_s:g}): '
                       'it crashed or was killed; the run cannot be measured')
            return
        self._guarded(self._policy)

    def _on_metrics_live(self, info: QoSLivelinessChangedInfo) -> None:
        self.metrics_live.changed(info.alive_count)

    def _guarded(self, fn, *args) -> None:
        """Run fn; an unexpected exception fails the run (callbacks must never raise)."""
        try:
            fn(*args)
        except Exception as err:  # noqa: BLE001 - see tf_common.runtime
            if not self.context.ok():
                return            # shutting down (SIGINT/SIGTERM) while publishing
            self._fail(f'internal error: {type(err).__name__}: {err}')

    def _policy(self) -> None:
        now = time.monotonic()
        if now - self.graph_checked >= GRAPH_CHECK_S and self.phase in ('startup', 'running'):
            self.graph_checked = now
            self._check_graph()
            if self.phase == 'failed':
                return
        if self.phase == 'readers':
            readers, hosts = self._missing_readers(), self._missing_hosts()
            missing = readers + hosts
            if not missing:
                self.phase = 'startup'
                self.get_logger().info('WorldState readers present: '
                                       + (', '.join(self.required_readers) or 'none required'))
                none = np.zeros(self.state.n)     # no step led to step 0
                self._publish_state(none, none, world_status(self.n, self.state.n))
                self.lock.begin(0)
            elif now - self.t_start > self.lock.policy.startup_timeout_s:
                what = ([f'WorldState reader {", ".join(readers)}'] if readers else []) + (
                    [f'vehicle host {", ".join(hosts)}'] if hosts else [])
                self._fail(f'startup: no {" and no ".join(what)} after '
                           f'{self.lock.policy.startup_timeout_s:g} s (is it running, with the '
                           'same ROS_DOMAIN_ID?)')
            return
        if self.phase == 'startup' and not self.frame0_sent:
            self._discovery(now)
            return
        if self.phase not in ('startup', 'running'):
            return
        if self.phase == 'running' and self.lock.complete:   # every awaited one dropped
            self._integrate()
            return
        if self.frame0_sent and self.lock.n == 0:
            # an open road with no vehicle on it: nobody to wait for (for up to a tick)
            until = now + TICK_S
            while (self.lock.n == 0 and self.phase in ('startup', 'running')
                   and time.monotonic() < until):
                self._integrate()
            return
        action = self.lock.poll()
        if action is Action.WAIT:
            return
        if action is Action.RESEND:
            if self.k == 0:
                self.get_logger().info(f'step 0: {self.lock.received}/{self.lock.n} '
                                       'vehicles answered: repeating the first frame')
                self._send_frame0('repeat')
            else:
                self.get_logger().warning(
                    f'step {self.k}: no command after {self.lock.policy.step_timeout_s:g} s '
                    f'from vehicle ids {_ids(self.lock.missing_ids())}: frame re-sent '
                    f'({self.lock.resends}/{self.lock.policy.max_resends})')
                self._publish_frame()
        elif action is Action.FALLBACK:
            self.get_logger().warning(
                f'step {self.k}: no command from vehicle ids {_ids(self.lock.missing_ids())} '
                f'after {self.lock.policy.max_resends} re-sends: fallback '
                f'{self.lock.policy.fallback!r} applied')
            self._integrate(fallback=True)
        elif action is Action.FAIL:
            self._policy_fail()

    def _policy_fail(self) -> None:
        self._fail(f'startup: no command for step 0 from vehicle ids '
                   f'{_ids(self.lock.missing_ids())} after '
                   f'{self.lock.policy.startup_timeout_s:g} s ({self.lock.received}/'
                   f'{self.lock.n} '
                   f'answered; V2V readers matched {self.pub_frame.get_subscription_count()}, '
                   f'command writers matched {self.sub_cmd.get_publisher_count()})')

    def _readers_of(self, topic: str) -> set[str]:
        """The nodes with a subscription to ``topic`` in the graph: name and /ns/name."""
        present: set[str] = set()
        for info in self.get_subscriptions_info_by_topic(topic):
            present.add(info.node_name)
            present.add(f'{info.node_namespace.rstrip("/")}/{info.node_name}')
        return present

    def _missing_readers(self) -> list[str]:
        """The required WorldState readers not yet in the graph (all of them while the
        writer has matched fewer readers than are required)."""
        present = self._readers_of(topics.WORLD_STATE)
        missing = [r for r in self.required_readers if r not in present]
        if not missing and self.pub_state.get_subscription_count() < len(self.required_readers):
            return list(self.required_readers)
        return missing

    def _missing_hosts(self) -> list[str]:
        """The required vehicle hosts (node names, or /ns/name) not yet ready: a pool host
        reads BeaconFrame itself once its CAV nodes are made and its kernel loaded."""
        if not self.required_hosts:
            return []
        present = self._readers_of(topics.BEACONS)
        return [h for h in self.required_hosts if h not in present]

    def _check_graph(self) -> None:
        """Fail on two command writers of nodes with one name cav_<id> (the same vehicle id
        twice, seen in the ROS graph before either commands anything)."""
        seen: dict[str, int] = {}
        for info in self.get_publishers_info_by_topic(topics.COMMANDS):
            m = CAV_NAME.fullmatch(info.node_name)
            if m is None:
                continue
            fqn = f'{info.node_namespace.rstrip("/")}/{info.node_name}'
            seen[fqn] = seen.get(fqn, 0) + 1
            if seen[fqn] == 2:
                self._fail(f'duplicate vehicle id {int(m.group(1))}: two command writers of '
                           f'nodes named {fqn} (vehicle ids must be unique across hosts)')
                return

    def _discovery(self, now: float) -> None:
        """Send frame 0 once every vehicle's V2V endpoints are matched (then settled for
        DISCOVERY_SETTLE_S), or once the matched counts stopped growing for
        startup_repeat_s (vehicles are missing: those present answer, the startup timeout
        then lists the others)."""
        counts = (self.pub_frame.get_subscription_count(), self.sub_cmd.get_publisher_count())
        if counts != self.discovery_counts:
            self.discovery_counts, self.discovery_changed = counts, now
        if min(counts) >= self.lock.n:
            if now - self.discovery_changed >= DISCOVERY_SETTLE_S:
                self._send_frame0(f'all V2V endpoints matched: {counts[0]} beacon readers, '
                                  f'{counts[1]} command writers')
        elif now - self.discovery_changed >= self.lock.policy.startup_repeat_s:
            self._send_frame0(f'only {counts[0]} beacon readers and {counts[1]} command '
                              f'writers of {self.lock.n} vehicles matched')
        elif now - self.t_start > self.lock.policy.startup_timeout_s:
            self._policy_fail()

    def _send_frame0(self, why: str) -> None:
        if not self.frame0_sent:
            self.get_logger().info(f'step 0: sending the first frame ({why})')
        self.frame0_sent = True
        self._publish_frame()
        self.lock.sent()

    def _integrate(self, fallback: bool = False) -> None:
        t0 = time.perf_counter()
        if self.prof is not None and self.k > 0:
            self.prof.add('barrier_wait', t0 - self.frame_sent_at)   # frame k -> all commands
        s, sc, n = self.state, self.scenario, self.n
        stopped = incidents.stopped(sc, n, s.vehicle_id, self.k)
        cav = self.driven if self.road_run is None else slice(None, n)
        if fallback or not self.lock.got.all():      # timed out, or dropped vehicles
            fbx, fby = fallback_command(self.lock.policy.fallback, s.vx[cav], s.vy[cav],
                                        self.time_step, sc.strategy.ux_min,
                                        sc.strategy.uy_max)
            ax, ay, fell = self.lock.commands(fbx, fby, replaced=stopped[cav])
        else:
            ax, ay, fell = self.lock.commands(replaced=stopped[cav])
        lk = self.lock
        if lk.rejoined_now:
            self.get_logger().warning(f'step {self.k}: vehicle ids {_ids(lk.rejoined_now)} '
                                      'answered again: back in the barrier')
        if lk.dropped_now:
            self.get_logger().warning(
                f'step {self.k}: vehicle ids {_ids(lk.dropped_now)} fell back '
                f'{lk.policy.drop_after} steps in a row: dropped from the barrier (fallback '
                f'every step until they answer; {int(lk.dropped.sum())} dropped now)')
        if self.road_run is not None:
            fx, fy, status = self._step_open_road(ax, ay, fell)
        else:
            fx, fy, fell_all = np.zeros(s.n), np.zeros(s.n), np.zeros(n, dtype=bool)
            fx[self.driven], fy[self.driven], fell_all[self.driven] = ax, ay, fell
            if self.drivers is not None:
                self.drivers.drive(s, RingOrder.of(s.x), fx, fy)
            cmd = engine.applied(fx, fy)
            if self.stops:
                cmd = incidents.override(cmd, s, stopped, sc)
            new = engine.step(s, cmd, sc)
            engine.observe(self.observers, self.k + 1, s, cmd, new)
            self.state = new
            fx, fy, status = cmd.fx, cmd.fy, world_status(n, s.n, fell_all, stopped)
        self.k += 1
        t1 = time.perf_counter()
        if self.k == 1:
            self.t_step1 = time.monotonic()
            self.phase = 'running'
            self.get_logger().info(f'all {self.lock.n} vehicles answered step 0 '
                                   f'({self.t_step1 - self.t_start:.1f} s after start)')
        self._publish_state(fx, fy, status)
        if self.k >= self.steps:
            self._finish()
            return
        self.lock.begin(self.k)
        self._publish_frame()
        self.frame_sent_at = time.perf_counter()
        if self.prof is not None:
            self.prof.add('integrate', t1 - t0)
            self.prof.add('publish', self.frame_sent_at - t1)
        if self.k % self.log_every == 0:
            self.get_logger().info(f'step {self.k}/{self.steps} ({self._rate():.1f} steps/s)')

    def _step_open_road(self, ax: np.ndarray, ay: np.ndarray, fell: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step of the open road (tf_core.sim.open_road.OpenRoad, the batch engine's
        loop) with the commands of the vehicles on it; the barrier then waits for those on
        the road after it, and the step's entries and exits are announced. Returns the
        WorldState's ax, ay and status of the vehicles after the step (0 and live for
        those that entered)."""
        s, lk = self.state, self.lock
        got = ~fell
        cmd = Commands(fx=ax, fy=ay, changed=lk.changed & got,
                       unsafe_pairs=np.where(got, lk.unsafe, 0))
        pools = self.pools
        for pool, lost in pools.update(s.vehicle_id, got, lk.dropped_now, lk.rejoined_now):
            if lost:
                self.get_logger().warning(
                    f'step {self.k}: pool {pool} ({self.required_hosts[pool]}) is lost: '
                    'none of its vehicles answered and some were dropped; its vehicles '
                    'brake to a stop (fallback), entering ones go to the other pools')
            else:
                self.get_logger().warning(f'step {self.k}: pool {pool} answers again')
        change = self.road_run.step(cmd if s.n else None)
        drivers = self._drivers(change)
        pools.enter(change.entered, change.left, [d != '' for d in drivers])
        new = self.state = self.road_run.state
        self.n = new.n
        if self.recorder is not None:
            rr = self.road_run
            self.recorder.on_road_step(rr.k, new, rr.ring, rr.bounds, rr.ledger)
        lk.change_vehicles(new.vehicle_id)
        queue = self.road_run.measure.queue       # (K + 1, B): each boundary's, each step
        k = self.road_run.k
        if change.left.size or change.entered.size or (queue[k] != queue[k - 1]).any():
            self._publish_entry_exit(change, queue[k], drivers)
        if any(drivers):
            # a CAV started by hand learns its id from EntryExit (reliable), before the
            # frame (best effort) of its first step reaches it
            t0 = time.monotonic()
            if not self.pub_entry_exit.wait_for_all_acked(Duration(seconds=HAND_ACK_S)):
                self.get_logger().warning(
                    f'step {self.k + 1}: not every EntryExit reader acknowledged within '
                    f'{HAND_ACK_S:g} s ({time.monotonic() - t0:.2f} s)')
            for v, d in zip(change.entered.tolist(), drivers):
                if d:
                    self.get_logger().info(f'step {self.k + 1}: {d} entered as vehicle {v}')
        before = np.searchsorted(s.vehicle_id, new.vehicle_id)
        stayed = np.isin(new.vehicle_id, s.vehicle_id)
        fx, fy = np.zeros(new.n), np.zeros(new.n)
        fx[stayed], fy[stayed] = ax[before[stayed]], ay[before[stayed]]
        fell_new = np.zeros(new.n, dtype=bool)
        fell_new[stayed] = fell[before[stayed]]
        return fx, fy, world_status(new.n, new.n, fell_new)

    def _drivers(self, change) -> list[str]:
        """Who drives each entered vehicle: a hand-started CAV's sender, else ''."""
        origin = self.road_run.ledger.origin
        return [self.hand.pop((origin[v], a), '') for v, a in
                zip(change.entered.tolist(), change.arrival.tolist())]

    def _on_request_entry(self, req: RequestEntry.Request,
                          res: RequestEntry.Response) -> RequestEntry.Response:
        """A CAV started by hand asks to enter (tf_msgs/srv/RequestEntry)."""
        res.step = self.k + 1
        names = [b.name for b in self.road_run.bounds]
        why = ''
        if req.entry not in names:
            why = f'entry={req.entry!r} is invalid: accepted are ' + ', '.join(names)
        elif not (req.length > 0 and req.width > 0 and req.desired_speed > 0):
            why = (f'length={req.length!r}, width={req.width!r}, desired_speed='
                   f'{req.desired_speed!r} are invalid: accepted range is > 0 each')
        elif self.phase not in ('readers', 'startup', 'running') or self.k + 1 >= self.steps:
            why = f'the run is over (step {self.k} of {self.steps})'
        elif req.sender in self.asked:
            why = f'{req.sender} asked already'
        if why:
            res.accepted, res.reason = False, why
            self.get_logger().warning(f'entry refused to {req.sender!r}: {why}')
            return res
        b = names.index(req.entry)
        index, res.ahead = self.road_run.add_arrival(b, req.length, req.width,
                                                     req.desired_speed)
        self.hand[(b, index)] = req.sender
        self.asked.add(req.sender)
        res.accepted, res.reason = True, ''
        self.get_logger().info(f'step {self.k}: {req.sender} joins the {req.entry} queue '
                               f'({res.ahead} before it)')
        return res

    def _publish_entry_exit(self, change, queued: np.ndarray, drivers: list[str]) -> None:
        m, s, ledger = EntryExit(), self.state, self.road_run.ledger
        m.header.frame_id = FRAME_ID
        m.header.stamp = stamp(self.k + 1, self.time_step_ns)
        m.step = self.k + 1
        entered = change.entered
        rows = np.searchsorted(s.vehicle_id, entered)
        names = [b.name for b in self.road_run.bounds]
        m.entered_id = u32(entered)
        m.entered_at = [names[ledger.origin[v]] for v in entered.tolist()]
        for name in ('x', 'y', 'vx', 'length', 'width', 'desired_speed'):
            setattr(m, name, f64(getattr(s, name)[rows]))
        m.driver = drivers
        m.left_id, m.left_x = u32(change.left), f64(change.left_x)
        m.boundary, m.queued = names, u32(queued)
        self.pub_entry_exit.publish(m)

    def _rate(self) -> float:
        if self.t_step1 is None or self.k <= 1:
            return float('nan')
        return (self.k - 1) / max(time.monotonic() - self.t_step1, 1e-9)

    def _finish(self) -> None:
        self.phase = 'finished'
        # Every WorldState reader has the last state before the hosts hear of the end. A
        # host that hears FINISHED destroys its command writers, and a reader drops what it
        # has not yet taken in of a writer that is gone: a recorder behind by 20 steps lost
        # the commands of those steps (tests/e2e/test_record_replay.py). A reader that has
        # the last state has taken in what was sent to it before it was sent.
        if not self.pub_state.wait_for_all_acked(Duration(seconds=END_ACK_S)):
            self.get_logger().warning('not every WorldState reader acknowledged the last '
                                      f'step within {END_ACK_S:g} s')
        self._publish_event(RunEvent.EVENT_FINISHED)
        if self.recorder is not None:
            self._write_npz()
        c = self.lock.counters
        self.get_logger().info(
            f'done: {self.steps} steps ({self._rate():.1f} steps/s), crashes '
            f'{self.monitor.crashes}, road exits {self.monitor.road_exits}, fallback '
            f'{c.fallback}, late {c.late}, rejected {c.rejected}, resends {c.frame_resends}, '
            f'startup repeats answered {c.startup_repeats}, re-sent frames answered again '
            f'{c.resend_answers}, dropped {c.dropped}, rejoined {c.rejoined} (rejected: '
            f'wrong step {c.rejected_wrong_step}, duplicate {c.rejected_duplicate}, '
            f'non-finite {c.rejected_non_finite}, unknown vehicle '
            f'{c.rejected_unknown_vehicle})')
        if self.road_run is not None:
            self._log_open_road()
        if self.causes is not None:
            self.get_logger().info(f'crashes caused by a CAV {self.causes.by_cav}, by a '
                                   f'human {self.causes.by_human} ('
                                   f'{self.driven.size} CAVs, {self.n - self.driven.size} '
                                   'humans)')
        if self.prof is not None:
            self.get_logger().info('profile ' + self.prof.as_json(node='world', n=self.n,
                                                                 steps=self.steps))
        if not self.pub_event.wait_for_all_acked(Duration(seconds=END_ACK_S)):
            self.get_logger().warning('not every RunEvent reader acknowledged the end')
        resolve(self.done, EXIT_OK)

    def _log_open_road(self) -> None:
        """The open road's result, as ``python -m tf_core.run`` prints it for the same
        options: its counts, then ``flow_veh_h=<value>`` (the last line)."""
        r = self.road_run.result()
        self.get_logger().info(f'{r.scenario} seed={r.seed} K={r.steps}: {r.counts_text()}')
        if self.result:
            write_road_result(self.result, r)
            self.get_logger().info(f'result written to {self.result}')
        self.get_logger().info(f'flow_veh_h={r.flow_veh_h}')

    def _stop(self, signum: int) -> None:
        """SIGINT/SIGTERM: tell everyone the run is stopped, then exit 128 + signum."""
        self.phase = 'stopped'
        name = signal_name(signum)
        self._publish_event(RunEvent.EVENT_STOPPED, f'world stopped by {name}')
        self.get_logger().warning(f'stopped by {name} at step {self.k} of {self.steps}: '
                                  'RunEvent STOPPED sent; exiting')
        for pub in (self.pub_event, self.pub_state):
            pub.wait_for_all_acked(Duration(seconds=STOP_ACK_S))
        resolve(self.done, exit_on_signal(signum))

    def _fail(self, why: str) -> None:
        if self.phase in ('failed', 'finished', 'stopped'):
            return
        self.phase = 'failed'
        self.failure = why
        self.get_logger().error(why)
        self._publish_event(RunEvent.EVENT_FAILED, why)
        self.pub_event.wait_for_all_acked(Duration(seconds=STOP_ACK_S))
        resolve(self.done, EXIT_FAILURE)

    # --- trajectory dump -----------------------------------------------------------------
    def _write_npz(self) -> None:
        path = self.dump_npz
        tmp = f'{path}.tmp{os.getpid()}.npz'
        if self.open:
            arrays = self.recorder.arrays()
            ids = np.arange(arrays['x'].shape[1])
        else:
            arrays, ids = self.recorder.arrays, self.state.vehicle_id
        np.savez(tmp, vehicle_id=ids, **arrays)
        os.replace(tmp, path)
        self.get_logger().info(f'trajectories written to {path}')


HAND = 255   # the frame's pool of a vehicle that a CAV started by hand drives


class Pools:
    """Which vehicle host pool drives each vehicle of an open road (the frame's ``pool``).

    Pool i is host i of the world's ``required_hosts`` (P of them). An entering vehicle
    goes to pool id % P, or, when that pool is lost, to the next live one; it stays there.
    A pool is lost when some of its vehicles were dropped from the barrier (rule 4 of
    tf_world/lockstep.py) in a step in which none of its vehicles answered (its host is
    gone or stalled), and live again when one of its vehicles is re-admitted. With P = 0
    (no required hosts) every vehicle is pool 0 and no pool is ever lost.
    """

    def __init__(self, count: int) -> None:
        self.count = count
        self.lost: set[int] = set()
        self.pool: dict[int, int] = {}

    def of(self, ids: np.ndarray) -> np.ndarray:
        """(n,) uint8: the pools of the vehicles ``ids``."""
        return np.array([self.pool[v] for v in ids.tolist()], dtype=np.uint8)

    def enter(self, entered: np.ndarray, left: np.ndarray, by_hand: list[bool]) -> None:
        """Give the entered vehicles their pools (HAND for those a CAV started by hand
        drives); forget those that left."""
        for v in left.tolist():
            self.pool.pop(v, None)
        for v, hand in zip(entered.tolist(), by_hand):
            self.pool[v] = HAND if hand else self._live(v % self.count if self.count else 0)

    def _live(self, first: int) -> int:
        for j in range(self.count):
            if (first + j) % self.count not in self.lost:
                return (first + j) % self.count
        return first

    def update(self, ids: np.ndarray, got: np.ndarray, dropped: list[int],
               rejoined: list[int]) -> list[tuple[int, bool]]:
        """A step's barrier result (the vehicles ``ids``, who answered, who was dropped
        and re-admitted): the pools that became lost (True) or live again (False)."""
        changes = []
        for v in rejoined:
            p = self.pool.get(v)
            if p in self.lost:
                self.lost.discard(p)
                changes.append((p, False))
        answered = {self.pool[v] for v in ids[got].tolist()}
        for p in sorted({self.pool[v] for v in dropped if v in self.pool} - {HAND}):
            if p not in answered and p not in self.lost and self.count:
                self.lost.add(p)
                changes.append((p, True))
        return changes


def open_road_scenario(scenario: Scenario, node: Node, texts: list[str], lane_drop: bool,
                       upstream: str, ramps: list[str]) -> Scenario:
    """The scenario of an open road with the demand of ``upstream`` and ``ramps`` (the
    preset's where empty); NodeParameterError for a bad demand or what only a ring has."""
    given = given_overrides(node)
    for name, bad in (('vehicles', 'vehicles' in given), ('incidents', bool(texts)),
                      ('lane_drop', lane_drop)):
        if bad:
            raise NodeParameterError(
                f'{name} is invalid on an open road (scenario={scenario.name!r}): accepted '
                'only on a ring; an open road\'s vehicles come from its demand '
                '(docs/roads.md)')
    try:
        return scenario.replace(demand=demand_of(upstream, ramps))
    except ParameterError as err:
        name = 'ramps' if ramps and 'ramp' in str(err) else 'upstream'
        raise NodeParameterError(f'{name}={(ramps if name == "ramps" else upstream)!r} is '
                                 'invalid: ' + accepted_after(err)) from None


ROAD_RESULT = ('scenario', 'seed', 'steps', 'arrived', 'entered', 'left', 'present',
               'queued', 'crashes', 'road_exits', 'unsafe_pairs', 'filter_changed_share',
               'vehicle_steps', 'flow_veh_h')


def write_road_result(path: str, r) -> None:
    """An open road's result (tf_core.sim.open_road.OpenRunResult) as a one-row CSV (the
    boundaries' counts summed), written whole or not at all."""
    values = {name: getattr(r, name) for name in ROAD_RESULT}
    for name in ('arrived', 'entered', 'queued'):
        values[name] = sum(values[name])
    tmp = f'{path}.tmp{os.getpid()}'
    with open(tmp, 'w', newline='') as fh:
        writer = csv.DictWriter(fh, fieldnames=ROAD_RESULT)
        writer.writeheader()
        writer.writerow(values)
    os.replace(tmp, path)


def _vehicles(m: BeaconFrame | WorldState, s) -> None:
    """The vehicles' ids and sizes of the message (the state's)."""
    m.vehicle_id = u32(s.vehicle_id)
    m.length, m.width, m.desired_speed = f64(s.length), f64(s.width), f64(s.desired_speed)


def with_incidents(scenario: Scenario, n: int, texts: list[str], lane_drop: bool) -> Scenario:
    """The scenario with the incidents ``texts`` (STEP:ID[,ID...] each) and the lane-drop
    block: the command lines' options (tf_core.sim.options), checked against the n
    vehicles (tf_core.sim.incidents.check); NodeParameterError otherwise."""
    try:
        out = scenario.replace(**incidents_of(
            argparse.Namespace(incident=texts, lane_drop=lane_drop), scenario.road))
        incidents.check(out, n)
    except ParameterError as err:
        raise NodeParameterError(f'incidents={texts!r} is invalid: '
                                 + accepted_after(err)) from None
    return out


def _ids(ids: list[int], limit: int = 20) -> str:
    """A list of ids for a log line (the first ``limit`` and a count)."""
    if len(ids) <= limit:
        return str(ids)
    return f'{ids[:limit]} and {len(ids) - limit} more'


def _note_signal(node: WorldNode, signum: int) -> None:
    """SIGINT/SIGTERM: the policy timer stops the run (tells everyone, then exits)."""
    node.signal = signum


def main(args: list[str] | None = None) -> int:
    return run_main('world', lambda done: WorldNode(done=done), _note_signal, args)


if __name__ == '__main__':
    sys.exit(main())
