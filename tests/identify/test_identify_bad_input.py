import numpy as np
import pytest

from oma.core import Record
from oma.identify import efdd, era, fdd, identify, select_modes, ssi_cov, ssi_data, stabilization


@pytest.fixture(scope="module")
def small():
    rng = np.random.default_rng(2)
    return Record(rng.standard_normal((3, 4000)), fs=50.0, channels=["a", "b", "c"])


def test_too_few_samples_for_orders():
    rec = Record(np.random.default_rng(0).standard_normal((3, 300)), fs=50.0)
    with pytest.raises(ValueError, match="needs at least .* samples|samples; SSI-cov"):
        ssi_cov(rec, orders=range(2, 121, 2))


def test_too_few_samples_ssi_data_and_era():
    rec = Record(np.random.default_rng(0).standard_normal((3, 300)), fs=50.0)
    with pytest.raises(ValueError, match="needs at least"):
        ssi_data(rec)
    with pytest.raises(ValueError, match="at least"):
        era(rec)


def test_orders_beyond_hankel_rank(small):
    """Infeasible orders: the feasible ones are used, with a warning and meta['orders_used']."""
    with pytest.warns(UserWarning, match=r"orders up to 60 exceed \(n_block_rows - 1\) \* "
                      r"n_channels = 27 .* used orders 2..26"):
        poles = ssi_cov(small, n_block_rows=10, orders=range(2, 61, 2))
    assert poles.meta["orders_used"] == list(range(2, 27, 2))
    assert poles.orders.max() == 26
    assert "27" in poles.meta["orders_note"]


def test_orders_beyond_numerical_rank():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(20000)
    rec = Record(np.vstack([x, 2 * x, -x]), fs=50.0)   # three copies of one signal
    with pytest.warns(UserWarning, match="numerical rank 20 of the block Hankel"):
        poles = ssi_cov(rec, n_block_rows=20, orders=range(2, 41, 2))
    assert poles.meta["orders_used"][-1] <= 20


def test_nan_samples_named(small):
    data = small.data.copy()
    data[1, 123] = np.nan
    rec = small.with_data(data)
    with pytest.raises(ValueError, match="NaN.*channel 'b' at sample 123"):
        identify(rec)


def test_one_channel_for_fdd():
    rec = Record(np.random.default_rng(0).standard_normal((1, 4000)), fs=50.0)
    with pytest.raises(ValueError, match="at least 2"):
        fdd(rec)
    with pytest.raises(ValueError, match="at least 2"):
        efdd(rec)
    with pytest.raises(ValueError, match="at least 2"):
        identify(rec, method="efdd")


def test_band_without_energy():
    rng = np.random.default_rng(4)
    from scipy.signal import butter, sosfiltfilt

    sos = butter(8, 5.0, fs=100.0, output="sos")
    rec = Record(sosfiltfilt(sos, rng.standard_normal((3, 20000)), axis=1) * 1e3, fs=100.0)
    with pytest.raises(ValueError, match="holds no energy"):
        identify(rec, freq_range=(30.0, 45.0))


def test_unknown_method(small):
    with pytest.raises(ValueError, match="method='foo' is not a valid option"):
        identify(small, method="foo")


def test_bad_orders(small):
    with pytest.raises(ValueError, match="orders is empty"):
        ssi_cov(small, orders=[])


def test_select_needs_poleset():
    with pytest.raises(TypeError, match="PoleSet"):
        select_modes(np.zeros(3))
    with pytest.raises(TypeError, match="PoleSet"):
        stabilization([1, 2])


def test_white_noise_gives_no_mode():
    """Pure white noise has no physical mode: a ValueError, not a made-up mode."""
    rec = Record(np.random.default_rng(5).standard_normal((4, 30000)), fs=100.0)
    with pytest.raises(ValueError, match="no stable physical mode"):
        identify(rec, orders=range(2, 41, 2))


@pytest.mark.parametrize("n_ch, max_order", [(6, 80), (6, 120), (5, 60), (8, 100), (3, 40)])
def test_default_block_rows_fit_every_order(n_ch, max_order):
    rng = np.random.default_rng(6)
    rec = Record(rng.standard_normal((n_ch, 6000)), fs=50.0)
    poles = ssi_cov(rec, orders=range(2, max_order + 1, 2))
    assert poles.orders.max() == max_order


def test_few_channels_warn_about_spurious_modes(chain_case):
    rec, _ = chain_case
    one = rec.select(["m1"])
    with pytest.warns(UserWarning, match="spurious"):
        identify(one, orders=range(2, 41, 2))


def test_too_few_welch_segments_for_channels(chain_case):
    rec, _ = chain_case
    with pytest.raises(ValueError, match="averages only 1 Welch segments for 5 channels.* use nperseg <= 8192"):
        fdd(rec, nperseg=32768)


def test_decimation_factor_for_a_band():
    from oma.identify.auto import decimation_factor

    assert decimation_factor(40.0, (0.5, 8.0)) == 2        # Nyquist 10 Hz >= 1.25 x 8 Hz
    assert decimation_factor(256.0, (1.0, 20.0)) == 5
    assert decimation_factor(40.0, (0.5, 16.0)) == 1
    assert decimation_factor(40.0, None) == 1
    assert decimation_factor(40.0, (0.5, 8.0), 1) == 1


def test_decimation_too_strong_for_the_band(small):
    with pytest.raises(ValueError, match="decimation=4 puts the Nyquist frequency at 6.25 Hz"):
        identify(small, freq_range=(1.0, 10.0), decimation=4)
    with pytest.raises(ValueError, match="decimation"):
        identify(small, freq_range=(1.0, 10.0), decimation="sometimes")
