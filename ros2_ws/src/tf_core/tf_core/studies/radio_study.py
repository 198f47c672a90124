"""What an imperfect V2V radio costs the fluid: the nominal FD of the authors' strategy with
the safety filter, for loss, latency and range one at a time, and their worst combination.

For every setting of :data:`SETTINGS` it runs the FD sweep of :mod:`tf_core.studies.experiment`
(family ``authors2019``, scenario ``nominal_nudging``, ``--safety filter``) into
``OUT/<slug>/`` (kept when that folder already holds a complete sweep of the same settings,
unless ``--rerun``; the sweeps run at once, on local processes or Dask:
:mod:`tf_core.studies.scheduler`) and writes into OUT:

* ``radio.csv``: per setting the capacity, its ratio to the perfect radio's and to the
  published capacity, the whole FD's flow against the perfect radio's (the sum of the
  flows over the densities both ran), the critical density, and the safety counts over
  every run: crashes, road exits, pairs of the true state neither longitudinally nor
  laterally safe (the invariant, checked on the world's state), blind pairs (assumption H
  failed) and the cases where the filter froze;
* ``radio.md``: the same as a Markdown table;
* ``radio_fd.png``: the FDs, one panel per factor, the perfect radio in each.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..params import Radio, load_scenario
from ..reference import published_fd
from . import experiment, pages, scheduler
from .fd_table import mean_flows, read_rows, write_csv

FAMILY, SCENARIO = 'authors2019', 'nominal_nudging'
# (slug, panel, radio): one factor at a time around the perfect radio, then the worst.
SETTINGS: tuple[tuple[str, str, Radio], ...] = (
    ('perfect', 'all', Radio()),
    ('loss_0.1', 'loss', Radio(loss=0.1)),
    ('loss_0.3', 'loss', Radio(loss=0.3)),
    ('loss_0.5', 'loss', Radio(loss=0.5)),
    ('latency_1', 'latency', Radio(latency=1)),
    ('latency_2', 'latency', Radio(latency=2)),
    ('range_100', 'range', Radio(range_m=100.0)),
    ('range_50', 'range', Radio(range_m=50.0)),
    ('worst', 'range', Radio(loss=0.5, latency=2, range_m=50.0)),
)
COLUMNS = ('setting', 'radio', 'loss', 'latency', 'range_m', 'hold_steps', 'capacity_veh_h',
           'capacity_vs_perfect_pct', 'fd_flow_vs_perfect_pct', 'capacity_vs_published_pct',
           'critical_density_veh_km',
           'runs', 'seeds', 'crashes', 'road_exits', 'unsafe_pairs', 'blind_pairs',
           'fallbacks', 'filter_changed_share')


def radio_argv(radio: Radio) -> list[str]:
    """The --v2v-* options of one radio (only those that differ from the default)."""
    out = []
    if radio.range_m is not None:
        out += ['--v2v-range', f'{radio.range_m:g}']
    if radio.loss:
        out += ['--v2v-loss', f'{radio.loss:g}']
    if radio.latency:
        out += ['--v2v-latency', str(radio.latency)]
    if radio.loss_model != 'bernoulli':
        out += ['--v2v-loss-model', radio.loss_model, '--v2v-burst', f'{radio.burst:g}']
    if radio.hold is not None:
        out += ['--v2v-hold', str(radio.hold)]
    return out


def run_sweeps(args: argparse.Namespace) -> None:
    """Run every setting's sweep not already complete with the same options, all at once
    on the backend."""
    plans = [(f'{slug} ({experiment.radio_label(radio)})',
              ['--family', FAMILY, '--scenarios', SCENARIO, '--safety', 'filter',
               '--seeds', *map(str, args.seeds), '--out', os.path.join(args.out, slug)]
              + radio_argv(radio) + (['--steps', str(args.steps)] if args.steps else []))
             for slug, _, radio in SETTINGS]
    experiment.run_kept(plans, args.rerun, args.backend, 'radio_study')


def summary(out: str) -> tuple[list[dict], dict[str, list[dict]]]:
    """(the table's rows, each setting's FD rows)."""
    ref = published_fd().get(SCENARIO, [])
    published = max(f for _, f in ref) if ref else None
    strategy = load_scenario(SCENARIO, FAMILY).strategy
    fds = {slug: read_rows(os.path.join(out, slug, 'fd.csv')) for slug, _, _ in SETTINGS}
    base = mean_flows(fds['perfect'])
    perfect = max(base.values())
    table = []
    for slug, _, radio in SETTINGS:
        rows = fds[slug]
        flows = mean_flows(rows)
        cap = max(flows.values())
        common = [d for d in flows if d in base]
        whole = sum(flows[d] for d in common) / sum(base[d] for d in common)
        table.append({
            'setting': slug, 'radio': experiment.radio_label(radio), 'loss': radio.loss,
            'latency': radio.latency, 'range_m': radio.reach(strategy),
            'hold_steps': radio.hold_steps, 'capacity_veh_h': round(cap),
            'capacity_vs_perfect_pct': round(100.0 * (cap / perfect - 1.0), 1),
            'fd_flow_vs_perfect_pct': round(100.0 * (whole - 1.0), 1),
            'capacity_vs_published_pct': (round(100.0 * (cap / published - 1.0), 1)
                                          if published else ''),
            'critical_density_veh_km': max(flows, key=flows.get), 'runs': len(rows),
            'seeds': len({r['seed'] for r in rows}),
            'crashes': sum(r['crashes'] for r in rows),
            'road_exits': sum(r['road_exits'] for r in rows),
            'unsafe_pairs': sum(r['unsafe_pairs'] for r in rows),
            'blind_pairs': sum(r.get('blind_pairs') or 0 for r in rows),
            'fallbacks': sum(r.get('fallbacks') or 0 for r in rows),
            'filter_changed_share': round(sum(r['filter_changed_share'] for r in rows)
                                          / len(rows), 4)})
    return table, fds


def markdown(table: list[dict]) -> str:
    """The table as Markdown."""
    head = ('| radio | hold H | capacity (veh/h) | vs perfect | whole FD vs perfect | vs '
            'published | crit. density | runs | crashes | road exits | unsafe pairs | blind '
            'pairs | froze | changed |\n'
            '|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n')
    lines = [f'| {r["radio"]} | {r["hold_steps"]} | {r["capacity_veh_h"]} | '
             f'{r["capacity_vs_perfect_pct"]:+.1f} % | {r["fd_flow_vs_perfect_pct"]:+.1f} % | '
             f'{r["capacity_vs_published_pct"]:+.1f} % '
             f'| {r["critical_density_veh_km"]:.0f} | {r["runs"]} | {r["crashes"]} | '
             f'{r["road_exits"]} | {r["unsafe_pairs"]} | {r["blind_pairs"]} | '
             f'{r["fallbacks"]} | '
             f'{100 * r["filter_changed_share"]:.1f} % |' for r in table]
    return head + '\n'.join(lines) + '\n'


def plot(fds: dict[str, list[dict]], path: str) -> None:
    """The FDs, one panel per factor (the perfect radio in each)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    panels = ('loss', 'latency', 'range')
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), sharey=True)
    labels = {slug: experiment.radio_label(radio) for slug, _, radio in SETTINGS}
    ref = published_fd().get(SCENARIO, [])
    for ax, panel in zip(axes, panels):
        for slug, where, _ in SETTINGS:
            if where not in (panel, 'all'):
                continue
            flows = mean_flows(fds[slug])
            style = dict(color='k', lw=2.2) if slug == 'perfect' else dict(lw=1.5, marker='o',
                                                                          ms=3.5)
            if slug == 'worst':
                style = dict(color='tab:red', lw=1.5, ls='--', marker='x', ms=4)
            ax.plot(list(flows), list(flows.values()), label=labels[slug]
                    + (' (worst of all)' if slug == 'worst' else ''), **style)
        if ref:
            ax.plot([d for d, _ in ref], [f for _, f in ref], 's', mfc='none', color='0.5', ms=5,
                    label='published (authors\' code)')
        ax.set_title(f'V2V {panel}')
        ax.set_xlabel('density (veh/km)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel('flow (veh/h)')
    rows = [r for slug in fds for r in fds[slug]]
    crashes = sum(r['crashes'] for r in rows)
    exits = sum(r['road_exits'] for r in rows)
    fig.suptitle(f'{SCENARIO} ({FAMILY}, safety filter): what an imperfect radio costs; '
                 f'{len(rows)} runs, {crashes} crashes, {exits} road exits')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


INTRO = (f'The nominal FD of `{FAMILY}` ({SCENARIO}) with the safety filter, on the V2V radio '
         'of `tf_core/radio/channel.py` (range, loss, latency; [usage.md](usage.md#the-v2v-radio) '
         'has the model and the options) and the aged filter ([safety.md](safety.md), "Aged '
         'information"): one factor at a time around the perfect radio, then their worst '
         'combination; the scenario\'s K and the published grid of n. Range 450 m is Delta, '
         'the perfect radio\'s. "hold H": the steps a sender within range is assumed heard '
         'at least once (`--v2v-hold`; the smallest H whose chance of H losses in a row is at '
         'most 1e-9). "whole FD" is the sum of the flows over the grid against the perfect '
         'radio\'s; "crashes" are overlap onsets; "unsafe pairs" are pairs of the true state '
         'neither longitudinally nor laterally safe (the invariant, checked on the world\'s '
         'state that no vehicle sees); "blind pairs" are pairs not longitudinally safe while '
         'one of the two held no valid beacon of the other (where the guarantee rests on H); '
         '"froze" counts (vehicle, neighbour, step) cases of the aged filter\'s lateral freeze; '
         '"changed" is the share of commands the filter changed.')


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog='python -m tf_core.studies.radio_study', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seeds', nargs='+', type=int, default=[1], help='[%(default)s]')
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                    help='parallel worker processes [%(default)s]')
    scheduler.add_options(ap)
    ap.add_argument('--steps', type=int, default=0,
                    help="K per run; 0 = the scenario's (5998) [%(default)s]")
    ap.add_argument('--out', default='results/radio', help='[%(default)s]')
    ap.add_argument('--rerun', action='store_true',
                    help='rerun complete sweeps too (every run: implies --no-resume)')
    ap.add_argument('--table-only', action='store_true',
                    help='only write the table and plot from the sweeps in OUT')
    ap.add_argument('--doc', default=None, metavar='PATH',
                    help='also write the study\'s page there (the table, the plot copied '
                         'beside it, the command, machine and date of every sweep)')
    args = ap.parse_args(argv)
    if args.jobs < 1 or args.steps < 0:
        ap.error('--jobs must be >= 1 and --steps >= 0')
    args.resume = args.resume and not args.rerun
    args.backend = scheduler.backend_of(args, ap)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    if not args.table_only:
        run_sweeps(args)
    try:
        table, fds = summary(args.out)
    except FileNotFoundError as err:
        print(f'radio_study: error: a sweep is missing ({err}); run without --table-only',
              file=sys.stderr)
        return 1
    write_csv(os.path.join(args.out, 'radio.csv'), COLUMNS, table)
    text = markdown(table)
    with open(os.path.join(args.out, 'radio.md'), 'w') as fh:
        fh.write(text)
    png = os.path.join(args.out, 'radio_fd.png')
    plot(fds, png)
    print('\n' + text)
    print(f'wrote {args.out}/radio.csv, radio.md, radio_fd.png')
    bad = sum(r['crashes'] + r['road_exits'] + r['unsafe_pairs'] for r in table)
    blind = sum(r['blind_pairs'] for r in table)
    if args.doc:
        counts = (f'{sum(r["runs"] for r in table)} runs: '
                  f'{sum(r["crashes"] for r in table)} crashes, '
                  f'{sum(r["road_exits"] for r in table)} road exits, '
                  f'{sum(r["unsafe_pairs"] for r in table)} unsafe pairs, {blind} blind pairs.')
        pages.write_page(args.doc, 'What an imperfect V2V radio costs', pages.command_line(
            'tf_core.studies.radio_study', argv), INTRO, [(png, 'radio_fd.png')],
            text + '\n' + counts + '\n',
            [os.path.join(args.out, slug) for slug, _, _ in SETTINGS])
        print(f'wrote {args.doc}')
    if blind:
        print(f'note: assumption H failed in {blind} (pair, step) cases (blind pairs)',
              file=sys.stderr)
    if bad:
        print(f'WARNING: {bad} crash, road-exit or unsafe-pair events', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
