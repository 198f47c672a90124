"""Every study's page (studies/pages.py and each study's --doc): the record of what made the
results, the stamp on the page, the figures beside it and the tables drawn from synthetic
sweeps (no simulation)."""

from __future__ import annotations

import json
import os

from tf_core.baseline import sweep as baseline
from tf_core.studies import (ablation, experiment, incident_study, mixed_study, pages,
                             radio_study, safety_table)
from tf_core.studies.fd_table import FD_COLUMNS, SUMMARY_COLUMNS, write_csv

PNG = b'\x89PNG\r\n\x1a\n'
SCENARIOS = ('no_nudging', 'moderate_nudging', 'nominal_nudging', 'nominal_widened')


def fd_rows(family: str, scenario: str, flows: dict[int, float], safety: str = 'filter',
            seeds: tuple[int, ...] = (1,), **extra) -> list[dict]:
    """FD rows of a sweep: one per n and seed, the flow given per n (+ the seed)."""
    return [{'scenario': scenario, 'family': family, 'safety': safety, 'engine': 'batch',
             'n': n, 'seed': seed, 'steps': 600, 'density_veh_km': float(n),
             'flow_veh_h': flow + seed, 'space_mean_flow_veh_h': flow,
             'mean_speed_m_s': 10.0, 'detector_crossings': 1, 'crashes': 0, 'road_exits': 0,
             'filter_changed_share': 0.02 if safety == 'filter' else 0.0, 'unsafe_pairs': 0,
             'wall_time_s': 1.0, **extra}
            for n, flow in flows.items() for seed in seeds]


def test_a_page_made_by_its_own_command_says_so_in_one_line(tmp_path):
    out, fig = tmp_path / 'results', tmp_path / 'results' / 'fd.png'
    out.mkdir()
    fig.write_bytes(PNG)
    pages.record(str(out), 'python -m x --out results', 12.3)
    stamp = json.loads((out / pages.MADE).read_text())
    assert stamp['command'] == 'python -m x --out results' and stamp['wall_s'] == 12.3
    assert stamp['cores'] == os.cpu_count() and len(stamp['date']) == 10
    doc = tmp_path / 'docs' / 'page.md'
    pages.write_page(str(doc), 'A title', 'python -m x --out results', 'The intro.',
                     [(str(fig), 'page.png')], 'The body.', [str(out)])
    text = doc.read_text()
    assert text.startswith('# A title\n\nMade by `python -m x --out results` on ')
    assert f', {stamp["date"]}, 12 s wall.' in text
    assert '![page](page.png)' in text and (tmp_path / 'docs' / 'page.png').read_bytes() == PNG
    assert text.index('The intro.') < text.index('![page]') < text.index('The body.')
    assert 'Where the results come from' not in text


def test_a_page_drawn_by_another_command_names_every_run_it_reads(tmp_path):
    made, bare = tmp_path / 'a', tmp_path / 'b'
    made.mkdir()
    bare.mkdir()
    pages.record(str(made), 'python -m sweep --out a', 60.0)
    doc = tmp_path / 'page.md'
    pages.write_page(str(doc), 'T', 'python -m study --table-only', 'I.', [], 'B.',
                     [str(made), str(bare)])
    text = doc.read_text()
    assert 'Drawn by `python -m study --table-only` on ' in text
    tail = text.split('## Where the results come from\n\n')[1].splitlines()
    assert tail[0].startswith(f'- `{made}`: `python -m sweep --out a` on ')
    assert tail[0].endswith(', 60 s wall')
    assert tail[1] == f'- `{bare}`: not recorded'


def test_the_fd_page_from_a_sweep_s_tables(tmp_path):
    out, doc = tmp_path / 'results', tmp_path / 'docs' / 'fd.md'
    out.mkdir()
    rows = []
    for s in SCENARIOS:
        rows += fd_rows('authors2019', s, {150: 11000.0, 200: 12000.0, 450: 0.0},
                        seeds=(1, 2))
    write_csv(str(out / 'fd.csv'), FD_COLUMNS, rows)
    argv = ['--family', 'authors2019', '--table-only', '--out', str(out), '--doc', str(doc)]
    assert experiment.main(argv) == 0
    text = doc.read_text()
    assert (tmp_path / 'docs' / 'fd.png').read_bytes()[:8] == PNG
    assert '![fd](fd.png)' in text
    # capacity: the mean over seeds 1 and 2 at 200 veh/km; the published no-nudging 11800
    assert '| no_nudging | 12002 | 11800 | +1.7 % | 200 | 150 | 450 | 450 | 200 |' in text
    # every density: mean (min-max); the published flow, and the difference above 1000 veh/h
    assert '| 150 | **11002** (11001-11002); published 11800, -7 % |' in text
    assert '| 450 | **2** (1-2); published 17 |' in text
    assert '| all | 24 | 0 (0) | 0 (0) | 0 | 2.0 %, 2.0 % |' in text
    assert f'- `{out}`: not recorded' in text     # written by hand here, not by a sweep
    assert experiment.main(['--table-only', '--out', str(tmp_path / 'none')]) == 1


def test_the_ablation_page_has_the_single_and_the_path_tables(tmp_path):
    rows = []
    for family, kind, _ in ablation.variants():
        scale = 0.5 if kind == 'cumulative' else 1.0
        for s in SCENARIOS:
            grid = ablation.GRID.get(s, ablation.DEFAULT_GRID)
            rows += [dict(r, family=family) for r in
                     fd_rows(family, s, {grid[0]: 10000.0 * scale, grid[1]: 9000.0 * scale},
                             safety='none')]
    write_csv(str(tmp_path / 'fd.csv'), FD_COLUMNS, rows)
    doc = tmp_path / 'ablation.md'
    assert ablation.main(['--table-only', '--out', str(tmp_path), '--doc', str(doc)]) == 0
    tables = doc.read_text().split('## Where the results come from')[0]
    single, path = tables.split('## From the text to the code')
    assert '| `authors2019-omega_text` | 10001 (+0.0 %) |' in single
    assert '| `paper` | 5001 (-50.0 %) |' in path
    assert '| `+omega` | 5001 (-50.0 %) |' in path     # a step named by what it adds
    assert path.rstrip().splitlines()[-1].startswith('| `authors2019` | 10001 (+0.0 %) |')


def test_the_safety_page_names_every_sweep(tmp_path):
    for safety in ('none', 'filter'):
        folder = safety_table.folder(str(tmp_path), 'authors2019', safety)
        os.makedirs(folder)
        write_csv(f'{folder}/fd.csv', FD_COLUMNS,
                  fd_rows('authors2019', 'nominal_nudging', {200: 15000.0}, safety=safety))
        pages.record(folder, f'python -m sweep {safety}', 1.0)
    doc = tmp_path / 'safety.md'
    assert safety_table.main(['--families', 'authors2019', '--table-only', '--out',
                              str(tmp_path), '--doc', str(doc)]) == 0
    text = doc.read_text()
    assert '| authors2019 | nominal_nudging | 15700 | 15001 (96 %) | 0 / 0 |' in text
    assert '- `filter`: 1 runs, 0 overlap onsets, 0 road-exit onsets, 0 unsafe pairs.' in text
    assert '- `none`: 1 runs, 0 overlap onsets, 0 road-exit onsets.' in text
    assert '![filter_changes](filter_changes.png)' in text
    assert text.count('`python -m sweep ') == 2


def test_the_radio_page_counts_every_run(tmp_path):
    for slug, _, radio in radio_study.SETTINGS:
        os.makedirs(tmp_path / slug)
        rows = fd_rows('authors2019', 'nominal_nudging', {200: 16000.0, 250: 15000.0},
                       radio=experiment.radio_label(radio), fallbacks=3, blind_pairs=0)
        write_csv(str(tmp_path / slug / 'fd.csv'), FD_COLUMNS + experiment.RADIO_COLUMNS, rows)
    doc = tmp_path / 'radio.md'
    assert radio_study.main(['--table-only', '--out', str(tmp_path), '--doc', str(doc)]) == 0
    text = doc.read_text()
    assert '| perfect | 1 | 16001 | +0.0 % | +0.0 % | +1.9 % | 200 | 2 | 0 | 0 | 0 | 0 | 6 |' \
        in text
    assert '18 runs: 0 crashes, 0 road exits, 0 unsafe pairs, 0 blind pairs.' in text
    assert text.count(': not recorded') == len(radio_study.SETTINGS)


def test_the_mixed_traffic_page_from_its_sweeps_and_the_sumo_check(tmp_path):
    """Synthetic sweeps: each share's flow 4000 + 10000 x share at n = 50 (the seeds add 1
    and 2), a truck sweep 10 % lower, one crash a human caused in each run; SUMO's
    all-human peak 4400."""
    for family, trucks in (('authors2019+passing', 0.0), ('authors2019', 0.0),
                           ('authors2019+passing', 0.1)):
        for share in mixed_study.SHARES:
            out = mixed_study.sweep_out(str(tmp_path), family, trucks, share)
            os.makedirs(out)
            flow = (4000.0 + 10000.0 * share) * (0.9 if trucks else 1.0)
            rows = fd_rows(family, 'nominal_nudging', {50: flow, 100: 0.5 * flow},
                           seeds=(1, 2), cav_share=share, truck_share=trucks, humans=0,
                           crashes_by_cav=0, crashes_by_human=1)
            write_csv(os.path.join(out, 'fd.csv'), FD_COLUMNS + experiment.MIXED_COLUMNS,
                      rows)
    for family, share in (('authors2019+passing', 1.0), ('authors2019+passing', 0.8),
                          ('authors2019+passing+no_yield', 1.0),
                          ('authors2019+passing+no_yield', 0.8)):
        out = mixed_study.emergency_out(str(tmp_path), family, share)
        os.makedirs(out)
        rows = fd_rows(family, 'nominal_nudging', {100: 9000.0}, cav_share=share,
                       truck_share=0.0, emergency=1, humans=0, crashes_by_cav=0,
                       crashes_by_human=0, emergency_speed_m_s=25.0, cav_speed_m_s=20.0)
        write_csv(os.path.join(out, 'fd.csv'), FD_COLUMNS + experiment.MIXED_COLUMNS, rows)
    # the stationary check: 80 % CAVs at 9000 veh/h in runs of K, 11000 in longer ones,
    # the all-CAV ring 14000 whatever their length
    for steps, share in mixed_study.stationary_settings(mixed_study.parse_args([])):
        out = mixed_study.stationary_out(str(tmp_path), 'authors2019+passing', steps, share)
        os.makedirs(out)
        flow = 14000.0 if share == 1.0 else 9000.0 if steps == 5998 else 11000.0
        rows = fd_rows('authors2019+passing', 'nominal_nudging', {150: flow, 200: 0.9 * flow},
                       cav_share=share, truck_share=0.0, humans=0, crashes_by_cav=0,
                       crashes_by_human=2)
        write_csv(os.path.join(out, 'fd.csv'), FD_COLUMNS + experiment.MIXED_COLUMNS, rows)
    sumo = tmp_path / 'sumo.csv'
    write_csv(str(sumo), FD_COLUMNS, [dict(r, scenario='sumo_idm_human', engine='sumo-1')
                                      for r in fd_rows('sumo', 'x', {50: 4398.5})])
    doc = tmp_path / 'mixed_fd.md'
    assert mixed_study.main(['--table-only', '--out', str(tmp_path), '--sumo', str(sumo),
                             '--doc', str(doc)]) == 0
    text = doc.read_text()
    # 0 % CAVs: mean over seeds 4001.5, seeds' peaks 4001-4002; all-CAV 14001.5
    assert '| authors2019+passing | 0 % | 0 % | 4002 | 4001-4002 | -71.4 % | 1.00 x |  | 50 |' \
        in text
    assert '| authors2019+passing | 10 % | 100 % | 12602 | 12601-12602 | +0.0 % | 3.50 x | ' \
        '-10.0 % | 50 |' in text
    assert '| SUMO sumo-1, IDM on three 3.4 m lanes (LC2013), 1 seed | 4400 | 50 | |' in text
    assert ("| ours: IDM with the HDM's reaction time and errors, MOBIL, 2 seeds | 4002 | 50 "
            '| -9.0 % |') in text
    assert '96 runs: 0 crashes caused by a CAV, 96 by a human, 0 road exits.' in text
    # runs of K = 5998 steps (1200 s at T = 0.2 s) and of 3 K, against the all-CAV 14000
    assert ('| authors2019+passing | 5998 (1200) | 80 % | 9001 | 9001-9001 | -35.7 % | 150 | 2 '
            '| 0 | 4 |') in text
    assert ('| authors2019+passing | 17994 (3599) | 80 % | 11001 | 11001-11001 | -21.4 % | 150 '
            '| 2 | 0 | 4 |') in text
    # the emergency vehicle at 25 m/s, the others at 20: 40 s/km against 50
    assert '| authors2019+passing+no_yield | 80 % | 100 | 1 | 40.0 | 50.0 | -20.0 % | 0 | 0 |' \
        in text
    for png in ('mixed_capacity.png', 'mixed_fd.png'):
        assert (tmp_path / png).read_bytes().startswith(PNG)


def test_the_baseline_page_from_its_tables_without_sumo(tmp_path):
    out = tmp_path / 'baseline'
    out.mkdir()
    rows = []
    for model, scale in (('sumo_krauss_tau1.0', 1.0), ('sumo_sublane_tau0.65', 2.0)):
        rows += [dict(r, family='sumo_baseline', safety='none', engine='sumo-1.28.0')
                 for r in fd_rows(model, model, {100: 5000.0 * scale, 150: 4000.0 * scale},
                                  seeds=(1, 2))]
    write_csv(str(out / 'fd.csv'), FD_COLUMNS, rows)
    ours = tmp_path / 'fd.csv'
    write_csv(str(ours), FD_COLUMNS, fd_rows('authors2019', 'no_nudging', {150: 10000.0}))
    doc = tmp_path / 'docs' / 'baseline_fd.md'
    assert baseline.main(['--table-only', '--out', str(out), '--ours', str(ours), '--doc',
                          str(doc)]) == 0
    text = doc.read_text()
    assert '| `sumo_krauss_tau1.0` | 5002 | 1667 | 100 | 100 | 150: 4002 (not back to ~0) |' \
        in text
    assert '| `sumo_sublane_tau0.65` | 10002 | (one lane) |' in text
    # claim 2: published 11800 and ours 10001 over the one lane-based baseline, 5002
    assert '| no_nudging | 11800 | 10001 | 2.36 / 2.00 |' in text
    assert '| 100 | 5002 (5001-5002) | 10002 (10001-10002) |' in text
    assert (tmp_path / 'docs' / 'baseline_fd.png').read_bytes()[:8] == PNG


def test_the_incident_page_names_every_sweep_it_reads(tmp_path):
    for c in incident_study.curves():
        os.makedirs(tmp_path / c['slug'])
        flow = 8000.0 if c['stopped'] or c['lane_drop'] else 10000.0
        write_csv(str(tmp_path / c['slug'] / 'fd.csv'), FD_COLUMNS,
                  fd_rows(c['family'], incident_study.SCENARIO, {150: flow, 200: flow}))
    for name in (incident_study.FAMILY, incident_study.FAMILY + '+passing'):
        folder = tmp_path / f'fd_{name}'
        os.makedirs(folder)
        rows = []
        for s in SCENARIOS:
            rows += fd_rows(name, s, {150: 11000.0, 200: 12000.0})
        write_csv(str(folder / 'fd_summary.csv'), SUMMARY_COLUMNS,
                  experiment.summarise(rows, list(SCENARIOS), experiment.JAM_FRACTION))
    doc = tmp_path / 'docs' / 'incidents.md'
    assert incident_study.main(['--table-only', '--out', str(tmp_path), '--doc',
                                str(doc)]) == 0
    text = doc.read_text()
    assert '![incidents](incidents.png)' in text and '![lanedrop](lanedrop.png)' in text
    assert (tmp_path / 'docs' / 'lanedrop.png').read_bytes()[:8] == PNG
    assert '| nominal_nudging | 12001 | 12001 | +0.0 % | 200 | 200 |' in text
    sources = text.split('## Where the results come from\n\n')[1].splitlines()
    assert len(sources) == len(incident_study.curves()) + 2
    assert all(line.endswith(': not recorded') for line in sources)
