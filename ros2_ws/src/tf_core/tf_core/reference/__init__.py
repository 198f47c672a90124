"""The published fundamental diagrams, as data shipped with the package.

``authors2019_recorded_fd.csv`` holds the flows behind the paper's Fig. 3, as the authors
recorded them from their 2019 simulator (its header comment gives the source). The widened
scenario has two recorded rows, ``nominal_widened_a`` and ``nominal_widened_b``; ``_b`` is
the one that matches the paper's claims, and :func:`published_fd` returns it as
``nominal_widened``.
"""

from __future__ import annotations

import csv
import io
from importlib import resources

PUBLISHED_CSV = 'authors2019_recorded_fd.csv'
# The recorded widened row that stands for the paper's nominal_widened scenario.
WIDENED_REFERENCE = 'nominal_widened_b'


def published_rows() -> list[dict]:
    """Every recorded row: dicts with scenario (str), density_veh_km and flow_veh_h (float)."""
    text = resources.files(__package__).joinpath(PUBLISHED_CSV).read_text()
    body = '\n'.join(line for line in text.splitlines() if not line.startswith('#'))
    return [{'scenario': r['scenario'], 'density_veh_km': float(r['density_veh_km']),
             'flow_veh_h': float(r['flow_veh_h'])}
            for r in csv.DictReader(io.StringIO(body))]


def published_fd() -> dict[str, list[tuple[float, float]]]:
    """Scenario name -> [(density veh/km, flow veh/h)] sorted by density, our names.

    ``nominal_widened`` is the recorded row ``nominal_widened_b``; ``_a`` is left out.
    """
    out: dict[str, list[tuple[float, float]]] = {}
    for r in published_rows():
        name = r['scenario']
        if name == WIDENED_REFERENCE:
            name = 'nominal_widened'
        elif name.startswith('nominal_widened'):
            continue
        out.setdefault(name, []).append((r['density_veh_km'], r['flow_veh_h']))
    return {k: sorted(v) for k, v in out.items()}
