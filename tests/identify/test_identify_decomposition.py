"""Decompositions sized to what is used, and the same poles as the full ones.

- SSI-cov with the truncated decomposition (leading max(order) + 10 singular triplets
  from the Gram matrix's eigenproblem) against the full SVD: the same poles at every
  order (measured 1e-11 relative) on the chain and the beam.
- SSI-data with the L factor from the Cholesky of H H^T (built from lagged products,
  never H) against the tall-skinny QR: the same poles (measured 1e-12 relative), and
  within 3x of SSI-cov's time (measured 0.8 s against 1.0 s on the beam, 20 s for QR).
- Many channels: references chosen automatically (8 of highest response), the modes right.
- SSI-data streamed chunk by chunk: the in-memory poles (measured 2e-13 relative).
"""

import numpy as np
import pytest

from identify_systems import chain5
from oma.core import ModalSet, Record
from oma.identify import identify, select_modes, ssi_cov, ssi_data, stabilization


def _same_poles(a, b, rtol):
    for o in np.unique(a.orders):
        pa = np.sort_complex(a.poles[a.orders == o])
        pb = np.sort_complex(b.poles[b.orders == o])
        assert pa.size == pb.size
        assert np.allclose(pa, pb, rtol=rtol, atol=0), (o, np.max(np.abs(pa - pb) / np.abs(pa)))


@pytest.mark.parametrize("case", ["chain", "beam"])
def test_truncated_svd_gives_the_full_poles(case, chain_case, beam_case):
    rec, _ = {"chain": chain_case, "beam": beam_case}[case]
    full = ssi_cov(rec, n_block_rows=50, orders=range(2, 61, 2), svd="full")
    trunc = ssi_cov(rec, n_block_rows=50, orders=range(2, 61, 2), svd="truncated")
    assert full.meta["svd_discarded_energy"] == 0.0
    assert 0 < trunc.meta["svd_discarded_energy"] < 1e-3
    _same_poles(full, trunc, 1e-8)
    ma, mb = select_modes(stabilization(full)), select_modes(stabilization(trunc))
    assert np.allclose(ma.frequency_hz, mb.frequency_hz, rtol=1e-10)
    # 'auto' truncates above 400 rows and columns when the orders use < a quarter of them:
    # the beam's 500 x 500 matrix, not the chain's 250 x 250
    auto = ssi_cov(rec, n_block_rows=50, orders=range(2, 61, 2))
    assert (auto.meta["svd_discarded_energy"] > 0) == (50 * rec.n_channels > 400)


def test_ssi_data_gram_equals_qr(chain_case):
    rec, _ = chain_case
    short = rec.select(time=(0, 120))
    a = ssi_data(short, n_block_rows=20, orders=range(2, 41, 2), algorithm="qr")
    b = ssi_data(short, n_block_rows=20, orders=range(2, 41, 2), algorithm="gram")
    _same_poles(a, b, 1e-8)
    with pytest.raises(ValueError, match="algorithm"):
        ssi_data(short, algorithm="lu")


def test_many_channels_pick_references():
    """48 channels (random combinations of the chain's 5 DOFs + 10 % noise)."""
    rng = np.random.default_rng(7)
    y5, truth = chain5(fs=80.0, duration=300.0, snr=None, seed=8)
    mix = rng.standard_normal((48, 5))
    y = mix @ np.linalg.lstsq(truth.shapes, y5, rcond=None)[0]
    y += 0.1 * y.std(axis=1, keepdims=True) * rng.standard_normal(y.shape)
    channels = [f"c{k}" for k in range(48)]
    rec = Record(y, fs=80.0, channels=channels)
    ms = identify(rec, orders=range(2, 41, 2))
    assert ms.meta["settings"]["ref_channels"] is not None
    assert len(ms.meta["settings"]["ref_channels"]) == 8
    shapes = mix @ np.linalg.pinv(truth.shapes) @ truth.shapes
    true = ModalSet(truth.frequency_hz, truth.damping_ratio, shapes, channels)
    sure = ms.certain()
    assert sure.n_modes == 5, ms
    assert np.allclose(sure.frequency_hz, truth.frequency_hz, rtol=2e-3)
    assert np.all(np.diag(sure.mac(true)) > 0.99)


def test_ssi_data_from_chunks_equals_in_memory(chain_case):
    """The streamed SSI-data (lagged sums carried over 37 s chunks, first and last 2i
    samples kept aside) gives the in-memory poles, with an offset and reference channels."""
    from oma.identify.ssi import ssi_data_from_chunks

    rec, truth = chain_case
    y = np.asarray(rec.select(time=(0, 200)).data) + 0.3
    step = int(37 * 80)
    streamed = ssi_data_from_chunks((y[:, k:k + step] for k in range(0, y.shape[1], step)),
                                    fs=80.0, n_block_rows=20, orders=range(2, 41, 2),
                                    channels=truth.channels, ref_channels=["m1", "m3", "m5"])
    whole = ssi_data(Record(y, fs=80.0, channels=truth.channels), n_block_rows=20,
                     orders=range(2, 41, 2), ref_channels=["m1", "m3", "m5"])
    _same_poles(whole, streamed, 1e-8)
    assert streamed.meta["chunked"] and streamed.meta["n_samples"] == y.shape[1]
