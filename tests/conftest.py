"""Hooks of every tier: the shared memory of dead Fast DDS participants is removed before
the run (proc_util.clean_fastdds_shm); a failing test keeps its temporary folder (node
logs, ROS logs, bags; pytest.ini: tmp_path_retention_policy = failed) and its report names
the folder."""

from __future__ import annotations

import pytest
from proc_util import clean_fastdds_shm


def pytest_sessionstart(session):
    """The suite starts on shared memory that no dead participant left behind."""
    clean_fastdds_shm()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    tmp = getattr(item, 'funcargs', {}).get('tmp_path')
    if report.failed and tmp is not None:
        report.sections.append(('kept', f'the logs of this test are kept in {tmp}'))
