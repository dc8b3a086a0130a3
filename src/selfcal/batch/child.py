"""The calibration process of one batch task: ``python -m selfcal.batch.child TASK.json ROW.json``.

Started by :func:`selfcal.batch.task.run_task`; reads the task and options, writes the row.
"""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from pathlib import Path

from ..results import to_jsonable
from .task import BatchOptions, run_task_here, task_from_json

#: Seconds between checks that the worker which started this process is still alive.
PARENT_POLL = 1.0


def _exit_with_parent() -> None:
    """End this process when its worker dies (it would be re-parented and run on, unseen
    by the scheduler, which reruns the task elsewhere)."""
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def main(argv: list[str]) -> int:
    src, out = argv
    _exit_with_parent()
    payload = json.loads(Path(src).read_text())
    try:  # OpenCV's own pool, which the thread environment variables do not reach
        import cv2

        cv2.setNumThreads(1)
    except ImportError:
        pass
    options = BatchOptions(**payload["options"])
    row = run_task_here(task_from_json(payload["task"]), options)
    tmp = Path(out).with_suffix(".part")
    tmp.write_text(json.dumps(to_jsonable(row), allow_nan=False))
    tmp.replace(out)  # the worker reads a complete row or none
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
