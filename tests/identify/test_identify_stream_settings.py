"""Settings of a streamed record (correlations chunk by chunk) as identify chooses them."""

import warnings

from oma.identify import identify


def test_streamed_block_rows_match_identify(htc_dir):
    """The block rows a streamed record would get from its first chunk (the first 160 s
    of HTC setup 1) through lowest_frequency_of_interest and lags_needed are those
    identify chooses for the whole record (40 rows at 40 Hz)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reference"))
    from identify_data import load_htc

    from oma.identify._common import lags_needed
    from oma.identify.settings import lowest_frequency_of_interest

    rec = load_htc(htc_dir, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ms = identify(rec, orders=range(2, 121, 2), decimation=1)
    first = rec.select(time=(0.0, 160.0))
    f_low = lowest_frequency_of_interest(first)
    _, i = lags_needed("ssi-cov", range(2, 121, 2), rec.n_channels, rec.n_channels,
                       fs=rec.fs, f_low=f_low, n_samples=rec.n_samples)
    assert i == ms.meta["settings"]["n_block_rows"] == 40
