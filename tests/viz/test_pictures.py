"""Pictures: snapshots draw every vehicle to scale, files are valid images of the right size,
bags and batch runs give the same pictures, and no ROS is imported."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tf_core.pictures import cli, colors
from tf_core.pictures.animation import animate, gif_frames
from tf_core.pictures.snapshot import draw_snapshot, place_in_stretch, vehicle_patches
from tf_core.pictures.source import from_batch
from tf_metrics import pictures_bag
from tf_metrics.pictures_bag import from_bag
from tf_core.pictures.spacetime import draw_spacetime, spacetime_segments

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / 'docs' / 'pictures'


@pytest.fixture(scope='module')
def run():
    return from_batch('nominal_nudging', n=45, seed=2, steps=60)


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    from tf_metrics import bag_io
    path = tmp_path_factory.mktemp('viz') / 'b'
    bag_io.write_batch_bag(path, 'nominal_nudging', 45, 2,
                           overrides={'measurement': {'steps': 60, 'window': 20}})
    return path


def _close(fig):
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_whole_ring_draws_every_vehicle_once_plus_row_straddlers(run):
    span, rows = 100.0, 10
    fig = draw_snapshot(run, step=60, x0=0.0, span=span, rows=rows, labels=False)
    patches = vehicle_patches(fig)
    ids = [int(p.get_gid().split(':')[1]) for p in patches]
    assert set(ids) == set(range(run.n))
    # A vehicle crossing a row boundary (x = 100 k, including the wrap at 0 = 1000 m) is
    # drawn in both rows; every other one once.
    x = np.mod(run.x[-1], run.road_length)
    lo, hi = x - 0.5 * run.length, x + 0.5 * run.length
    straddle = np.floor(lo / span) != np.floor(hi / span)
    assert len(patches) == run.n + int(straddle.sum())
    # To scale: each patch is the vehicle's length x width.
    for p in patches:
        i = int(p.get_gid().split(':')[1])
        assert p.get_width() == run.length[i] and p.get_height() == run.width[i]
    _close(fig)


def test_stretch_draws_the_vehicles_in_it_coloured_by_speed(run):
    x0, span = 930.0, 120.0                      # crosses the wrap at 1000 m
    fig = draw_snapshot(run, step=40, x0=x0, span=span, rows=1, labels=True)
    patches = vehicle_patches(fig)
    x = np.mod(run.x[40], run.road_length)
    xs = np.where(x < 500, x + run.road_length, x)   # unrolled into [500, 1500)
    inside = (xs + 0.5 * run.length > x0) & (xs - 0.5 * run.length < x0 + span)
    assert sorted(int(p.get_gid()[8:]) for p in patches) == sorted(np.flatnonzero(inside))
    pct = colors.speed_pct(run.vx[40], run.desired_speed)
    cmap, norm = colors.speed_cmap(), colors.speed_norm()
    for p in patches:
        i = int(p.get_gid()[8:])
        assert np.allclose(p.get_facecolor()[:3], cmap(norm(pct[i]))[:3])
        assert np.allclose(p.get_facecolor()[:3], colors.speed_rgb(pct[i]), atol=0.01)
    texts = [t.get_text() for t in fig.axes[0].texts if t.get_text().endswith('%')]
    assert len(texts) == len(patches)
    assert not [ln for ln in fig.axes[0].lines if ln.get_gid() == 'detector']  # at 500 m
    _close(fig)


def test_detector_is_marked(run):
    fig = draw_snapshot(run, x0=450.0, span=100.0, rows=1)
    assert [ln.get_xdata()[0] for ln in fig.axes[0].lines if ln.get_gid() == 'detector'] \
        == [run.detector_x]
    _close(fig)


def test_png_sizes_and_spacetime(run, tmp_path):
    from tf_core.pictures.snapshot import save_snapshot
    from tf_core.pictures.spacetime import save_spacetime
    out = save_snapshot(run, str(tmp_path / 's.png'), dpi=50, span=100.0, rows=2,
                        width_in=12.0)
    with Image.open(out) as im:
        assert im.format == 'PNG' and im.size[0] == 600
        h = im.size[1]
    assert 150 < h < 400
    segs, val = spacetime_segments(run)
    x = np.mod(run.x, run.road_length)
    assert len(segs) == int((x[1:] >= x[:-1]).sum()) and val.shape == (len(segs),)
    assert (segs[:, 1, 0] - segs[:, 0, 0] == pytest.approx(run.time_step))
    out = save_spacetime(run, str(tmp_path / 't.png'), dpi=40, figsize=(10.0, 6.0),
                         colour='pct')
    with Image.open(out) as im:
        assert im.size == (400, 240)
    fig = draw_spacetime(run, x0=200.0, span=300.0, y_min=0.0, y_max=5.0)
    assert fig.axes[0].get_ylim() == (200.0, 500.0)
    _close(fig)


def test_gif_animation(run, tmp_path):
    out = animate(run, str(tmp_path / 'a.gif'), x0=400.0, span=150.0, start=50, stop=58,
                  every=2, fps=5, dpi=40, width_in=8.0)
    assert gif_frames(out) == 5
    with Image.open(out) as im:
        assert im.format == 'GIF' and im.size[0] == 320


def test_bag_source_equals_batch(run, bag):
    b = from_bag(str(bag))
    for name in ('steps', 'x', 'y', 'vx', 'vy', 'length', 'width', 'desired_speed'):
        assert np.array_equal(getattr(b, name), getattr(run, name)), name
    assert b.detector_x == run.detector_x and b.scenario == run.scenario
    p1 = place_in_stretch(run, 30, 0.0, 1000.0)
    p2 = place_in_stretch(b, 30, 0.0, 1000.0)
    assert np.array_equal(p1.vehicle_id, p2.vehicle_id) and np.array_equal(p1.pct, p2.pct)


def test_cli_from_bag_and_batch(bag, tmp_path):
    assert pictures_bag.main(['snapshot', '--source', 'bag', '--bag', str(bag), '--step',
                              '30', '--out', str(tmp_path / 's.png'), '--dpi', '40']) == 0
    assert pictures_bag.main(['spacetime', '--source', 'bag', '--bag', str(bag), '--every',
                              '3', '--out', str(tmp_path / 't.png'), '--dpi', '40']) == 0
    assert cli.main(['animate', '--source', 'batch', '--n', '20', '--steps', '6',
                     '--start', '3', '--out', str(tmp_path / 'a.gif'), '--dpi', '30']) == 0
    assert gif_frames(str(tmp_path / 'a.gif')) == 4
    for f in ('s.png', 't.png'):
        with Image.open(tmp_path / f) as im:
            im.verify()
    with pytest.raises(SystemExit):
        pictures_bag.main(['snapshot', '--source', 'bag'])
    with pytest.raises(SystemExit):              # the core's command line has no bags
        cli.main(['snapshot', '--source', 'bag', '--bag', str(bag)])


def test_pictures_do_not_import_rclpy(bag, tmp_path):
    code = ('import sys\n'
            'from tf_metrics import pictures_bag\n'
            f'pictures_bag.main(["snapshot", "--source", "bag", "--bag", {str(bag)!r}, '
            f'"--out", {str(tmp_path / "x.png")!r}, "--dpi", "30"])\n'
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "tf_msgs")]\n'
            'assert not bad, bad\n')
    subprocess.run([sys.executable, '-c', code], check=True, capture_output=True)


@pytest.mark.parametrize('name, fmt, limit', [('snapshot.png', 'PNG', 300_000),
                                              ('spacetime.png', 'PNG', 300_000),
                                              ('animation.gif', 'GIF', 2_000_000)])
def test_docs_examples(name, fmt, limit):
    path = DOCS / name
    assert path.is_file(), f'{path} missing (see docs/recording.md for the commands)'
    assert path.stat().st_size < limit
    with Image.open(path) as im:
        assert im.format == fmt and min(im.size) >= 200
        if fmt == 'GIF':
            assert im.n_frames > 10
