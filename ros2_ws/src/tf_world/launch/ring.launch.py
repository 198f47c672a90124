"""One distributed TrafficFluid run on the ring, as ``scripts/launch_ring.sh`` starts it:
the world, the metrics node, the markers and N CAVs over P ``vehicle_host`` processes.

    ros2 launch tf_world ring.launch.py vehicles:=150 scenario:=nominal_nudging steps:=600
    ros2 launch tf_world ring.launch.py vehicles:=100 family:=authors2019+passing \\
        incidents:=300:0
    ros2 launch tf_world ring.launch.py --show-args

The launch arguments are the launch script's options (``--v2v-loss 0.3`` is
``v2v_loss:=0.3``); each node checks its own parameters (one clear line, exit 2). The
run ends as the launch script's does: the world's end of run reaches every node (the
CAVs exit by themselves), the metrics node writes the FD point to ``result`` and exits,
and then the launch shuts down, printing the point's last line ``flow_veh_h=<value>``.
A node that fails ends the launch with its status.
"""

import csv
import os
import tempfile

from launch.actions import EmitEvent, LogInfo, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch_ros.actions import Node
from tf_common.node_params import RADIO_DESCRIPTIONS, RADIO_PARAMS
from tf_common.status import EXIT_RUN_FAILED
from tf_world.launch_file import describe

# name -> (default, description): the launch script's options, its defaults
ARGUMENTS = {
    'vehicles': ('150', 'number of vehicles n'),
    'scenario': ('nominal_nudging', 'preset scenario'),
    'family': ('paper', 'preset family (tf_core.params.family_names())'),
    'steps': ('0', "steps of the run; 0 = the scenario's"),
    'window': ('0', "flow window in steps; 0 = the scenario's, capped at K"),
    'seed': ('1', 'seed of the initial state'),
    'safety': ('filter', 'none, layer or filter (docs/safety.md)'),
    'processes': ('2', 'vehicle_host processes, vehicles split in contiguous blocks'),
    'result': ('', 'CSV file for the FD point [a new /tmp/tf_ring.XXXXXX/result.csv]'),
    'markers': ('true', 'publish /trafficfluid/markers (RViz2/Foxglove)'),
    'markers_rate': ('5.0', 'MarkerArray rate, Hz'),
    'v2v_reliability': ('best_effort', 'best_effort or reliable, QoS of beacons and commands'),
    'executor': ('events', 'events or single, executor of every node'),
    'shared_evaluation': ('true', 'a host evaluates its CAVs in one call'),
    'startup_timeout': ('60', 'seconds for discovery and the step-0 handshake'),
    'incidents': ('', 'STEP:ID[,ID...] breakdowns, several separated by ";"'),
    'lane_drop': ('false', "the authors' lane-drop block"),
    'cav_share': ('1.0', "the CAVs' share, the rest human drivers (the world drives them)"),
    'truck_share': ('0.0', "the trucks' share"),
    'emergency': ('0', 'this many of the CAV cars are emergency vehicles'),
    **{name: (str(default), RADIO_DESCRIPTIONS[name])
       for name, (_, default, _, _) in RADIO_PARAMS.items()},
}


def _nodes(context):
    """The run's nodes and its end, from the launch arguments' values."""
    arg = {name: context.launch_configurations[name] for name in ARGUMENTS}
    vehicles, processes = int(arg['vehicles']), int(arg['processes'])
    startup = int(arg['startup_timeout'])
    result = arg['result'] or os.path.join(tempfile.mkdtemp(prefix='tf_ring.'), 'result.csv')
    if os.path.exists(result):
        os.remove(result)
    common = {'scenario': arg['scenario'], 'family': arg['family'],
              'safety': arg['safety'], 'v2v_reliability': arg['v2v_reliability'],
              'executor': arg['executor']}
    for name, (_, default, kind, _) in RADIO_PARAMS.items():
        if kind(arg[name]) != default:
            common[name] = kind(arg[name])
    traffic = {'cav_share': float(arg['cav_share']), 'truck_share': float(arg['truck_share']),
               'emergency': int(arg['emergency'])}
    if traffic != {'cav_share': 1.0, 'truck_share': 0.0, 'emergency': 0}:
        common.update(traffic)
    incidents = [t.strip() for t in arg['incidents'].split(';') if t.strip()]
    world_params = {'vehicles': vehicles, 'seed': int(arg['seed']),
                    'steps': int(arg['steps']), 'window': int(arg['window']),
                    'required_state_readers': ['metrics'], 'startup_timeout_s': float(startup),
                    'lane_drop': arg['lane_drop'].lower() == 'true', **common}
    if incidents:
        world_params['incidents'] = incidents
    world = Node(package='tf_world', executable='world', name='world', output='screen',
                 parameters=[world_params])
    metrics = Node(package='tf_metrics', executable='metrics', name='metrics',
                   output='screen', parameters=[{'result': result,
                                                 'executor': arg['executor']}])
    blocks = _blocks(arg, vehicles, processes, traffic)
    hosts = [Node(package='tf_vehicle', executable='vehicle_host', name=f'vehicle_host_{h}',
                  output='screen',
                  parameters=[{**which, 'shared_evaluation':
                               arg['shared_evaluation'].lower() == 'true',
                               'use_sim_time': True, 'frame_timeout_s': float(startup + 60),
                               **common}])
             for h, which in enumerate(blocks)]
    actions = [metrics, world, *hosts]
    if arg['markers'].lower() == 'true':
        actions.append(Node(package='tf_metrics', executable='markers_node', name='markers',
                            output='screen',
                            parameters=[{'rate_hz': float(arg['markers_rate']),
                                         'style': 'cube_lists'}]))

    ended = set()

    def world_ended(event, _context):
        ended.add('world')
        if event.returncode != 0:
            return [LogInfo(msg=f'world exited with status {event.returncode}'),
                    EmitEvent(event=Shutdown(reason='the world failed'))]
        return _end_if_done()

    def metrics_ended(event, _context):
        ended.add('metrics')
        if event.returncode == EXIT_RUN_FAILED and 'world' not in ended:
            return None    # it followed the world's failure: the world's exit reports it
        if event.returncode != 0 or not os.path.isfile(result):
            return [LogInfo(msg=f'metrics exited with status {event.returncode}, no '
                                f'result in {result}'),
                    EmitEvent(event=Shutdown(reason='the metrics node failed'))]
        with open(result) as fh:
            row = next(csv.DictReader(fh))
        print(f'[ring.launch.py] {row["scenario"]} n={row["n"]} seed={row["seed"]} '
              f'K={row["steps"]}: result {result}', flush=True)
        return _end_if_done()

    def _end_if_done():
        # the world and the metrics node both ended by themselves: the run is over (the
        # CAVs have their end-of-run event; the markers node is stopped)
        if ended != {'world', 'metrics'}:
            return None
        with open(result) as fh:
            print(f'flow_veh_h={next(csv.DictReader(fh))["flow_veh_h"]}', flush=True)
        return [EmitEvent(event=Shutdown(reason='the run ended'))]

    actions += [RegisterEventHandler(OnProcessExit(target_action=world, on_exit=world_ended)),
                RegisterEventHandler(OnProcessExit(target_action=metrics,
                                                   on_exit=metrics_ended))]
    return actions


def _blocks(arg, vehicles: int, processes: int, traffic: dict) -> list[dict]:
    """Each host's vehicles, as launch_ring.sh splits them: contiguous blocks of ids; with
    human drivers, blocks of the CAVs' ids (tf_core.sim.kinds, as the world draws them),
    at most one host per CAV. A mixed traffic the scenario refuses: blocks of ids with the
    world's n and seed, and the nodes say why."""
    if traffic['cav_share'] < 1.0:
        from tf_core.params import ParameterError, load_scenario
        from tf_core.sim import kinds
        seed = int(arg['seed'])
        try:
            scenario = load_scenario(arg['scenario'], arg['family'],
                                     strategy={'safety': arg['safety']}, traffic=traffic)
            cavs = kinds.cav_ids(scenario, vehicles, seed)
        except (ParameterError, ValueError):
            cavs = None
        if cavs is not None:
            hosts = min(processes, len(cavs))
            return [{'vehicle_ids': cavs[len(cavs) * h // hosts:len(cavs) * (h + 1) // hosts],
                     'vehicles': vehicles, 'seed': seed} for h in range(hosts)]
    out, first = [], 0
    for h in range(processes):
        count = vehicles * (h + 1) // processes - first
        out.append({'first_id': first, 'count': count})
        first += count
    if traffic['cav_share'] < 1.0:
        for block in out:
            block.update(vehicles=vehicles, seed=int(arg['seed']))
    return out


def generate_launch_description():
    return describe(ARGUMENTS, _nodes)
