"""Where a sweep's runs execute: local processes (the default) or a Dask cluster.

Every run of a sweep is a pure task: a module-level function of one frozen dataclass of
parameters (:class:`tf_core.studies.experiment.Point`, :class:`tf_core.baseline.sweep.Job`)
that returns the run's result. Its key (:func:`task_key`) is the function, the parameters
and the fingerprint of the code that computes them (:func:`code_fingerprint`); the same
key gives the same result whatever process, worker or machine computes it, so:

* a :class:`Runner` sends the tasks to a ``concurrent.futures`` process pool (``--jobs``),
  to a ``dask.distributed`` cluster started here (``--dask-workers N``, a ``LocalCluster``)
  or to an existing one (``--scheduler tcp://host:8786``, workers started with
  ``dask worker ADDRESS --nthreads 1``); a worker checks the fingerprint before it runs a
  task, so a worker with other code or other numerical libraries refuses instead of
  computing other numbers;
* a sweep resumes: each result is written to its sweep's :class:`Journal` (``OUT/runs/``)
  as it arrives, and a task whose key is there is not run again (``--no-resume`` runs
  everything); a worker lost in the middle of a run costs that run, which the cluster runs
  again elsewhere, and a key is reported once, so no run is lost or counted twice;
* progress is one live display (tqdm: counts, rate, ETA) with a line per finished run
  above it; without a terminal (a log file), the lines alone, each with the counts and
  the time left.

Dask is imported only when asked for.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import gc
import hashlib
import json
import os
import platform
import queue
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Callable

import numba
import numpy as np
from tqdm import tqdm


@dataclasses.dataclass(frozen=True)
class Backend:
    """What runs a sweep's tasks.

    Attributes:
        jobs: local worker processes (used when neither Dask option is given).
        scheduler: address of a running Dask scheduler, e.g. ``tcp://10.0.0.1:8786``.
        dask_workers: start a Dask ``LocalCluster`` of this many one-thread processes.
        resume: take the results of tasks already in a sweep's journal.
    """

    jobs: int = os.cpu_count() or 1
    scheduler: str | None = None
    dask_workers: int | None = None
    resume: bool = True

    def describe(self) -> str:
        """The backend in words, for a sweep's first line."""
        if self.scheduler:
            return f'Dask scheduler {self.scheduler}'
        if self.dask_workers:
            return f'Dask LocalCluster of {self.dask_workers} workers'
        return f'{self.jobs} local process{"es" if self.jobs != 1 else ""}'


def add_options(ap: argparse.ArgumentParser) -> None:
    """The Dask and resume options of every sweep (``--jobs`` is the sweep's own)."""
    ap.add_argument('--scheduler', default=None, metavar='ADDRESS',
                    help='run on an existing Dask cluster: the address of its scheduler '
                         '(tcp://host:8786; workers: `dask worker ADDRESS --nthreads 1` in '
                         'this environment); --jobs is then unused')
    ap.add_argument('--dask-workers', type=int, default=None, metavar='N',
                    help='start a local Dask cluster of N worker processes for this sweep')
    ap.add_argument('--no-resume', dest='resume', action='store_false',
                    help='run every task again, also those whose results are in the '
                         "sweep's journal (OUT/runs/); by default they are taken from it")


def backend_of(args: argparse.Namespace, ap: argparse.ArgumentParser) -> Backend:
    """The backend of parsed options (:func:`add_options` and ``--jobs``); errors via ``ap``."""
    if args.scheduler and args.dask_workers is not None:
        ap.error('--scheduler and --dask-workers exclude each other')
    if args.dask_workers is not None and args.dask_workers < 1:
        ap.error(f'--dask-workers={args.dask_workers} is invalid: accepted range is an '
                 'integer >= 1')
    return Backend(jobs=args.jobs, scheduler=args.scheduler, dask_workers=args.dask_workers,
                   resume=args.resume)


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """What determines a task's result besides its parameters: tf_core's files and the
    versions of Python, numpy, numba (with llvmlite) and the C library (its libm)."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob('*') if p.is_file()
                       and '__pycache__' not in p.parts):
        digest.update(str(path.relative_to(root)).encode() + b'\0' + path.read_bytes())
    import llvmlite
    digest.update(json.dumps([platform.python_version(), np.__version__, numba.__version__,
                              llvmlite.__version__, platform.libc_ver()]).encode())
    return digest.hexdigest()[:16]


def task_key(fn: Callable, task: Any) -> str:
    """The key of ``fn(task)``: ``<function name>-<hash of the function, the parameters
    (a dataclass of JSON values) and the code fingerprint>``; the same in every process."""
    spec = {'function': f'{fn.__module__}.{fn.__qualname__}', 'code': code_fingerprint(),
            'task': [type(task).__qualname__, dataclasses.asdict(task)]}
    text = json.dumps(spec, sort_keys=True, allow_nan=False)
    return f'{fn.__name__}-{hashlib.sha256(text.encode()).hexdigest()[:24]}'


def execute(fn: Callable, task: Any, fingerprint: str) -> Any:
    """``fn(task)`` on a worker, after checking that the worker runs the sweep's code."""
    mine = code_fingerprint()
    if mine != fingerprint:
        raise RuntimeError(f'this worker runs other code or libraries (fingerprint {mine}, '
                           f'the sweep\'s {fingerprint}): start it from the same checkout '
                           'and environment (source scripts/env.sh)')
    # what the worker holds already (the libraries, the compiled kernels) stays out of the
    # garbage collector's scans from now on: a run allocates many short-lived objects, and
    # the scans of those long-lived ones took ~10 % of a run's time on an imperfect radio
    gc.freeze()
    return fn(task)


def _plain(value: Any) -> Any:
    """numpy scalars and arrays as JSON values."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    raise TypeError(f'{type(value).__name__} is not a JSON value')


class Journal:
    """The results of one sweep's finished tasks, a JSON file per key in ``folder``."""

    def __init__(self, folder: str) -> None:
        self.folder = folder

    def _path(self, key: str) -> str:
        return os.path.join(self.folder, f'{key}.json')

    def get(self, key: str) -> tuple[bool, Any]:
        """(found, the result) of ``key``."""
        try:
            with open(self._path(key)) as fh:
                return True, json.load(fh)['result']
        except (FileNotFoundError, json.JSONDecodeError, KeyError):
            return False, None

    def put(self, key: str, task: Any, result: Any) -> None:
        """Store a result (a temporary file renamed into place: never half a file)."""
        os.makedirs(self.folder, exist_ok=True)
        path = self._path(key)
        tmp = f'{path}.tmp{os.getpid()}'
        with open(tmp, 'w') as fh:
            json.dump({'key': key, 'task': dataclasses.asdict(task), 'result': result}, fh,
                      default=_plain)
        os.replace(tmp, path)


class Progress:
    """Counts, rate and time left of a runner's tasks: a tqdm bar on a terminal, the
    counts on every line otherwise. Resumed tasks count as done but not in the rate."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.total = self.done = self.resumed = 0
        self.start = time.perf_counter()
        self.bar = tqdm(total=0, desc=label, unit='run', disable=None, file=sys.stderr,
                        dynamic_ncols=True, leave=True)

    def add(self) -> None:
        self.total += 1
        if not self.bar.disable:
            self.bar.total = self.total - self.resumed
            self.bar.refresh()

    def write(self, line: str) -> None:
        """A line above the bar."""
        if self.bar.disable:
            print(line, flush=True)
        else:
            self.bar.write(line, file=sys.stdout)

    def finish(self, line: str | None, resumed: bool) -> None:
        """One task done; ``line`` (None: nothing) is printed above the bar."""
        self.done += 1
        if resumed:
            self.resumed += 1
            line = None if line is None else f'{line}  [resumed]'
        if not self.bar.disable:
            if resumed:
                self.bar.total = self.total - self.resumed
                self.bar.set_postfix_str(f'{self.resumed} resumed', refresh=True)
            else:
                self.bar.update(1)
            if line is not None:
                self.write(line)
            return
        if line is None:
            return
        elapsed = time.perf_counter() - self.start
        ran = self.done - self.resumed
        left = f'~{elapsed / ran * (self.total - self.done):.0f} s left' if ran else '...'
        print(f'[{self.done:3d}/{self.total:3d}] {line} (elapsed {elapsed:.0f} s, {left})',
              flush=True)

    def close(self) -> None:
        self.bar.close()
        if self.resumed:
            print(f'{self.label}: {self.done - self.resumed} runs computed, '
                  f'{self.resumed} taken from the journal', flush=True)


OnDone = Callable[[Any, Any], 'str | None']


class Runner:
    """Runs keyed tasks on a :class:`Backend`; a context manager (it owns the pool or the
    Dask client, and the cluster it started).

    :meth:`submit` queues a task with a callback ``on_done(task, result)``, which may
    submit more tasks and returns the line to print for it (or None); :meth:`run` waits
    until no task is left, calling the callbacks in this process as results arrive.

    Args:
        backend: where the tasks run.
        label: the progress display's name.
        exclusive: every task needs a process of its own (libsumo); a Dask cluster whose
            workers have several threads is refused.
    """

    def __init__(self, backend: Backend, label: str, exclusive: bool = False) -> None:
        self.backend, self.label, self.exclusive = backend, label, exclusive
        self.executed = self.resumed = 0
        self._callbacks: dict[str, list[tuple[Any, OnDone, Journal | None]]] = {}
        self._futures: dict[str, Any] = {}
        self._done: queue.Queue = queue.Queue()
        self._pool: ProcessPoolExecutor | None = None
        self._client = self._cluster = None
        self.progress: Progress | None = None

    def __enter__(self) -> 'Runner':
        b = self.backend
        if b.scheduler or b.dask_workers:
            from distributed import Client, LocalCluster
            if b.dask_workers:
                # no dashboard: its fixed port would collide with other clusters here
                self._cluster = LocalCluster(n_workers=b.dask_workers, threads_per_worker=1,
                                             processes=True, dashboard_address=None)
            self._client = Client(self._cluster or b.scheduler)
            threads = [w['nthreads'] for w in
                       self._client.scheduler_info()['workers'].values()]
            if self.exclusive and any(t > 1 for t in threads):
                self.__exit__()
                raise SystemExit(f'{self.label}: every run needs a process of its own: start '
                                 'the Dask workers with --nthreads 1')
        else:
            self._pool = ProcessPoolExecutor(max_workers=b.jobs)
        self.progress = Progress(self.label)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.progress is not None:
            self.progress.close()
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def submit(self, fn: Callable, task: Any, on_done: OnDone,
               journal: Journal | None = None) -> None:
        """Queue ``fn(task)`` (a task already queued or done under the same key is not run
        again; its callback gets the same result)."""
        key = task_key(fn, task)
        self.progress.add()
        waiting = self._callbacks.setdefault(key, [])
        waiting.append((task, on_done, journal))
        if len(waiting) > 1:
            return
        found, result = (journal.get(key) if journal is not None and self.backend.resume
                         else (False, None))
        if found:
            self._done.put((key, True, result))
            return
        args = (execute, fn, task, code_fingerprint())
        if self._client is not None:
            fut = self._client.submit(*args, key=key, pure=False)
        else:
            fut = self._pool.submit(*args)
        self._futures[key] = fut
        fut.add_done_callback(lambda _, key=key: self._done.put((key, False, None)))

    def run(self) -> None:
        """Wait for every queued task (and those the callbacks queue); a task's error is
        raised here."""
        while self._callbacks:
            key, resumed, result = self._done.get()
            if not resumed:
                result = self._futures.pop(key).result()
                self.executed += 1
            else:
                self.resumed += 1
            for task, on_done, journal in self._callbacks.pop(key):
                if journal is not None and not resumed:
                    journal.put(key, task, result)
                self.progress.finish(on_done(task, result), resumed)
