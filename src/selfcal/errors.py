"""Exceptions raised by selfcal.

Caller mistakes (wrong shapes, NaN or inf, too few points, unknown options) raise
:class:`InputError`. Data-dependent failures such as a degenerate configuration are *not*
exceptions: they come back as a falsy result whose ``status`` and ``diagnostics.message`` say
why (see :mod:`selfcal.results`).
"""

from __future__ import annotations

__all__ = ["InputError", "SelfCalError"]


class SelfCalError(Exception):
    """Base class of every exception raised by selfcal."""


class InputError(SelfCalError, ValueError):
    """The caller passed something selfcal cannot use.

    The message names what was expected and what arrived, e.g.
    ``"F: expected a finite (3, 3) array, got shape (3, 4)"``.
    """
