"""Readers of field records into :class:`oma.Record`, and writers.

read          any supported file -> Record (suffix dispatch, common options)
write         Record -> csv / hdf5 / tdms / mat / uff, read back equal
read_layout   sensor layout file (CSV or TOML) -> SensorLayout
ReadError     bad input (a ValueError naming file, channel/line, problem, fix)
QualityWarning  dead / clipped / NaN channels found while reading

open_dataset_safely  an HDF5 dataset for chunked reading, nothing from outside the file

Formats: ``.csv .txt .tsv`` delimited text (:mod:`oma.io.text`), ``.asc .dat``
plain ASCII matrices, ``.mat`` MATLAB v5/v7.3 (:mod:`oma.io.matlab`), ``.h5
.hdf5`` HDF5 (:mod:`oma.io.hdf5`, layout documented there), ``.tdms`` NI TDMS
(:mod:`oma.io.tdms`), ``.uff .unv`` UFF 58 (:mod:`oma.io.uff`), ``.v2`` COSMOS /
CSMIP Volume 2 (:mod:`oma.io.cosmos`), ``.zip`` (one text record, or the
``.v2`` files of an event) and ``.gz`` holding one text record.

Nothing is read from outside the file (HDF5 external links and storage are
refused unless ``allow_external=True``), and nothing larger than the read limit
is inflated or loaded (``max_bytes=``, ``OMA_MAX_READ_BYTES``, default 4 GiB; see
:mod:`oma.io._limits`).
"""

from ._dispatch import FORMATS, WRITABLE, read, write
from ._errors import QualityWarning, ReadError
from ._limits import DEFAULT_MAX_BYTES, ENV_MAX_BYTES
from .hdf5 import check_dataset, open_dataset_safely
from .layout import read_layout

__all__ = ["read", "write", "read_layout", "ReadError", "QualityWarning", "FORMATS", "WRITABLE",
           "open_dataset_safely", "check_dataset", "DEFAULT_MAX_BYTES", "ENV_MAX_BYTES"]
