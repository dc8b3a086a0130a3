"""What native libraries print: captured, so that a damaged file gives one clear error line.

libjpeg ("Premature end of JPEG file"), libpng and FFmpeg ("moov atom not found") write
straight to file descriptor 2, past Python's ``sys.stderr``. :func:`captured_stderr`
redirects the descriptor for the duration of a decode and hands the text back to the caller,
which turns it into an :class:`~selfcal.errors.InputError` naming the file.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Capture what native code writes to fd 2 inside the block; the list holds its lines
    (empty when nothing was written) once the block ends."""
    lines: list[str] = []
    fd = 2  # native code writes to the descriptor, whatever Python's sys.stderr is
    try:
        sys.stderr.flush()
        saved = os.dup(fd)
    except (OSError, ValueError):  # no descriptor 2 in this process
        yield lines
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), fd)
        try:
            yield lines
        finally:
            sys.stderr.flush()
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", "replace")
            lines.extend(ln.strip() for ln in text.splitlines() if ln.strip())


def native_message(lines: list[str]) -> str:
    """The captured lines as one short clause ("" when none)."""
    return "; ".join(lines[:3])[:300]
