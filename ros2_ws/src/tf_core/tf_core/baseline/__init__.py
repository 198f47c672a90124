"""A conventional, lane-based baseline for claim 2: the same ring in SUMO.

SUMO (Eclipse SUMO, the ``eclipse-sumo`` and ``libsumo`` packages of
``requirements/python.txt``) is optional at run time: nothing in :mod:`tf_core` imports it,
and :func:`require_sumo` turns its absence into one :class:`SumoMissing` error that says how
to install it. ``python -m tf_core.baseline --help`` gives the command line.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from types import ModuleType

INSTALL_HINT = ('install it with `bash scripts/setup.sh` (it pins eclipse-sumo and libsumo '
                'in requirements/python.txt) or `pip install eclipse-sumo libsumo`')


class SumoMissing(RuntimeError):
    """SUMO (its Python bindings or its binaries) is not installed."""


@dataclass(frozen=True)
class Sumo:
    """The pieces of an installed SUMO that the baseline uses.

    Attributes:
        libsumo: the in-process SUMO library (one simulation per process at a time).
        netconvert: path of SUMO's network converter.
        version: SUMO's version string, e.g. ``1.28.0``.
    """

    libsumo: ModuleType
    netconvert: str
    version: str


def require_sumo() -> Sumo:
    """The installed SUMO, or :class:`SumoMissing` with the way to install it."""
    try:
        import libsumo
        import sumo
    except ImportError as err:
        raise SumoMissing(f'SUMO is not installed ({err}); {INSTALL_HINT}') from None
    # The eclipse-sumo wheel ships its binaries under its own SUMO_HOME; a system SUMO on
    # PATH is the fallback so that a distribution's package works too.
    netconvert = os.path.join(sumo.SUMO_HOME, 'bin', 'netconvert')
    if not os.access(netconvert, os.X_OK):
        netconvert = shutil.which('netconvert') or ''
    if not netconvert:
        raise SumoMissing(f'SUMO\'s netconvert binary was not found; {INSTALL_HINT}')
    return Sumo(libsumo=libsumo, netconvert=netconvert,
                version=libsumo.getVersion()[1].split()[-1])
