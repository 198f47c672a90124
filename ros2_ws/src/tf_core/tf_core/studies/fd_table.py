"""The FD row schema: the columns of a sweep's result files, and how they are written.

The batch sweep (:mod:`tf_core.studies.experiment`) and the ROS 2 metrics node write the same
rows, so the schema lives here, in the core, where both can import it, with the one
reader that types them back (:func:`typed_row`).
"""

from __future__ import annotations

import csv
import os

FD_COLUMNS = ('scenario', 'family', 'safety', 'engine', 'n', 'seed', 'steps',
              'density_veh_km', 'flow_veh_h', 'space_mean_flow_veh_h', 'mean_speed_m_s',
              'detector_crossings', 'crashes', 'road_exits', 'filter_changed_share',
              'unsafe_pairs', 'wall_time_s')
SUMMARY_COLUMNS = ('scenario', 'capacity_veh_h', 'critical_density_veh_km',
                   'max_density_veh_km', 'max_density_observed', 'plateau_min_veh_km',
                   'plateau_max_veh_km', 'points', 'seeds', 'crashes', 'road_exits',
                   'published_capacity_veh_h', 'capacity_diff_pct',
                   'published_critical_density_veh_km', 'published_max_density_veh_km')
# fd_vs_published.csv: our mean flow (over seeds) beside the published one, per density.
VERSUS_COLUMNS = ('scenario', 'density_veh_km', 'flow_veh_h', 'flow_min_veh_h',
                  'flow_max_veh_h', 'seeds', 'published_flow_veh_h', 'diff_pct')


# The typed columns of an FD row read back from CSV (the ROS 2 rows add the runtime's
# counters; a cell left empty, e.g. the filter's counts of a ROS 2 row, stays '').
INT_COLUMNS = ('n', 'seed', 'steps', 'detector_crossings', 'crashes', 'road_exits',
               'unsafe_pairs', 'gap_steps', 'fallback_commands', 'rejected_commands',
               'late_commands', 'frame_resends', 'fallbacks', 'blind_pairs', 'humans',
               'crashes_by_cav', 'crashes_by_human', 'emergency')
FLOAT_COLUMNS = ('density_veh_km', 'flow_veh_h', 'space_mean_flow_veh_h', 'mean_speed_m_s',
                 'filter_changed_share', 'wall_time_s', 'steps_per_s', 'cav_share',
                 'truck_share', 'emergency_speed_m_s', 'cav_speed_m_s')
BOOL_COLUMNS = ('complete',)


def typed_row(raw: dict[str, str]) -> dict:
    """A result CSV row with the batch engine's types."""
    row: dict = dict(raw)
    for k in INT_COLUMNS:
        if k in row and row[k] != '':
            row[k] = int(row[k])
    for k in FLOAT_COLUMNS:
        if k in row and row[k] != '':
            row[k] = float(row[k])
    for k in BOOL_COLUMNS:
        if k in row:
            row[k] = row[k] == 'True'
    return row


def read_rows(path: str) -> list[dict]:
    """The typed rows of an FD CSV (``fd.csv`` of a sweep)."""
    with open(path, newline='') as fh:
        return [typed_row(r) for r in csv.DictReader(fh)]


def write_csv(path: str, columns: tuple[str, ...], rows: list[dict]) -> None:
    """Write rows atomically (a temporary file renamed into place: never half a CSV)."""
    tmp = f'{path}.tmp{os.getpid()}'
    with open(tmp, 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction='ignore')
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, path)


def mean_flows(rows: list[dict]) -> dict[float, float]:
    """Mean flow over seeds (veh/h) per density (veh/km), densities in order."""
    by: dict[float, list[float]] = {}
    for r in rows:
        by.setdefault(r['density_veh_km'], []).append(r['flow_veh_h'])
    return {d: sum(v) / len(v) for d, v in sorted(by.items())}
