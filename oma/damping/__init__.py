"""Damping from the free vibration a train leaves behind.

DampingEstimate       damped sinusoids fitted to a free decay (f, zeta, amplitude, phase)
prony                 least-squares Prony (linear prediction, SVD-truncated)
matrix_pencil         matrix-pencil method
era_decay             ERA on a free decay (oma.identify.era)
log_decrement         logarithmic decrement of a single-mode decay (peaks or Hilbert)
amplitude_dependence  sliding-window zeta and f against vibration amplitude
AmplitudeDampingLaw   zeta(a) = zeta0 + c * a**p, fitted by fit_amplitude_law
passage_damping       segment, filter per band, fit: one passage
damping_table         per passage and mode, plus the mean per mode (a failing passage: one row)
rate_fit              uncertainty and quality flag (good / uncertain / bad) with reasons
electrical_lines      16.7 / 50 / 60 Hz and harmonics, kept out of the automatic bands
"""

from ._result import DampingEstimate, DecayFit
from .amplitude import (AmplitudeDampingLaw, AmplitudeDependence, amplitude_dependence,
                        envelope_law, fit_amplitude_law)
from .decrement import hilbert_envelope, log_decrement
from .era import era_decay
from .passages import (LINE_FREQUENCIES, METHODS, PassageDamping, auto_bands,
                       band_energy_fraction, damping_table, electrical_lines, passage_damping)
from .trust import decay_checks, fit_spread, rate_fit
from .prony import estimate_order, fit_amplitudes, matrix_pencil, prony, singular_values

__all__ = ["DampingEstimate", "DecayFit", "prony", "matrix_pencil", "era_decay",
           "log_decrement", "hilbert_envelope", "singular_values", "estimate_order",
           "fit_amplitudes", "auto_bands", "band_energy_fraction", "PassageDamping",
           "passage_damping", "damping_table", "METHODS", "AmplitudeDampingLaw",
           "AmplitudeDependence", "amplitude_dependence", "fit_amplitude_law", "envelope_law",
           "LINE_FREQUENCIES", "electrical_lines", "rate_fit", "decay_checks", "fit_spread"]
