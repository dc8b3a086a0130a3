"""Keep selfcal's own numerics single-threaded where threads cannot help.

selfcal works on many small matrices (3x3 to a few hundred columns). A multi-threaded BLAS
spends more time waking its pool than computing on those, and several selfcal processes on
one machine then oversubscribe the cores: four concurrent reproductions on two cores ran 28x
slower than one with the default OpenBLAS pool, against 2x with one thread each.
:func:`limit_threads` caps the BLAS/OpenMP pools for the duration of a call and restores the
caller's settings afterwards (threadpoolctl, a dependency; without it, in an environment
that dropped it, this is a no-op).
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

__all__ = ["limit_threads", "single_threaded"]

_F = TypeVar("_F", bound=Callable[..., Any])


@contextlib.contextmanager
def limit_threads(num_threads: int = 1) -> Iterator[None]:
    """Cap the BLAS and OpenMP thread pools at ``num_threads`` inside the ``with`` block.

    The caller's own settings are restored on exit (threadpoolctl's ``threadpool_limits``);
    without threadpoolctl this is a no-op.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional: only an accelerator of concurrency
        yield
        return
    with threadpool_limits(limits=num_threads):
        yield


def single_threaded(func: _F) -> _F:
    """Decorator: run ``func`` inside :func:`limit_threads` (one thread)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with limit_threads(1):
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
