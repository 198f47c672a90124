"""The soak benchmark as a test (deselected by default; `pytest -m soak`, ~4-10 min): n = 450,
K = 6000 over 2 vehicle processes, nothing lost, late or rejected, memory flat."""

from __future__ import annotations

import importlib.util

import pytest

from .conftest import ROOT


@pytest.mark.soak
def test_soak_450_vehicles_6000_steps(tmp_path):
    spec = importlib.util.spec_from_file_location('soak', ROOT / 'benchmarks' / 'soak.py')
    soak = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(soak)
    assert soak.main(['--json', str(tmp_path / 'soak.json')]) == 0
