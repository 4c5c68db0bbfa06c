"""The command line reads nothing outside the file it was given."""

import numpy as np
import pytest

from oma.cli import main

h5py = pytest.importorskip("h5py")


def _linked(tmp_path):
    secret = tmp_path / "secret.h5"
    with h5py.File(secret, "w") as f:
        f["data"] = np.random.default_rng(0).standard_normal((3, 4096))
        f["data"].attrs["fs"] = 64.0
    outer = tmp_path / "outer.h5"
    with h5py.File(outer, "w") as f:
        f["data"] = h5py.ExternalLink(str(secret), "/data")
    return outer


def test_identify_stream_refuses_an_external_link(tmp_path, capsys):
    rc = main(["identify", str(_linked(tmp_path)), "--stream"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "external" in err.lower() and "Traceback" not in err


def test_read_options_include_time_unit_and_limits(capsys):
    with pytest.raises(SystemExit):
        main(["info", "--help"])
    out = capsys.readouterr().out
    for opt in ("--time-unit", "--max-bytes", "--allow-external", "--time-column"):
        assert opt in out
