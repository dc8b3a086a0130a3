"""The transition from ``n_points``/``n_views`` to ``num_points``/``num_views`` (one
vocabulary for counts): the old keywords still work for one release, with a
DeprecationWarning. Remove this module once no caller uses them."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

from ..errors import InputError

_F = TypeVar("_F", bound=Callable[..., Any])
RENAMED = {"n_points": "num_points", "n_views": "num_views"}


def old_count_keywords(fn: _F) -> _F:
    """Accept ``n_points=``/``n_views=`` as deprecated spellings of the new keywords."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        for old, new in RENAMED.items():
            if old in kwargs:
                if new in kwargs:
                    raise InputError(f"{old}, {new}: pass {new} only ({old} is its old name)")
                warnings.warn(f"{fn.__name__}: {old}= is deprecated, use {new}=",
                              DeprecationWarning, stacklevel=2)
                kwargs[new] = kwargs.pop(old)
        return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def deprecated_count(new: str) -> property:
    """A read-only property with the old name that warns and returns ``self.<new>``."""

    def get(self: Any) -> int:
        old = next(k for k, v in RENAMED.items() if v == new)
        warnings.warn(f"{type(self).__name__}.{old} is deprecated, use .{new}",
                      DeprecationWarning, stacklevel=2)
        return getattr(self, new)

    return property(get)
