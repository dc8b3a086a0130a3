"""Many cameras: calibrate every sequence of a manifest on Dask, resumably.

* :func:`run_batch` - run a manifest (CSV ``name,path`` and optional options per row) on an
  embedded ``LocalCluster`` or a running scheduler, appending one JSON line per sequence;
* :func:`read_manifest`, :class:`Task` - the manifest and its rows;
* :func:`read_results`, :func:`append_row` - the JSON Lines results file;
* :func:`summarize`, :class:`BatchSummary` - counts by status, focal std, slowest tasks;
* :func:`write_report` - a static HTML page, one row per sequence with its plot.

Each task runs :func:`selfcal.calibrate_images` (:func:`calibrate_task`) in its own process.
dask.distributed (``pip install 'selfcal[batch]'``) is imported only when a batch runs.
"""

from __future__ import annotations

from .manifest import Task, images_in_folder, natural_key, read_manifest, task_inputs
from .report import calibration_from_row, write_report
from .results import append_row, read_results, row_focal
from .run import batch_client, default_workers, run_batch
from .summary import BatchSummary, summarize
from .task import ERROR, TIMEOUT, BatchOptions, calibrate_task, run_task, run_task_here

__all__ = [
    "ERROR",
    "TIMEOUT",
    "BatchOptions",
    "BatchSummary",
    "Task",
    "append_row",
    "batch_client",
    "calibrate_task",
    "calibration_from_row",
    "default_workers",
    "images_in_folder",
    "natural_key",
    "read_manifest",
    "read_results",
    "row_focal",
    "run_batch",
    "run_task",
    "run_task_here",
    "summarize",
    "task_inputs",
    "write_report",
]
