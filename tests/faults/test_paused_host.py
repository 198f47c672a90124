"""A vehicle host paused past its deadlines (SIGSTOP, then SIGCONT): a live process that
fell behind, as a host starved of CPU on a loaded machine is. The world falls back for its
vehicles, drops them from the barrier after drop_after steps, and re-admits each on its
first late answer (tf_world/lockstep.py rule 4), so that they answer in time again and the
run completes with their own commands. With one host every vehicle is dropped: each step
is then complete as soon as it begins, the world runs ahead of every answer, and only a
late answer can bring a vehicle back."""

from __future__ import annotations

import csv
import os
import re
import signal
import time

import pytest

from .conftest import barrier_params, log_ids, processes_of, wait_for

pytestmark = pytest.mark.e2e

K, N, PAUSE_AT = 600, 10, 100
STEP_TIMEOUT_S, MAX_RESENDS, DROP_AFTER = 0.3, 1, 2
PAUSE_S = 3.0       # > DROP_AFTER x (MAX_RESENDS + 1) x STEP_TIMEOUT_S = 1.2 s


def test_a_paused_host_is_dropped_then_waited_for_again(launch):
    result = launch.log_dir.parent / 'result.csv'
    p = launch.start('--vehicles', str(N), '--processes', '1', '--steps', str(K),
                     '--result', str(result),
                     *barrier_params(STEP_TIMEOUT_S, MAX_RESENDS, DROP_AFTER))
    assert wait_for(lambda: re.search(rf'step ({PAUSE_AT}|[1-9][0-9]{{2}})/',
                                      launch.log('world')), 90), launch.log('world')
    host = launch.node_pid('vehicle_host_0')
    assert host is not None
    os.killpg(host, signal.SIGSTOP)
    try:
        assert wait_for(lambda: 'dropped from the barrier' in launch.log('world'),
                        PAUSE_S), launch.log('world')
        time.sleep(max(0.0, PAUSE_S - 1.2))
    finally:
        os.killpg(host, signal.SIGCONT)
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 0, out
    world = launch.log('world')
    assert f'done: {K} steps' in world, world
    drops = log_ids(r'step (\d+): vehicle ids \[([0-9, ]+)\] fell back 2 steps in a row', world)
    rejoins = log_ids(r'step (\d+): vehicle ids \[([0-9, ]+)\] answered again: back in the '
                   r'barrier', world)
    assert {v for _, v in drops} == set(range(N)), world
    # each drop is followed by a return, and the last event of every vehicle is a return
    for v in range(N):
        events = sorted([(s, 'drop') for s, w in drops if w == v]
                        + [(s, 'back') for s, w in rejoins if w == v])
        assert events[-1][1] == 'back', (v, events)
    row = next(csv.DictReader(open(result)))
    assert row['complete'] == 'True' and row['gap_steps'] == '0'
    # the fallbacks cover the pause and the steps until the answers came back, not the
    # rest of the run (a world that never waited again: every vehicle on it to step K)
    fb = int(row['fallback_commands'])
    last_back = max(s for s, _ in rejoins)
    assert fb <= N * (last_back - PAUSE_AT + 1) and last_back < K - 100, (fb, last_back)
    assert f'dropped {len(drops)}' in world and f'rejoined {len(rejoins)}' in world
    assert processes_of(launch.log_dir) == []
    print(f'{len(drops)} drops, {len(rejoins)} returns, the last at step {last_back}; '
          f'fallback {fb}')
