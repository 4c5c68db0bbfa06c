"""``oma monitor`` on a generated campaign with known truth, on Dask clusters.

Six days of hourly 2-minute records (150, 6 channels, 50 Hz) with a freezing
kink, bad records and a stiffness loss from record 115 on; identified once on
a LocalCluster of 2 workers (the module fixture), then re-analysed cheaply by
``--resume`` where a test needs another temperature file or another model.
"""

import importlib.util
import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from oma.cli import main
from oma.monitor.store import PARTS, read_parts

ROOT = Path(__file__).resolve().parents[2]
N_RECORDS, DAMAGE_AT, N_TRAIN = 150, 115, 38
ORDERS = "2:40"  # 4 modes: modest orders keep each identification well under a second


def _generator():
    spec = importlib.util.spec_from_file_location(
        "make_monitoring", ROOT / "sample_records" / "monitoring" / "make_monitoring.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign")
    info = _generator().make_campaign(folder, n_records=N_RECORDS, duration=120.0, fs=50.0,
                                      damage_at=DAMAGE_AT, seed=12)
    return info


@pytest.fixture(scope="module")
def monitored(campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "monitoring"
    js = out.parent / "summary.json"
    argv = ["monitor", *map(str, campaign["records"]), "--out", str(out), "--temperature",
            str(campaign["temperature"]), "--workers", "2", "--orders", ORDERS,
            "--json", str(js), "-q"]
    assert main(argv) == 0
    return {"out": out, "summary": json.loads(js.read_text()),
            "records": pd.read_parquet(out / "records.parquet"),
            "modes": pd.read_parquet(out / "modes.parquet"), "truth": campaign["truth"]}


def test_tables_have_the_contract_columns(monitored):
    assert {"record", "start", "track", "frequency_hz", "damping_ratio", "frequency_std", "mac",
            "temperature_degC"} <= set(monitored["modes"].columns)
    assert {"record", "start", "n_modes", "novelty", "threshold", "alarm",
            "error"} <= set(monitored["records"].columns)
    assert len(monitored["records"]) == N_RECORDS
    assert monitored["records"]["start"].is_monotonic_increasing
    assert monitored["records"]["training"].sum() == N_TRAIN  # the first quarter by default


def test_tracked_frequencies_within_half_a_percent(monitored):
    tracks = monitored["summary"]["tracks"]
    assert len(tracks) == 4
    assert np.allclose([t["frequency_hz"] for t in tracks], [2.2, 3.1, 5.9, 8.3], rtol=0.05)
    truth = monitored["truth"]
    good = truth[~truth["anomaly"].isin(["truncated", "missing_channel"])]
    modes = monitored["modes"]
    for k in (1, 2, 3):
        m = good[["record", f"f{k}_hz"]].merge(modes[modes["track"] == k], on="record",
                                               how="left")
        err = np.abs(m["frequency_hz"] / m[f"f{k}_hz"] - 1)
        frac = float(np.mean(err < 0.005))  # a missed mode (NaN) counts as a miss
        assert frac >= 0.95, (k, frac)


def test_no_alarm_while_healthy_and_alarm_soon_after_the_damage(monitored):
    r = monitored["records"].merge(monitored["truth"][["record", "damaged"]], on="record")
    healthy_after = r[~r["training"] & ~r["damaged"]]
    assert len(healthy_after) > 70
    assert not healthy_after["alarm"].any(), healthy_after[healthy_after["alarm"]]
    damaged = r[r["damaged"]].reset_index(drop=True)
    first = np.flatnonzero(damaged["alarm"].to_numpy())
    assert first.size and first[0] < 24
    # the statistic itself: the damaged records stand far above the threshold
    assert np.nanmedian(damaged["novelty"]) > 3 * r["threshold"].iloc[0]


def test_failed_records_keep_their_row_and_reason(monitored):
    r = monitored["records"].merge(monitored["truth"][["record", "anomaly"]], on="record")
    trunc = r[r["anomaly"] == "truncated"]
    assert len(trunc) == 1 and "cannot be read" in trunc["error"].iloc[0]
    assert trunc["start"].notna().all()  # from the file name
    miss = r[r["anomaly"] == "missing_channel"]
    assert len(miss) == 1 and "different channel set" in miss["error"].iloc[0]
    assert "missing B3" in miss["error"].iloc[0]
    assert not r.loc[r["error"] != "", "alarm"].any()
    # a dead channel is left out, the record is still identified and tracked
    dead = r[r["anomaly"] == "dead"]
    assert len(dead) and (dead["error"] == "").all() and (dead["n_tracked"] >= 3).all()
    assert dead["notes"].str.contains("left out").all()
    spikes = r[r["anomaly"] == "spike"]
    assert (spikes["error"] == "").all() and spikes["notes"].str.contains("spikes replaced").all()
    failures = {f["record"]: f["error"] for f in monitored["summary"]["failures"]}
    assert set(failures) == set(r.loc[r["error"] != "", "record"])


def test_report_is_self_contained_with_the_figures(monitored):
    out = monitored["out"]
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 3
    assert "Failed records" in html and "different channel set" in html
    for name in ("frequency_time.png", "frequency_temperature.png", "novelty.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _cli_summary(argv, tmp):
    js = tmp / "s.json"
    assert main([*argv, "--json", str(js), "-q"]) == 0
    return json.loads(js.read_text())


def test_resume_identifies_no_record_twice(monitored, campaign, tmp_path):
    out = tmp_path / "again"
    shutil.copytree(monitored["out"], out)
    parts = sorted((out / PARTS).glob("*.parquet"))
    lost = pd.read_parquet(parts[-1])  # a crash lost the last part
    parts[-1].unlink()
    # other identification settings than the stored ones: refused before any work
    assert main(["monitor", *map(str, campaign["records"]), "--out", str(out), "--orders",
                 "2:30", "--resume", "-q"]) == 2
    s = _cli_summary(["monitor", *map(str, campaign["records"]), "--out", str(out),
                      "--temperature", str(campaign["temperature"]), "--workers", "2",
                      "--orders", ORDERS, "--resume", "--no-report"], tmp_path)
    assert s["identified_now"] == len(lost) and s["resumed"] == N_RECORDS - len(lost)
    every = read_parts(out)["path"]
    assert len(every) == N_RECORDS and every.is_unique  # one identification per record
    # a second resume has nothing left to identify and gives the same tables
    s2 = _cli_summary(["monitor", *map(str, campaign["records"]), "--out", str(out),
                       "--temperature", str(campaign["temperature"]), "--resume",
                       "--no-report"], tmp_path)
    assert s2["identified_now"] == 0 and len(read_parts(out)) == N_RECORDS
    a = pd.read_parquet(out / "records.parquet")
    b = monitored["records"]
    assert (a["alarm"].to_numpy() == b["alarm"].to_numpy()).all()


def test_temperature_gap_flags_no_temperature_never_a_far_reading(monitored, campaign, tmp_path):
    out = tmp_path / "gap"
    shutil.copytree(monitored["out"], out)
    t = pd.read_csv(campaign["temperature"])
    cut = pd.Timestamp(campaign["truth"]["start"].iloc[130])
    t[pd.to_datetime(t["time"]) < cut - pd.Timedelta(hours=3)].to_csv(tmp_path / "t.csv",
                                                                      index=False)
    main(["monitor", *map(str, campaign["records"]), "--out", str(out), "--temperature",
          str(tmp_path / "t.csv"), "--resume", "--no-report", "-q"])
    r = pd.read_parquet(out / "records.parquet")
    late = r[pd.to_datetime(r["start"]) >= cut - pd.Timedelta(hours=1)]
    assert len(late) >= 18
    assert late["temperature_degC"].isna().all()
    ok = late[late["error"] == ""]
    assert ok["notes"].str.contains("no temperature").all()
    assert (ok["n_tracked"] >= 3).all()  # identified and tracked all the same
    assert ok["novelty"].isna().all() and not ok["alarm"].any()
    early = r[pd.to_datetime(r["start"]) < cut - pd.Timedelta(hours=4)]
    assert early["temperature_degC"].notna().all()


def test_output_only_model_without_temperature(monitored, campaign, tmp_path):
    out = tmp_path / "pca"
    shutil.copytree(monitored["out"], out)
    s = _cli_summary(["monitor", *map(str, campaign["records"]), "--out", str(out), "--resume"],
                     tmp_path)
    assert s["model"]["kind"] == "pca" and s["identified_now"] == 0
    r = pd.read_parquet(out / "records.parquet").merge(
        campaign["truth"][["record", "damaged"]], on="record")
    assert not r.loc[~r["damaged"] & ~r["training"], "alarm"].any()
    assert r.loc[r["damaged"], "alarm"].any()
    assert not (out / "frequency_temperature.png").exists()


def test_an_output_folder_that_is_an_input_is_refused(campaign, capsys):
    rec = str(campaign["records"][0])
    assert main(["monitor", rec, "--out", rec]) == 2
    err = capsys.readouterr().err
    assert err.startswith("oma monitor: error:") and "one of the inputs" in err


def test_unreachable_scheduler_is_one_line_at_once(campaign, capsys, tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again: nothing listens there
    t = time.perf_counter()
    assert main(["monitor", str(campaign["records"][0]), "--out", str(tmp_path / "unused"),
                 "--scheduler", f"tcp://127.0.0.1:{port}"]) == 2
    assert time.perf_counter() - t < 10
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"tcp://127.0.0.1:{port}" in err[0]
    assert err[0].startswith("oma monitor: error:")


def _dask_cli():
    exe = shutil.which("dask", path=os.path.dirname(sys.executable)) or shutil.which("dask")
    if exe is None:
        pytest.skip("the dask command line (distributed) is not installed")
    return exe


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_existing_cluster_from_dask_scheduler_and_two_workers(campaign, tmp_path):
    from distributed import Client

    exe = _dask_cli()
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    procs = []
    try:
        procs.append(subprocess.Popen([exe, "scheduler", "--host", "127.0.0.1", "--port",
                                       str(port), "--no-dashboard"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.time() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.time() > deadline or procs[0].poll() is not None:
                    pytest.fail("dask scheduler did not start")
                time.sleep(0.3)
        for _ in range(2):
            procs.append(subprocess.Popen([exe, "worker", addr, "--nthreads", "1",
                                           "--no-nanny", "--no-dashboard"], env=env,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(addr, timeout="30s") as c:
            c.wait_for_workers(2, timeout=90)
        records = [str(p) for p in campaign["records"][:20]]
        out = tmp_path / "remote"
        s = _cli_summary(["monitor", *records, "--out", str(out), "--temperature",
                          str(campaign["temperature"]), "--scheduler", addr, "--orders", ORDERS,
                          "--train-records", "10", "--no-report"], tmp_path)
        assert s["records"] == 20 and s["identified_now"] == 20 and len(s["tracks"]) == 4
        pids = set(read_parts(out)["worker"])
        assert pids <= {p.pid for p in procs[1:]}  # identified in the two worker processes
        assert len(pids) == 2
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_train_until_sets_the_training_records(monitored, campaign):
    from oma.monitor import analyse
    from oma.monitor.timebase import read_temperature

    until = pd.Timestamp(campaign["truth"]["start"].iloc[59])
    _, recs, _, model = analyse(read_parts(monitored["out"]), read_temperature(
        campaign["temperature"]), train_until=until.isoformat())
    assert recs["training"].sum() == 60
    assert (pd.to_datetime(recs.loc[recs["training"], "start"]) <= until).all()
    assert model["n_training"] == 60 - int((recs["training"] & (recs["error"] != "")).sum())


def test_help_shows_every_option_with_its_default(capsys):
    with pytest.raises(SystemExit):
        main(["monitor", "--help"])
    text = capsys.readouterr().out
    for opt in ("--out", "--temperature", "--train-records", "--train-until", "--scheduler",
                "--workers", "--method", "--resume", "--quiet", "--verbose"):
        assert opt in text
    assert "(default: ssi-cov)" in text and "--workers N" in text


def test_monitoring_report_opens_in_chromium(monitored):
    """report.html in a real browser: no console error, every figure drawn with a size."""
    sys.path.insert(0, str(ROOT / "tests"))
    from browser.chromium import inspect_report

    seen = inspect_report(monitored["out"] / "report.html", "monitoring_report.png")
    assert seen["errors"] == []
    assert len(seen["images"]) >= 3
    for alt, w, h in seen["images"]:
        assert w > 300 and h > 150, (alt, w, h)
    assert seen["screenshot"].stat().st_size > 20_000
