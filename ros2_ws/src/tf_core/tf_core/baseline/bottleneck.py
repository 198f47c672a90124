"""The bottleneck study with SUMO's lanes beside ours (``make bottleneck``): the command
line of :func:`tf_core.studies.bottleneck.study` with the SUMO runs of
:mod:`tf_core.baseline.roads` (upstream vehicles fed over the first kilometre,
``feed='random_free'``, so that SUMO's own insertion is not the bottleneck).

    python -m tf_core.baseline.bottleneck --seeds 1 2 3 --out results/bottleneck
"""

from __future__ import annotations

import sys

from ..params import Scenario
from ..studies.bottleneck import SUMO_MODELS, Job, run_job, study
from . import SumoMissing, require_sumo
from .models import model_by_name
from .roads import SumoRoadRun, run_sumo_road


def sumo_runner(scenario: Scenario, engine: str, seed: int) -> SumoRoadRun:
    """One SUMO run of the study: the model ``engine`` on the scenario's road."""
    return run_sumo_road(scenario, model_by_name(engine), seed, feed='random_free')


def run_sumo_job(job: Job) -> dict:
    """The study's task of a SUMO job (:func:`tf_core.studies.bottleneck.run_job` with
    :func:`sumo_runner`)."""
    return run_job(job, sumo_runner)


def main(argv: list[str] | None = None) -> int:
    prog = 'tf_core.baseline.bottleneck'
    try:
        version = require_sumo().version
    except SumoMissing as err:
        print(f'python -m {prog}: {err}', file=sys.stderr)
        return 2
    return study(argv, prog, lanes_job=run_sumo_job, models=SUMO_MODELS,
                 sumo_version=version)


if __name__ == '__main__':
    sys.exit(main())
