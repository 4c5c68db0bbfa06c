"""oma diagnose --report owns its folder: a manifest, reruns replace only oma's files, a
folder oma did not write is refused before any work."""

import json
from pathlib import Path

from oma.cli import main

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "sample_records" / "scenario.toml"


def test_foreign_folder_is_refused_before_work(tmp_path, capsys, monkeypatch):
    import oma.campaign

    def boom(*a, **k):
        raise AssertionError("the campaign ran although the folder was refused")

    monkeypatch.setattr(oma.campaign, "run_campaign", boom)
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("my own notes")
    rc = main(["diagnose", str(SCENARIO), "--report", str(folder), "-q"])
    assert rc == 2
    assert "--force" in capsys.readouterr().err
    assert (folder / "notes.txt").read_text() == "my own notes"


def test_rerun_replaces_only_oma_files(tmp_path, capsys):
    folder = tmp_path / "report"
    args = ["diagnose", str(SCENARIO), "--no-diagnose", "--report", str(folder),
            "--json", str(folder / "diagnosis.json"), "-q"]
    assert main(args) == 0
    manifest = json.loads((folder / ".oma-manifest.json").read_text())
    names = json.dumps(manifest)
    for f in ("report.md", "report.html", "diagnosis.json"):
        assert f in names
    # as if an earlier run had written a figure this run does not write: oma's own, stale
    import hashlib

    stale = folder / "passage9_time.png"
    stale.write_bytes(b"old figure")
    manifest["files"].append({"name": stale.name, "size": stale.stat().st_size,
                              "sha256": hashlib.sha256(b"old figure").hexdigest()})
    (folder / ".oma-manifest.json").write_text(json.dumps(manifest))
    mine = folder / "my_notes.txt"  # a file oma did not write: kept
    mine.write_text("keep me")
    import os
    import time

    for f in (stale, mine):  # written well before the rerun
        os.utime(f, (time.time() - 60, time.time() - 60))
    assert main(args) == 0
    capsys.readouterr()
    assert not stale.exists()
    assert mine.read_text() == "keep me"
    assert json.loads((folder / "diagnosis.json").read_text())["verdict"] == "not_diagnosed"
