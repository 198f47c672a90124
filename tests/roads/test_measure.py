"""The measurement of an open road (sim/road_measure.py, studies/road_report.py) on hand
cases, and one run of ``python -m tf_core.run`` on an open road with its outputs."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from tf_core import run as run_cli
from tf_core.params import load_scenario
from tf_core.sim.road_measure import RoadMeasure

T = 0.2


def _scenario(**detectors):
    return load_scenario('motorway_lanedrop', detectors={'spacing': 250.0, 'interval': 10.0,
                                                         'cell': 100.0, **detectors})


def test_detectors_and_cells_by_hand():
    """Two vehicles for 100 steps (20 s, two 10 s intervals): one at 10 m/s from x = 200,
    one standing at x = 620. The moving one crosses the detector at 250 m in step 25 and
    drives cell [200, 300) in the first interval, [300, 400) in the second: Edie's speed
    is 10 m/s there, 0 where the other stands, and density is time spent over area."""
    s = _scenario()
    m = RoadMeasure(s, 100, 1)
    x = np.array([200.0, 620.0])
    for k in range(1, 101):
        new = x + np.array([10.0 * T, 0.0])
        m.on_move(k, x, new)
        x = new
    assert m.detector_x[:3].tolist() == [250.0, 500.0, 750.0]
    assert m.count[0].tolist() == [1, 0] and m.count[1].sum() == 0   # reaches 400 m
    assert m.flow_veh_h[0, 0] == pytest.approx(360.0)                # 1 per 10 s
    assert m.time_mean_speed[0, 0] == pytest.approx(10.0)
    assert m.space_mean_speed[0, 0] == pytest.approx(10.0)
    assert m.density_veh_km[0, 0] == pytest.approx(360.0 / 36.0)     # q / v = 10 veh/km
    # cells: 200..300 in the first 10 s, 300..400 in the next; the standing one in 600..700
    assert m.dist[2].tolist() == [100.0, 0.0] and m.dist[3].tolist() == [0.0, 100.0]
    assert m.time[2, 0] == pytest.approx(10.0) and m.time[6].tolist() == pytest.approx(
        [10.0, 10.0])
    assert m.cell_speed[2, 0] == pytest.approx(10.0) and m.cell_speed[6, 0] == 0.0
    assert np.isnan(m.cell_speed[0, 0])
    assert m.cell_density_veh_km[6, 0] == pytest.approx(10.0)          # 1 veh in 100 m
    assert m.cell_flow_veh_h[2, 0] == pytest.approx(360.0)


def test_a_shorter_last_interval_keeps_its_length():
    m = RoadMeasure(_scenario(), 75, 1)                  # 15 s: 10 s and 5 s
    assert m.duration_s.tolist() == [10.0, 5.0]
    x = np.array([240.0])
    for k in range(1, 76):
        m.on_move(k, x, x + 2.0)
        x = x + 2.0
    assert m.count[0].tolist() == [1, 0]
    assert m.cell_flow_veh_h[:, 1].sum() > 0


def test_a_measurement_survives_json_with_its_dtypes_and_shapes():
    """What a sweep's journal keeps (to_plain, through JSON) gives back every array with
    its dtype and shape, an empty one (no boundary: (0, I)) too, and the same figures."""
    m = RoadMeasure(_scenario(), 75, 0)
    x = np.array([240.0, 700.0])
    for k in range(1, 76):
        m.on_move(k, x, x + np.array([2.0, 0.5]))
        x = x + np.array([2.0, 0.5])
    back = RoadMeasure.from_plain(json.loads(json.dumps(m.to_plain())))
    assert vars(back).keys() == vars(m).keys()
    for name, v in vars(m).items():
        if isinstance(v, np.ndarray):
            got = getattr(back, name)
            assert (got.dtype, got.shape) == (v.dtype, v.shape), name
            assert np.array_equal(got, v), name
        else:
            assert getattr(back, name) == v, name
    assert m.entries.shape == (0, 2) and back.entries.shape == (0, 2)
    assert np.array_equal(back.cell_speed, m.cell_speed, equal_nan=True)


def test_run_cli_on_an_open_road_writes_its_measurement(tmp_path, capsys):
    out = tmp_path / 'drop'
    assert run_cli.main(['--scenario', 'motorway_lanedrop', '--steps', '400',
                         '--upstream', '0:3000,60:6000', '--out', str(out), '--quiet']) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith('flow_veh_h=')
    for name in ('detectors.csv', 'cells.csv', 'vehicles.csv', 'queues.csv', 'summary.csv',
                 'heatmap.png', 'fd_scatter.png', 'cumulative.png', 'queues.png'):
        assert (out / name).stat().st_size > 0
    with open(out / 'summary.csv') as fh:
        row = next(csv.DictReader(fh))
    assert (row['crashes'], row['road_exits'], row['unsafe_pairs']) == ('0', '0', '0')
    assert int(row['arrived']) == int(row['left']) + int(row['present']) + int(row['queued'])
    with open(out / 'vehicles.csv') as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == int(row['entered']) and all(r['origin'] == 'upstream' for r in rows)
    with open(out / 'detectors.csv') as fh:
        det = list(csv.DictReader(fh))
    assert {float(r['detector_x_m']) for r in det} == {250.0 * k for k in range(1, 16)}
    # the measured flow at the last detector is the printed one
    counts = sum(int(r['count']) for r in det if float(r['detector_x_m']) == 3750.0)
    assert float(last.split('=')[1]) == pytest.approx(counts * 3600.0 / 80.0)


@pytest.mark.parametrize('argv, match', [
    (['--scenario', 'motorway_onramp', '--upstream', 'lots'], 'demand'),
    (['--scenario', 'motorway_onramp', '--ramp', '100', '--ramp', '200'], 'demand.ramps'),
    (['--scenario', 'motorway_onramp', '--v2v-loss', '0.2'], 'radio'),
])
def test_run_cli_refuses_bad_road_options(argv, match, capsys):
    assert run_cli.main(argv + ['--steps', '5', '--quiet']) == 2
    assert match in capsys.readouterr().err
