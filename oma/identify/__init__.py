"""Modal identification from ambient records and free decays.

State-space methods return a :class:`~oma.core.PoleSet` over model orders:

ssi_cov        covariance-driven SSI (block Hankel of correlations, one SVD)
ssi_data       data-driven SSI (LQ projection of the data Hankel matrix)
ssi_data_from_chunks   the same for a record read chunk by chunk (24 h and more)
era            ERA on NExT correlations or a free decay (EMAC, MPC; ERA/DC option)
okid_era       OKID (observer Markov parameters from input and output) then ERA

then

stabilization  classes stable / stable in frequency / unstable over orders
select_modes   clusters of stable poles -> ModalSet (mean/std of f, zeta; n_poles)
identify       one call Record -> ModalSet for any method (the CLI and campaign use it)

Frequency-domain methods return a :class:`~oma.core.ModalSet` directly:

fdd, efdd      (enhanced) frequency domain decomposition; fdd_svd for the singular values
merge_setups   multi-setup merge on reference sensors
"""

from .auto import METHODS, identify, identify_poles
from .clustering import cluster_poles, select_modes
from .era import era
from .fdd import FDDResult, efdd, fdd, fdd_svd, pick_peaks
from .multisetup import merge_setups
from .okid import okid_era, okid_markov
from .ssi import ssi_cov, ssi_data, ssi_data_from_chunks
from .stabilization import CLASS_NAMES, STABLE, STABLE_FREQUENCY, UNSTABLE, stabilization

__all__ = ["ssi_cov", "ssi_data", "ssi_data_from_chunks", "era", "stabilization", "select_modes", "cluster_poles",
           "identify", "identify_poles", "METHODS", "fdd", "efdd", "fdd_svd", "FDDResult",
           "pick_peaks", "merge_setups", "okid_era", "okid_markov", "STABLE", "STABLE_FREQUENCY", "UNSTABLE", "CLASS_NAMES"]
