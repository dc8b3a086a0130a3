"""The calibration process of one batch task: ``python -m selfcal.batch.child TASK.json ROW.json``.

Started by :func:`selfcal.batch.task.run_task`; reads the task and options, writes the row.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..results import to_jsonable
from .task import BatchOptions, run_task_here, task_from_json


def main(argv: list[str]) -> int:
    src, out = argv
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
