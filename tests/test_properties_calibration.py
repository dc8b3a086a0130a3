"""Property-based tests (hypothesis) of the entry points above the solvers: the closed-form
focal lengths, two-view geometry, tracks, the maximum-likelihood refinement, the options of
the image pipeline, and the command line.

The invariants, strategies and profiles are those of ``test_properties.py`` (only
:class:`selfcal.InputError` escapes, no warning reaches the caller, a truthy result is
finite and physically valid, a provably degenerate input is never OK); ``pytest -m fuzz``
runs the long twins.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st

import selfcal
from selfcal import InputError, Status
from selfcal.cli.main import main as cli_main
from selfcal.geometry import hat, intrinsics
from selfcal.simulation import pure_translation
from selfcal.tracks import Tracks, build_tracks
from selfcal.twoview import Configuration, TwoViewOptions, estimate_two_view_geometry
from test_properties import (  # noqa: F401 (_fuzz_only: the fixture of the fuzz twins)
    IMAGE,
    _finite_F,
    _fuzz_only,
    _garbage,
    _matrix_input,
    _points,
    _property,
)

_PP = (319.5, 239.5)
_K = intrinsics(800.0, _PP)
_SIZES = st.sampled_from([IMAGE, IMAGE, (1e-3, 1e-3), (1e9, 1e9), (640, -1), (np.nan, 480),
                          None, "640x480", (640,)])


def _focal_ok(r: Any) -> None:
    for v in (r.f, r.f1, r.f2):
        if v is not None:
            assert np.isfinite(v) and v > 0
    for v in (r.f_std, r.f1_std, r.f2_std):
        if v is not None:
            assert np.isfinite(v) and v >= 0


# -- closed forms ---------------------------------------------------------------------------

@_property("large")
def _closed_forms(data: Any) -> None:
    F = data.draw(_matrix_input())
    pp1 = data.draw(st.one_of(st.just(_PP), st.just((1e300, 0.0)), st.just((np.nan, 1.0)),
                              _garbage()))
    pp2 = data.draw(st.one_of(st.just(_PP), st.just(pp1)))
    shared = data.draw(st.booleans())
    if shared:
        r = selfcal.shared_focal_from_fundamental(F, pp1)
    else:
        r = selfcal.focal_lengths_from_fundamental(F, pp1, pp2)
    assert isinstance(r.status, (Status, np.ndarray))
    if r:
        _focal_ok(r)


test_closed_forms, test_closed_forms_fuzz = _closed_forms


@_property("small")
def _closed_forms_of_a_translation(data: Any) -> None:
    """A pure translation (F skew-symmetric for one camera) never gives a focal length."""
    seed = data.draw(st.integers(0, 2**32 - 1))
    direction = np.random.default_rng(seed).normal(size=3)
    F = np.linalg.inv(_K).T @ hat(direction) @ np.linalg.inv(_K)
    F = F * data.draw(st.sampled_from([1.0, 1e-200, 1e200, -3.0]))
    assert not selfcal.shared_focal_from_fundamental(F, _PP)
    assert not selfcal.focal_lengths_from_fundamental(F, _PP, _PP)


test_closed_forms_of_a_translation, test_closed_forms_of_a_translation_fuzz = (
    _closed_forms_of_a_translation)


# -- two-view geometry ----------------------------------------------------------------------

@_property("medium")
def _two_view_geometry(data: Any) -> None:
    x1, x2 = data.draw(_points(0, 60))
    size = data.draw(_SIZES)
    g = estimate_two_view_geometry(x1, x2, image_size=size, rng=0)
    assert isinstance(g.configuration, Configuration)
    if g.configuration == Configuration.GENERAL:
        _finite_F(g.F)
        posed = g.with_pose(_K)
        assert np.allclose(posed.R @ posed.R.T, np.eye(3), atol=1e-8)
        assert np.isclose(np.linalg.norm(posed.t), 1.0)
    if g.configuration == Configuration.PURE_ROTATION:
        assert np.all(np.isfinite(g.H))


test_two_view_geometry, test_two_view_geometry_fuzz = _two_view_geometry


@_property("small")
def _two_view_options(data: Any) -> None:
    value = data.draw(st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                                st.integers(-10, 100), _garbage()))
    name = data.draw(st.sampled_from(["threshold", "min_matches", "homography_ratio",
                                      "translation_noise_ratio", "rotation_tolerance"]))
    opts = TwoViewOptions(**{name: value})
    assert np.isfinite(float(getattr(opts, name)))


test_two_view_options, test_two_view_options_fuzz = _two_view_options


# -- tracks ---------------------------------------------------------------------------------

@_property("medium")
def _tracks(data: Any) -> None:
    which = data.draw(st.sampled_from(["table", "views", "build"]))
    if which == "table":
        table = data.draw(st.one_of(_garbage(), st.just(np.array([[0, 5, 1.0, 2.0],
                                                                   [1, 5, 3.0, 4.0]]))))
        tr = Tracks.from_table(table)
    elif which == "views":
        views = data.draw(st.lists(_garbage(), min_size=0, max_size=3))
        tr = Tracks.from_views(views, data.draw(st.one_of(st.none(), _garbage())))
    else:
        n = data.draw(st.integers(0, 6))
        pts = [np.arange(2.0 * n).reshape(n, 2) + v for v in range(3)]
        idx = np.array(data.draw(st.lists(st.integers(-2, n + 1), min_size=0, max_size=6)))
        tr = build_tracks(pts, [(0, 1, idx, idx[::-1]), (1, 2, idx, idx)])
    assert tr.view.dtype == np.int64 and tr.point.dtype == np.int64
    assert np.all(np.isfinite(tr.xy))
    if tr.num_observations:
        assert tr.point.max() < tr.num_points and tr.view.max() < tr.num_views


test_tracks, test_tracks_fuzz = _tracks


# -- refinement -----------------------------------------------------------------------------

@_property("small")
def _estimate_focal_lengths(data: Any) -> None:
    x1, x2 = data.draw(_points(0, 40))
    shared = data.draw(st.booleans())
    r = selfcal.estimate_focal_lengths(x1, x2, image_size=IMAGE, shared_focal=shared, rng=0,
                                       max_iterations=30)
    assert isinstance(r.status, Status)
    if r:
        _focal_ok(r)
        assert r.f1 < 1e6


test_estimate_focal_lengths, test_estimate_focal_lengths_fuzz = _estimate_focal_lengths


@_property("small")
def _refine_calibration(data: Any) -> None:
    x1, x2 = data.draw(_points(0, 30))
    K0 = data.draw(st.one_of(st.just(_K), st.just(_K * [[1e300], [1], [1]]), _garbage()))
    model = data.draw(st.sampled_from(["f", "f1f2", "f+pp"]))
    cal = selfcal.refine_calibration([x1, x2], K0, model=model, max_iterations=30)
    assert isinstance(cal.status, Status)
    if cal:
        assert np.all(np.isfinite(cal.K)) and cal.K[0, 0] > 0 and cal.K[1, 1] > 0


test_refine_calibration, test_refine_calibration_fuzz = _refine_calibration


def test_a_pure_translation_is_never_calibrated():
    """Provably degenerate: every focal length explains a pure translation."""
    for seed in range(5):
        scene = pure_translation("X" if seed % 2 else (0.3, 0.2, 1.0), seed, num_points=80)
        x1, x2 = scene.project(0), scene.project(1)
        assert not selfcal.estimate_focal_lengths(x1, x2, image_size=scene.image_size, rng=0)
        g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=0)
        assert g.configuration == Configuration.PURE_TRANSLATION


# -- pipeline options and the command line --------------------------------------------------

@_property("small")
def _calibration_options(data: Any) -> None:
    name = data.draw(st.sampled_from(["shared_focal", "principal_point", "prior_focal",
                                      "max_frames", "max_side", "refine", "max_tracks",
                                      "min_informative_fraction", "two_view"]))
    value = data.draw(st.one_of(_garbage(), st.floats(allow_nan=True), st.integers(-5, 5),
                                st.text(max_size=5)))
    selfcal.CalibrationOptions(**{name: value})


test_calibration_options, test_calibration_options_fuzz = _calibration_options


@_property("small")
def _cli_focal(data: Any) -> None:
    """`selfcal focal` on any matrix file and principal point: exit 0, 2 or 3, never a
    traceback (in-process, so that hypothesis can shrink)."""
    import io
    import tempfile
    from contextlib import redirect_stderr, redirect_stdout

    F = data.draw(_matrix_input())
    text = data.draw(st.one_of(
        st.just("\n".join(" ".join(repr(float(v)) for v in row)
                          for row in np.asarray(F).tolist())
                if isinstance(F, np.ndarray) and F.dtype.kind == "f" and F.ndim == 2
                else "1 2 3"),
        st.text(max_size=40)))
    pp = data.draw(st.sampled_from(["319.5,239.5", "nan,1", "--", "1e999,0", "a,b", "1"]))
    with tempfile.TemporaryDirectory() as d:
        path = f"{d}/F.txt"
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
        out, err = io.StringIO(), io.StringIO()
        with redirect_stdout(out), redirect_stderr(err):
            try:
                code = cli_main(["focal", "--fundamental", path, f"--principal-point1={pp}",
                                 "--json", "-"])
            except SystemExit as exc:  # argparse's own exit on a malformed flag
                code = exc.code
    assert code in (0, 2, 3), err.getvalue()
    assert "Traceback" not in err.getvalue()


test_cli_focal, test_cli_focal_fuzz = _cli_focal


def _matrix_text(data: Any, count: int) -> str:
    """A matrix file of ``count`` 3x3 matrices drawn from the strategies, or garbage text."""
    rows = []
    for _ in range(count):
        M = data.draw(_matrix_input())
        if not (isinstance(M, np.ndarray) and M.dtype.kind == "f" and M.shape == (3, 3)):
            return data.draw(st.text(max_size=60))
        rows.extend(" ".join(repr(float(v)) for v in row) for row in M)
    return "\n".join(rows)


@_property("small")
def _cli_matrices(data: Any) -> None:
    """`selfcal kruppa` and `selfcal rotating` on any matrix file: exit 0, 2 or 3, never a
    traceback."""
    import io
    import tempfile
    from contextlib import redirect_stderr, redirect_stdout

    command = data.draw(st.sampled_from(["kruppa", "rotating"]))
    text = _matrix_text(data, data.draw(st.integers(0, 4)))
    flag = "--fundamentals" if command == "kruppa" else "--homographies"
    extra = (["--motion", data.draw(st.sampled_from(["auto", "parallel", "perpendicular",
                                                      "general"]))]
             if command == "kruppa" else [])
    with tempfile.TemporaryDirectory() as d:
        path = f"{d}/M.txt"
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
        err = io.StringIO()
        with redirect_stdout(io.StringIO()), redirect_stderr(err):
            try:
                code = cli_main([command, flag, path, *extra, "--json", "-"])
            except SystemExit as exc:
                code = exc.code
    assert code in (0, 2, 3), err.getvalue()
    assert "Traceback" not in err.getvalue()


test_cli_matrices, test_cli_matrices_fuzz = _cli_matrices


def test_input_errors_name_the_argument():
    try:
        selfcal.estimate_focal_lengths(np.zeros((10, 3, 3)), np.zeros((10, 2)),
                                       image_size=IMAGE)
    except InputError as exc:
        assert "x1" in str(exc)
    else:  # pragma: no cover - the assertion documents the contract
        raise AssertionError("no InputError")
