"""Each end of a run (tf_common/run_end.py) with real node processes started by hand: Ctrl-C
(SIGINT) on the world, SIGKILL of the world, SIGKILL of the metrics node. Every other node
learns it and exits within 10 s with the end's status and line; the metrics node writes its
partial row; the recorder closes a readable bag. (A vehicle host killed is not an end: the
world's policy drops its vehicles and the run completes, tests/faults/test_killed_vehicle.py;
a host of several nodes killed: tests/multihost.)"""

from __future__ import annotations

import csv
import signal
import time

import pytest

from tf_metrics.replay import replay

from .conftest import wait_for

pytestmark = pytest.mark.e2e

N = 20
EXIT_WITHIN_S = 10.0

# victim, signal -> expected exit status and last-line words of every other node
ENDS = {
    'ctrl_c_world': ('world', signal.SIGINT, {
        'world': (130, 'stopped by SIGINT at step'),
        'metrics': (3, 'the world stopped the run at step'),
        'vehicles_0': (3, 'the world stopped the run at step'),
        'vehicles_1': (3, 'the world stopped the run at step'),
        'markers': (3, 'the world stopped the run at step'),
        'recorder': (0, 'bag closed')}),
    'sigkill_world': ('world', signal.SIGKILL, {
        'metrics': (1, 'the world is gone'),
        'vehicles_0': (1, 'the world is gone'),
        'vehicles_1': (1, 'the world is gone'),
        'markers': (1, 'the world is gone'),
        'recorder': (0, 'bag closed')}),
    'sigkill_metrics': ('metrics', signal.SIGKILL, {
        'world': (1, 'the metrics node is gone'),
        'vehicles_0': (4, 'the world failed the run at step'),
        'vehicles_1': (4, 'the world failed the run at step'),
        'markers': (4, 'the world failed the run at step'),
        'recorder': (0, 'bag closed')}),
}


def start_run(nodes, tmp_path):
    nodes.start('recorder', 'tf_metrics', 'recorder', f'bag_path:={tmp_path}/bag',
                'stop_at_end:=true')
    nodes.start('markers', 'tf_metrics', 'markers_node', 'rate_hz:=5.0')
    nodes.start('metrics', 'tf_metrics', 'metrics', f'result:={tmp_path}/result.csv')
    # the markers node among the readers the world waits for: a node that is not up yet
    # when the world is killed never sees it alive, so cannot learn that it is gone (it
    # waits for a world, as a viewer does; launch_ring.sh and ring.launch.py stop it)
    nodes.start('world', 'tf_world', 'world', f'vehicles:={N}', 'steps:=100000',
                'required_state_readers:=[metrics,recorder,markers]', 'log_every:=100')
    for h in range(2):
        nodes.start(f'vehicles_{h}', 'tf_vehicle', 'vehicle_host',
                    f'-r __node:=vehicle_host_{h}', f'first_id:={10 * h}', 'count:=10')


@pytest.mark.parametrize('case', list(ENDS))
def test_every_other_node_learns_the_end_and_exits_within_10_s(nodes, tmp_path, case):
    victim, sig, expected = ENDS[case]
    start_run(nodes, tmp_path)
    assert wait_for(lambda: 'step 200/' in nodes.log('world'), 90), nodes.log('world')
    t0 = time.monotonic()
    nodes.procs[victim].send_signal(sig)
    exited = {}
    while len(exited) < len(expected) and time.monotonic() - t0 < EXIT_WITHIN_S:
        for name in expected:
            if name not in exited and nodes.procs[name].poll() is not None:
                exited[name] = time.monotonic() - t0
        time.sleep(0.05)
    for name in expected:
        assert name in exited, (f'{case}: {name} still running {EXIT_WITHIN_S:g} s after '
                                f'the {sig.name}:\n{nodes.log(name)[-3000:]}')
    for name, (status, words) in expected.items():
        log = nodes.log(name)
        assert nodes.procs[name].returncode == status, (name, log[-3000:])
        assert words in log, (name, log[-3000:])
    if 'metrics' in expected:
        row = next(csv.DictReader(open(tmp_path / 'result.csv')))
        assert row['complete'] == 'False' and row['steps'] == '100000'
        assert 'partial FD point up to step' in nodes.log('metrics')
        assert 100000 - int(row['gap_steps']) >= 200      # every step it saw, measured
    r = replay(str(tmp_path / 'bag'))
    assert r.first_step == 0 and r.last_step >= 200 and not r.complete
    print(f'{case}: exited after ' + ', '.join(f'{n} {t:.1f} s' for n, t in exited.items()))
