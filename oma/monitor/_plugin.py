"""A Dask worker plugin that warms every worker up before it gets records."""

from __future__ import annotations

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["WarmUp"]


class WarmUp(WorkerPlugin):
    """Run :func:`oma.monitor.worker.warm_up` once on every worker (also on workers
    that join or restart later), so no record pays for imports and kernel loading.

    Parameters
    ----------
    method : str
        Identification method of the run.
    identify_options : dict, optional
        Its keyword arguments.
    """

    def __init__(self, method: str = "ssi-cov", identify_options=None):
        self.method = method
        self.identify_options = identify_options

    def setup(self, worker):
        from .worker import warm_up

        warm_up(self.method, self.identify_options)
