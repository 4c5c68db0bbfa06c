"""Nothing is read from outside the file, and nothing larger than the read limit is loaded."""

import h5py
import numpy as np
import pytest

from oma.core import Record
from oma.io import ReadError, read, write
from oma.io.hdf5 import check_dataset, get_dataset, open_dataset_safely


@pytest.fixture
def outside(tmp_path):
    """Another local file whose bytes must never come back as a channel."""
    secret = tmp_path / "secret.h5"
    with h5py.File(secret, "w") as f:
        f["values"] = np.arange(200.0).reshape(2, 100)
    raw = tmp_path / "raw.bin"
    raw.write_bytes(np.arange(200.0).tobytes())
    return secret, raw


def _file(tmp_path, build, name="a.h5"):
    p = tmp_path / name
    with h5py.File(p, "w") as f:
        build(f)
    return p


def test_external_link_refused(tmp_path, outside):
    secret, _ = outside
    p = _file(tmp_path, lambda f: f.__setitem__("data", h5py.ExternalLink(str(secret), "/values")))
    with pytest.raises(ReadError, match=r"'/data' is an external link to '/values' in the file "
                                        r".*secret\.h5.*allow_external=True"):
        read(p, dataset="data", fs=10.0)
    rec = read(p, dataset="data", fs=10.0, allow_external=True)
    np.testing.assert_array_equal(rec.data, np.arange(200.0).reshape(2, 100))


def test_external_link_in_group_path_refused(tmp_path, outside):
    secret, _ = outside

    def build(f):
        f["grp"] = h5py.ExternalLink(str(secret), "/")
    p = _file(tmp_path, build)
    with pytest.raises(ReadError, match="'/grp' is an external link"):
        read(p, dataset="grp/values", fs=10.0)


def test_external_storage_refused(tmp_path, outside):
    _, raw = outside
    p = _file(tmp_path, lambda f: f.create_dataset("data", shape=(2, 100), dtype="f8",
                                                    external=[(str(raw), 0, 1600)]))
    with pytest.raises(ReadError, match=r"dataset '/data' stores its values in external file.*"
                                        r"raw\.bin.*allow_external=True"):
        read(p, fs=10.0)
    with pytest.raises(ReadError, match="external file"):
        read(p, dataset="data", fs=10.0)
    rec = read(p, dataset="data", fs=10.0, allow_external=True)
    assert rec.data[1, -1] == 199.0


def test_virtual_dataset_outside_refused_inside_allowed(tmp_path, outside):
    secret, _ = outside

    def build(f):
        lay = h5py.VirtualLayout(shape=(2, 100), dtype="f8")
        lay[:] = h5py.VirtualSource(str(secret), "values", shape=(2, 100))
        f.create_virtual_dataset("data", lay)
    p = _file(tmp_path, build)
    with pytest.raises(ReadError, match="virtual dataset whose sources are in other file"):
        read(p, fs=10.0)

    def build_inside(f):
        f["base"] = np.arange(200.0).reshape(2, 100)
        lay = h5py.VirtualLayout(shape=(2, 100), dtype="f8")
        lay[:] = h5py.VirtualSource(".", "base", shape=(2, 100))
        f.create_virtual_dataset("view", lay)
    q = _file(tmp_path, build_inside, "b.h5")
    assert read(q, dataset="view", fs=10.0).data[1, 99] == 199.0


def test_oma_layout_data_as_external_link_refused(tmp_path, outside, record):
    secret, _ = outside
    p = write(record, tmp_path / "r.h5")
    with h5py.File(p, "a") as f:
        attrs = dict(f["data"].attrs)
        del f["data"]
        f["data"] = h5py.ExternalLink(str(secret), "/values")
        assert attrs
    with pytest.raises(ReadError, match="external link"):
        read(p)


def test_dangling_soft_link_has_its_own_message(tmp_path):
    def build(f):
        f["real"] = np.ones((2, 50))
        f["data"] = h5py.SoftLink("/gone")
    p = _file(tmp_path, build)
    with pytest.raises(ReadError, match=r"'/data' is a soft link to '/gone', which does not exist"):
        read(p, dataset="data", fs=10.0)


def test_soft_link_inside_file_followed(tmp_path):
    def build(f):
        f["real"] = np.arange(100.0).reshape(2, 50)
        f["alias"] = h5py.SoftLink("/real")
    p = _file(tmp_path, build)
    assert read(p, dataset="alias", fs=10.0).data[1, 0] == 50.0


def test_mat73_external_link_refused(tmp_path, outside):
    secret, _ = outside

    def build(f):
        f["X"] = h5py.ExternalLink(str(secret), "/values")
    p = _file(tmp_path, build, "m.mat")
    with pytest.raises(ReadError, match="external link"):
        read(p, fs=10.0)
    with pytest.raises(ReadError, match="external link"):
        read(p, variable="X", fs=10.0)


def test_mat73_external_storage_refused(tmp_path, outside):
    _, raw = outside
    p = _file(tmp_path, lambda f: f.create_dataset("X", shape=(100, 2), dtype="f8",
                                                    external=[(str(raw), 0, 1600)]), "m.mat")
    with pytest.raises(ReadError, match="external file"):
        read(p, fs=10.0)


def test_public_helpers(tmp_path, outside):
    secret, raw = outside

    def build(f):
        f["ok"] = np.ones((2, 10))
        f["ext"] = h5py.ExternalLink(str(secret), "/values")
        f.create_dataset("store", shape=(2, 100), dtype="f8", external=[(str(raw), 0, 1600)])
    p = _file(tmp_path, build)
    with open_dataset_safely(p, "ok") as ds:
        assert ds.shape == (2, 10)
    with pytest.raises(ReadError, match="external link"):
        with open_dataset_safely(p, "ext"):
            pass
    with pytest.raises(ReadError, match="external file"):
        with open_dataset_safely(p, "store"):
            pass
    with pytest.raises(ReadError, match="no dataset 'nope'"):
        with open_dataset_safely(p, "nope"):
            pass
    with h5py.File(p, "r") as f:
        assert get_dataset(f, "nope") is None
        with pytest.raises(ReadError, match="more than the read limit"):
            check_dataset(f["ok"], max_bytes=100)


def test_declared_huge_hdf5_dataset_refused_before_reading(tmp_path):
    p = _file(tmp_path, lambda f: f.create_dataset("data", shape=(8, 10 ** 11), dtype="f8",
                                                    chunks=(1, 1024)))
    assert p.stat().st_size < 100_000
    with pytest.raises(ReadError, match=r"declared shape \(8, 100000000000\) would take 5.82 TiB.*"
                                        r"limit is 4 GiB.*max_bytes"):
        read(p, fs=10.0)


def test_max_bytes_option_and_environment(tmp_path, monkeypatch, record):
    p = write(record, tmp_path / "r.h5")  # 3 x 600 float64 = 14400 bytes
    with pytest.raises(ReadError, match=r"the limit is 9.77 KiB \(10000 bytes\)"):
        read(p, max_bytes=10_000)
    assert read(p, max_bytes="1M").n_samples == 600
    monkeypatch.setenv("OMA_MAX_READ_BYTES", "10K")
    with pytest.raises(ReadError, match="OMA_MAX_READ_BYTES"):
        read(p)
    monkeypatch.setenv("OMA_MAX_READ_BYTES", "nonsense")
    with pytest.raises(ValueError, match="OMA_MAX_READ_BYTES='nonsense' is not a size"):
        read(p)


def test_declared_huge_mat_v5_refused(tmp_path):
    import scipy.io

    p = tmp_path / "m.mat"
    scipy.io.savemat(p, {"X": np.zeros((1000, 4))})
    with pytest.raises(ReadError, match="the arrays the MATLAB file declares would take 31.2 KiB"):
        read(p, fs=10.0, max_bytes=10_000)
    assert read(p, fs=10.0).n_channels == 4
