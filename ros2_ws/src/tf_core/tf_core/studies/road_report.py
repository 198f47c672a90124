"""The measurement of an open-road run as CSV files and plots (docs/roads.md).

``write(result, scenario, out)`` writes into ``out``:

| file | what |
|---|---|
| ``detectors.csv`` | per detector and interval: ``detector_x_m,t_start_s,t_end_s,count,cumulative_count,flow_veh_h,time_mean_speed_m_s,space_mean_speed_m_s,density_veh_km`` |
| ``cells.csv`` | the heat map, per cell and interval (Edie): ``x_start_m,x_end_m,t_start_s,t_end_s,flow_veh_h,density_veh_km,speed_m_s`` |
| ``vehicles.csv`` | per vehicle: ``id,origin,arrival_s,entry_s,exit_s,queue_delay_s,travel_time_s`` (exit and travel time empty while on the road) |
| ``queues.csv`` | per boundary and interval: ``boundary,t_start_s,t_end_s,demand_veh_h,arrived,entered,mean_queue,max_queue,mean_delay_s`` |
| ``summary.csv`` | one row: the run's counts and safety |
| ``heatmap.png``, ``fd_scatter.png``, ``cumulative.png``, ``queues.png`` | the plots |
"""

from __future__ import annotations

import csv
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

from ..params import Scenario
from ..sim.boundaries import cumulative_demand
from ..sim.open_road import OpenRunResult

SUMMARY = ('scenario', 'seed', 'steps', 'arrived', 'entered', 'queued', 'left', 'present',
           'crashes', 'road_exits', 'unsafe_pairs', 'filter_changed_share', 'vehicle_steps',
           'wall_time_s')


def stamp(command: str) -> str:
    """The line every figure carries: its command, the machine and the date."""
    return (f'{command}  |  {platform.node()} ({os.cpu_count()} cores)  |  '
            f'{time.strftime("%Y-%m-%d")}')


def _fmt(v: float) -> str:
    return '' if isinstance(v, float) and not math.isfinite(v) else f'{v:.6g}'


def detector_rows(r: OpenRunResult) -> list[dict]:
    m = r.measure
    starts = np.concatenate([[0.0], np.cumsum(m.duration_s)[:-1]])
    cum = np.cumsum(m.count, axis=1)
    rows = []
    for d, x in enumerate(m.detector_x):
        for i, t0 in enumerate(starts):
            rows.append({'detector_x_m': x, 't_start_s': t0, 't_end_s': t0 + m.duration_s[i],
                         'count': int(m.count[d, i]), 'cumulative_count': int(cum[d, i]),
                         'flow_veh_h': m.flow_veh_h[d, i],
                         'time_mean_speed_m_s': m.time_mean_speed[d, i],
                         'space_mean_speed_m_s': m.space_mean_speed[d, i],
                         'density_veh_km': m.density_veh_km[d, i]})
    return rows


def cell_rows(r: OpenRunResult) -> list[dict]:
    m = r.measure
    starts = np.concatenate([[0.0], np.cumsum(m.duration_s)[:-1]])
    flow, dens, speed = m.cell_flow_veh_h, m.cell_density_veh_km, m.cell_speed
    rows = []
    for c in range(m.dist.shape[0]):
        x0 = c * m.cell_m
        for i, t0 in enumerate(starts):
            rows.append({'x_start_m': x0, 'x_end_m': x0 + m.cell_length[c], 't_start_s': t0,
                         't_end_s': t0 + m.duration_s[i], 'flow_veh_h': flow[c, i],
                         'density_veh_km': dens[c, i], 'speed_m_s': speed[c, i]})
    return rows


def vehicle_rows(r: OpenRunResult) -> list[dict]:
    t, led = r.time_step, r.ledger
    rows = []
    for vid in range(led.entered):
        gone = led.exit[vid] >= 0
        rows.append({'id': vid, 'origin': r.boundary_names[led.origin[vid]],
                     'arrival_s': led.arrival[vid] * t, 'entry_s': led.entry[vid] * t,
                     'exit_s': led.exit[vid] * t if gone else float('nan'),
                     'queue_delay_s': (led.entry[vid] - led.arrival[vid]) * t,
                     'travel_time_s': (led.exit[vid] - led.entry[vid]) * t if gone
                     else float('nan')})
    return rows


def queue_rows(r: OpenRunResult, scenario: Scenario) -> list[dict]:
    m, t, led = r.measure, r.time_step, r.ledger
    profiles = [scenario.demand.upstream] + list(scenario.demand.ramps)
    per = m.interval_steps
    origin = np.array(led.origin, dtype=int)
    arrival = np.array(led.arrival, dtype=int)
    entry = np.array(led.entry, dtype=int)
    rows = []
    for b, name in enumerate(r.boundary_names):
        mine = origin == b
        for i in range(m.duration_s.size):
            lo, hi = i * per + 1, min((i + 1) * per, r.steps)
            q = m.queue[lo:hi + 1, b]
            inside = mine & (entry >= lo) & (entry <= hi)
            t0, t1 = (lo - 1) * t, hi * t
            demand = (cumulative_demand(profiles[b], t1) - cumulative_demand(profiles[b], t0))
            rows.append({'boundary': name, 't_start_s': t0, 't_end_s': t1,
                         'demand_veh_h': demand * 3600.0 / (t1 - t0),
                         'arrived': int(m.arrivals[b, i]),
                         'entered': int(np.count_nonzero(inside)),
                         'mean_queue': float(q.mean()), 'max_queue': int(q.max()),
                         'mean_delay_s': float(np.mean(entry[inside] - arrival[inside]) * t)
                         if inside.any() else float('nan')})
    return rows


def _write_csv(path: Path, rows: list[dict], fields: list[str] | None = None) -> None:
    with open(path, 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=fields or list(rows[0]))
        w.writeheader()
        for row in rows:
            w.writerow({k: _fmt(v) if isinstance(v, float) else v for k, v in row.items()})


def summary_row(r: OpenRunResult) -> dict:
    out = {}
    for key in SUMMARY:
        v = getattr(r, key)
        out[key] = ' '.join(str(x) for x in v) if isinstance(v, tuple) else v
    return out


def write(r: OpenRunResult, scenario: Scenario, out: str, command: str) -> list[str]:
    """Write the CSV files and plots of a run into ``out``; returns the paths written."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    tables = {'detectors.csv': detector_rows(r), 'cells.csv': cell_rows(r),
              'vehicles.csv': vehicle_rows(r), 'queues.csv': queue_rows(r, scenario),
              'summary.csv': [summary_row(r)]}
    paths = []
    for name, rows in tables.items():
        if rows:
            _write_csv(folder / name, rows)
            paths.append(str(folder / name))
    caption = stamp(command)
    paths.append(heatmap(r, scenario, str(folder / 'heatmap.png'), caption))
    paths.append(fd_scatter(r, str(folder / 'fd_scatter.png'), caption))
    paths.append(cumulative(r, str(folder / 'cumulative.png'), caption))
    paths.append(queues(r, str(folder / 'queues.png'), caption))
    return paths


def _save(fig, path: str) -> str:
    import matplotlib.pyplot as plt
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _figure(caption: str, size=(9.0, 5.5)):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=size, dpi=110)
    fig.text(0.01, 0.005, caption, fontsize=6.5, color='0.35', ha='left', va='bottom')
    return fig, ax


def geometry_marks(scenario: Scenario) -> list[tuple[float, float, str]]:
    """(x_start, x_end, label) of the stretches where the road's edges change."""
    marks = [(ramp.x0, ramp.x1 + ramp.taper, f'on-ramp {k + 1}')
             for k, ramp in enumerate(scenario.road.on_ramps)]
    prof = scenario.road.profile
    changes = [(a[0], b[0]) for a, b in zip(prof, prof[1:]) if a[1] != b[1]]
    if changes:
        marks.append((changes[0][0], changes[-1][1], 'width changes'))
    return marks


def heatmap(r: OpenRunResult, scenario: Scenario, path: str, caption: str,
            ax=None) -> str:
    """The time-space speed heat map (Edie's speed per cell and interval, km/h)."""
    m = r.measure
    own = ax is None
    if own:
        fig, ax = _figure(caption)
    t_edges = np.concatenate([[0.0], np.cumsum(m.duration_s)]) / 60.0
    x_edges = np.concatenate([[0.0], np.cumsum(m.cell_length)])
    mesh = ax.pcolormesh(t_edges, x_edges, 3.6 * m.cell_speed, cmap='RdYlGn', vmin=0.0,
                         vmax=140.0, shading='flat')
    for x0, x1, label in geometry_marks(scenario):
        ax.axhspan(x0, x1, color='k', alpha=0.08, lw=0)
        ax.text(t_edges[0], 0.5 * (x0 + x1), f' {label}', fontsize=7, va='center')
    ax.set_xlabel('time (min)')
    ax.set_ylabel('x (m)')
    ax.set_title(f'{scenario.name}: speed (km/h), {m.cell_m:g} m x {m.interval_s:g} s cells')
    if own:
        fig.colorbar(mesh, ax=ax, label='speed (km/h)')
        fig.tight_layout(rect=(0, 0.02, 1, 1))
        return _save(fig, path)
    return path


def fd_scatter(r: OpenRunResult, path: str, caption: str) -> str:
    """Flow against density per detector and interval: the FD the road gives."""
    import matplotlib.pyplot as plt
    m = r.measure
    fig, ax = _figure(caption)
    cmap = plt.get_cmap('viridis')
    for d, x in enumerate(m.detector_x):
        ok = m.count[d] > 0
        ax.scatter(m.density_veh_km[d, ok], m.flow_veh_h[d, ok], s=9,
                   color=cmap(d / max(1, m.detector_x.size - 1)), label=f'{x:g} m')
    ax.set_xlabel('density (veh/km), flow / space-mean speed')
    ax.set_ylabel('flow (veh/h)')
    ax.set_title(f'{r.scenario}: per detector, {m.interval_s:g} s intervals')
    ax.legend(fontsize=6, ncol=2, title='detector', title_fontsize=7)
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    return _save(fig, path)


def cumulative(r: OpenRunResult, path: str, caption: str) -> str:
    """Cumulative counts N(x_d, t) at every detector."""
    import matplotlib.pyplot as plt
    m = r.measure
    fig, ax = _figure(caption)
    cmap = plt.get_cmap('viridis')
    t_end = np.cumsum(m.duration_s) / 60.0
    for d, x in enumerate(m.detector_x):
        ax.plot(t_end, np.cumsum(m.count[d]), lw=1.0,
                color=cmap(d / max(1, m.detector_x.size - 1)), label=f'{x:g} m')
    ax.set_xlabel('time (min)')
    ax.set_ylabel('cumulative count (veh)')
    ax.set_title(f'{r.scenario}: cumulative counts')
    ax.legend(fontsize=6, ncol=2, title='detector', title_fontsize=7)
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    return _save(fig, path)


def queues(r: OpenRunResult, path: str, caption: str) -> str:
    """Each boundary's point queue over time."""
    m = r.measure
    fig, ax = _figure(caption, size=(9.0, 4.0))
    minutes = np.arange(m.queue.shape[0]) * r.time_step / 60.0
    for b, name in enumerate(r.boundary_names):
        ax.plot(minutes, m.queue[:, b], lw=1.0, label=name)
    ax.set_xlabel('time (min)')
    ax.set_ylabel('vehicles waiting')
    ax.set_title(f'{r.scenario}: entry queues')
    ax.legend(fontsize=8)
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    return _save(fig, path)
