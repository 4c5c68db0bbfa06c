"""The UFJF laboratory frame: impact free decays, intact and two damage states, 5 repeats each.

No reference damping is published; what must hold is that the repeats agree and that
the stiffness loss of the damaged states lowers the frequencies (README of the data).
"""

from pathlib import Path

import numpy as np
import pytest

from oma.damping import matrix_pencil
from oma.signal import chebyshev, decay_after_peak

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "realdata" / "ufjf_lab_frame_impact"
BANDS = [(3.0, 6.0), (12.0, 17.0), (30.0, 46.0), (50.0, 66.0)]
STATES = ["M0", "M1", "M2"]

pytestmark = pytest.mark.realdata


@pytest.fixture(scope="module")
def fits():
    if not DATA.is_dir():
        pytest.skip(f"real data not found at {DATA.resolve()}")
    from oma.io import read

    out = {}
    for st in STATES:
        files = sorted(DATA.glob(f"{st}_*.mat"))
        if len(files) < 5:
            pytest.skip(f"expected 5 repeats of {st} in {DATA}")
        rows = []
        for f in files:
            rec = read(f, fs=500.0)          # fs from the authors' script (README)
            row = []
            for band in BANDS:
                filt = chebyshev(rec, btype="bandpass", cutoff=band, order=6, kind=2, rs=40.0)
                est = matrix_pencil(decay_after_peak(filt, delay=0.05, duration=3.0),
                                    band=band, n_modes=1)
                row.append((est.frequency_hz[0], est.damping_ratio[0]))
            rows.append(row)
        out[st] = np.array(rows)               # (repeat, mode, [f, zeta])
    return out


def test_repeats_agree(fits):
    for st, a in fits.items():
        f, z = a[:, :, 0], a[:, :, 1]
        cv_f = f.std(axis=0, ddof=1) / f.mean(axis=0)
        cv_z = z.std(axis=0, ddof=1) / z.mean(axis=0)
        print(f"{st}: f = {np.round(f.mean(0), 2)} Hz (cv {np.round(100 * cv_f, 2)} %), "
              f"zeta = {np.round(100 * z.mean(0), 2)} % (cv {np.round(100 * cv_z, 0)} %)")
        assert np.all(cv_f < 0.01), (st, cv_f)
        # modes 2 (15 Hz) and 4 (55-60 Hz) are isolated: their damping repeats within 25 %;
        # modes 1 and 3 have close neighbours and scatter more (reported above)
        assert np.all(cv_z[[1, 3]] < 0.25), (st, cv_z)
        assert np.all((z > 0) & (z < 0.05))


def test_damage_lowers_frequencies(fits):
    f = {st: a[:, :, 0] for st, a in fits.items()}
    for mode in (0, 2, 3):
        m0, m1, m2 = (f[st][:, mode] for st in STATES)
        spread = max(m0.std(ddof=1), m1.std(ddof=1), m2.std(ddof=1))
        assert m0.mean() > m1.mean() > m2.mean(), mode
        assert m0.mean() - m1.mean() > 5 * spread and m1.mean() - m2.mean() > 5 * spread
    # the third mode drops the most: about 10 % per damage state
    assert f["M1"][:, 2].mean() / f["M0"][:, 2].mean() < 0.93
    assert f["M2"][:, 2].mean() / f["M1"][:, 2].mean() < 0.93


UNIBW = DATA.parent / "unibw_munich_test_bridge"
METHODS = ["prony", "matrix_pencil", "era", "log_decrement"]


def _print_table(title, df):
    cols = ["file", "method", "frequency_hz", "damping_ratio", "damping_std", "quality",
            "residual", "error"]
    show = df[[c for c in cols if c in df.columns]].copy()
    show["file"] = [Path(str(v)).name for v in show["file"]]
    with __import__("pandas").option_context("display.width", 200, "display.max_rows", 200):
        print(f"\n{title}\n{show.to_string(index=False)}")


def _honest(df):
    """A fit with a relative residual above 0.5 is never 'good'; zeta < 0.05 % never 'good'."""
    fitted = df[df["frequency_hz"].notna()]
    assert not ((fitted["residual"] > 0.5) & (fitted["quality"] == "good")).any()
    assert not ((fitted["damping_ratio"] < 5e-4) & (fitted["quality"] == "good")).any()
    assert set(df["quality"]) <= {"good", "uncertain", "bad"}


def test_ufjf_impacts_every_method_with_defaults():
    """Pure free decays from the first sample (the impact), automatic bands, every method."""
    if not DATA.is_dir():
        pytest.skip(f"real data not found at {DATA.resolve()}")
    from oma.damping import damping_table
    from oma.io import read

    files = [DATA / f"{st}_001.mat" for st in STATES]
    recs = [read(f, fs=500.0) for f in files]
    table = damping_table(recs, names=[f.name for f in files], free_decay=True, method="all",
                          with_mean=False)
    _print_table("UFJF frame, impact free decays, every method (defaults)", table)
    _honest(table)
    assert (table["error"] == "").all()
    per = table[table["passage"] == 1]
    # the intact frame's isolated 15 Hz and 41.5 Hz modes are found by every method
    for f0 in (14.7, 41.6):
        rows = per[np.abs(per["frequency_hz"] - f0) / f0 < 0.03]
        assert set(rows["method"]) == set(METHODS), f0
        assert rows["damping_ratio"].between(0.001, 0.05).all()
    assert (table["quality"] == "good").any()
    assert (table["quality"] != "good").any()      # the side peak near 5.5 Hz is not
    assert np.isfinite(per["damping_std"]).all()


def test_unibw_ambient_record_is_no_free_decay():
    """The UniBw record holds a support-load test at ambient level: no free decay.

    With defaults the energy envelope picks a 1.6 s stretch after the last burst at
    554 s; with the exit given and a band around the 5.9 Hz peak, every method fits
    something.  None of it may be rated good: ambient vibration is no free decay.
    """
    if not UNIBW.is_dir():
        pytest.skip(f"real data not found at {UNIBW.resolve()}")
    from oma.damping import damping_table
    from oma.io import read

    path = next(UNIBW.glob("*.zip"))
    rec = read(path)
    table = damping_table([rec], names=[path.name], method="all", with_mean=False)
    _print_table("UniBw, defaults", table)
    _honest(table)
    assert not (table["quality"] == "good").any()
    acc = rec.select(channels=[rec.channels[0]], time=(540.0, 600.0))
    table = damping_table([acc], names=[path.name], method="all", t_exit=14.26,
                          band=(5.0, 7.0), with_mean=False)
    _print_table("UniBw, t_exit 554.26 s, band 5-7 Hz", table)
    _honest(table)
    fitted = table[table["frequency_hz"].notna()]
    assert len(fitted) >= 3
    assert not (fitted["quality"] == "good").any()
