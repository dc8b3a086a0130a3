"""A progress bar that is quiet unless asked for or stderr is a terminal (tqdm if installed)."""

from __future__ import annotations

import sys
from typing import Any


class _NullBar:
    def update(self, n: int = 1) -> None:
        pass

    def set_description(self, desc: str) -> None:
        pass

    def close(self) -> None:
        pass


def progress_enabled(enabled: bool | None) -> bool:
    """``enabled`` if given, else whether stderr is a terminal."""
    if enabled is None:
        return bool(getattr(sys.stderr, "isatty", lambda: False)())
    return bool(enabled)


def progress_bar(*, total: int | None, desc: str, unit: str = "it",
                 enabled: bool | None = None) -> Any:
    """A tqdm bar on stderr, or a no-op object with the same ``update``/``close`` methods."""
    if not progress_enabled(enabled):
        return _NullBar()
    try:
        from tqdm import tqdm
    except ImportError:
        return _NullBar()
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=False)
