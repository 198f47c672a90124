"""The bottleneck study's page (studies/bottleneck.py, docs/roads.md) from kept results:
``--table-only`` reads runs.csv and series.csv back, redraws the tables and plots, and
writes the page with its figures beside it and the capacities, entry limits and the
widening's gain per metre from the rows. No simulation."""

from __future__ import annotations

import json
import math

import pytest

from tf_core.studies import bottleneck as bn
from tf_core.studies import pages


def _run(engine: str, case: str, widen: float, capacity: float, breakdown: float,
         seed: int = 1) -> dict:
    return {'case': case, 'engine': engine, 'seed': seed, 'widen_m': widen,
            'capacity_veh_h': capacity, 'breakdown_min': breakdown,
            'discharge_veh_h': capacity - 500.0 if math.isfinite(breakdown) else math.nan,
            'capacity_drop_pct': 100.0 * 500.0 / capacity if math.isfinite(breakdown)
            else math.nan, 'entry_max_veh_h': 16000.0, 'free_speed_m_s': 30.0,
            'max_entry_queue': 40, 'arrived': 900, 'entered': 860, 'queued': 40,
            'left': 800, 'crashes': 0, 'road_exits': 0, 'unsafe_pairs': 0,
            'vehicle_steps': 1000, 'wall_time_s': 2.0}


def _series(r: dict) -> list[dict]:
    return [{'case': r['case'], 'engine': r['engine'], 'seed': r['seed'], 'run': 'ramp',
             't_start_s': 60.0 * i, 'upstream_demand_veh_h': 6000.0 + 100.0 * i,
             'entered_veh_h': 6000.0, 'up_flow_veh_h': 6000.0, 'up_speed_m_s': 30.0,
             'down_flow_veh_h': 6000.0, 'down_speed_m_s': 30.0, 'entry_queue': 0}
            for i in range(6)]


def test_table_only_writes_the_page_from_kept_runs(tmp_path):
    out, doc = tmp_path / 'results', tmp_path / 'docs' / 'roads.md'
    out.mkdir()
    runs = [_run('lane_free', 'onramp', 0.0, 15000.0, 25.0),
            _run('lane_free', 'onramp_widened_1.7', 1.7, 11600.0, 20.0),
            _run('lane_free', 'onramp_widened_3.4', 3.4, 13300.0, math.nan),
            _run('lane_free', 'plain', 0.0, 16100.0, math.nan),
            _run('sumo_krauss_tau1.0', 'onramp', 0.0, 6000.0, 30.0),
            _run('sumo_krauss_tau1.0', 'onramp_widened_3.4', 3.4, 7400.0, 35.0)]
    bn._write(str(out / 'runs.csv'), runs, bn.RUN_COLUMNS)
    series = [row for r in runs for row in _series(r)]
    bn._write(str(out / 'series.csv'), series, list(series[0]))
    command = 'python -m tf_core.studies.bottleneck --seeds 1 --out results'
    (out / 'study.json').write_text(json.dumps({'command': command, 'wall_time_s': 60.0,
                                                'jobs': 1, 'minutes': 60.0, 'sumo': None}))
    pages.record(str(out), command, 60.0)
    argv = ['--out', str(out), '--table-only', '--doc', str(doc)]
    assert bn.study(argv, 'tf_core.studies.bottleneck') == 0
    text = doc.read_text()
    assert text.startswith(f'# {bn.TITLE}\n')
    assert f'`{command}`' in text and f'--table-only --doc {doc}' in text
    for name in ('roads_series.png',):          # no heat map's runs kept: no heat map
        assert (doc.parent / name).is_file() and f']({name})' in text
    assert not (doc.parent / 'roads_breakdown.png').exists()
    # the capacities beside the entry's limit, the runs without breakdown counted
    assert '| lane_free | onramp | **15000** (15000-15000) | 0/1 | 16000 | 14500 |' in text
    assert '| lane_free | onramp_widened_3.4 | **13300** (13300-13300) | 1/1 | 16000 | - |' in text
    # the gain per metre of widening over the on-ramp, lane-free and in SUMO's lanes
    assert '| lane_free | 1.7 m | -3400 | -2000 |' in text
    assert '| sumo_krauss_tau1.0 | 3.4 m | +1400 | +412 |' in text
    assert 'The bottleneck is not dissolved.' in text           # 1.7 m broke down
    assert 'seeds 1 only' in text
    for name in ('summary.csv', 'bottleneck.md', 'series.png'):
        assert (out / name).is_file()


def _keep(out, runs: list[dict], command: str) -> None:
    out.mkdir()
    bn._write(str(out / 'runs.csv'), runs, bn.RUN_COLUMNS)
    series = [row for r in runs for row in _series(r)]
    bn._write(str(out / 'series.csv'), series, list(series[0]))
    (out / 'study.json').write_text(json.dumps({'command': command, 'wall_time_s': 60.0,
                                                'jobs': 1, 'minutes': 60.0, 'sumo': None}))
    pages.record(str(out), command, 60.0)


def test_with_joins_the_seeds_of_other_folders(tmp_path):
    one, two, doc = tmp_path / 'one', tmp_path / 'two', tmp_path / 'roads.md'
    _keep(one, [_run('lane_free', 'onramp', 0.0, 15000.0, 25.0, seed=1)], 'a --seeds 1')
    _keep(two, [_run('lane_free', 'onramp', 0.0, 14000.0, 25.0, seed=2),
                _run('lane_free', 'onramp', 0.0, 16000.0, 25.0, seed=3)], 'b --seeds 2 3')
    argv = ['--out', str(one), '--with', str(two), '--table-only', '--doc', str(doc)]
    assert bn.study(argv, 'tf_core.studies.bottleneck') == 0
    text = doc.read_text()
    assert '| lane_free | onramp | **15000** (14000-16000) | 0/3 |' in text
    assert '`a --seeds 1`' in text and '`b --seeds 2 3`' in text      # both records
    assert 'Seeds 1, 2, 3;' in text and 'only.' not in text
    assert 'in 2 min wall (2 commands, one after another)' in text
    with pytest.raises(SystemExit):
        bn.study(['--with', str(two)], 'tf_core.studies.bottleneck')


def test_table_only_without_results_says_so(tmp_path, capsys):
    argv = ['--out', str(tmp_path), '--table-only']
    assert bn.study(argv, 'tf_core.studies.bottleneck') == 1
    assert 'run without --table-only' in capsys.readouterr().err


def test_sumo_only_runs_no_lane_free_job():
    jobs = bn.jobs_of([2, 3], ('m1', 'm2'), lane_free=False)
    assert {j.engine for j in jobs} == {'m1', 'm2'}
    assert [j.seed for j in jobs if j.triangle] == [2]            # the first model's
    # per model 4 cases (SUMO has no 1.7 m widening) x 2 seeds, and one heat map's run
    assert len(jobs) == 2 * 4 * 2 + 1
    assert len(bn.jobs_of([2, 3], ('m1',))) == 5 * 2 + 1 + 4 * 2 + 1
