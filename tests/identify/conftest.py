import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reference"))

from identify_systems import beam, chain5  # noqa: E402

from oma.core import ModalSet, Record  # noqa: E402


def _record(gen, fs, seed):
    y, truth = gen(fs=fs, seed=seed)
    rec = Record(y, fs=fs, channels=truth.channels, positions=truth.positions)
    ms = ModalSet(truth.frequency_hz, truth.damping_ratio, truth.shapes, truth.channels,
                  truth.positions, method="analytical")
    return rec, ms


@pytest.fixture(scope="session")
def chain_case():
    """5-DOF chain, 10 min at 80 Hz, SNR 10: (record, true ModalSet)."""
    return _record(chain5, 80.0, 3)


@pytest.fixture(scope="session")
def beam_case():
    """FE beam with bending 2 / torsion 1 3 % apart, 10 min at 100 Hz, SNR 10."""
    return _record(beam, 100.0, 4)


@pytest.fixture(scope="session")
def htc_dir():
    from identify_data import HTC_DIR

    if not HTC_DIR.is_dir():
        pytest.skip("Heritage Court Tower records not present (real-data folder beside the "
                    "repository)")
    return HTC_DIR


_CACHE = {}


@pytest.fixture(scope="session")
def identified(chain_case, beam_case):
    """identified(case_name, method) -> ModalSet, computed once per session."""
    from oma.identify import identify

    cases = {"chain": chain_case, "beam": beam_case}

    def get(case, method):
        key = (case, method)
        if key not in _CACHE:
            _CACHE[key] = identify(cases[case][0], method=method)
        return _CACHE[key]

    return get
