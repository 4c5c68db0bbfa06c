"""oma._output: outputs resolved before any work, atomic writes, owned report folders, strict JSON."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from oma._output import (LOCK_NAME, MANIFEST_NAME, OutputError, ReportFolder, atomic_path,
                         atomic_write_text, dumps_strict, resolve_outputs)


def _strict_loads(text):
    def refuse(c):
        raise ValueError(f"not strict JSON: {c}")

    return json.loads(text, parse_constant=refuse)


# ----------------------------------------------------------------------------- resolve_outputs
def test_output_equal_to_input_is_refused_by_any_spelling(tmp_path, monkeypatch):
    rec = tmp_path / "passage_1.csv"
    rec.write_text("time,A1\n0,1\n")
    (tmp_path / "sub").mkdir()
    link = tmp_path / "link.csv"
    link.symlink_to(rec)
    hard = tmp_path / "hard.csv"
    os.link(rec, hard)
    monkeypatch.chdir(tmp_path / "sub")
    for spelling in [str(rec), "../passage_1.csv", str(tmp_path / "sub" / ".." / "passage_1.csv"),
                     str(link), str(hard)]:
        with pytest.raises(OutputError, match="is an input of this run") as e:
            resolve_outputs([str(rec)], {"--out": spelling})
        assert str(rec) in str(e.value) and spelling in str(e.value)
    assert rec.read_text() == "time,A1\n0,1\n"


def test_the_same_output_twice_is_refused(tmp_path):
    with pytest.raises(OutputError, match="are the same file"):
        resolve_outputs([], {"--out": tmp_path / "a.json", "--json": tmp_path / "." / "a.json"})


def test_folder_for_file_and_file_for_folder(tmp_path):
    f = tmp_path / "f.txt"
    f.write_text("x")
    with pytest.raises(OutputError, match="is a folder where a file is expected"):
        resolve_outputs([], {"--out": tmp_path})
    with pytest.raises(OutputError, match="is a file where a folder is expected"):
        resolve_outputs([], folders={"--report": f})
    with pytest.raises(OutputError, match="is a file, not a folder"):
        resolve_outputs([], {"--out": f / "below.json"})


def test_unwritable_location_is_refused():
    with pytest.raises(OutputError, match="cannot write into the folder"):
        resolve_outputs([], {"--out": "/proc/oma-test/out.json"})


def test_missing_parents_are_created_after_every_check(tmp_path):
    target = tmp_path / "a" / "b" / "m.json"
    got = resolve_outputs([], {"--out": target})
    assert got["--out"] == target.resolve() and target.parent.is_dir()
    # a refused run creates nothing
    with pytest.raises(OutputError):
        resolve_outputs([], {"--out": tmp_path / "n1" / "x.json", "--json": tmp_path / "n1" / "x.json"})
    assert not (tmp_path / "n1").exists()


def test_stdout_and_none_are_not_paths(tmp_path):
    assert resolve_outputs([tmp_path / "x"], {"--json": "-", "--out": None}) == {}


# ----------------------------------------------------------------------------- atomic writes
def test_atomic_path_keeps_the_old_file_when_interrupted(tmp_path):
    p = tmp_path / "modes.json"
    p.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(p) as tmp:
            assert tmp.parent == p.parent and tmp.suffix == ".json" and tmp != p
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert p.read_text() == "old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["modes.json"]
    atomic_write_text(p, "new")
    assert p.read_text() == "new"


def test_atomic_write_keeps_the_mode_of_an_existing_file(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("a")
    os.chmod(p, 0o640)
    atomic_write_text(p, "b")
    assert (os.stat(p).st_mode & 0o777) == 0o640


# ----------------------------------------------------------------------------- strict JSON
def test_dumps_strict_nulls_non_finite_and_converts_numpy():
    obj = {"a": float("nan"), "b": [1.0, float("inf"), -float("inf")],
           "c": np.array([1.5, np.nan]), "d": np.float64(2.0), "e": np.int64(3),
           "f": {"g": (np.nan, 1)}}
    text = dumps_strict(obj)
    assert _strict_loads(text) == {"a": None, "b": [1.0, None, None], "c": [1.5, None],
                                   "d": 2.0, "e": 3, "f": {"g": [None, 1]}}
    with pytest.raises(ValueError):
        json.dumps({"a": float("nan")}, allow_nan=False)  # what dumps_strict avoids


# ----------------------------------------------------------------------------- report folders
def _names(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def test_report_folder_manifest_rerun_removes_stale_files(tmp_path):
    d = tmp_path / "report"
    with ReportFolder(d) as rf:
        rf.write_text("report.md", "first")
        rf.write_bytes("figures/old.png", b"png1")
        rf.write_bytes("figures/kept.png", b"png2")
    man = json.loads((d / MANIFEST_NAME).read_text())
    assert [f["name"] for f in man["files"]] == ["figures/kept.png", "figures/old.png", "report.md"]
    assert not (d / LOCK_NAME).exists()
    (d / "notes.txt").write_text("mine")  # the user's own file in oma's folder
    with ReportFolder(d) as rf:
        rf.write_text("report.md", "second")
        rf.write_bytes("figures/kept.png", b"png3")
    assert _names(d) == [MANIFEST_NAME, "figures/kept.png", "notes.txt", "report.md"]
    assert (d / "report.md").read_text() == "second"
    assert (d / "notes.txt").read_text() == "mine"


def test_report_folder_keeps_a_stale_file_the_user_changed(tmp_path):
    d = tmp_path / "r"
    with ReportFolder(d) as rf:
        rf.write_text("a.md", "oma")
        rf.write_text("b.md", "oma")
    (d / "b.md").write_text("edited by hand")
    with ReportFolder(d) as rf:
        rf.write_text("a.md", "oma 2")
    assert (d / "b.md").read_text() == "edited by hand"
    assert rf.stale_kept == ["b.md"]


def test_report_folder_refuses_a_foreign_non_empty_folder_unless_forced(tmp_path):
    d = tmp_path / "thesis"
    d.mkdir()
    (d / "chapter1.tex").write_text("precious")
    with pytest.raises(OutputError, match="not written by oma.*--force"):
        with ReportFolder(d):
            pass
    assert _names(d) == ["chapter1.tex"]
    with ReportFolder(d, force=True) as rf:
        rf.write_text("report.md", "x")
    with ReportFolder(d, force=True) as rf:  # a rerun never removes what oma did not write
        rf.write_text("report2.md", "y")
    assert _names(d) == [MANIFEST_NAME, "chapter1.tex", "report2.md"]


def test_report_folder_refuses_a_file(tmp_path):
    f = tmp_path / "report"
    f.write_text("x")
    with pytest.raises(OutputError, match="is a file where a report folder is expected"):
        with ReportFolder(f):
            pass


def test_report_folder_names_must_stay_inside(tmp_path):
    with ReportFolder(tmp_path / "r") as rf:
        for bad in ("../escape.md", "/etc/passwd", MANIFEST_NAME):
            with pytest.raises(OutputError):
                rf.path(bad)


def test_report_folder_error_keeps_both_runs_listed(tmp_path):
    d = tmp_path / "r"
    with ReportFolder(d) as rf:
        rf.write_text("a.md", "1")
    with pytest.raises(RuntimeError):
        with ReportFolder(d) as rf:
            rf.write_text("b.md", "2")
            raise RuntimeError("failed half way")
    man = json.loads((d / MANIFEST_NAME).read_text())
    assert [f["name"] for f in man["files"]] == ["a.md", "b.md"] and man["complete"] is False
    assert not (d / LOCK_NAME).exists()


def test_concurrent_run_into_one_folder_is_refused(tmp_path):
    d = tmp_path / "r"
    code = textwrap.dedent(f"""
        import sys, time
        from oma._output import ReportFolder
        with ReportFolder({str(d)!r}) as rf:
            rf.write_text("report.md", "other run")
            print("locked", flush=True)
            sys.stdin.readline()
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "locked"
        with pytest.raises(OutputError, match=rf"another oma run is writing into this folder "
                                              rf"\(process {proc.pid}"):
            with ReportFolder(d):
                pass
    finally:
        proc.communicate("\n", timeout=60)
    assert (d / "report.md").read_text() == "other run"
    with ReportFolder(d) as rf:  # free again
        rf.write_text("report.md", "this run")


def test_lock_of_a_dead_process_is_taken_over(tmp_path):
    import socket

    d = tmp_path / "r"
    d.mkdir()
    proc = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True)
    dead = int(proc.stdout)
    (d / LOCK_NAME).write_text(json.dumps({"pid": dead, "host": socket.gethostname()}))
    with ReportFolder(d) as rf:
        rf.write_text("a.md", "x")
    assert not (d / LOCK_NAME).exists()


def test_nested_report_folders_share_one_lock_and_manifest(tmp_path):
    d = tmp_path / "r"
    with ReportFolder(d) as outer:
        with ReportFolder(d) as inner:  # e.g. a library writer inside a command
            inner.write_text("inner.md", "1")
        (d / "fig.png").write_bytes(b"p")
        assert "fig.png" in outer.register_changed()
    man = json.loads((d / MANIFEST_NAME).read_text())
    assert [f["name"] for f in man["files"]] == ["fig.png", "inner.md"]
