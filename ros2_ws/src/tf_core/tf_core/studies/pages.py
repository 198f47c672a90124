"""A study's page under docs/, written by the study's own command from its results: the
command, machine and date that made them, its figures (copied beside the page) and its
tables, so that a reader of a figure knows where it came from.

Every command that runs simulations records in its output folder what made them
(:func:`record`: ``made.json``, the command, machine, date and wall time); a page names the
record of every folder it is drawn from, and the command that drew it where that is
another one (a study of many sweeps, or ``--table-only``).
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import shutil
import sys

MADE = 'made.json'


def command_line(module: str, argv: list[str] | None) -> str:
    """The command that is running: ``python -m MODULE`` and its arguments."""
    return ' '.join(['python -m', module, *(sys.argv[1:] if argv is None else argv)])


def now(command: str, wall_s: float | None = None) -> dict:
    """The stamp of ``command`` running here now: the machine (system, processor, cores,
    the load average at this moment), today's date and, when given, its wall time (s)."""
    cpu = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo') as fh:
            cpu = next((line.split(':', 1)[1].strip() for line in fh
                        if line.startswith('model name')), cpu)
    except OSError:
        pass
    return {'command': command, 'system': f'{platform.system()} {platform.machine()}',
            'cpu': cpu, 'cores': os.cpu_count(), 'load': round(os.getloadavg()[0], 1),
            'date': datetime.date.today().isoformat(), 'wall_s': wall_s}


def describe(stamp: dict) -> str:
    """'`command` on <system> (<cpu>), <n> cores, load average <l>, <date>[, <t> s wall]'."""
    wall = '' if stamp.get('wall_s') is None else f', {stamp["wall_s"]:.0f} s wall'
    return (f'`{stamp["command"]}` on {stamp["system"]} ({stamp["cpu"]}), {stamp["cores"]} '
            f'cores, load average {stamp["load"]:.1f} at the end, {stamp["date"]}{wall}')


def record(out: str, command: str, wall_s: float) -> None:
    """Note in ``out`` that ``command`` made the results there, here, today."""
    with open(os.path.join(out, MADE), 'w') as fh:
        json.dump(now(command, wall_s), fh, indent=1)


def made(out: str) -> dict | None:
    """What made the results in ``out`` (:func:`record`), or None where nothing did."""
    path = os.path.join(out, MADE)
    if not os.path.isfile(path):
        return None
    with open(path) as fh:
        return json.load(fh)


def write_page(path: str, title: str, command: str, intro: str,
               figures: list[tuple[str, str]], body: str, sources: list[str]) -> None:
    """Write the page at ``path``: the title, where it comes from, the intro, each figure
    and the body (Markdown).

    ``figures`` are (file, name) pairs: the file is copied beside the page as ``name``.
    ``sources`` are the folders of the results the page is drawn from: where ``command``
    made the one folder itself, the page says so in one line; else it names ``command``
    and, at its end, the record of every folder.
    """
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    shown = []
    for fig, name in figures:
        if os.path.abspath(fig) != os.path.join(folder, name):
            shutil.copyfile(fig, os.path.join(folder, name))
        shown += [f'![{os.path.splitext(name)[0]}]({name})', '']
    stamps = [made(s) for s in sources]
    tail = []
    if len(sources) == 1 and stamps[0] and stamps[0]['command'] == command:
        head = f'Made by {describe(stamps[0])}.'
    else:
        head = (f'Drawn by {describe(now(command))}, from the results of the runs listed '
                'at the end of the page.')
        tail = ['', '## Where the results come from', '']
        tail += [f'- `{s}`: ' + (describe(st) if st else 'not recorded')
                 for s, st in zip(sources, stamps)]
    text = [f'# {title}', '', head, '', intro, '', *shown, body.rstrip('\n'), *tail]
    with open(path, 'w') as fh:
        fh.write('\n'.join(text).rstrip('\n') + '\n')
