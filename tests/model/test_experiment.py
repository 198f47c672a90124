"""Experiment CLI (experiment.py): the CSVs and plot it writes, and argparse errors."""

from __future__ import annotations

import csv
import os

import pytest
from PIL import Image

from tf_core.experiment import main

FD_REQUIRED = ['scenario', 'n', 'density_veh_km', 'flow_veh_h', 'mean_speed_m_s', 'crashes',
               'road_exits', 'seed']
SUMMARY_REQUIRED = ['scenario', 'capacity_veh_h', 'critical_density_veh_km',
                    'max_density_veh_km']


def _read(path):
    with open(path, newline='') as fh:
        reader = csv.DictReader(fh)
        return reader.fieldnames, list(reader)


@pytest.fixture(scope='module')
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('fd')
    rc = main(['--quick', '--scenarios', 'no_nudging', '--grid', '50', '100', '--out',
               str(out), '--jobs', '1'])
    return rc, out


def test_quick_run_writes_fd_csv(quick_run):
    rc, out = quick_run
    assert rc == 0
    header, rows = _read(os.path.join(out, 'fd.csv'))
    assert set(FD_REQUIRED) <= set(header)
    assert [(r['scenario'], int(r['n'])) for r in rows] == [('no_nudging', 50),
                                                            ('no_nudging', 100)]
    for r in rows:
        assert float(r['density_veh_km']) == pytest.approx(int(r['n']))   # 1 km ring
        assert float(r['flow_veh_h']) > 0.0
        assert float(r['mean_speed_m_s']) > 0.0
        assert int(r['crashes']) == 0 and int(r['road_exits']) == 0
        assert int(r['seed']) == 1
        assert int(r['steps']) == 600          # --quick: K = 600


def test_quick_run_writes_summary(quick_run):
    _, out = quick_run
    header, rows = _read(os.path.join(out, 'fd_summary.csv'))
    assert set(SUMMARY_REQUIRED) <= set(header)
    assert len(rows) == 1 and rows[0]['scenario'] == 'no_nudging'
    _, fd = _read(os.path.join(out, 'fd.csv'))
    flows = {float(r['density_veh_km']): float(r['flow_veh_h']) for r in fd}
    best = max(flows, key=flows.get)
    assert float(rows[0]['capacity_veh_h']) == pytest.approx(flows[best], abs=0.1)
    assert float(rows[0]['critical_density_veh_km']) == pytest.approx(best)
    assert float(rows[0]['max_density_veh_km']) >= best


def test_quick_run_writes_png(quick_run):
    _, out = quick_run
    with Image.open(os.path.join(out, 'fd.png')) as img:
        img.verify()
    with Image.open(os.path.join(out, 'fd.png')) as img:
        assert img.format == 'PNG'
        w, h = img.size
        assert w >= 300 and h >= 200
        grey_levels = sum(1 for count in img.convert('L').histogram() if count)
        assert grey_levels > 10                       # not a blank canvas


@pytest.mark.parametrize('argv', [
    ['--scenarios', 'no_such_scenario'],
    ['--steps', '0'],
    ['--steps', '-5'],
    ['--steps', 'ten'],
    ['--steps', '100', '--window', '200'],
    ['--jobs', '0'],
    ['--family', 'nope'],
])
def test_bad_cli_input_exits_2(argv, tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        main(argv + ['--out', str(tmp_path)])
    assert err.value.code == 2
    assert 'error' in capsys.readouterr().err
    assert not os.path.exists(os.path.join(tmp_path, 'fd.csv'))
