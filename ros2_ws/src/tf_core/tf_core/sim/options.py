"""The command-line options of incidents and obstacles and of mixed traffic, shared by one
batch run (``tf_core.run``) and the sweep (``tf_core.studies.experiment``), and of an open
road's demand (``tf_core.run``; the world node's ``upstream`` and ``ramps``); the launch
script takes the incidents' and the demand's."""

from __future__ import annotations

import argparse
from typing import Any

from ..params import ParameterError, Road, lane_drop, parse_incident


def incident_options(ap: argparse.ArgumentParser) -> None:
    """``--incident`` (repeatable) and ``--lane-drop``, in a group of their own."""
    g = ap.add_argument_group('incidents (docs/model.md, "Incidents"; default: none)')
    g.add_argument('--incident', action='append', default=[], metavar='STEP:ID[,ID...]',
                   help='vehicles ID... break down at step STEP: they brake by the backup '
                   'policy to a stop and stay (repeatable)')
    g.add_argument('--lane-drop', action='store_true',
                   help="the authors' lane-drop block: a stationary 0.25 L x 3.0 m obstacle "
                   'against the right edge, from x = 0 to 0.25 L')


def incidents_of(args: argparse.Namespace, road: Road) -> dict[str, Any]:
    """The scenario fields (``incidents``, ``obstacles``) of the parsed options, for
    ``Scenario.replace`` (ParameterError for bad values)."""
    return {'incidents': tuple(parse_incident(text) for text in args.incident),
            'obstacles': (lane_drop(road),) if args.lane_drop else ()}


def demand_profile(text: str) -> list[list[float]]:
    """The [t, q] points of ``Q`` (a constant, veh/h) or ``T:Q,T:Q,...`` (t in s)."""
    try:
        if ':' not in text:
            return [[0.0, float(text)]]
        return [[float(a), float(b)] for a, b in (p.split(':') for p in text.split(','))]
    except ValueError:
        raise ParameterError(f'demand={text!r} is invalid: accepted forms are Q or '
                             'T:Q,T:Q,... (s, veh/h)') from None


def demand_of(upstream: str | None, ramps: list[str]) -> dict[str, Any]:
    """The ``demand`` group overrides of ``--upstream`` and ``--ramp`` (None / []: the
    preset's), for ``Scenario.replace`` (ParameterError for bad values)."""
    demand: dict[str, Any] = {}
    if upstream:
        demand['upstream'] = demand_profile(upstream)
    if ramps:
        demand['ramps'] = [demand_profile(text) for text in ramps]
    return demand


def traffic_options(ap: argparse.ArgumentParser) -> None:
    """``--cav-share``, ``--truck-share`` and ``--emergency``, in a group of their own."""
    g = ap.add_argument_group('mixed traffic (docs/mixed_traffic.md; default: every '
                              'vehicle a CAV car)')
    g.add_argument('--cav-share', type=float, default=1.0, metavar='S',
                   help='the CAVs\' share of the vehicles, in [0, 1]; the others are human '
                   'drivers (IDM, MOBIL, on 3.4 m lanes) [%(default)s]')
    g.add_argument('--truck-share', type=float, default=0.0, metavar='S',
                   help='the share of the vehicles that are trucks (12-17 m x 2.5 m, lower '
                   'limits), CAVs and humans alike, in [0, 1) [%(default)s]')
    g.add_argument('--emergency', type=int, default=0, metavar='N',
                   help='how many CAV cars are emergency vehicles (desired speed 40 m/s; '
                   'the CAVs ahead make way unless the family has +no_yield) [%(default)s]')


def traffic_of(args: argparse.Namespace) -> dict[str, Any]:
    """The scenario field ``traffic`` of the parsed options, for ``Scenario.replace``."""
    return {'traffic': {'cav_share': args.cav_share, 'truck_share': args.truck_share,
                        'emergency': args.emergency}}
