"""The bottleneck study's runs (studies/bottleneck.py) as tasks of the sweeps' scheduler:
each job's result is kept in the study's journal (``OUT/runs/``) as it arrives, and the
same command again computes nothing and writes the same tables and the same heat map's
measurement. Short runs (6 minutes of demand ramp, one seed), lane-free only, run as a
user runs them: ``python -m tf_core.studies.bottleneck`` in a process of its own (whose
pool forks a process without the test runner's threads: a kernel compiled in a child
forked from a threaded parent can crash)."""

from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np

from tf_core.studies import bottleneck as bn

TABLES = ('runs.csv', 'series.csv', 'summary.csv', 'bottleneck.md')


def _study(argv: list[str]) -> str:
    p = subprocess.run([sys.executable, '-m', 'tf_core.studies.bottleneck', *argv],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def test_the_study_resumes_from_its_journal_with_the_same_outputs(tmp_path):
    out = tmp_path / 'study'
    argv = ['--seeds', '4', '--minutes', '6', '--jobs', '2', '--out', str(out)]
    first = _study(argv)
    jobs = bn.jobs_of([4], minutes=6.0)
    assert len(jobs) == len(bn.CASES) + 1                      # and the heat map's run
    assert len(list((out / 'runs').glob('*.json'))) == len(jobs)
    assert f'{len(jobs)} runs on 2 local processes' in first
    assert first.count('lane_free onramp seed 4') == 2           # ramp and triangle
    kept = {name: (out / name).read_text() for name in TABLES}
    with open(out / bn.BREAKDOWN_RUNS, 'rb') as fh:
        heat = pickle.load(fh)

    again = _study(argv)
    assert f'0 runs computed, {len(jobs)} taken from the journal' in again
    for name in TABLES:
        assert (out / name).read_text() == kept[name], name
    with open(out / bn.BREAKDOWN_RUNS, 'rb') as fh:
        (resumed,) = pickle.load(fh)
    (computed,) = heat
    assert resumed['scenario'] == computed['scenario']
    for name, v in vars(computed['measure']).items():
        got = getattr(resumed['measure'], name)
        if isinstance(v, np.ndarray):
            assert got.dtype == v.dtype and np.array_equal(got, v), name
        else:
            assert got == v, name
    assert computed['measure'].count.sum() > 0                   # vehicles were counted
