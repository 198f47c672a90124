"""The transcripts of docs/ros2_runtime.md (regenerated from real runs by
scripts/doc_transcripts.py) show the flows the batch engine gives for the same options:
every ``scripts/launch_ring.sh ...`` of a transcript and the ``flow_veh_h=`` it printed,
against ``python -m tf_core.run`` with those options."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from tf_core import run

DOC = Path(__file__).resolve().parents[1] / 'docs' / 'ros2_runtime.md'
BLOCK = re.compile(r'<!-- transcript (\w+) -->\n(.*?)<!-- /transcript -->', re.S)
# launch_ring.sh's options that say how to run, not what (python -m tf_core.run has none)
HOW = {'--domain-id': 1, '--processes': 1, '--log-dir': 1, '--result': 1, '--quiet': 0,
       '--no-markers': 0, '--markers-rate': 1, '--executor': 1}


def runs() -> list[tuple[str, list[str], str]]:
    """(transcript, launch_ring.sh's options, the flow_veh_h= line it printed)."""
    out = []
    for name, body in BLOCK.findall(DOC.read_text()):
        cmd = re.search(r'^scripts/launch_ring\.sh (.*?)( &)?$', body, re.M)
        flow = re.search(r'^#\s+(flow_veh_h=\S+)$', body, re.M)
        if cmd:
            assert flow, f'transcript {name}: a run without its flow_veh_h= line'
            out.append((name, shlex.split(cmd[1]), flow[1]))
    return out


def model_options(args: list[str]) -> list[str]:
    kept, i = [], 0
    while i < len(args):
        if args[i] in HOW:
            i += 1 + HOW[args[i]]
        else:
            kept.append(args[i])
            i += 1
    return kept


def test_the_transcripts_show_runs():
    assert {name for name, _, _ in runs()} == {'launch', 'session', 'incident', 'mixed'}


@pytest.mark.parametrize('name, args, flow', runs(), ids=[r[0] for r in runs()])
def test_a_transcript_s_flow_is_the_batch_engine_s(capsys, name, args, flow):
    assert run.main(model_options(args)) == 0
    assert capsys.readouterr().out.rstrip().splitlines()[-1] == flow
