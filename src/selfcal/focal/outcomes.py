"""Outcome codes of the focal kernels: one small integer per outcome, and one table each
for its status, its named configuration and its message (so a batch stores one int8 per
item and the strings are looked up once)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from ..results import Status

__all__ = ["CONFIGURATION", "MESSAGE", "OUTCOMES", "STATUS", "Outcome"]


class Outcome(IntEnum):
    """What a kernel concluded about one F."""

    OK = 0
    ZERO = 1  # F = 0
    RANK1 = 2
    BOTH = 3  # classes (i) and (ii) together
    TRANSLATION = 4
    CLASS_I = 5
    CLASS_II = 6
    IMAG_1 = 7
    IMAG_2 = 8
    IMAG_12 = 9
    S_TRANSLATION = 10  # shared focal: pure translation
    S_DEGENERATE = 11
    S_IMAGINARY = 12
    S_AMBIGUOUS = 13


O = Outcome
#: Status, named configuration and message of each outcome.
OUTCOMES: dict[int, tuple[Status, str | None, str]] = {
    O.OK: (Status.OK, None, "ok"),
    O.ZERO: (Status.DEGENERATE, "pure rotation",
             "F is zero: no translation (pure rotation), F determines no focal length; "
             "use the rotation method"),
    O.RANK1: (Status.DEGENERATE, "rank-deficient F", "F has rank 1: not a fundamental matrix"),
    O.BOTH: (Status.DEGENERATE, "baseline along an optical axis",
             "degenerate classes (i) and (ii) together: the baseline is (nearly) along an "
             "optical axis, the focal lengths are not determined"),
    O.TRANSLATION: (Status.DEGENERATE, "pure translation",
                    "class (i) degenerate configuration, pure translation (R = I): parallel "
                    "optical axes, coplanar with the baseline; the focal lengths are not "
                    "determined"),
    O.CLASS_I: (Status.DEGENERATE, "coplanar optical axes",
                "class (i) degenerate configuration: the optical axes are (nearly) coplanar "
                "with the baseline (factor (28), F33 after the shift, ~ 0); two focal lengths "
                "are not determined, a shared one may be (shared_focal_from_fundamental)"),
    O.CLASS_II: (Status.DEGENERATE, "class (ii)",
                 "class (ii) degenerate configuration: one optical axis, the baseline and the "
                 "normal to the baseline and the other axis are (nearly) coplanar (factor (29) "
                 "~ 0); the focal lengths are not determined"),
    O.IMAG_1: (Status.IMAGINARY_FOCAL, None,
               "f1^2 <= 0 (or not finite): no real focal length for the camera of x1 (noise or "
               "a wrong model, e.g. a wrong principal point)"),
    O.IMAG_2: (Status.IMAGINARY_FOCAL, None,
               "f2^2 <= 0 (or not finite): no real focal length for the camera of x2 (noise or "
               "a wrong model, e.g. a wrong principal point)"),
    O.IMAG_12: (Status.IMAGINARY_FOCAL, None,
                "f1^2 <= 0 and f2^2 <= 0 (or not finite): no real focal lengths (noise or a "
                "wrong model)"),
    O.S_TRANSLATION: (Status.DEGENERATE, "pure translation",
                      "pure translation (R = I, or a rotation below ~1 deg): the shared-focal "
                      "equations vanish, the focal length is not determined"),
    O.S_DEGENERATE: (Status.DEGENERATE, "shared focal not determined",
                     "the shared-focal equation vanishes or is singular at its root: the "
                     "focal length is not determined (parallel optical axes, optical axes "
                     "meeting at a point equidistant from the two centres, pure translation)"),
    O.S_IMAGINARY: (Status.IMAGINARY_FOCAL, None,
                    "no root with f^2 > 0: no real shared focal length (noise, or the focal "
                    "lengths differ)"),
    O.S_AMBIGUOUS: (Status.DEGENERATE, "shared focal not determined",
                    "the equations leave two positive f^2: the focal length is ambiguous"),
}
del O

#: The three columns of :data:`OUTCOMES` as object arrays indexed by the code.
STATUS = np.empty(len(Outcome), dtype=object)
CONFIGURATION = np.empty(len(Outcome), dtype=object)
MESSAGE = np.empty(len(Outcome), dtype=object)
for _code, (_status, _config, _message) in OUTCOMES.items():
    STATUS[_code], CONFIGURATION[_code], MESSAGE[_code] = _status, _config, _message
del _code, _status, _config, _message
