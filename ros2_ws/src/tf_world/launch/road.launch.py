"""One distributed TrafficFluid run on an open road (docs/roads.md), as
``scripts/launch_ring.sh --scenario <road>`` starts it: the world, P ``vehicle_host``
processes whose pools of CAV nodes take the vehicles as they enter, and the markers.

    ros2 launch tf_world road.launch.py scenario:=motorway_onramp steps:=2500 \\
        upstream:=0:8500,240:8500,241:0 ramps:=0:1500,240:1500,241:0
    ros2 launch tf_world road.launch.py --show-args

The launch arguments are the launch script's options for an open road (``--ramp`` is
``ramps``, several separated by ";"); each node checks its own parameters (one clear
line, exit 2). The run ends as the launch script's does: the world's end of run reaches
every node, the world writes the run's result to ``result`` and exits, the hosts exit by
themselves, and then the launch shuts down (the markers node with it), printing its last
line ``flow_veh_h=<value>``, what ``python -m tf_core.run`` prints for the same options.
A world that fails ends the launch at once.
"""

import csv
import functools
import os
import tempfile

from launch.actions import EmitEvent, LogInfo, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch_ros.actions import Node
from tf_common.pools import pool_size
from tf_core.params import load_scenario, road_family
from tf_core.sim.options import demand_of
from tf_world.launch_file import describe

# name -> (default, description): the launch script's options on an open road
ARGUMENTS = {
    'scenario': ('motorway_onramp', 'open-road preset (tf_core.params.road_names())'),
    'family': ('', "preset family [the road's own]"),
    'steps': ('0', "steps of the run; 0 = the scenario's"),
    'seed': ('1', 'seed of the arrivals'),
    'safety': ('filter', 'none, layer or filter (docs/safety.md)'),
    'processes': ('2', 'vehicle_host processes, one pool each'),
    'pool': ('0', "CAV nodes per host at the start; 0 = from the demand's peak"),
    'upstream': ('', "the upstream demand, Q or T:Q,... (s, veh/h) [the preset's]"),
    'ramps': ('', "the on-ramps' demands, several separated by ';' [the preset's]"),
    'road_length': ('0', "the road's length, m; 0 = the preset's"),
    'result': ('', "CSV file for the run's result [a new /tmp/tf_road.XXXXXX/result.csv]"),
    'markers': ('true', 'publish /trafficfluid/markers (RViz2/Foxglove)'),
    'markers_rate': ('5.0', 'MarkerArray rate, Hz'),
    'v2v_reliability': ('best_effort', 'best_effort or reliable, QoS of beacons and commands'),
    'executor': ('events', 'events or single, executor of every node'),
    'startup_timeout': ('60', 'seconds for the hosts and the first step'),
}


def _nodes(context):
    """The run's nodes and its end, from the launch arguments' values."""
    arg = {name: context.launch_configurations[name] for name in ARGUMENTS}
    processes, startup = int(arg['processes']), int(arg['startup_timeout'])
    family = arg['family'] or road_family(arg['scenario'])
    ramps = [t.strip() for t in arg['ramps'].split(';') if t.strip()]
    length = float(arg['road_length'])
    scenario = load_scenario(arg['scenario'], family)
    if length:
        scenario = scenario.replace(road={'length': length})
    pool = int(arg['pool']) or pool_size(
        scenario.replace(demand=demand_of(arg['upstream'], ramps)), processes)
    result = arg['result'] or os.path.join(tempfile.mkdtemp(prefix='tf_road.'), 'result.csv')
    if os.path.exists(result):
        os.remove(result)
    common = {'scenario': arg['scenario'], 'family': family, 'safety': arg['safety'],
              'v2v_reliability': arg['v2v_reliability'], 'executor': arg['executor'],
              **({'road_length': length} if length else {})}
    hosts = [f'vehicle_host_{h}' for h in range(processes)]
    world_params = {'seed': int(arg['seed']), 'steps': int(arg['steps']),
                    'required_state_readers': [''], 'required_hosts': hosts,
                    'startup_timeout_s': float(startup), 'result': result, **common}
    if arg['upstream']:
        world_params['upstream'] = arg['upstream']
    if ramps:
        world_params['ramps'] = ramps
    world = Node(package='tf_world', executable='world', name='world', output='screen',
                 parameters=[world_params])
    actions = [world]
    for h, name in enumerate(hosts):
        actions.append(Node(package='tf_vehicle', executable='vehicle_host', name=name,
                            output='screen',
                            parameters=[{'pool': pool, 'pool_index': h, 'use_sim_time': True,
                                         'frame_timeout_s': float(startup + 60),
                                         **common}]))
    if arg['markers'].lower() == 'true':
        actions.append(Node(package='tf_metrics', executable='markers_node', name='markers',
                            output='screen',
                            parameters=[{'rate_hz': float(arg['markers_rate']),
                                         'style': 'cube_lists'}]))

    ended: dict[str, int] = {}

    def node_ended(name, event, _context):
        ended[name] = event.returncode
        if name == 'world' and event.returncode != 0:
            return [LogInfo(msg=f'world exited with status {event.returncode}'),
                    EmitEvent(event=Shutdown(reason='the world failed'))]
        if 'world' not in ended or len(ended) < 1 + len(hosts):
            return None        # the hosts end on the world's end-of-run event, by themselves
        if not os.path.isfile(result):
            return [LogInfo(msg=f'no result in {result}'),
                    EmitEvent(event=Shutdown(reason='the world wrote no result'))]
        with open(result) as fh:
            row = next(csv.DictReader(fh))
        print(f'[road.launch.py] {row["scenario"]} seed={row["seed"]} K={row["steps"]}: '
              f'entered {row["entered"]}, left {row["left"]}, crashes {row["crashes"]}; '
              f'result {result}', flush=True)
        print(f'flow_veh_h={row["flow_veh_h"]}', flush=True)
        return [EmitEvent(event=Shutdown(reason='the run ended'))]

    ends = [RegisterEventHandler(OnProcessExit(target_action=node,
                                               on_exit=functools.partial(node_ended, name)))
            for node, name in zip(actions, ['world', *hosts])]   # the world, then the hosts
    return actions + ends


def generate_launch_description():
    return describe(ARGUMENTS, _nodes)
