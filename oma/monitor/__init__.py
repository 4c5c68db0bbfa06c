"""Continuous monitoring of one bridge over many records (``oma monitor``).

Each record is read and identified in a Dask worker; the modes of the training
records define the mode tracks; an environmental model (frequency on
temperature with a freezing kink, or principal components without a
temperature) explains the normal variation; a Hotelling T^2 over the residuals
of all tracks, with a threshold from the training records and a persistence
rule, raises the alarms.  Results stream to Parquet.

>>> from oma.monitor import run                                   # doctest: +SKIP
>>> res = run("records/*.csv.gz", out="monitoring", temperature="temperature.csv")  # doctest: +SKIP
>>> res.records[res.records.alarm].head()                          # doctest: +SKIP
"""

from .execute import SchedulerUnreachable, dask_client
from .pipeline import MonitorResult, analyse, resolve_records, run
from .timebase import match_temperature, read_temperature, record_start, start_from_name
from .worker import identify_record

__all__ = ["run", "MonitorResult", "analyse", "identify_record", "resolve_records",
           "SchedulerUnreachable", "dask_client", "read_temperature", "match_temperature",
           "record_start", "start_from_name"]
