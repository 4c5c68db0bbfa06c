"""Compare simulated and measured passages; diagnose the missing physical effect.

compare            a simulated Record against a measured one -> Comparison
Comparison         aligned signals, metrics per sensor x phase, spectra, residual map
ResidualMap        residual energy by phase x frequency band x sensor
nmae, nmae_dtw     the error measures (plain and after dynamic time warping)
rms_ratio, peak_ratio
train_distances    axle / bogie / car distances of a train (passing frequencies v/d)
diagnose           add the missing effects in turn: score, fit, validate, add, repeat
diagnose_scenario  the same on a scenario's passages (records, sensors, free-decay evidence)
Diagnosis          ranking, added steps, verdict, reason, warnings; to_json() is SCENARIO.md's
ErrorHistory       baseline, + effect A, + effect B ... error on each passage
error_history      build one by adding effects to the baseline models one after the other
"""

from .align import Alignment, LowpassSpec, align, apply_lowpass
from .comparison import METRICS, PHASES, Comparison, compare, train_distances
from .metrics import amplitude_spectrum, band_mean_square, nmae, peak_ratio, rms_ratio
from .diagnose import (CandidateResult, DiagnoseOptions, Diagnosis, Step, default_simulate,
                       diagnose, diagnose_scenario, error_history)
from .dtw import dtw, nmae_dtw
from .history import ErrorHistory
from .residuals import Band, ResidualMap, partition_bands, passing_bands, residual_map

__all__ = ["compare", "Comparison", "PHASES", "METRICS", "Alignment", "LowpassSpec", "align",
           "apply_lowpass", "nmae", "nmae_dtw", "dtw", "rms_ratio", "peak_ratio",
           "band_mean_square", "amplitude_spectrum", "ResidualMap", "Band", "partition_bands",
           "passing_bands", "residual_map", "train_distances", "diagnose", "diagnose_scenario",
           "DiagnoseOptions", "Diagnosis", "Step",
           "CandidateResult", "default_simulate", "ErrorHistory", "error_history"]
