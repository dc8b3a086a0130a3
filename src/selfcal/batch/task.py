"""One task of a batch: a manifest row -> one JSON row of results.

:func:`run_task` is what a Dask worker runs. It starts the calibration in a child Python
process (:mod:`selfcal.batch.child`) rather than in the worker's thread, because a thread
cannot be stopped: a child process can be killed when it exceeds the timeout, and a crash
inside it (a segfault in a native library, memory exhaustion) becomes an ``ERROR`` row
instead of taking the worker down. The child starts with every numeric library at one
thread (:data:`THREAD_ENV` and :func:`selfcal.threads.limit_threads`): the workers already
use every core, and oversubscribed BLAS pools make concurrent calibrations many times
slower. The cost is one interpreter start per task (about half a second).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import InputError
from ..pipeline import CalibrationOptions, ImageCalibration, calibrate_images
from ..pipeline.features import DEFAULT_MAX_SIDE
from ..threads import limit_threads
from .manifest import Task, task_inputs

__all__ = [
    "ERROR",
    "THREAD_ENV",
    "TIMEOUT",
    "BatchOptions",
    "calibrate_task",
    "error_row",
    "run_task",
    "run_task_here",
]

#: Status of a row whose task raised (or whose process died).
ERROR = "ERROR"
#: Status of a row whose task exceeded the timeout and was killed.
TIMEOUT = "TIMEOUT"
#: Environment of the calibration process: one thread for every numeric library.
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1"}
#: Characters of the child's stderr kept in the message of a row whose process died.
STDERR_TAIL = 2000


@dataclass(frozen=True)
class BatchOptions:
    """Options shared by every task of a batch.

    Attributes
    ----------
    max_side : int or None
        Passed to :func:`selfcal.calibrate_images` (feature detection resolution).
    seed : int
        Seed of every task (each sequence is calibrated as ``selfcal calibrate --seed``).
    timeout : float or None
        Seconds a task may run (its calibration process is killed after that); None: no limit.
    """

    max_side: int | None = DEFAULT_MAX_SIDE
    seed: int = 0
    timeout: float | None = None


def calibrate_task(task: Task, options: BatchOptions) -> ImageCalibration:
    """The one place where a manifest row becomes a :func:`selfcal.calibrate_images` call."""
    extra = {} if task.max_frames is None else {"max_frames": task.max_frames}
    calibration = CalibrationOptions(principal_point=task.principal_point,
                                     prior_focal=task.prior_focal, max_side=options.max_side,
                                     **extra)
    return calibrate_images(task_inputs(task), calibration, progress=False, rng=options.seed)


def error_row(name: str, status: str, reason: str, **extra: Any) -> dict[str, Any]:
    """The row of a task that produced no calibration (``status`` :data:`ERROR` or
    :data:`TIMEOUT`), with the same ``name``/``status``/``reason`` keys as a result row."""
    return {"name": name, "status": status, "reason": reason, **extra,
            "selfcal_version": __version__}


def run_task_here(task: Task, options: BatchOptions) -> dict[str, Any]:
    """Calibrate ``task`` in this process, single-threaded; never raises.

    Returns the ``--json`` object of ``selfcal calibrate`` with ``name`` first and
    ``selfcal_version`` added, or an :func:`error_row` naming the exception.
    """
    try:
        with limit_threads(1):
            result = calibrate_task(task, options)
    except InputError as exc:
        return error_row(task.name, ERROR, str(exc), error="InputError")
    except Exception as exc:  # any failure of one sequence is that sequence's row
        tb = traceback.format_exc(limit=-8)
        return error_row(task.name, ERROR, f"{type(exc).__name__}: {exc}",
                         error=type(exc).__name__, traceback=tb)
    return {"name": task.name, **result.as_dict(), "selfcal_version": __version__}


def task_to_json(task: Task) -> dict[str, Any]:
    return asdict(task)


def task_from_json(d: dict[str, Any]) -> Task:
    pp = d.get("principal_point", "center")
    return Task(**{**d, "principal_point": pp if isinstance(pp, str) else tuple(pp)})


def _child_env() -> dict[str, str]:
    """This environment, one thread per numeric library, and this selfcal first on the path
    (so the child runs exactly the code the worker imported)."""
    root = str(Path(__file__).resolve().parents[2])
    path = os.environ.get("PYTHONPATH", "")
    return {**os.environ, **THREAD_ENV,
            "PYTHONPATH": root + (os.pathsep + path if path else "")}


def _died(returncode: int, stderr: str) -> str:
    how = f"exit code {returncode}"
    if returncode < 0:
        try:
            how = f"signal {signal.Signals(-returncode).name}"
        except ValueError:
            how = f"signal {-returncode}"
    tail = stderr.strip()[-STDERR_TAIL:]
    return f"the calibration process died ({how})" + (f"; its last output: {tail}" if tail
                                                       else "")


def run_task(task: Task, options: BatchOptions,
             hook: Callable[[Task], Any] | None = None) -> dict[str, Any]:
    """Run one task in a child process and return its row (the function Dask workers run).

    The row is :func:`run_task_here`'s, with ``wall_time_s`` (seconds from the start of the
    task to its end, process start included). A task running longer than
    ``options.timeout`` is killed and gives a :data:`TIMEOUT` row; a child that dies gives
    an :data:`ERROR` row. ``hook(task)``, when given, runs first in the worker process
    (tests use it to kill a worker mid-task).
    """
    if hook is not None:
        hook(task)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="selfcal-batch-") as tmp:
        src, out = Path(tmp) / "task.json", Path(tmp) / "row.json"
        src.write_text(json.dumps({"task": task_to_json(task), "options": asdict(options)}))
        try:
            proc = subprocess.run([sys.executable, "-m", "selfcal.batch.child", str(src),
                                   str(out)], env=_child_env(), capture_output=True, text=True,
                                  timeout=options.timeout, check=False)
        except subprocess.TimeoutExpired:
            row = error_row(task.name, TIMEOUT, f"the task exceeded the timeout of "
                                                f"{options.timeout:g} s and was stopped")
        else:
            if proc.returncode == 0 and out.is_file():
                row = json.loads(out.read_text())
            else:
                row = error_row(task.name, ERROR, _died(proc.returncode, proc.stderr),
                                error="ProcessDied")
    row["wall_time_s"] = round(time.perf_counter() - start, 3)
    return row
