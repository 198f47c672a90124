"""The sweeps' backend (studies/scheduler.py): task keys, the journal and resume, and the
same fd.csv from local processes, a Dask LocalCluster and Dask workers over TCP, also when
a worker is killed in the middle of a sweep."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from tf_core.params import Radio
from tf_core.studies import scheduler
from tf_core.studies.experiment import Point, main, run_point

POINT = Point('nominal_nudging', 'authors2019', 'filter', 60, 1, 100, 50)
# a small sweep: 6 runs of a few tenths of a second each
SWEEP = ['--family', 'authors2019', '--scenarios', 'nominal_nudging', '--grid', '40', '80',
         '120', '--steps', '300', '--window', '100', '--no-extend', '--no-refine', '--seeds',
         '1', '2']


def _rows(out: Path) -> list[dict]:
    """fd.csv's rows without their wall times."""
    with open(out / 'fd.csv', newline='') as fh:
        return [{k: v for k, v in r.items() if k != 'wall_time_s'} for r in csv.DictReader(fh)]


def _sweep(out: Path, *backend: str, extra: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'tf_core.studies.experiment', *SWEEP,
                           *extra, '--out', str(out), *backend], capture_output=True,
                          text=True, timeout=300, check=True)


def test_a_task_key_is_its_function_its_parameters_and_the_code():
    key = scheduler.task_key(run_point, POINT)
    assert key.startswith('run_point-') and key == scheduler.task_key(run_point, POINT)
    changed = [replace(POINT, n=61), replace(POINT, seed=2), replace(POINT, steps=101),
               replace(POINT, radio=Radio(loss=0.3)), replace(POINT, radio=Radio(latency=1))]
    keys = {scheduler.task_key(run_point, p) for p in changed}
    assert len(keys) == len(changed) and key not in keys
    # another process (another hash seed) computes the same key
    code = ('from tf_core.params import Radio; from tf_core.studies import scheduler; from '
            'tf_core.studies.experiment import Point, run_point; '
            f'print(scheduler.task_key(run_point, {POINT!r}))')
    for seed in ('0', '12345'):
        out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                             check=True, env=dict(os.environ, PYTHONHASHSEED=seed))
        assert out.stdout.strip() == key


def test_other_code_gives_other_keys_and_a_worker_with_other_code_refuses(monkeypatch):
    key = scheduler.task_key(run_point, POINT)
    with pytest.raises(RuntimeError, match='other code or libraries'):
        scheduler.execute(run_point, POINT, 'not-this-code')
    monkeypatch.setattr(scheduler, 'code_fingerprint', lambda: 'other-code')
    assert scheduler.task_key(run_point, POINT) != key


def test_the_journal_keeps_a_result_as_it_was(tmp_path):
    journal = scheduler.Journal(str(tmp_path / 'runs'))
    key = scheduler.task_key(run_point, POINT)
    assert journal.get(key) == (False, None)
    row = run_point(POINT)
    journal.put(key, POINT, row)
    found, back = journal.get(key)
    assert found and back == row
    assert json.loads((tmp_path / 'runs' / f'{key}.json').read_text())['task']['n'] == 60


def test_a_sweep_resumes_from_the_runs_already_done(tmp_path, capsys):
    assert main([*SWEEP, '--jobs', '2', '--out', str(tmp_path)]) == 0
    with open(tmp_path / 'fd.csv', 'rb') as fh:
        first = fh.read()
    runs = sorted((tmp_path / 'runs').glob('*.json'))
    assert len(runs) == 6
    for path in runs[:2]:             # as if the sweep had stopped before these two
        path.unlink()
    capsys.readouterr()
    assert main([*SWEEP, '--jobs', '2', '--out', str(tmp_path)]) == 0
    assert 'fd_sweep: 2 runs computed, 4 taken from the journal' in capsys.readouterr().out
    assert _rows(tmp_path) == [{k: v for k, v in r.items() if k != 'wall_time_s'}
                               for r in csv.DictReader(first.decode().splitlines())]
    # every run again: the same rows
    assert main([*SWEEP, '--jobs', '2', '--no-resume', '--out', str(tmp_path)]) == 0
    assert 'taken from the journal' not in capsys.readouterr().out
    assert len(_rows(tmp_path)) == 6


@pytest.fixture(scope='module')
def local(tmp_path_factory):
    out = tmp_path_factory.mktemp('local')
    _sweep(out, '--jobs', '2')
    return _rows(out)


def test_a_local_dask_cluster_gives_the_same_fd_csv(local, tmp_path):
    done = _sweep(tmp_path, '--dask-workers', '2')
    assert 'on Dask LocalCluster of 2 workers' in done.stdout
    assert _rows(tmp_path) == local and len(local) == 6


class Cluster:
    """A ``dask scheduler`` and two ``dask worker`` processes started apart, over TCP."""

    def __init__(self, folder: Path) -> None:
        env = dict(os.environ, PYTHONUNBUFFERED='1')
        file = folder / 'scheduler.json'
        dask = [sys.executable, '-m', 'distributed.cli.dask_scheduler']
        self.scheduler = subprocess.Popen(
            [*dask, '--port', '0', '--no-dashboard', '--scheduler-file', str(file)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        deadline = time.monotonic() + 60
        while not (file.exists() and file.stat().st_size) and time.monotonic() < deadline:
            time.sleep(0.1)
        self.address = json.loads(file.read_text())['address']
        assert self.address.startswith('tcp://')
        self.workers = [subprocess.Popen(
            [sys.executable, '-m', 'distributed.cli.dask_worker', self.address, '--nthreads',
             '1', '--no-nanny', '--no-dashboard'], stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, env=env) for _ in range(2)]

    def close(self) -> None:
        for p in (*self.workers, self.scheduler):
            p.kill()
            p.wait(timeout=30)


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    yield c
    c.close()


def test_two_dask_workers_over_tcp_give_the_same_fd_csv(local, cluster, tmp_path):
    done = _sweep(tmp_path / 'out', '--scheduler', cluster.address)
    assert f'on Dask scheduler {cluster.address}' in done.stdout
    assert _rows(tmp_path / 'out') == local


def test_a_worker_killed_mid_sweep_loses_no_run_and_doubles_none(cluster, tmp_path):
    # longer runs: both workers are busy when the first result comes in
    extra = ('--steps', '1500', '--window', '500')
    reference = tmp_path / 'local'
    _sweep(reference, '--jobs', '2', extra=extra)
    out = tmp_path / 'out'
    sweep = subprocess.Popen([sys.executable, '-m', 'tf_core.studies.experiment', *SWEEP,
                              *extra, '--out', str(out), '--scheduler', cluster.address],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    lines = []
    for line in sweep.stdout:
        lines.append(line)
        if line.startswith('[  1/'):
            cluster.workers[0].send_signal(signal.SIGKILL)
            break
    lines += sweep.stdout.readlines()
    assert sweep.wait(timeout=300) == 0, ''.join(lines)
    assert cluster.workers[0].wait(timeout=30) == -signal.SIGKILL
    rows = _rows(out)
    assert rows == _rows(reference) and len(rows) == 6
    assert len([line for line in lines if line.startswith('[')]) == 6
