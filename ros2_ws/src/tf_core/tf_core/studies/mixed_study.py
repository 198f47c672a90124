"""Mixed traffic on the ring: the FD of CAVs among human drivers at CAV shares from 0 to 1
(docs/mixed_traffic.md).

For every share of :data:`SHARES` it runs the FD sweep of :mod:`tf_core.studies.experiment`
(scenario ``nominal_nudging``, each of the CAVs' ``--families``, ``--safety filter``, the
grid :data:`GRID`, which reaches down to the all-human FD's peak) into
``OUT/<family>/cav_<share>/``, and for the first family again with ``--trucks`` of the
vehicles trucks into ``OUT/<family>+trucks<share>/cav_<share>/`` (kept when complete with
the same settings, unless ``--rerun``; every sweep at once on one runner:
:mod:`tf_core.studies.scheduler`) and writes into OUT:

* ``mixed.csv`` / ``mixed.md``: per family, truck share and CAV share the capacity (the
  peak of the FD of the mean flow over seeds) and the spread of the seeds' own peaks, the
  capacity against the all-CAV and the all-human ones (with trucks also against the same
  share without), the critical density, and the crashes by cause;
* ``mixed_capacity.png``: capacity against the CAV share, one line per family, beside the
  figures of the lane-free microscopic study the issue names (5 % humans: -16 %; 20 %:
  about half; lane-free beats all-human traffic only from about 60 % CAVs);
* ``mixed_fd.png``: the FDs, one panel per family, one curve per share;
* ``emergency.csv`` / ``emergency.md``: one emergency vehicle among the first family's CAVs
  (all CAVs, and 80 % CAVs among humans) at :data:`EMERGENCY_GRID`, with the CAVs making
  way and without (``+no_yield``): its travel time per km against the other CAV cars';
* ``stationary.csv`` / ``stationary.md``: the first family's capacity at
  :data:`STATIONARY_SHARES` from runs :data:`RUN_LENGTHS` times the study's K (the flow
  window unchanged, at their end), on :data:`STATIONARY_GRID`, beside the all-CAV capacity of runs
  as long: whether the FD of the paper's run length is that of a stationary state;
* with ``--sumo FD_CSV`` (``python -m tf_core.baseline --models sumo_idm_human``: SUMO's IDM
  on three lanes with the human driver's parameters), ``sumo_check.md``: the all-human
  capacity beside SUMO's.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..params import load_scenario
from . import experiment, pages, scheduler
from .fd_table import mean_flows, read_rows, write_csv

SCENARIO = 'nominal_nudging'
FAMILIES = ('authors2019+passing', 'authors2019')
SHARES = (0.0, 0.05, 0.2, 0.4, 0.6, 0.8, 0.95, 1.0)
# n on the 1 km ring: down to 20 (the all-human FD peaks near 50-70 veh/km), up past the
# all-CAV FD's peak (about 200).
GRID = (20, 30, 40, 50, 60, 70, 80, 100, 125, 150, 200, 250, 300, 350, 400, 450)
# The lane-free microscopic study of mixed traffic on a ring the issue cites (CAVs on a
# potential-lines controller among strip-based human drivers): (CAV share, capacity
# against all-CAV) where it gives a figure, and the share from which lane-free traffic beats
# all-human traffic. Its words: 5 % humans cut capacity by 16 %, 20 % "nearly halve" it.
LITERATURE = ((0.95, 0.84), (0.8, 0.5))
LITERATURE_BREAK_EVEN = 0.6
# The emergency vehicle's runs: densities (veh/km) and CAV shares.
EMERGENCY_GRID = (50, 100, 150, 200)
EMERGENCY_SHARES = (1.0, 0.8)
# The stationary check: runs 1, 2 and 3 times the study's K (the flow window the family's,
# at the end of each), for the first family at the goal's share and all-CAV, on a grid
# about the capacity. In a mixed ring the humans sort onto the right lane (MOBIL's
# keep-right bias) over many minutes, and a run of the paper's K may end before they do.
RUN_LENGTHS = (1, 2, 3)
STATIONARY_SHARES = (0.8, 0.95, 1.0)
STATIONARY_GRID = (100, 125, 150, 175, 200, 250)
STATIONARY_COLUMNS = ('family', 'steps', 'cav_share', 'capacity_veh_h',
                      'seed_capacity_min_veh_h', 'seed_capacity_max_veh_h',
                      'capacity_vs_all_cav_pct', 'critical_density_veh_km', 'runs',
                      'crashes_by_cav', 'crashes_by_human')
EMERGENCY_COLUMNS = ('family', 'cav_share', 'density_veh_km', 'runs',
                     'emergency_travel_s_km', 'cav_travel_s_km', 'emergency_vs_cav_pct',
                     'crashes_by_cav', 'crashes_by_human')
COLUMNS = ('family', 'truck_share', 'cav_share', 'capacity_veh_h', 'seed_capacity_min_veh_h',
           'seed_capacity_max_veh_h', 'capacity_vs_all_cav_pct', 'capacity_vs_all_human',
           'capacity_vs_no_trucks_pct', 'critical_density_veh_km', 'runs', 'seeds',
           'crashes', 'crashes_by_cav', 'crashes_by_human', 'road_exits', 'unsafe_pairs')


def slug(share: float) -> str:
    """The folder of one share's sweep, e.g. cav_0.8."""
    return f'cav_{share:g}'


def sweep_out(out: str, family: str, trucks: float, share: float) -> str:
    """The folder of one sweep."""
    return os.path.join(out, family + (f'+trucks{trucks:g}' if trucks else ''), slug(share))


def settings(args: argparse.Namespace) -> list[tuple[str, float]]:
    """The (family, truck share) pairs: every family without trucks, the first with."""
    return ([(family, 0.0) for family in args.families]
            + ([(args.families[0], args.trucks)] if args.trucks else []))


def emergency_settings(args: argparse.Namespace) -> list[tuple[str, float]]:
    """The (family, CAV share) pairs of the emergency vehicle's runs: the first family with
    the CAVs making way and without."""
    return [(family, share) for family in (args.families[0], args.families[0] + '+no_yield')
            for share in EMERGENCY_SHARES]


def emergency_out(out: str, family: str, share: float) -> str:
    """The folder of one of the emergency vehicle's sweeps."""
    return os.path.join(out, 'emergency', family, slug(share))


def study_steps(args: argparse.Namespace) -> int:
    """The study's K: ``--steps``, else the family's."""
    return args.steps or load_scenario(SCENARIO, args.families[0]).measurement.steps


def stationary_out(out: str, family: str, steps: int, share: float) -> str:
    """The folder of one sweep of the stationary check."""
    return os.path.join(out, 'stationary', family, f'steps_{steps}', slug(share))


def stationary_settings(args: argparse.Namespace) -> list[tuple[int, float]]:
    """The (K, CAV share) pairs of the stationary check."""
    k = study_steps(args)
    return [(m * k, share) for m in RUN_LENGTHS for share in STATIONARY_SHARES]


def run_sweeps(args: argparse.Namespace) -> None:
    """Every sweep not already complete, all at once on the backend."""
    steps = ['--steps', str(args.steps)] if args.steps else []
    common = ['--scenarios', SCENARIO, '--safety', 'filter', '--seeds', *map(str, args.seeds),
              '--no-extend']
    plans = [(f'{family} trucks {trucks:g} CAV share {share:g}',
              ['--family', family, *common, '--grid', *map(str, GRID),
               '--out', sweep_out(args.out, family, trucks, share), '--cav-share',
               f'{share:g}'] + (['--truck-share', f'{trucks:g}'] if trucks else []) + steps)
             for family, trucks in settings(args) for share in SHARES]
    plans += [(f'{family} emergency CAV share {share:g}',
               ['--family', family, *common, '--grid', *map(str, EMERGENCY_GRID),
                '--out', emergency_out(args.out, family, share), '--cav-share', f'{share:g}',
                '--emergency', '1'] + steps)
              for family, share in emergency_settings(args)]
    plans += [(f'{args.families[0]} CAV share {share:g}, K = {steps}',
               ['--family', args.families[0], *common, '--grid', *map(str, STATIONARY_GRID),
                '--out', stationary_out(args.out, args.families[0], steps, share),
                '--cav-share', f'{share:g}', '--steps', str(steps)])
              for steps, share in stationary_settings(args)]
    experiment.run_kept(plans, args.rerun, args.backend, 'mixed_study')


def emergency_table(out: str, pairs: list[tuple[str, float]]) -> list[dict]:
    """Per (family, share, density): the emergency vehicle's and the other CAV cars' mean
    travel times per km over the seeds (1000 / their mean speed over the flow window)."""
    table = []
    for family, share in pairs:
        rows = read_rows(os.path.join(emergency_out(out, family, share), 'fd.csv'))
        for density in sorted({r['density_veh_km'] for r in rows}):
            mine = [r for r in rows if r['density_veh_km'] == density]
            ev = sum(1000.0 / r['emergency_speed_m_s'] for r in mine) / len(mine)
            cav = sum(1000.0 / r['cav_speed_m_s'] for r in mine) / len(mine)
            table.append({'family': family, 'cav_share': share, 'density_veh_km': density,
                          'runs': len(mine), 'emergency_travel_s_km': round(ev, 1),
                          'cav_travel_s_km': round(cav, 1),
                          'emergency_vs_cav_pct': round(100.0 * (ev / cav - 1.0), 1),
                          'crashes_by_cav': sum(r['crashes_by_cav'] for r in mine),
                          'crashes_by_human': sum(r['crashes_by_human'] for r in mine)})
    return table


def emergency_markdown(table: list[dict]) -> str:
    """The emergency vehicle's table as Markdown."""
    head = ('| CAVs\' family | CAV share | density (veh/km) | runs | emergency vehicle (s/km) '
            '| other CAV cars (s/km) | emergency vs others | crashes: by a CAV | by a human |\n'
            '|---|---:|---:|---:|---:|---:|---:|---:|---:|\n')
    return head + '\n'.join(
        f'| {r["family"]} | {100 * r["cav_share"]:.0f} % | {r["density_veh_km"]:.0f} | '
        f'{r["runs"]} | {r["emergency_travel_s_km"]} | {r["cav_travel_s_km"]} | '
        f'{r["emergency_vs_cav_pct"]:+.1f} % | {r["crashes_by_cav"]} | '
        f'{r["crashes_by_human"]} |' for r in table) + '\n'


def stationary_table(out: str, family: str, pairs: list[tuple[int, float]]) -> list[dict]:
    """Per (K, share) of the stationary check: the capacity (the peak of the FD of the mean
    flow over seeds), the seeds' own peaks, the capacity against the all-CAV one of runs as
    long, and the crashes by cause."""
    fds = {key: read_rows(os.path.join(stationary_out(out, family, *key), 'fd.csv'))
           for key in pairs}
    flows = {key: mean_flows(rows) for key, rows in fds.items()}
    table = []
    for steps, share in pairs:
        rows, mine = fds[(steps, share)], flows[(steps, share)]
        all_cav = max(flows[(steps, 1.0)].values())
        stats = _fd_stats(rows, mine)
        table.append({'family': family, 'steps': steps, 'cav_share': share, **stats,
                      'capacity_vs_all_cav_pct': round(
                          100.0 * (max(mine.values()) / all_cav - 1.0), 1)})
    return table


def stationary_markdown(table: list[dict], time_step: float) -> str:
    """The stationary check's table as Markdown."""
    head = ('| CAVs\' family | run: steps (s) | CAV share | capacity (veh/h) | seeds\' peaks | vs '
            'all-CAV, runs as long | crit. density | runs | crashes: by a CAV | by a human |\n'
            '|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n')
    return head + '\n'.join(
        f'| {r["family"]} | {r["steps"]} ({r["steps"] * time_step:.0f}) | '
        f'{100 * r["cav_share"]:.0f} % | '
        f'{r["capacity_veh_h"]} | {r["seed_capacity_min_veh_h"]}-'
        f'{r["seed_capacity_max_veh_h"]} | {r["capacity_vs_all_cav_pct"]:+.1f} % | '
        f'{r["critical_density_veh_km"]:.0f} | {r["runs"]} | {r["crashes_by_cav"]} | '
        f'{r["crashes_by_human"]} |' for r in table) + '\n'


def _fd_stats(rows: list[dict], flows: dict) -> dict:
    """What both tables give of one sweep (its FD rows, and the mean flow over seeds per
    density): the capacity, the seeds' own peaks, the critical density, the runs and the
    crashes by cause."""
    peaks = _seed_peaks(rows)
    return {'capacity_veh_h': round(max(flows.values())),
            'seed_capacity_min_veh_h': round(min(peaks)),
            'seed_capacity_max_veh_h': round(max(peaks)),
            'critical_density_veh_km': max(flows, key=flows.get), 'runs': len(rows),
            'crashes_by_cav': sum(r.get('crashes_by_cav') or 0 for r in rows),
            'crashes_by_human': sum(r.get('crashes_by_human') or 0 for r in rows)}


def _seed_peaks(rows: list[dict]) -> list[float]:
    """Each seed's own FD peak (veh/h)."""
    peaks: dict[int, float] = {}
    for r in rows:
        peaks[r['seed']] = max(peaks.get(r['seed'], 0.0), r['flow_veh_h'])
    return list(peaks.values())


def summary(out: str, pairs: list[tuple[str, float]]) -> tuple[list[dict], dict]:
    """(the table's rows, each (family, trucks, share)'s FD rows)."""
    fds = {(f, t, s): read_rows(os.path.join(sweep_out(out, f, t, s), 'fd.csv'))
           for f, t in pairs for s in SHARES}
    fd_flows = {key: mean_flows(rows) for key, rows in fds.items()}
    capacity = {key: max(flows.values()) for key, flows in fd_flows.items()}
    table = []
    for family, trucks in pairs:
        for share in SHARES:
            rows = fds[(family, trucks, share)]
            cap = capacity[(family, trucks, share)]
            plain = capacity.get((family, 0.0, share)) if trucks else None
            table.append({
                'family': family, 'truck_share': trucks, 'cav_share': share,
                **_fd_stats(rows, fd_flows[(family, trucks, share)]),
                'capacity_vs_all_cav_pct': round(
                    100.0 * (cap / capacity[(family, trucks, 1.0)] - 1.0), 1),
                'capacity_vs_all_human': round(cap / capacity[(family, trucks, 0.0)], 2),
                'capacity_vs_no_trucks_pct': (round(100.0 * (cap / plain - 1.0), 1)
                                              if plain else ''),
                'seeds': len({r['seed'] for r in rows}),
                'crashes': sum(r['crashes'] for r in rows),
                'road_exits': sum(r['road_exits'] for r in rows),
                'unsafe_pairs': sum(r['unsafe_pairs'] for r in rows)})
    return table, fds


def markdown(table: list[dict]) -> str:
    """The table as Markdown."""
    head = ('| CAVs\' family | trucks | CAV share | capacity (veh/h) | seeds\' peaks | vs '
            'all-CAV | vs all-human | vs no trucks | crit. density | runs | crashes: by a '
            'CAV | by a human | road exits | unsafe pairs |\n'
            '|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n')
    lines = []
    for r in table:
        trucks = r['capacity_vs_no_trucks_pct']
        lines.append(
            f'| {r["family"]} | {100 * r["truck_share"]:.0f} % | {100 * r["cav_share"]:.0f} % '
            f'| {r["capacity_veh_h"]} | {r["seed_capacity_min_veh_h"]}-'
            f'{r["seed_capacity_max_veh_h"]} | {r["capacity_vs_all_cav_pct"]:+.1f} % | '
            f'{r["capacity_vs_all_human"]:.2f} x | '
            + (f'{trucks:+.1f} %' if trucks != '' else '') +
            f' | {r["critical_density_veh_km"]:.0f} | {r["runs"]} | {r["crashes_by_cav"]} | '
            f'{r["crashes_by_human"]} | {r["road_exits"]} | {r["unsafe_pairs"]} |')
    return head + '\n'.join(lines) + '\n'


def sumo_check(table: list[dict], sumo_csv: str) -> str:
    """The all-human capacities (0 % CAVs, no trucks) beside SUMO's IDM's, as Markdown."""
    sumo = [r for r in read_rows(sumo_csv) if r['scenario'] == 'sumo_idm_human']
    if not sumo:
        raise ValueError(f'{sumo_csv} holds no sumo_idm_human rows')
    flows = mean_flows(sumo)
    peak = max(flows, key=flows.get)
    sumo_cap = flows[peak]
    seeds = len({r['seed'] for r in sumo})
    # with no CAV the family does not matter: its first all-human sweep
    ours = next(r for r in table if r['cav_share'] == 0.0 and not r['truck_share'])
    lines = ['| all-human traffic | capacity (veh/h) | crit. density | vs SUMO |',
             '|---|---:|---:|---:|',
             f'| SUMO {sumo[0]["engine"]}, IDM on three 3.4 m lanes (LC2013), {seeds} '
             f'seed{"s" if seeds != 1 else ""} | {round(sumo_cap)} | {peak:.0f} | |',
             f'| ours: IDM with the HDM\'s reaction time and errors, MOBIL, {ours["seeds"]} '
             f'seed{"s" if ours["seeds"] != 1 else ""} | {ours["capacity_veh_h"]} | '
             f'{ours["critical_density_veh_km"]:.0f} | '
             f'{100.0 * (ours["capacity_veh_h"] / sumo_cap - 1.0):+.1f} % |']
    return '\n'.join(lines) + '\n'


def _label(family: str, trucks: float) -> str:
    return family + (f', {100 * trucks:.0f} % trucks' if trucks else '')


def plot_capacity(table: list[dict], path: str, longest: list[dict],
                  time_step: float) -> None:
    """Capacity against the CAV share, beside the literature's figures and the stationary
    check's longest runs (``longest``: its rows of one K)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    pairs = list(dict.fromkeys((r['family'], r['truck_share']) for r in table))
    for family, trucks in pairs:
        mine = [r for r in table if (r['family'], r['truck_share']) == (family, trucks)]
        share = [100 * r['cav_share'] for r in mine]
        ax.plot(share, [r['capacity_veh_h'] for r in mine], marker='o',
                ls='--' if trucks else '-', label=_label(family, trucks))
        ax.fill_between(share, [r['seed_capacity_min_veh_h'] for r in mine],
                        [r['seed_capacity_max_veh_h'] for r in mine], alpha=0.15)
    if longest:
        ax.plot([100 * r['cav_share'] for r in longest],
                [r['capacity_veh_h'] for r in longest], marker='D', ls='none', color='k',
                mfc='none', label=f'{longest[0]["family"]}, runs of '
                f'{longest[0]["steps"] * time_step:.0f} s')
    cars = [r for r in table if not r['truck_share']]
    top = max(r['capacity_veh_h'] for r in cars if r['cav_share'] == 1.0)
    human = min(r['capacity_veh_h'] for r in cars if r['cav_share'] == 0.0)
    ax.plot([100 * s for s, _ in LITERATURE], [top * f for _, f in LITERATURE], 'kx', ms=9,
            label='the microscopic study\'s figures (x our best all-CAV capacity)')
    ax.axhline(human, color='0.5', ls=':', lw=1, label='all-human capacity (ours)')
    ax.axvline(100 * LITERATURE_BREAK_EVEN, color='k', ls='--', lw=0.8,
               label='the study: beats all-human from here')
    ax.axvline(80, color='tab:green', ls='-.', lw=0.8, label='goal: 20 % humans cost <= 25 %')
    ax.plot([80], [0.75 * top], marker='v', color='tab:green', ms=8, ls='none')
    ax.set_xlabel('CAV share (%)')
    ax.set_ylabel('capacity (veh/h): the FD\'s peak')
    ax.set_title(f'{SCENARIO}, 1 km ring, safety filter: CAVs among human drivers')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_fds(fds: dict, pairs: list[tuple[str, float]], path: str) -> None:
    """The FDs, a panel per (family, trucks), a curve per share."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(pairs), figsize=(6.0 * len(pairs), 4.6), sharey=True,
                             squeeze=False)
    cmap = plt.get_cmap('viridis')
    for ax, (family, trucks) in zip(axes[0], pairs):
        for k, share in enumerate(SHARES):
            flows = mean_flows(fds[(family, trucks, share)])
            ax.plot(list(flows), list(flows.values()), marker='o', ms=3,
                    color=cmap(k / (len(SHARES) - 1)), label=f'{100 * share:.0f} % CAVs')
        ax.set_title(_label(family, trucks))
        ax.set_xlabel('density (veh/km)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0][0].set_ylabel('flow (veh/h)')
    fig.suptitle(f'{SCENARIO} with the safety filter, humans on 3.4 m lanes (IDM, MOBIL)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


INTRO = ('The FD of the ring scenario `nominal_nudging` with the safety filter, its vehicles '
         'a share of CAVs (the family named) and human drivers: IDM car following with the '
         'Human Driver Model\'s reaction time and estimation errors, MOBIL lane changes on '
         '3.4 m virtual lanes (the model and its sources: [mixed_traffic.md]'
         '(mixed_traffic.md)). A human is seen where some CAV\'s sensing range (200 m) '
         'reaches it, the CAVs sharing what they see; the range rule holds against the '
         'rest ([safety.md](safety.md#human-drivers-mixed-traffic)). The humans are drawn '
         'from '
         'each run\'s seed. "capacity" is '
         'the peak of the FD of the mean flow over the seeds, "seeds\' peaks" the range of '
         'each seed\'s own; "crashes by a CAV / by a human" split the overlap onsets by the '
         'vehicle that caused each (tf_core/safety/blame.py: who moved into the other\'s '
         'band within 12 s, else the follower); "unsafe pairs" are (CAV, step) pairs the '
         'filter found neither longitudinally nor laterally safe, with a human taken at its '
         'reasonable worst case: most are humans following a CAV closer than that worst '
         'case allows, which no CAV can prevent.')


STATIONARY_INTRO = (
    'The FDs above are measured as the paper measures the all-CAV ring: {k} steps ('
    '{seconds:.0f} s) from the placement, the flow over the window at their end. A mixed '
    'ring is slower to settle: its humans drift onto the right lane (MOBIL\'s keep-right '
    'bias), each change waiting for a gap in a lane that fills with humans, and until they '
    'have, humans left on the middle or the left lane hold the CAVs there back. Near the '
    'capacity a {seconds:.0f} s run ends before or after that depending on its seed (the '
    'spread of the seeds\' peaks above). The same sweeps with runs 1, 2 and 3 times as long '
    '(the flow window the same length, at their end), on a grid about the capacity ({grid} '
    'veh/km), each against the all-CAV FD of runs as long:')


EMERGENCY_INTRO = ('One of the CAV cars an emergency vehicle: desired speed 40 m/s, and the '
                   'CAVs up to 150 m ahead of it whose band overlaps its own head for the '
                   'nearer side of its band (`Strategy.yield_range`; `+no_yield`: none does, '
                   'it has its nudging alone). Its travel time per km, 1000 s over its mean '
                   'speed over the flow window, against the mean of the other CAV cars\'; '
                   'the mean over the seeds.')


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog='python -m tf_core.studies.mixed_study',
                                 description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--families', nargs='+', default=list(FAMILIES),
                    help="the CAVs' families [%(default)s]")
    ap.add_argument('--seeds', nargs='+', type=int, default=[1, 2, 3], help='[%(default)s]')
    ap.add_argument('--trucks', type=float, default=0.1, metavar='SHARE',
                    help='the truck share of the first family\'s second set of sweeps; 0: '
                    'none [%(default)s]')
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                    help='parallel worker processes [%(default)s]')
    scheduler.add_options(ap)
    ap.add_argument('--steps', type=int, default=0,
                    help="K per run; 0 = the family's (5998) [%(default)s]")
    ap.add_argument('--out', default='results/mixed', help='[%(default)s]')
    ap.add_argument('--sumo', default=None, metavar='FD_CSV',
                    help='the fd.csv of SUMO\'s sumo_idm_human baseline, to check the '
                    'all-human capacity against')
    ap.add_argument('--rerun', action='store_true',
                    help='rerun complete sweeps too (every run: implies --no-resume)')
    ap.add_argument('--table-only', action='store_true',
                    help='only write the table and plots from the sweeps in OUT')
    ap.add_argument('--doc', default=None, metavar='PATH',
                    help="also write the study's page there (the table, the plots copied "
                         'beside it, the command, machine and date of every sweep)')
    args = ap.parse_args(argv)
    if args.jobs < 1 or args.steps < 0 or not 0.0 <= args.trucks < 1.0:
        ap.error('--jobs must be >= 1, --steps >= 0 and --trucks in [0, 1)')
    args.families = tuple(args.families)
    args.resume = args.resume and not args.rerun
    args.backend = scheduler.backend_of(args, ap)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    if not args.table_only:
        run_sweeps(args)
    try:
        table, fds = summary(args.out, settings(args))
        ev_table = emergency_table(args.out, emergency_settings(args))
        still_pairs = stationary_settings(args)
        still = stationary_table(args.out, args.families[0], still_pairs)
    except FileNotFoundError as err:
        print(f'mixed_study: error: a sweep is missing ({err}); run without --table-only',
              file=sys.stderr)
        return 1
    write_csv(os.path.join(args.out, 'mixed.csv'), COLUMNS, table)
    text = markdown(table)
    with open(os.path.join(args.out, 'mixed.md'), 'w') as fh:
        fh.write(text)
    cap_png = os.path.join(args.out, 'mixed_capacity.png')
    fd_png = os.path.join(args.out, 'mixed_fd.png')
    time_step = load_scenario(SCENARIO, args.families[0]).measurement.time_step
    k = study_steps(args)
    longest = max(r['steps'] for r in still)
    plot_capacity(table, cap_png, [r for r in still if r['steps'] == longest], time_step)
    plot_fds(fds, settings(args), fd_png)
    write_csv(os.path.join(args.out, 'emergency.csv'), EMERGENCY_COLUMNS, ev_table)
    ev_text = emergency_markdown(ev_table)
    with open(os.path.join(args.out, 'emergency.md'), 'w') as fh:
        fh.write(ev_text)
    write_csv(os.path.join(args.out, 'stationary.csv'), STATIONARY_COLUMNS, still)
    still_text = stationary_markdown(still, time_step)
    with open(os.path.join(args.out, 'stationary.md'), 'w') as fh:
        fh.write(still_text)
    check = ''
    if args.sumo:
        check = sumo_check(table, args.sumo)
        with open(os.path.join(args.out, 'sumo_check.md'), 'w') as fh:
            fh.write(check)
    print('\n' + text + '\n' + still_text + '\n' + ev_text + ('\n' + check if check else ''))
    print(f'wrote {args.out}/mixed.csv, mixed.md, stationary.csv, stationary.md, '
          'emergency.csv, emergency.md, mixed_capacity.png, mixed_fd.png'
          + (', sumo_check.md' if check else ''))
    by_cav = sum(r['crashes_by_cav'] for r in table + ev_table + still)
    if args.doc:
        counts = (f'{sum(r["runs"] for r in table)} runs: '
                  f'{sum(r["crashes_by_cav"] for r in table)} crashes caused by a CAV, '
                  f'{sum(r["crashes_by_human"] for r in table)} by a human, '
                  f'{sum(r["road_exits"] for r in table)} road exits.')
        pages.write_page(args.doc, 'CAVs among human drivers: the FD at CAV shares',
                         pages.command_line('tf_core.studies.mixed_study', argv), INTRO,
                         [(cap_png, 'mixed_capacity.png'), (fd_png, 'mixed_fd.png')],
                         text + '\n' + counts + '\n'
                         + '\n## Stationary capacity: longer runs\n\n'
                         + STATIONARY_INTRO.format(
                             k=k, seconds=k * time_step,
                             grid=', '.join(map(str, STATIONARY_GRID)))
                         + '\n\n' + still_text
                         + ('\n## All-human traffic against SUMO\n\n' + check if check
                            else '')
                         + '\n## An emergency vehicle\n\n' + EMERGENCY_INTRO + '\n\n'
                         + ev_text,
                         [sweep_out(args.out, f, t, s) for f, t in settings(args)
                          for s in SHARES]
                         + [emergency_out(args.out, f, s) for f, s in emergency_settings(args)]
                         + [stationary_out(args.out, args.families[0], steps, s)
                            for steps, s in still_pairs])
        print(f'wrote {args.doc}')
    if by_cav or sum(r['road_exits'] for r in table):
        print(f'WARNING: {by_cav} crashes caused by a CAV, '
              f'{sum(r["road_exits"] for r in table)} road exits', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
