"""Heritage Court Tower (4 ambient setups, 40 Hz): the published modes in every setup."""

import numpy as np
import pytest

from identify_data import HTC_REFERENCES as REFERENCES
from identify_data import load_htc
from oma.identify import identify
from oma.identify.multisetup import merge_setups

PUBLISHED = [1.23, 1.29, 1.45, 3.86, 4.26, 5.35]
# two peer tools agree on these to 0.05 % for setup 1
CONSENSUS_SETUP1 = [1.2262, 1.2866, 1.4479, 3.8544, 4.2446, 5.3504, 6.3966]
ORDER_RANGES = (60, 120, 200)

pytestmark = pytest.mark.realdata

_MODES = {}


def _modes(htc_dir, k, method="ssi-cov", top=None):
    if (k, method, top) not in _MODES:
        rec = load_htc(htc_dir, k)
        if top is None:
            _MODES[k, method, top] = identify(rec, method=method, freq_range=(0.5, 8.0))
        else:     # the command-line defaults: no band, only the orders change
            _MODES[k, method, top] = identify(rec, method=method, orders=range(2, top + 1, 2))
    return _MODES[k, method, top]


def _nearest(ms, f):
    j = int(np.argmin(np.abs(ms.frequency_hz - f)))
    return j, ms.frequency_hz[j]


@pytest.mark.parametrize("top", ORDER_RANGES)
def test_setup1_consensus_modes_at_every_order_range(htc_dir, top):
    """Setup 1, orders 2:60, 2:120 and 2:200 with no other setting: the seven peer-consensus
    modes within 0.5 %, each 'certain', with a frequency standard deviation (jackknife over
    record segments and spread over orders) that is positive and below 1 % of the frequency.

    Measured (this record): every mode within 0.2 % at each of the three ranges; the
    block rows come from the lowest spectral peak (40 rows at 40 Hz: lags over 2 s, two
    periods of 0.8 x 1.45 Hz) whatever the orders.
    """
    ms = _modes(htc_dir, 1, top=top)
    assert ms.meta["settings"]["n_block_rows"] == 40
    for f in CONSENSUS_SETUP1:
        j, fm = _nearest(ms, f)
        assert abs(fm / f - 1) < 0.005, (top, f, ms.frequency_hz.round(4))
        assert ms.quality[j] == "certain", (f, ms.quality[j], ms.meta["quality_reasons"][j])
        assert 0 < ms.frequency_std[j] < 0.01 * fm
        assert 0 < ms.damping_std[j] < ms.damping_ratio[j]


@pytest.mark.parametrize("setup", [2, 3, 4])
def test_other_setups_same_modes_at_every_order_range(htc_dir, setup):
    """Setups 2-4 at orders 2:60, 2:120, 2:200 with no other setting: each of the seven
    consensus modes of setup 1 within 0.5 % at every range, found at the same
    frequency (0.5 %) at every range, never 'suspect', with a positive frequency
    standard deviation (below 1 % when 'certain', 2 % when 'uncertain').

    Setup 4 at 2:60: at 40 Hz the faint 1.29 Hz mode next to 1.22 Hz has no pole
    below order 56 (two poles at 58 and 60, damping 9 % and 6 %); the half-rate pass
    (20 Hz, the same orders over 0..8 Hz) finds it as a stable cluster, and it is
    reported 'uncertain' (found at the half rate only) rather than dropped.
    Measured: every mode within 0.5 % of the consensus (largest: setup 3, 6.3655 Hz,
    -0.49 % at 2:200), the spread over the three ranges at most 0.4 %; setup 2 at
    2:60 gives 5.373 Hz 'uncertain' (frequency std 1.02 %).
    """
    sets = [_modes(htc_dir, setup, top=top) for top in ORDER_RANGES]
    for f in CONSENSUS_SETUP1:
        got = []
        for top, ms in zip(ORDER_RANGES, sets):
            j, fm = _nearest(ms, f)
            assert abs(fm / f - 1) < 0.005, (setup, top, f, ms.frequency_hz.round(4))
            assert ms.quality[j] in ("certain", "uncertain"), (setup, top, f, ms.quality[j])
            # 'certain' implies a std below 1 % (else the mode is 'uncertain')
            limit = 0.01 if ms.quality[j] == "certain" else 0.02
            assert 0 < ms.frequency_std[j] < limit * fm, (setup, top, f, ms.frequency_std[j])
            got.append(fm)
        assert max(got) / min(got) - 1 < 0.005, (setup, f, got)


def test_setup4_faint_mode_at_low_orders(htc_dir):
    """Setup 4 at 2:60: the 1.29 Hz mode, which at 40 Hz has no pole below order 56, is
    'certain' from the reference orders 2:120 (its poles there, not at the orders asked).
    Without the reference orders (``reference_orders=None``) the half-rate pass finds it,
    flagged 'uncertain' with the reason; without that pass either, the orders 2:60 at
    40 Hz miss it."""
    ms = _modes(htc_dir, 4, top=60)
    j, fm = _nearest(ms, 1.2866)
    assert abs(fm / 1.2866 - 1) < 0.005 and ms.quality[j] == "certain"
    assert ms.meta["settings"]["reference"]["orders"] == [2, 120]
    rec = load_htc(htc_dir, 4)
    own = identify(rec, orders=range(2, 61, 2), reference_orders=None)
    j, fm = _nearest(own, 1.2866)
    assert own.quality[j] == "uncertain"
    assert "decimated to 20 Hz" in own.meta["quality_reasons"][j]
    zoom = own.meta["settings"]["zoom"]
    assert zoom["fs"] == 20.0 and any(abs(v / fm - 1) < 1e-9 for v in zoom["added_hz"])
    off = identify(rec, orders=range(2, 61, 2), half_rate=False, reference_orders=None)
    assert off.meta["settings"]["zoom"] is None
    assert np.min(np.abs(off.frequency_hz / 1.2866 - 1)) > 0.02, off.frequency_hz


@pytest.mark.parametrize("setup", [1, 2, 3, 4])
def test_certain_modes_do_not_hang_on_the_orders(htc_dir, setup):
    """Each setup at orders 2:60, 2:120 and 2:200: the same 'certain' modes, to rounding
    (they come from the stable poles of the reference orders 2:120 whatever the orders
    asked), and every mode that not all three ranges report is 'uncertain' or 'suspect',
    the orders that found it named in its reason.

    Measured: setup 1 gives the seven consensus modes and 9.276 Hz 'certain' at every
    range (before, 11.69 Hz was 'certain' at 2:60 only and 9.28 Hz 'uncertain' at 2:200);
    the orders 2:60 add 11.69 Hz as 'uncertain'.
    """
    sets = [_modes(htc_dir, setup, top=top) for top in ORDER_RANGES]
    sure = [ms.frequency_hz[np.array(ms.quality) == "certain"] for ms in sets]
    for top, f in zip(ORDER_RANGES[1:], sure[1:]):
        assert f.size == sure[0].size and np.allclose(f, sure[0], rtol=1e-6), (
            setup, top, f.round(3), sure[0].round(3))
    assert sure[0].size >= 7
    for top, ms in zip(ORDER_RANGES, sets):
        for m in range(ms.n_modes):
            everywhere = all(np.any(np.abs(o.frequency_hz / ms.frequency_hz[m] - 1) < 0.005)
                             for o in sets)
            if not everywhere:
                assert ms.quality[m] in ("uncertain", "suspect"), (setup, top, m)
                assert ms.meta["quality_reasons"][m], (setup, top, m)


@pytest.mark.parametrize("method", ["ssi-cov", "ssi-data", "era"])
@pytest.mark.parametrize("setup", [1, 2, 3, 4])
def test_published_modes_in_every_setup(htc_dir, setup, method):
    """All six published modes come out of the automatic selection in every setup.

    With freq_range=(0.5, 8) the 40 Hz records are decimated to 20 Hz (Nyquist
    10 Hz) and the block rows raised to span a period of 0.5 Hz (20 rows); the
    faint 1.29 Hz mode of setup 4 then forms a cluster of 32 stable poles (at
    40 Hz with 16 block rows it had none: 18 poles stable in frequency only,
    their damping drifting from order to order; 15 are needed).

    FDD / EFDD are not asked for the 1.23 / 1.29 Hz pair: 327.7 s of 8 channels
    allow Welch segments of at most ~60 s (>= 10 averages for a full-rank CSD
    matrix), lines >= 0.017 Hz apart (0.039 Hz at EFDD's default 1024), while
    the pair is 0.06 Hz apart with half-power bandwidths of ~0.04 Hz: the Hann
    main lobe (+-2 lines) merges them.
    """
    ms = _modes(htc_dir, setup, method)
    assert ms.meta["method_options"]["decimation"] == 2
    missing = []
    for f in PUBLISHED:
        # 1.23 / 1.29 Hz are 5 % apart: search within 2 %
        if not np.any(np.abs(ms.frequency_hz / f - 1) < 0.02):
            missing.append(f)
    assert not missing, f"setup {setup}: {ms.frequency_hz.round(3)} misses {missing}"
    sure = ms.certain()
    assert np.all((sure.damping_ratio > 0.003) & (sure.damping_ratio < 0.04)), sure
    # one mode each near 1.23 and 1.29 Hz: the pair is resolved, not split further
    assert np.sum(np.abs(ms.frequency_hz - 1.26) < 0.06) == 2


def test_manual_override_setup4(htc_dir):
    rec = load_htc(htc_dir, 4)
    forced = identify(rec, method="ssi-cov", freq_range=(0.5, 8.0), frequencies=[1.29],
                      selection_options={"search_tol": 0.02})
    assert forced.n_modes == 1
    assert abs(forced.frequency_hz[0] / 1.29 - 1) < 0.02


def test_merge_four_setups(htc_dir):
    sets = [_modes(htc_dir, k) for k in (1, 2, 3, 4)]
    merged = merge_setups(sets, REFERENCES, min_mac=0.8)
    assert len(merged.channels) == 2 + 4 + 6 * 3
    for f in (1.23, 1.45, 3.86, 4.26, 5.35):
        assert np.any(np.abs(merged.frequency_hz / f - 1) < 0.02), merged
    assert np.all(merged.frequency_std < 0.01 * merged.frequency_hz)


def test_fdd_defaults_setup1(htc_dir):
    """FDD with its defaults on setup 1: the 0.14 Hz peak of half-power damping 29 % (a
    slow quasi-static drift, no lightly damped mode) is 'suspect' with the reason; the
    other peaks are consensus modes within 0.5 % (or the 9.27 / 11.75 Hz modes above
    them), mostly 'certain' in frequency, with the damping flagged 'suspect'; no numpy
    warning from the record quarters.

    Measured: 0.136 (suspect), 1.447, 3.847, 4.242, 5.354, 6.411, 9.273, 11.748 Hz (FDD
    does not split the 1.23 / 1.29 Hz pair, see test_published_modes_in_every_setup).
    """
    import warnings

    rec = load_htc(htc_dir, 1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ms = identify(rec, method="fdd")
    text = " ".join(str(w.message) for w in caught)
    assert "Degrees of freedom" not in text, text
    low = ms.frequency_hz < 1.0
    assert low.sum() == 1 and ms.quality[int(np.flatnonzero(low)[0])] == "suspect"
    assert "damping ratio of 29 %" in ms.meta["quality_reasons"][int(np.flatnonzero(low)[0])]
    for f in ms.frequency_hz[~low & (ms.frequency_hz < 7)]:
        assert np.min(np.abs(np.array(CONSENSUS_SETUP1) / f - 1)) < 0.005, f
    assert np.sum(~low & (ms.frequency_hz < 7)) >= 5
    assert set(ms.meta["damping_quality"]) == {"suspect"}
    assert np.sum(np.array(ms.quality) == "certain") >= 4


@pytest.mark.parametrize("setup", [1, 2, 3, 4])
def test_cli_same_modes_at_three_order_ranges(htc_dir, setup, tmp_path, capsys):
    """`oma identify dheritaK.asc --fs 40 --orders 2:N` for N = 60, 120, 200, as a user
    runs it: the seven consensus modes within 0.5 % in the JSON at every range, each
    mode with its std, MPC, quality, quality_reason and damping_quality, and the same
    'certain' modes at the three ranges."""
    import json

    from oma.cli import main

    sure = []
    for top in ORDER_RANGES:
        out = tmp_path / f"m{top}.json"
        rc = main(["identify", str(htc_dir / f"dherita{setup}.asc"), "--fs", "40",
                   "--orders", f"2:{top}", "-q", "-o", str(out)])
        assert rc == 0
        modes = json.loads(out.read_text())["modes"]
        f = np.array([m["frequency_hz"] for m in modes])
        for c in CONSENSUS_SETUP1:
            j = int(np.argmin(np.abs(f - c)))
            assert abs(f[j] / c - 1) < 0.005, (setup, top, c, f.round(4))
            m = modes[j]
            assert m["quality"] in ("certain", "uncertain") and m["frequency_std"] > 0
            assert {"mpc", "quality_reason", "damping_quality"} <= set(m)
        sure.append(np.array([m["frequency_hz"] for m in modes if m["quality"] == "certain"]))
    for f in sure[1:]:
        assert f.size == sure[0].size and np.allclose(f, sure[0], rtol=1e-6), (setup, sure)
    capsys.readouterr()


def test_fdd_requested_frequency_stays_near_the_request(htc_dir):
    """FDD at a requested frequency on a quarter of setup 1 (82 s, lines 0.078 Hz): the
    3.85 Hz line lies on the skirt of the stronger 4.24 Hz peak; its estimate stays
    within 2 % of the consensus 3.8544 Hz (the half-power centroid gave 4.10-4.15 Hz)."""
    from oma.identify import fdd

    rec = load_htc(htc_dir, 1)
    n = rec.n_samples
    for k in range(4):
        seg = rec.select(time=(k * n / 4 / rec.fs, (k + 1) * n / 4 / rec.fs))
        got = fdd(seg, frequencies=[3.8544])
        assert abs(got.frequency_hz[0] / 3.8544 - 1) <= 0.02, (k, got.frequency_hz)
