"""Result conventions: truthiness, JSON output, and the InputError contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

import selfcal
from selfcal import Calibration, Diagnostics, FocalResult, FundamentalResult, InputError, Status
from selfcal.validation import as_matrices, as_matrix, as_point_pair, as_points, as_rng, choice


def test_results_are_truthy_only_when_ok():
    assert FundamentalResult(np.eye(3), Status.OK)
    assert not FundamentalResult(None, Status.TOO_FEW_INLIERS)
    assert not Calibration(None, Status.DEGENERATE, Diagnostics(message="pure translation"))
    batch = FocalResult(np.array([1.0, np.nan]), np.array([1.0, np.nan]),
                        np.array([Status.OK, Status.DEGENERATE], dtype=object))
    assert batch.is_batch and not batch
    assert batch.ok.tolist() == [True, False]


# One F's FocalResult as pickled before FocalResult and Diagnostics were slotted (their
# state an instance dict): f1 = 0.74019245..., method "newsam".
_OLD_PICKLE = (
    "gASVSwMAAAAAAACMD3NlbGZjYWwucmVzdWx0c5SMC0ZvY2FsUmVzdWx0lJOUKYGUfZQojAFmlE6MBmYxX3N0ZJRO"
    "jAZmMl9zdGSUTowFZl9zdGSUTowHaW5saWVyc5ROjAFGlIwWbnVtcHkuX2NvcmUubXVsdGlhcnJheZSMDF9yZWNv"
    "bnN0cnVjdJSTlIwFbnVtcHmUjAduZGFycmF5lJOUSwCFlEMBYpSHlFKUKEsBSwNLA4aUaA6MBWR0eXBllJOUjAJm"
    "OJSJiIeUUpQoSwOMATyUTk5OSv////9K/////0sAdJRiiENIV8Ou5JgM5L9OfTcBC9PBv8LGTd8vrPC/AjgSjDBy"
    "4L97fhnWjojuPw1o+z1ZDcm/jZdL0zqfmb+HXb2ZU5ziPzv7NbwyhNQ/lHSUYowGbWV0aG9klIwGbmV3c2FtlIwC"
    "ZjGURz/nr6gTtPZbjAJmMpRHP/B6VOTYMIOMBnN0YXR1c5RoAIwGU3RhdHVzlJOUjAJPS5SFlFKUjAtkaWFnbm9z"
    "dGljc5RoAIwLRGlhZ25vc3RpY3OUk5QpgZR9lCiMB21lc3NhZ2WUjFluZXdzYW06IGYxID0gMC43NDAxOTIgcHgs"
    "IGYyID0gMS4wMjk4NyBweCAoY2xhc3MgKGkpIHNjb3JlIDAuMjU1LCBjbGFzcyAoaWkpIHNjb3JlIDAuMzczKZSM"
    "DWNvbmZpZ3VyYXRpb26UTowPc2luZ3VsYXJfdmFsdWVzlGgNaBBLAIWUaBKHlFKUKEsBSwOFlGgaiUMY8YjHsuMJ"
    "AEATvoflR0H8P6j0l5t346E8lHSUYowQY29uZGl0aW9uX251bWJlcpROjAhyZXNpZHVhbJRHPJr/kf493QiMBnNj"
    "b3Jlc5R9lCiMB2NsYXNzX2mURz/QV4eecp6ujAhjbGFzc19paZRHP9fmeYyhDCGMCWZhY3Rvcl8yOJRHP97fXsKw"
    "5ryMCWZhY3Rvcl8yOZRHP+aTZgNhBgmMBWRldF9DlEc/1cfFrGiTpYwKZjFfc3F1YXJlZJRHP+GIRdYefGKMCmYy"
    "X3NxdWFyZWSURz/w+FEaFLGQjAVzY2FsZZRHP/AAAAAAAACMCXRocmVzaG9sZJRHP3R64UeuFHt1dWJ1Yi4="
)


def test_a_pickle_from_before_the_slots_loads_and_results_are_weakly_referable():
    """A slotted dataclass unpickles from its fields' values in order; an older pickle holds
    the instance dict, whose keys would become the values (f1 = 'f', silently): both load.
    Weak references work as before the slots."""
    import base64
    import pickle
    import weakref

    old = pickle.loads(base64.b64decode("".join(_OLD_PICKLE)))  # noqa: S301 (our own bytes)
    assert isinstance(old, FocalResult) and old.status == Status.OK
    assert old.method == "newsam" and abs(old.f1 - 0.7401924500370102) < 1e-15
    assert old.diagnostics.message.startswith("newsam: f1 = 0.740192 px")
    new = selfcal.focal_lengths_from_fundamental(old.F, (0.0, 0.0), (0.0, 0.0))
    assert new.f1 == old.f1 and new.f2 == old.f2
    again = pickle.loads(pickle.dumps(new))
    assert again.f1 == new.f1 and again.diagnostics.scores == new.diagnostics.scores
    assert weakref.ref(new)() is new and weakref.ref(new.diagnostics)() is new.diagnostics


def test_results_are_frozen():
    r = FundamentalResult(np.eye(3), Status.OK)
    with pytest.raises(AttributeError):
        r.F = None  # type: ignore[misc]


def test_status_prints_and_compares_as_its_name():
    assert str(Status.DEGENERATE) == "DEGENERATE"
    assert Status.OK == "OK"


def test_as_dict_is_json_ready_with_nan_as_null():
    r = FocalResult(np.array([1.0, np.nan]), 2.0, np.array([Status.OK, Status.DEGENERATE],
                                                          dtype=object),
                    Diagnostics(message="m", scores={"det": np.float64(0.5)}))
    d = r.as_dict()
    text = json.dumps(d, allow_nan=False)
    assert '"DEGENERATE"' in text and "null" in text
    assert d["diagnostics"]["scores"]["det"] == 0.5


def test_calibration_std_from_covariance():
    c = Calibration(np.eye(3), Status.OK, covariance=np.diag([4.0, 9.0]),
                    parameter_names=("f", "cx"))
    assert c.std == {"f": 2.0, "cx": 3.0}


def test_input_error_is_a_value_error():
    assert issubclass(InputError, ValueError)
    assert issubclass(InputError, selfcal.SelfCalError)


def test_checks_name_what_was_expected_and_what_arrived():
    with pytest.raises(InputError, match=r"F: expected an array of shape \(3, 3\), got shape"):
        as_matrix(np.zeros((2, 3)), "F")
    with pytest.raises(InputError, match="2 NaN or inf"):
        as_matrix(np.array([[np.nan, 0, 0], [0, np.inf, 0], [0, 0, 1]]), "F")
    with pytest.raises(InputError, match="numbers"):
        as_matrix([["a", "b", "c"]] * 3, "F")
    with pytest.raises(InputError, match="at least 8 points, got 3"):
        as_points(np.zeros((3, 2)), "x1", 8)
    with pytest.raises(InputError, match="same number"):
        as_point_pair(np.zeros((9, 2)), np.zeros((8, 2)), 8)
    with pytest.raises(InputError, match="at least 3 matrices"):
        as_matrices([np.eye(3)] * 2, "Fs", 3)
    with pytest.raises(InputError, match="one of"):
        choice("foo", "method", ["a", "b"])
    with pytest.raises(InputError, match="rng"):
        as_rng("seed")
    assert as_points(np.ones((4, 3)) * 2, "x").tolist() == [[1.0, 1.0]] * 4
    assert as_matrix(np.zeros((2, 3, 3)), "F", batch=True).shape == (2, 3, 3)


def test_public_api_names_resolve_or_are_documented():
    assert len(set(selfcal.__all__)) == len(selfcal.__all__)
    for name in ("InputError", "Status", "FocalResult", "Calibration"):
        assert hasattr(selfcal, name)
    with pytest.raises(AttributeError):
        selfcal.no_such_function  # noqa: B018


def test_one_policy_for_matrices_that_are_not_an_F():
    from selfcal.validation import as_fundamental

    F = np.array([[0.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    assert as_fundamental(F) is not None and as_fundamental(1e200 * F) is not None
    with pytest.raises(InputError, match="rank 1"):
        as_fundamental(np.outer([1.0, 2, 3], [3.0, 1, 2]))
    with pytest.raises(InputError, match="rank 3"):
        as_fundamental(np.eye(3))
    with pytest.raises(InputError, match="zero matrix"):
        as_fundamental(np.zeros((3, 3)))
    assert not as_fundamental(np.zeros((3, 3)), allow_zero=True).any()
    with pytest.raises(InputError, match="rank 3"):
        selfcal.shared_focal_from_fundamental(np.eye(3), (320, 240))
    with pytest.raises(InputError, match="non-zero"):
        selfcal.sampson_error(np.zeros((3, 3)), [[0.0, 0.0]], [[1.0, 1.0]])


def test_negative_seed_is_bad_input():
    with pytest.raises(InputError, match="non-negative"):
        as_rng(-1)
    with pytest.raises(InputError, match="rng"):
        as_rng(True)


def test_result_fields_are_typed_not_any():
    """A type checker sees what a field holds: no field of a result is annotated Any."""
    import dataclasses
    import typing

    from selfcal import results
    from selfcal.pipeline import ImageCalibration

    classes = [results.Diagnostics, results.FundamentalResult, results.HomographyResult,
               results.FocalResult, results.Candidate, results.Calibration,
               results.MotionResult, ImageCalibration]
    for cls in classes:
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            assert hints[f.name] is not typing.Any, f"{cls.__name__}.{f.name}"
    hints = typing.get_type_hints(FocalResult)
    assert hints["f1"] == float | np.ndarray | None
    assert hints["status"] == Status | np.ndarray
    # what a batch result holds matches its annotation
    batch = FocalResult(np.array([1.0, np.nan]), np.array([2.0, np.nan]),
                        np.array([Status.OK, Status.DEGENERATE], dtype=object))
    assert isinstance(batch.f1, np.ndarray) and isinstance(batch.status, np.ndarray)
