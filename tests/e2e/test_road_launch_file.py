"""tf_world's road.launch.py: the launch script's open-road options as launch arguments,
the same nodes with the same parameters, and its end: the world's result's flow as the
last line. Loaded against the recording stand-ins of test_ring_launch_file.py (`launch`
and `launch_ros` are not on PyPI)."""

from __future__ import annotations

import re
import subprocess
import types

from tf_common.pools import pool_size
from tf_core.params import load_scenario

from .test_ring_launch_file import ROOT, SCRIPT, _launched, _load_with_stand_ins, _nodes

LAUNCH_FILE = ROOT / 'ros2_ws/src/tf_world/launch/road.launch.py'
# the script's open-road options and their launch arguments (the rest are the ring's or
# the script's own, as in test_ring_launch_file.py)
OPEN_ROAD = {'scenario': 'scenario', 'family': 'family', 'steps': 'steps', 'seed': 'seed',
             'safety': 'safety', 'processes': 'processes', 'pool': 'pool',
             'upstream': 'upstream', 'ramp': 'ramps', 'road-length': 'road_length',
             'no-markers': 'markers',
             'markers-rate': 'markers_rate', 'v2v-reliability': 'v2v_reliability',
             'executor': 'executor', 'startup-timeout': 'startup_timeout'}


def test_the_open_road_options_of_the_launch_script_are_launch_arguments(monkeypatch):
    mod = _load_with_stand_ins(monkeypatch, LAUNCH_FILE)
    usage = subprocess.run(['bash', str(SCRIPT), '--help'], capture_output=True, text=True,
                           check=True).stdout
    options = set(re.findall(r'^\s+--([a-z0-9-]+)', usage, re.M))
    assert set(OPEN_ROAD) <= options
    assert set(OPEN_ROAD.values()) | {'result'} == set(mod.ARGUMENTS)


def test_the_nodes_and_their_parameters_are_the_launch_scripts(monkeypatch, tmp_path):
    mod = _load_with_stand_ins(monkeypatch, LAUNCH_FILE)
    actions = _launched(mod, tmp_path, processes=3, steps=900, seed=4,
                        upstream='0:4500,40:4500,41:0', ramps='0:900,40:900,41:0')
    nodes = _nodes(actions)
    hosts = [f'vehicle_host_{h}' for h in range(3)]
    assert set(nodes) == {'world', 'markers', *hosts}
    (world,) = nodes['world']['parameters']
    assert world['required_hosts'] == hosts and world['required_state_readers'] == ['']
    assert (world['steps'], world['seed'], world['upstream'], world['ramps']) == (
        900, 4, '0:4500,40:4500,41:0', ['0:900,40:900,41:0'])
    assert world['family'] == 'authors2019+passing'          # the road's own
    assert world['result'] == str(tmp_path / 'result.csv')
    s = load_scenario('motorway_onramp', 'authors2019+passing', demand={
        'upstream': [[0, 4500], [40, 4500], [41, 0]], 'ramps': [[[0, 900], [40, 900],
                                                                 [41, 0]]]})
    pools = [nodes[h]['parameters'][0] for h in hosts]
    assert [(p['pool'], p['pool_index']) for p in pools] == [(pool_size(s, 3), h)
                                                             for h in range(3)]
    assert all(p['family'] == 'authors2019+passing' and p['use_sim_time'] for p in pools)
    handlers = [a for a in actions if type(a).__name__ == 'RegisterEventHandler']
    assert len(handlers) == 4                                 # the world's end, the hosts'


def test_the_end_prints_the_worlds_flow_last(monkeypatch, tmp_path, capsys):
    mod = _load_with_stand_ins(monkeypatch, LAUNCH_FILE)
    actions = _launched(mod, tmp_path, pool=7, markers='false')
    assert _nodes(actions)['vehicle_host_0']['parameters'][0]['pool'] == 7
    world, *hosts = [a.args[0].kwargs['on_exit'] for a in actions
                     if type(a).__name__ == 'RegisterEventHandler']
    (tmp_path / 'result.csv').write_text('scenario,seed,steps,entered,left,crashes,'
                                         'flow_veh_h\nmotorway_onramp,1,10,3,2,0,720.0\n')
    ok = types.SimpleNamespace(returncode=0)
    assert hosts[0](ok, None) is None and world(ok, None) is None   # host 1 still runs
    (shutdown,) = hosts[1](ok, None)
    assert type(shutdown).__name__ == 'EmitEvent'
    assert capsys.readouterr().out.rstrip().splitlines()[-1] == 'flow_veh_h=720.0'
    failed = world(types.SimpleNamespace(returncode=1), None)
    assert [type(a).__name__ for a in failed] == ['LogInfo', 'EmitEvent']
