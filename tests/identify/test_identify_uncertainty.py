"""Uncertainty, quality classes and results that do not hang on the model orders.

- Coverage: 20 seeded 5-min records of the 5-DOF chain; the intervals f +- 2 std and
  zeta +- 2 std (jackknife over 8 segments and the spread over orders) hold the true
  value in at least 90 % of the 100 (mode, record) pairs, each for frequency and damping.
  Measured: 100 % (frequency) and 99 % (damping), every mode found (the modes come from
  the reference orders 2:120; deciding on the orders 2:40 asked, ``reference_orders=None``,
  gives 98 % / 98 %).
- Order ranges: the same modes (0.2 %) at orders 2:20 (the smallest range that holds the
  five modes with the noise poles) up to 2:80, on the chain and the beam with two close modes.
- ModalSet: the new per-mode fields survive JSON and HDF5 and old files without them load.
"""

import json
import warnings

import numpy as np
import pytest

from identify_systems import chain5
from oma.core import ModalSet, Record
from oma.identify import fdd, identify


def _truth_set(truth):
    return ModalSet(truth.frequency_hz, truth.damping_ratio, truth.shapes, truth.channels)


def test_uncertainty_intervals_cover_the_truth():
    hits_f, hits_z, missed = [], [], 0
    for seed in range(20):
        y, truth = chain5(fs=80.0, duration=300.0, seed=100 + seed)
        ms = identify(Record(y, fs=80.0, channels=truth.channels), orders=range(2, 41, 2))
        assert "jackknife over 8 segments" in ms.meta["uncertainty"]
        mac = ms.mac(_truth_set(truth))
        for j in range(5):
            i = int(np.argmax(mac[:, j]))
            if abs(ms.frequency_hz[i] / truth.frequency_hz[j] - 1) > 0.01 or mac[i, j] < 0.9:
                missed += 1
                continue
            assert np.isfinite(ms.frequency_std[i]) and ms.frequency_std[i] > 0
            assert np.isfinite(ms.damping_std[i]) and ms.damping_std[i] > 0
            hits_f.append(abs(ms.frequency_hz[i] - truth.frequency_hz[j])
                          <= 2 * ms.frequency_std[i])
            hits_z.append(abs(ms.damping_ratio[i] - truth.damping_ratio[j])
                          <= 2 * ms.damping_std[i])
    assert missed <= 2
    assert np.mean(hits_f) >= 0.9, np.mean(hits_f)
    assert np.mean(hits_z) >= 0.9, np.mean(hits_z)


@pytest.mark.parametrize("reference", ["default", None])
@pytest.mark.parametrize("case", ["chain", "beam"])
def test_same_modes_at_every_order_range(case, reference, chain_case, beam_case):
    """Also when the modes are decided on the orders asked (``reference_orders=None``)."""
    rec, truth = {"chain": chain_case, "beam": beam_case}[case]
    sets = {}
    for top in (20, 40, 80):
        sets[top] = identify(rec, orders=range(2, top + 1, 2), reference_orders=reference)
        assert sets[top].n_modes == truth.n_modes, (top, sets[top])
        assert all(q == "certain" for q in sets[top].quality), (
            top, sets[top].quality, sets[top].meta["quality_reasons"])
    # the block rows come from the record (lowest peak and fs), not from the orders
    assert len({ms.meta["settings"]["n_block_rows"] for ms in sets.values()}) == 1
    ref = sets[80].frequency_hz
    for top, ms in sets.items():
        assert np.allclose(ms.frequency_hz, ref, rtol=2e-3), (top, ms.frequency_hz, ref)
        assert np.allclose(ms.frequency_hz, truth.frequency_hz, rtol=2e-3)


def test_infeasible_orders_are_cut_with_a_warning(chain_case):
    """Orders beyond what the record allows: the feasible range is used and said, no error."""
    rec, truth = chain_case
    short = rec.select(time=(0, 60))
    with pytest.warns(UserWarning, match="used orders 2"):
        ms = identify(short, orders=range(2, 401, 2), n_block_rows=30)
    assert ms.meta["orders_used"][-1] < 400
    assert ms.meta["orders_note"]
    assert np.any(np.abs(ms.frequency_hz / truth.frequency_hz[0] - 1) < 0.01)


def test_quality_fields_round_trip(tmp_path, chain_case):
    rec, _ = chain_case
    ms = identify(rec, orders=range(2, 41, 2))
    assert ms.mpc.shape == (ms.n_modes,) and np.all((ms.mpc > 0.9) & (ms.mpc <= 1))
    assert np.all((ms.mpd >= 0) & (ms.mpd < 10))
    assert set(ms.quality) <= {"certain", "uncertain", "suspect"}
    for path in (tmp_path / "m.json", tmp_path / "m.h5"):
        back = ModalSet.load(ms.save(path))
        assert back.quality == ms.quality
        assert np.allclose(back.mpc, ms.mpc) and np.allclose(back.mpd, ms.mpd)
        assert np.allclose(back.frequency_std, ms.frequency_std)
        assert np.array_equal(back.n_poles, ms.n_poles)
    # a file written before these fields existed still loads (defaults: NaN, '')
    d = ms.to_dict()
    for m in d["modes"]:
        for k in ("mpc", "mpd", "quality"):
            m.pop(k)
    old = tmp_path / "old.json"
    old.write_text(json.dumps(d))
    back = ModalSet.load(old)
    assert back.quality == ("",) * ms.n_modes and np.all(np.isnan(back.mpc))
    assert back.certain().n_modes == ms.n_modes
    with pytest.raises(ValueError, match="quality 'great' is not one of"):
        ms.with_(quality=("great",) * ms.n_modes)


def test_select_keeps_per_mode_fields(chain_case):
    rec, _ = chain_case
    ms = identify(rec, orders=range(2, 41, 2))
    sub = ms.select([0, 2])
    assert sub.quality == (ms.quality[0], ms.quality[2])
    assert np.allclose(sub.mpc, ms.mpc[[0, 2]])
    assert sub.meta["order_range"] == [ms.meta["order_range"][0], ms.meta["order_range"][2]]


def test_fdd_damping_is_flagged(chain_case):
    rec, _ = chain_case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ms = identify(rec, method="fdd")
    # the frequencies and shapes are sound (every quarter finds them, std < 1 %): the
    # mode is 'certain'; its half-power damping is flagged on its own
    assert ms.quality == ("certain",) * ms.n_modes
    assert ms.meta["damping_quality"] == ["suspect"] * ms.n_modes
    assert "half-power" in ms.meta["damping_note"]
    d = ms.to_dict()["modes"]
    assert [m["damping_quality"] for m in d] == ["suspect"] * ms.n_modes
    assert np.all(ms.frequency_std > 0) and np.all(ms.frequency_std < 0.01 * ms.frequency_hz)
    assert fdd(rec).n_modes == ms.n_modes


def test_state_space_damping_quality(chain_case):
    """SSI-cov: the damping's class is the mode's unless its std reaches half of it."""
    rec, _ = chain_case
    ms = identify(rec, orders=range(2, 41, 2))
    dq = ms.meta["damping_quality"]
    for q, d, z, zs in zip(ms.quality, dq, ms.damping_ratio, ms.damping_std):
        assert d == (q if zs < 0.5 * z else "uncertain")
    assert ms.select([0]).meta["damping_quality"] == dq[:1]
