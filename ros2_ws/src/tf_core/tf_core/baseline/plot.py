"""The comparison plot: SUMO's conventional FDs beside ours and the published ones.

Left: flow against density, our FDs (the mean over seeds of a ``fd.csv`` of
``tf_core.studies.experiment``, when given), the published ones
(:func:`tf_core.reference.published_fd`) and the SUMO baselines. Right, when the sweep ran
the sublane model: the histogram of its vehicles' lateral positions at its capacity, with
our three zone centres marked.

``python -m tf_core.baseline.plot`` redraws it from the CSVs of a finished sweep.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from ..reference import published_fd  # noqa: E402
from ..studies.fd_plot import STYLE  # noqa: E402
from .lateral import ZONES  # noqa: E402
from .models import MODELS  # noqa: E402

# (colour, line style) of the baselines, in the order of models.MODELS.
LINES = (('0.15', '-'), ('0.15', '--'), ('tab:purple', '-'), ('tab:purple', '--'),
         ('tab:brown', '-.'), ('tab:olive', ':'))
SUMO_STYLE = {m.name: (colour, ls, f'SUMO {"sublane (1 lane of 10.2 m), " if m.sublane else ""}'
                                   f'{m.car_following}, tau {m.tau} s')
              for m, (colour, ls) in zip(MODELS, LINES)}
NUMERIC = ('n', 'seed', 'density_veh_km', 'flow_veh_h', 'y_low_m', 'y_high_m', 'share',
           'lateral_std_m', 'near_centre_share', 'streams', 'occupied_width_share',
           'mean_vehicle_range_m')


def read_rows(path: str) -> list[dict]:
    """A CSV's rows, with the columns this module uses as numbers."""
    with open(path, newline='') as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for k in NUMERIC:
            if k in r:
                r[k] = float(r[k])
    return rows


def mean_curve(rows: list[dict], scenario: str) -> tuple[list[float], list[float]]:
    """(densities, mean flow over seeds) of one scenario, by density."""
    flows: dict[float, list[float]] = defaultdict(list)
    for r in rows:
        if r['scenario'] == scenario:
            flows[float(r['density_veh_km'])].append(float(r['flow_veh_h']))
    dens = sorted(flows)
    return dens, [sum(flows[d]) / len(flows[d]) for d in dens]


def plot_compare(rows: list[dict], lateral: list[dict], ours_csv: str | None,
                 path: str, hist: list[dict] | None = None) -> None:
    """Draw the comparison into ``path`` (PNG).

    Args:
        rows: the baseline's fd rows.
        lateral: the sublane runs' lateral spreads (each with its ``hist``), or [].
        ours_csv: our own fd.csv, or None.
        path: output PNG.
        hist: histogram rows (sublane_lateral_hist.csv) when ``lateral`` has no ``hist``.
    """
    fig, axes = plt.subplots(1, 2 if lateral else 1, figsize=(13.0 if lateral else 8.5, 5.8),
                             dpi=110, gridspec_kw={'width_ratios': [2, 1]} if lateral else None,
                             squeeze=False)
    ax = axes[0][0]
    if ours_csv:
        ours = read_rows(ours_csv)
        for s in sorted({r['scenario'] for r in ours}, key=list(STYLE).index):
            colour, marker, label = STYLE[s]
            family = next(r['family'] for r in ours if r['scenario'] == s)
            ax.plot(*mean_curve(ours, s), color=colour, marker=marker, ms=4, lw=1.4,
                    label=f'ours ({family}): {label}')
    for s, points in published_fd().items():
        colour, marker, label = STYLE[s]
        ax.plot(*zip(*points), color=colour, marker=marker, ms=5, mfc='none', lw=0.9,
                ls=':', label=f'published: {label}')
    for s in [m for m in SUMO_STYLE if any(r['scenario'] == m for r in rows)]:
        colour, ls, label = SUMO_STYLE[s]
        ax.plot(*mean_curve(rows, s), color=colour, ls=ls, lw=2.0, marker='.', ms=4,
                label=label)
    ax.set_xlabel('density (veh/km)')
    ax.set_ylabel('flow (veh/h)')
    ax.set_title('Lane-free FDs against SUMO on the same 1 km ring (K = 6000, T = 0.2 s)',
                 fontsize=10)
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(loc='upper center', bbox_to_anchor=(0.5, -0.11), fontsize=7, ncol=3)
    if lateral:
        _lateral_panel(axes[0][1], lateral, hist)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _lateral_panel(ax, lateral: list[dict], hist: list[dict] | None) -> None:
    """Histogram of lateral positions at the sublane model's capacity (first seed)."""
    by_n = defaultdict(list)
    for s in lateral:
        by_n[s['n']].append(s['flow_veh_h'])
    peak = max(by_n, key=lambda n: sum(by_n[n]) / len(by_n[n]))
    at = min((s for s in lateral if s['n'] == peak), key=lambda s: s['seed'])
    bins = at.get('hist') or [(h['y_low_m'], h['y_high_m'], h['share']) for h in hist
                              if h['n'] == peak and h['seed'] == at['seed']
                              and h['scenario'] == at['scenario']]
    lows, highs, shares = zip(*bins)
    ax.bar(lows, shares, width=[h - lo for lo, h in zip(lows, highs)], align='edge',
           color='tab:brown', alpha=0.8)
    width = highs[-1]
    for k in range(ZONES):
        ax.axvline(width * (k + 0.5) / ZONES, color='k', ls='--', lw=0.8)
    ax.set_xlabel('lateral position y (m from the right edge)')
    ax.set_ylabel('share of vehicle-steps')
    ax.set_title(f'SUMO sublane at its capacity (n = {peak:.0f}, seed {at["seed"]:.0f}),\n'
                 f'last window; dashed: our zone centres', fontsize=9)
    ax.text(0.5, 0.98, f'{at["streams"]:.0f} streams over {at["occupied_width_share"]:.0%} '
            f'of the width\nwithin 0.85 m of a dashed centre: {at["near_centre_share"]:.0%}\n'
            f'mean per-vehicle lateral range {at["mean_vehicle_range_m"]:.2f} m',
            transform=ax.transAxes, va='top', ha='center', fontsize=8,
            bbox={'facecolor': 'white', 'alpha': 0.9, 'lw': 0})
    ax.set_xlim(0, width)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog='python -m tf_core.baseline.plot',
        description='Redraw the comparison of a finished baseline sweep: SUMO FDs beside '
                    'ours and the published ones.')
    ap.add_argument('--baseline', default='results/baseline',
                    help='folder of the baseline sweep [%(default)s]')
    ap.add_argument('--ours', default='results/fd.csv',
                    help='our own fd.csv (left out when missing) [%(default)s]')
    ap.add_argument('--out', default=None,
                    help='output PNG [BASELINE/fd_compare.png]')
    a = ap.parse_args(argv)
    fd = os.path.join(a.baseline, 'fd.csv')
    if not os.path.exists(fd):
        ap.error(f'{fd} does not exist: run `python -m tf_core.baseline` first')
    lateral_csv = os.path.join(a.baseline, 'sublane_lateral.csv')
    hist_csv = os.path.join(a.baseline, 'sublane_lateral_hist.csv')
    lateral = read_rows(lateral_csv) if os.path.exists(lateral_csv) else []
    hist = read_rows(hist_csv) if lateral else None
    out = a.out or os.path.join(a.baseline, 'fd_compare.png')
    plot_compare(read_rows(fd), lateral, a.ours if os.path.exists(a.ours) else None, out,
                 hist)
    print(f'wrote {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
