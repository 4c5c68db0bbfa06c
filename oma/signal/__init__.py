"""Signal processing on Records: filters, segmentation, spectra, correlations.

Each module appends its public names below (edit this file with small, targeted
changes: several people add to it).

The filters (:mod:`oma.signal.filters`) need :mod:`scipy.signal`, whose import
takes most of a second; they are imported at the first use of one of their
names (``oma.signal.decimate``, ``from oma.signal import chebyshev``), so that
the identification path, which needs only the correlations, does not pay for
them.
"""

__all__: list[str] = []

#: names of :mod:`.filters`, imported at first use (see the module docstring)
_LAZY = {name: "filters" for name in (
    "bandpass_1_30hz", "bandpass_7_16hz", "chebyshev", "decimate", "design_chebyshev",
    "detrend", "filter_record", "lowpass_30hz")}

from .segment import (PassageSegments, decay_after_peak, energy_envelope,  # noqa: E402
                      segment_passage)

__all__ += ["design_chebyshev", "chebyshev", "filter_record", "bandpass_1_30hz",
            "bandpass_7_16hz", "lowpass_30hz", "detrend", "decimate",
            "PassageSegments", "segment_passage", "energy_envelope", "decay_after_peak"]

from .correlation import (Correlation, correlation, correlation_from_chunks,  # noqa: E402
                          resolve_ref_channels)
from .spectral import Spectrum, anpsd, csd_matrix  # noqa: E402
from .decimation import decimate_fft  # noqa: E402

__all__ += ["Correlation", "correlation", "correlation_from_chunks", "resolve_ref_channels",
            "Spectrum", "csd_matrix", "anpsd", "decimate_fft"]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
