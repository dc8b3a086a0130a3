"""Run a manifest on a Dask cluster: :func:`run_batch` (and :func:`batch_client` to get one).

The client submits one task per sequence not yet in the results file, appends each row as
its task finishes (the client is the only writer) and leaves the scheduler to retry a task
whose worker died. dask.distributed is imported only here, and only when a batch runs
(``pip install 'selfcal[batch]'``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import uuid
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from .manifest import Task, read_manifest
from .report import write_report
from .results import append_row, read_results
from .summary import BatchSummary, latest_rows, summarize
from .task import ERROR, THREAD_ENV, TIMEOUT, BatchOptions, error_row, run_task

__all__ = ["batch_client", "default_workers", "run_batch"]


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise ImportError("selfcal batch runs on dask.distributed: pip install "
                          "'selfcal[batch]'") from None
    return distributed


@contextlib.contextmanager
def batch_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A ``dask.distributed.Client`` for a batch, closed on exit.

    Parameters
    ----------
    workers : int, optional
        Workers of the embedded ``LocalCluster`` (default :func:`default_workers`): one
        process with one thread each, numeric libraries at one thread (:data:`THREAD_ENV`).
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``) to use instead; its workers
        need selfcal installed and must see the manifest's paths.
    """
    distributed = _distributed()
    if scheduler is not None:
        if workers is not None:
            raise ValueError("give either workers (a local cluster) or scheduler, not both")
        with distributed.Client(scheduler) as client:
            yield client
        return
    n = default_workers() if workers is None else int(workers)
    if n < 1:
        raise ValueError(f"workers: expected at least 1, got {n}")
    with distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                  env=dict(THREAD_ENV), dashboard_address=None,
                                  silence_logs=logging.ERROR) as cluster, \
            distributed.Client(cluster) as client:
        yield client


def _progress_bar(total: int, enabled: bool | None) -> Any:
    if enabled is None:
        enabled = bool(getattr(sys.stderr, "isatty", lambda: False)())
    if enabled:
        with contextlib.suppress(ImportError):
            from tqdm import tqdm

            return tqdm(total=total, desc="selfcal batch", unit="seq", file=sys.stderr)
    return None


def _execute(client: Any, tasks: Sequence[Task], options: BatchOptions, results: Path,
             progress: bool | None, hook: Callable[[Task], Any] | None) -> int:
    """Submit ``tasks``, append each row as it arrives; returns the number of rows written."""
    distributed = _distributed()
    token = uuid.uuid4().hex[:8]
    futures = {client.submit(run_task, task, options, hook, pure=False,
                             key=f"selfcal-batch-{token}-{k}"): task
               for k, task in enumerate(tasks)}
    bar = _progress_bar(len(futures), progress)
    failed = written = 0
    try:
        for future in distributed.as_completed(futures):
            task = futures[future]
            try:
                row = future.result()
            except Exception as exc:  # e.g. KilledWorker: its worker died too many times
                row = error_row(task.name, ERROR, f"the task failed on the cluster: "
                                f"{type(exc).__name__}: {exc}", error=type(exc).__name__)
            append_row(results, row)
            written += 1
            failed += row.get("status") in (ERROR, TIMEOUT)
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"{failed} failed", refresh=False)
    finally:
        if bar is not None:
            bar.close()
        client.cancel([f for f in futures if not f.done()])
    return written


def run_batch(manifest: str | Path | Sequence[Task], results: str | Path, *,
              options: BatchOptions | None = None, client: Any = None,
              workers: int | None = None, scheduler: str | None = None,
              report: str | Path | None = None, retry_failed: bool = False,
              progress: bool | None = None,
              task_hook: Callable[[Task], Any] | None = None) -> BatchSummary:
    """Calibrate every sequence of ``manifest`` not yet in ``results``, on Dask.

    Parameters
    ----------
    manifest : path or sequence of Task
        A manifest CSV (:func:`~selfcal.batch.read_manifest`) or its tasks.
    results : path
        JSON Lines file; one row is appended per finished task (the ``--json`` object of
        ``selfcal calibrate`` plus ``name``, ``wall_time_s`` and ``selfcal_version``, or an
        ``ERROR``/``TIMEOUT`` row with its ``reason``). Names already in it are skipped.
    retry_failed : bool
        Also run the names whose latest row is ``ERROR`` or ``TIMEOUT`` (their new row is
        appended; readers take the latest row of a name).
    options : BatchOptions, optional
        Resolution, seed and timeout of every task.
    client : dask.distributed.Client, optional
        Run on this client; else :func:`batch_client` with ``workers``/``scheduler``.
    report : path, optional
        Also write the HTML report (:func:`~selfcal.batch.write_report`) of the manifest's rows.
    progress : bool or None
        Progress bar over tasks on stderr; None: only when stderr is a terminal.
    task_hook : callable, optional
        Called with each task in the worker before it runs (tests, instrumentation).

    Returns
    -------
    BatchSummary
        Counts by status over the manifest's rows, the slowest tasks, the missing names.
    """
    tasks = read_manifest(manifest) if isinstance(manifest, (str, Path)) else list(manifest)
    options = options or BatchOptions()
    results = Path(results)
    latest = latest_rows(read_results(results))
    done = {name for name, row in latest.items()
            if not (retry_failed and row.get("status") in (ERROR, TIMEOUT))}
    todo = [t for t in tasks if t.name not in done]
    written = 0
    if todo:
        if client is not None:
            written = _execute(client, todo, options, results, progress, task_hook)
        else:
            with batch_client(workers, scheduler) as own:
                written = _execute(own, todo, options, results, progress, task_hook)
    rows = read_results(results)
    names = [t.name for t in tasks]
    if report is not None:
        write_report(names, rows, report)
    return summarize(names, rows, num_run=written, num_skipped=len(tasks) - len(todo))
