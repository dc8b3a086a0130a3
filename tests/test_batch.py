"""selfcal batch: the manifest, the results file, and runs on a 2-worker Dask LocalCluster
(one cluster for the module: starting one costs seconds) on the bundled example and, where
present, ../shared/data."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import selfcal
from selfcal import CalibrationOptions, InputError, calibrate_images
from selfcal.batch import (
    BatchOptions,
    Task,
    append_row,
    batch_client,
    calibration_from_row,
    images_in_folder,
    natural_key,
    read_manifest,
    read_results,
    run_batch,
    run_task_here,
    summarize,
    task_inputs,
    write_report,
)
from selfcal.cli.main import main
from selfcal.datasets import example_images

pytest.importorskip("distributed")

#: Small images keep every task around a second.
MAX_SIDE = 400
OPTIONS = BatchOptions(max_side=MAX_SIDE)
EXAMPLE = example_images()[0].parent


@pytest.fixture(scope="module")
def client():
    with batch_client(workers=2) as c:
        yield c


def write_manifest(path: Path, rows: list[str], header: str = "name,path") -> Path:
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


def example_manifest(tmp_path: Path) -> Path:
    """Three sequences of the bundled example: the folder and two pairs of its images."""
    a, b, c = (EXAMPLE / n for n in ("001.jpg", "002.jpg", "003.jpg"))
    return write_manifest(tmp_path / "manifest.csv", [
        f"folder,{EXAMPLE}",
        f"pair12,{a};{b}",
        f"pair13,{a};{c}",
    ])


NAMES = ["folder", "pair12", "pair13"]


# --- the manifest ---------------------------------------------------------------------------

def test_natural_key_orders_numbers_by_value():
    names = ["img10.jpg", "img2.jpg", "img1.jpg", "IMG3.jpg"]
    assert sorted(names, key=natural_key) == ["img1.jpg", "img2.jpg", "IMG3.jpg", "img10.jpg"]


def test_images_in_folder_skips_other_files_and_sorts_naturally(tmp_path):
    for n in ("f10.png", "f2.JPG", "f1.jpg", "notes.txt", "clip.mp4"):
        (tmp_path / n).write_bytes(b"")
    assert [p.name for p in images_in_folder(tmp_path)] == ["f1.jpg", "f2.JPG", "f10.png"]
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="holds no images"):
        images_in_folder(tmp_path / "empty")


def test_read_manifest_options_and_relative_paths(tmp_path):
    m = write_manifest(tmp_path / "m.csv", [
        "a,imgs,1200,auto,,10",
        'b,x.jpg;y.jpg,exif,"300.5,200",simple_pinhole,',
        "c,/abs/clip.mp4,,310;240.5,,",
    ], header="name,path,prior_focal,principal_point,camera_model,max_frames")
    a, b, c = read_manifest(m)
    assert a == Task("a", str(tmp_path / "imgs"), 1200.0, "auto", "SIMPLE_PINHOLE", 10, 2)
    assert b.path == f"{tmp_path / 'x.jpg'};{tmp_path / 'y.jpg'}"
    assert (b.prior_focal, b.principal_point, b.max_frames) == ("exif", (300.5, 200.0), None)
    assert (c.path, c.principal_point, c.prior_focal) == ("/abs/clip.mp4", (310.0, 240.5), None)


@pytest.mark.parametrize("header, row, match", [
    ("name", "a", "missing column"),
    ("name,path,focal", "a,x,1", "unknown column"),
    ("name,path", ",x", "empty name"),
    ("name,path", "a,", "empty path"),
    ("name,path,prior_focal", "a,x,-3", "prior_focal"),
    ("name,path,prior_focal", "a,x,nan", "prior_focal"),
    ("name,path,principal_point", "a,x,1;2;3", "principal_point"),
    ("name,path,max_frames", "a,x,1", "max_frames"),
    ("name,path,camera_model", "a,x,OPENCV", "reserved"),
    ("name,path", "a,x,300,200", "more fields than columns"),
])
def test_read_manifest_rejects_bad_rows(tmp_path, header, row, match):
    m = write_manifest(tmp_path / "m.csv", [row], header=header)
    with pytest.raises(InputError, match=match):
        read_manifest(m)


def test_read_manifest_rejects_repeated_names_and_missing_file(tmp_path):
    m = write_manifest(tmp_path / "m.csv", ["a,x", "b,y", "a,z"])
    with pytest.raises(InputError, match="repeats line 2"):
        read_manifest(m)
    with pytest.raises(InputError, match="no such file"):
        read_manifest(tmp_path / "absent.csv")


def test_task_inputs_folder_list_and_missing(tmp_path):
    assert task_inputs(Task("e", str(EXAMPLE))) == [str(EXAMPLE / f"00{k}.jpg") for k in (1, 2, 3)]
    with pytest.raises(InputError, match="no such file or folder"):
        task_inputs(Task("m", str(tmp_path / "nothing")))
    with pytest.raises(InputError, match="no such image"):
        task_inputs(Task("m", f"{EXAMPLE / '001.jpg'};{tmp_path / 'gone.jpg'}"))


# --- rows and the results file --------------------------------------------------------------

def test_row_is_the_calibrate_json_plus_name_and_version():
    row = run_task_here(Task("ex", str(EXAMPLE)), OPTIONS)
    images = sorted(str(p) for p in EXAMPLE.glob("*.jpg"))
    direct = calibrate_images(images, CalibrationOptions(max_side=MAX_SIDE), progress=False,
                              rng=0).as_dict()
    assert row["name"] == "ex" and row["selfcal_version"] == selfcal.__version__
    assert {k: v for k, v in row.items() if k not in ("name", "selfcal_version", "timings")} == \
        {k: v for k, v in direct.items() if k != "timings"}
    # the report plots a calibration rebuilt from the row: it must be the same one
    again = calibration_from_row(json.loads(json.dumps(row)))
    assert again.as_dict() | {"timings": None} == direct | {"timings": None}


def test_bad_input_becomes_an_error_row_not_an_exception(tmp_path):
    row = run_task_here(Task("one", str(EXAMPLE / "001.jpg")), OPTIONS)
    assert row["status"] == "ERROR" and row["error"] == "InputError"
    assert "at least two images" in row["reason"]
    assert calibration_from_row(row) is None


def test_append_row_terminates_a_torn_line_and_read_skips_it(tmp_path):
    path = tmp_path / "r.jsonl"
    append_row(path, {"name": "a", "status": "OK", "f": np.float64(1.5)})
    with path.open("a") as fh:
        fh.write('{"name": "b", "sta')  # an interrupted writer
    append_row(path, {"name": "c", "status": "ERROR", "x": float("nan")})
    with pytest.warns(UserWarning, match="line 2"):
        rows = read_results(path)
    assert rows == [{"name": "a", "status": "OK", "f": 1.5},
                    {"name": "c", "status": "ERROR", "x": None}]
    assert read_results(tmp_path / "absent.jsonl") == []


def test_summary_counts_latest_row_per_name():
    rows = [{"name": "a", "status": "ERROR", "wall_time_s": 9.0},
            {"name": "a", "status": "OK", "f": 500.0, "f_std": 10.0, "wall_time_s": 2.0},
            {"name": "b", "status": "OK", "f": 1000.0, "f_std": 40.0, "wall_time_s": 3.0},
            {"name": "other", "status": "OK", "wall_time_s": 99.0}]
    s = summarize(["a", "b", "c"], rows)
    assert s.counts == {"OK": 2} and s.missing == ("c",) and s.num_failed == 0
    assert s.median_f_std == pytest.approx(25.0)
    assert s.median_relative_f_std == pytest.approx(0.03)
    assert s.slowest == (("b", 3.0), ("a", 2.0))
    assert "missing" in s.format()


# --- runs on the cluster --------------------------------------------------------------------

def test_three_sequences_three_rows_and_a_rerun_adds_none(tmp_path, client):
    manifest, out = example_manifest(tmp_path), tmp_path / "results.jsonl"
    s = run_batch(manifest, out, options=OPTIONS, client=client, progress=False)
    rows = read_results(out)
    assert sorted(r["name"] for r in rows) == NAMES
    assert s.num_run == 3 and s.num_skipped == 0 and s.counts == {"OK": 3} and not s.missing
    by = {r["name"]: r for r in rows}
    assert [len(by[n]["images"]) for n in NAMES] == [3, 2, 2]
    assert all(r["wall_time_s"] > 0 and r["selfcal_version"] == selfcal.__version__
               for r in rows)
    before = out.read_bytes()
    again = run_batch(manifest, out, options=OPTIONS, client=client, progress=False)
    assert out.read_bytes() == before
    assert again.num_run == 0 and again.num_skipped == 3 and again.counts == {"OK": 3}


def test_a_worker_killed_mid_task_is_retried(tmp_path, client):
    manifest, out = example_manifest(tmp_path), tmp_path / "results.jsonl"
    marker = tmp_path / "killed-once"

    def kill_worker_once(task):
        if task.name == "pair12" and not marker.exists():
            marker.touch()
            os._exit(1)  # the whole worker process dies, as on a lost machine

    s = run_batch(manifest, out, options=OPTIONS, client=client, progress=False,
                  task_hook=kill_worker_once)
    assert marker.exists()
    rows = read_results(out)
    assert sorted(r["name"] for r in rows) == NAMES
    assert s.counts == {"OK": 3}


def test_error_rows_do_not_stop_the_batch(tmp_path, client):
    manifest = write_manifest(tmp_path / "m.csv", [
        f"good,{EXAMPLE / '001.jpg'};{EXAMPLE / '003.jpg'}",
        f"missing,{tmp_path / 'no-such-folder'}",
        f"single,{EXAMPLE / '001.jpg'}",
        f"broken,{EXAMPLE}",
    ])
    out = tmp_path / "r.jsonl"

    def fail_in_worker(task):
        if task.name == "broken":
            raise RuntimeError("the worker failed")  # the future itself raises

    s = run_batch(manifest, out, options=OPTIONS, client=client, progress=False,
                  task_hook=fail_in_worker)
    by = {r["name"]: r for r in read_results(out)}
    assert by["good"]["status"] == "OK"
    assert by["missing"]["status"] == "ERROR" and "no such file" in by["missing"]["reason"]
    assert by["single"]["status"] == "ERROR" and "two images" in by["single"]["reason"]
    assert by["broken"]["status"] == "ERROR"
    assert by["broken"]["reason"] == ("the task failed on the cluster: RuntimeError: the "
                                      "worker failed")
    assert s.counts == {"OK": 1, "ERROR": 3} and s.num_failed == 3


def test_timeout_row(tmp_path, client):
    # far below what starting the calibration process alone takes
    manifest = write_manifest(tmp_path / "m.csv", [f"slow,{EXAMPLE}"])
    out = tmp_path / "r.jsonl"
    s = run_batch(manifest, out, options=BatchOptions(max_side=MAX_SIDE, timeout=0.05),
                  client=client, progress=False)
    (row,) = read_results(out)
    assert row["status"] == "TIMEOUT" and "timeout of 0.05 s" in row["reason"]
    assert s.counts == {"TIMEOUT": 1} and s.num_failed == 1
    # a plain rerun keeps the row; --retry-failed runs it again and the new row counts
    assert run_batch(manifest, out, options=OPTIONS, client=client).num_run == 0
    s = run_batch(manifest, out, options=OPTIONS, client=client, progress=False,
                  retry_failed=True)
    assert [r["status"] for r in read_results(out)] == ["TIMEOUT", "OK"]
    assert s.num_run == 1 and s.counts == {"OK": 1} and s.num_failed == 0


def test_cli_on_a_running_scheduler_with_report(tmp_path, client, capsys):
    a, c = EXAMPLE / "001.jpg", EXAMPLE / "003.jpg"
    manifest = write_manifest(tmp_path / "m.csv", [f"pair13,{a};{c}"])
    out, report = tmp_path / "r.jsonl", tmp_path / "report.html"
    args = ["batch", str(manifest), "--out", str(out), "--scheduler", client.scheduler.address,
            "--max-side", str(MAX_SIDE), "--quiet"]
    assert main(args + ["--report", str(report)]) == 0
    text = capsys.readouterr().out
    assert "1 run now" in text and "OK" in text and "slowest" in text
    (row,) = read_results(out)
    assert row["name"] == "pair13" and row["status"] == "OK"
    page = report.read_text()
    assert "<td>pair13</td>" in page and 'src="report_files/' in page
    assert len(list((tmp_path / "report_files").glob("*.png"))) == 1
    # a rerun runs nothing and exits 0; a sequence that raised exits 3
    assert main(args) == 0
    assert "0 run now, 1 already" in capsys.readouterr().out
    bad = write_manifest(tmp_path / "bad.csv", [f"gone,{tmp_path / 'gone'}"])
    assert main(args[:1] + [str(bad)] + args[2:]) == 3


def test_cli_rejects_a_bad_manifest_before_starting_a_cluster(tmp_path, capsys):
    bad = write_manifest(tmp_path / "m.csv", ["a,x,1"], header="name,path,camera_model")
    assert main(["batch", str(bad), "--out", str(tmp_path / "r.jsonl")]) == 2
    assert "camera_model" in capsys.readouterr().err


def test_report_without_matplotlib_says_so(tmp_path, monkeypatch):
    rows = [run_task_here(Task("ex", str(EXAMPLE)), OPTIONS),
            {"name": "bad", "status": "ERROR", "reason": "no <such> file"}]
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    page = write_report(["ex", "bad", "never-run"], rows, tmp_path / "r.html").read_text()
    assert "matplotlib is not installed" in page and "<img" not in page
    assert "no &lt;such&gt; file" in page and "missing" in page
    assert not (tmp_path / "r_files").exists()


def test_shared_data_sequences(tmp_path, client, shared_data):
    moto = shared_data / "skimage-middlebury2014-motorcycle"
    manifest = write_manifest(tmp_path / "m.csv", [
        f"merton,{shared_data / 'oxford-merton-college-1' / 'images'},1100",
        f"motorcycle,{moto / 'motorcycle_left.png'};{moto / 'motorcycle_right.png'},",
        f"uzh-pair,{shared_data / 'uzh-vamr-two-view-pair'},",  # a folder with other files
    ], header="name,path,prior_focal")
    out = tmp_path / "r.jsonl"
    s = run_batch(manifest, out, options=OPTIONS, client=client, progress=False)
    by = {r["name"]: r for r in read_results(out)}
    assert set(by) == {"merton", "motorcycle", "uzh-pair"} and not s.missing
    # Merton College I: fx ~1094-1132 px (RQ of the VGG cameras)
    assert by["merton"]["status"] == "OK" and by["merton"]["prior_focal"] == 1100.0
    assert abs(by["merton"]["f"] - 1110) < 0.06 * 1110
    assert by["motorcycle"]["status"] == "DEGENERATE"
    assert "pure translation" in by["motorcycle"]["reason"]
    assert len(by["uzh-pair"]["images"]) == 2 and by["uzh-pair"]["status"] != "ERROR"
