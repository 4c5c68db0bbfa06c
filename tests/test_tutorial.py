"""The tutorial as a newcomer runs it: the wheel installed into a fresh virtual environment,
an empty folder, CSV files written here, every command of docs/tutorial.md verbatim, and the
HTML report it ends with opened in a real browser."""

import re
import subprocess
import sys
import venv
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = ROOT / "docs" / "tutorial.md"


def _blocks(kind: str) -> list[str]:
    text = TUTORIAL.read_text(encoding="utf-8")
    return re.findall(rf"```{kind}\n(.*?)```", text, flags=re.S)


def _write_csv(record, path: Path) -> None:
    """A plain CSV as a logger would write it: a time column, one column per sensor."""
    t = np.arange(record.n_samples) / record.fs
    table = np.column_stack([t, record.data.T])
    header = ",".join(["time", *record.channels])
    np.savetxt(path, table, delimiter=",", header=header, comments="",
               fmt=["%.6f"] + ["%.6g"] * record.n_channels)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh venv (system site-packages for the dependencies, no network) with the wheel."""
    base = tmp_path_factory.mktemp("venv")
    dist = base / "dist"
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                          "--no-build-isolation", "-q", "-w", str(dist), str(ROOT)],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    wheel = next(dist.glob("bridge_oma-*.whl"))
    env_dir = base / "env"
    venv.EnvBuilder(system_site_packages=True, with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    out = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index",
                          str(wheel)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return env_dir


def test_tutorial_end_to_end(installed, tmp_path):
    import oma.io

    work = tmp_path / "my_bridge"
    work.mkdir()
    src = ROOT / "sample_records"
    for name, f in (("ambient.csv", "ambient.csv.gz"), ("passage_1.csv", "passage_1.csv"),
                    ("passage_2.csv", "passage_2.csv")):
        _write_csv(oma.io.read(src / f), work / name)
    (toml,) = _blocks("toml")
    (work / "campaign.toml").write_text(toml, encoding="utf-8")

    bindir = installed / "bin"
    env = {"PATH": f"{bindir}:/usr/bin:/bin", "HOME": str(tmp_path), "MPLBACKEND": "Agg"}
    where = subprocess.run([str(bindir / "python"), "-c", "import oma; print(oma.__file__)"],
                           cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert str(installed) in where.stdout, where.stdout + where.stderr
    for block in _blocks("bash"):
        for line in block.strip().splitlines():
            out = subprocess.run(line, shell=True, cwd=work, env=env, capture_output=True,
                                 text=True, timeout=900)
            assert out.returncode == 0, f"{line}\n{out.stdout[-2000:]}\n{out.stderr[-3000:]}"
    for produced in ("modes.json", "stabilisation.png", "damping.csv", "sim_1.csv",
                     "report/report.html", "report/report.md", "report/diagnosis.json"):
        assert (work / produced).is_file(), produced
    # nothing oma installed was written into (no numba cache in site-packages)
    site = next((installed / "lib").glob("python3*/site-packages"))
    assert not list((site / "oma").rglob("*.nbi"))

    from browser.chromium import inspect_report

    seen = inspect_report(work / "report" / "report.html", "tutorial_report.png",
                          zoom_figure="fig1")
    assert seen["errors"] == []
    assert seen["figures"] and all(w > 300 and h > 200 for _, w, h in seen["figures"])
    before, after = seen["zoom"]
    assert after[1] - after[0] < 0.6 * (before[1] - before[0])
