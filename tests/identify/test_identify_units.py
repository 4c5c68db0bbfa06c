"""Records whose channels have different units: each channel is weighed alike."""

import warnings

import numpy as np
import pytest

from oma.core import Record
from oma.identify import identify
from oma.modal.criteria import mac


def _mixed(chain_case, factor=1e5):
    """The 5-DOF chain with channel m1 given in another unit (values x ``factor``)."""
    rec, truth = chain_case
    y = np.array(rec.data, dtype=float)
    y[0] *= factor
    units = ["N"] + ["m/s^2"] * (rec.n_channels - 1)
    return Record(y, fs=rec.fs, channels=rec.channels, units=units), truth


@pytest.mark.parametrize("method", ["ssi-cov", "fdd"])
def test_mixed_units_same_modes_and_shapes_in_own_units(chain_case, method):
    """Channel m1 x 1e5 in 'N': the five modes within 0.5 % as from the plain record, a
    warning says the channels were scaled, and the shapes are in the channels' own
    units (divided back by 1e5 in row m1: MAC > 0.99 with the truth)."""
    rec, truth = _mixed(chain_case)
    with pytest.warns(UserWarning, match="different units"):
        ms = identify(rec, method=method)
    assert ms.meta["settings"]["channel_scaling"]
    # in own units the m1 component is 1e5 x that of the truth: undo it and compare
    back = ms.shapes / np.array([1e5, 1, 1, 1, 1])[:, None]
    for k, f in enumerate(truth.frequency_hz):
        j = int(np.argmin(np.abs(ms.frequency_hz - f)))
        assert abs(ms.frequency_hz[j] / f - 1) < 0.005, (f, ms.frequency_hz)
        m = float(np.ravel(mac(back[:, j], truth.shapes[:, k]))[0])
        assert m > 0.99, (f, m)


def test_same_units_not_scaled(chain_case):
    rec, _ = chain_case
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        ms = identify(rec, orders=range(2, 41, 2))
    assert "channel_scaling" not in ms.meta["settings"]

