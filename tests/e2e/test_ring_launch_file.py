"""tf_world's ring.launch.py: the launch script's options as launch arguments, the same
nodes with the same parameters, and (where `launch` and `launch_ros` are installed, as on
a ROS 2 install) the same FD point as the batch engine.

`launch` and `launch_ros` are not on PyPI: without them the file is loaded against
recording stand-ins of the few classes it uses, and what it would launch is checked."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from tf_common.status import EXIT_RUN_FAILED

ROOT = Path(__file__).resolve().parents[2]
LAUNCH_FILE = ROOT / 'ros2_ws/src/tf_world/launch/ring.launch.py'
SCRIPT = ROOT / 'scripts/launch_ring.sh'
# options of the launch script that are no run setting a launch file needs: its own
# logging and process handling, recording, hand-started extras (ros2 launch has its own)
SCRIPT_ONLY = {'raw-strategy', 'domain-id', 'log-dir', 'dump-npz', 'record', 'state-reader',
               'storage', 'profile', 'extra-vehicle', 'world-param', 'quiet', 'help',
               # open roads: the script's, not the ring's launch file
               'upstream', 'ramp', 'pool', 'road-length'}
# launch script option -> launch argument, where the name differs
RENAMED = {'incident': 'incidents', 'startup-timeout': 'startup_timeout',
           'no-markers': 'markers', 'no-shared-evaluation': 'shared_evaluation'}


class _Recorded:
    """A stand-in of a launch class: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _load_with_stand_ins(monkeypatch, path=LAUNCH_FILE):
    names = {'launch': ['LaunchDescription'],
             'launch.actions': ['DeclareLaunchArgument', 'EmitEvent', 'LogInfo',
                                'OpaqueFunction', 'RegisterEventHandler',
                                'SetEnvironmentVariable'],
             'launch.event_handlers': ['OnProcessExit'], 'launch.events': ['Shutdown'],
             'launch_ros': [], 'launch_ros.actions': ['Node']}
    for module, classes in names.items():
        fake = types.ModuleType(module)
        for cls in classes:
            setattr(fake, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module, fake)
    spec = importlib.util.spec_from_file_location(path.stem.replace(".", "_"), path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _launched(mod, tmp_path, **given):
    """The actions the file's OpaqueFunction returns for the given launch arguments."""
    values = {name: default for name, (default, _) in mod.ARGUMENTS.items()}
    values['result'] = str(tmp_path / 'result.csv')
    values.update({k: str(v) for k, v in given.items()})
    context = types.SimpleNamespace(launch_configurations=values)
    described = mod.generate_launch_description()
    (opaque,) = [a for a in described.args[0] if type(a).__name__ == 'OpaqueFunction']
    return opaque.kwargs['function'](context)


def _nodes(actions):
    return {a.kwargs['name']: a.kwargs for a in actions if type(a).__name__ == 'Node'}


def test_every_run_option_of_the_launch_script_is_a_launch_argument(monkeypatch):
    mod = _load_with_stand_ins(monkeypatch)
    usage = subprocess.run(['bash', str(SCRIPT), '--help'], capture_output=True, text=True,
                           check=True).stdout
    options = set(re.findall(r'^\s+--([a-z0-9-]+)', usage, re.M))
    assert {'vehicles', 'family', 'v2v-loss', 'lane-drop'} <= options
    wanted = {RENAMED.get(o, o.replace('-', '_')) for o in options - SCRIPT_ONLY}
    missing = wanted - set(mod.ARGUMENTS)
    assert not missing, f'launch arguments missing for {sorted(missing)}'


def test_the_nodes_and_their_parameters_are_the_launch_scripts(monkeypatch, tmp_path):
    mod = _load_with_stand_ins(monkeypatch)
    actions = _launched(mod, tmp_path, vehicles=7, processes=3, family='authors2019+passing',
                        steps=120, seed=4, v2v_loss=0.3, incidents='50:0;60:2,3',
                        lane_drop='true', markers='false')
    nodes = _nodes(actions)
    assert set(nodes) == {'world', 'metrics', 'vehicle_host_0', 'vehicle_host_1',
                          'vehicle_host_2'}
    (world,) = nodes['world']['parameters']
    assert world['vehicles'] == 7 and world['seed'] == 4 and world['steps'] == 120
    assert world['incidents'] == ['50:0', '60:2,3'] and world['lane_drop'] is True
    assert world['family'] == 'authors2019+passing' and world['v2v_loss'] == 0.3
    assert 'v2v_latency' not in world          # the nodes' own defaults where not given
    hosts = [nodes[f'vehicle_host_{h}']['parameters'][0] for h in range(3)]
    # the launch script's contiguous blocks: count = n (h + 1) / P - first
    assert [(p['first_id'], p['count']) for p in hosts] == [(0, 2), (2, 2), (4, 3)]
    assert all(p['v2v_loss'] == 0.3 and p['use_sim_time'] for p in hosts)
    assert nodes['metrics']['parameters'][0]['result'] == str(tmp_path / 'result.csv')
    handlers = [a for a in actions if type(a).__name__ == 'RegisterEventHandler']
    assert len(handlers) == 2                   # the world's end and the metrics node's


def test_mixed_traffic_gives_the_hosts_the_cavs_ids(monkeypatch, tmp_path):
    """As launch_ring.sh: the run's traffic goes to every node, and the hosts get the
    CAVs' ids in blocks (the world drives the humans)."""
    from tf_core.model.kernel import HUMAN
    from tf_core.params import load_scenario
    from tf_core.sim import kinds
    mod = _load_with_stand_ins(monkeypatch)
    nodes = _nodes(_launched(mod, tmp_path, vehicles=30, processes=2, seed=3,
                             family='authors2019+passing', cav_share=0.6, truck_share=0.1))
    (world,) = nodes['world']['parameters']
    assert (world['cav_share'], world['truck_share'], world['emergency']) == (0.6, 0.1, 0)
    hosts = [nodes[f'vehicle_host_{h}']['parameters'][0] for h in range(2)]
    sc = load_scenario('nominal_nudging', 'authors2019+passing',
                       traffic={'cav_share': 0.6, 'truck_share': 0.1})
    cavs = np.flatnonzero(kinds.kinds(sc, 30, 3) != HUMAN).tolist()
    assert hosts[0]['vehicle_ids'] + hosts[1]['vehicle_ids'] == cavs
    assert all(p['vehicles'] == 30 and p['seed'] == 3 and p['cav_share'] == 0.6
               for p in hosts)


def test_defaults_give_the_launch_scripts_run(monkeypatch, tmp_path):
    mod = _load_with_stand_ins(monkeypatch)
    nodes = _nodes(_launched(mod, tmp_path))
    (world,) = nodes['world']['parameters']
    assert (world['vehicles'], world['steps'], world['seed'], world['safety']) == (
        150, 0, 1, 'filter')
    assert 'incidents' not in world and world['lane_drop'] is False
    assert 'markers' in nodes


def _real_launch() -> bool:
    try:
        import launch  # noqa: F401
        import launch_ros  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.skipif(not _real_launch(), reason='launch and launch_ros are not installed '
                    '(they come with a ROS 2 install, not from PyPI)')
def test_a_launched_ring_gives_the_batch_runs_flow(tmp_path):
    from launch import LaunchDescription, LaunchService
    from launch.actions import IncludeLaunchDescription
    from launch.launch_description_sources import PythonLaunchDescriptionSource
    result = tmp_path / 'result.csv'
    args = {'vehicles': '20', 'steps': '200', 'window': '100', 'family': 'authors2019',
            'result': str(result)}
    os.environ.setdefault('ROS_DOMAIN_ID', '97')
    service = LaunchService()
    service.include_launch_description(LaunchDescription([IncludeLaunchDescription(
        PythonLaunchDescriptionSource(str(LAUNCH_FILE)), launch_arguments=args.items())]))
    assert service.run() == 0
    batch = subprocess.run([sys.executable, '-m', 'tf_core.run', '--vehicles', '20',
                            '--steps', '200', '--window', '100', '--family', 'authors2019'],
                           capture_output=True, text=True, check=True).stdout
    flow = result.read_text().splitlines()[1].split(',')
    header = result.read_text().splitlines()[0].split(',')
    assert f'flow_veh_h={flow[header.index("flow_veh_h")]}' == batch.strip().splitlines()[-1]


def test_the_launch_ends_when_world_and_metrics_have_ended_or_one_failed(monkeypatch,
                                                                        tmp_path, capsys):
    mod = _load_with_stand_ins(monkeypatch)

    def handlers():
        actions = _launched(mod, tmp_path)
        return [a.args[0].kwargs['on_exit'] for a in actions
                if type(a).__name__ == 'RegisterEventHandler']

    def shuts_down(out):
        return any(type(a).__name__ == 'EmitEvent' for a in out or [])

    world, metrics = handlers()
    assert shuts_down(world(types.SimpleNamespace(returncode=1), None))
    world, metrics = handlers()
    assert shuts_down(metrics(types.SimpleNamespace(returncode=2), None))
    world, metrics = handlers()       # metrics ended with the world's failure: the world says
    assert not shuts_down(metrics(types.SimpleNamespace(returncode=EXIT_RUN_FAILED), None))
    said = world(types.SimpleNamespace(returncode=1), None)
    assert shuts_down(said)
    assert [a.kwargs['msg'] for a in said if type(a).__name__ == 'LogInfo'] == [
        'world exited with status 1']
    world, metrics = handlers()
    (tmp_path / 'result.csv').write_text('scenario,n,seed,steps,flow_veh_h\n'
                                         'nominal_nudging,150,1,600,12570.0\n')
    assert not shuts_down(metrics(types.SimpleNamespace(returncode=0), None))
    assert shuts_down(world(types.SimpleNamespace(returncode=0), None))
    assert capsys.readouterr().out.splitlines()[-1] == 'flow_veh_h=12570.0'
