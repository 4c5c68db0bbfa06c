"""``run``: records -> per-record modes on Dask -> tracks -> environmental model -> novelty."""

from __future__ import annotations

import datetime as _dt
import glob
import math
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._validation import check_positive_int
from .environment import fit_pca_model, fit_temperature_model
from .novelty import f_limit, fit_covariance, hotelling_t2, persistent_alarms
from .store import PARTS, PartWriter, clear_parts, done_paths, read_parts
from .timebase import match_temperature, read_temperature
from .tracking import assign_modes, define_tracks

__all__ = ["run", "analyse", "MonitorResult", "resolve_records", "OUTPUT_FILES"]

#: files ``run`` writes into ``out`` (besides the parts folder)
OUTPUT_FILES = ("modes.parquet", "records.parquet", "report.html", "frequency_time.png",
                "frequency_temperature.png", "novelty.png")


@dataclass
class MonitorResult:
    """What :func:`run` found.

    Attributes
    ----------
    modes : pandas.DataFrame
        One row per record and tracked mode: ``record``, ``start``, ``track``,
        ``frequency_hz``, ``damping_ratio``, ``frequency_std``, ``damping_std``,
        ``quality``, ``mac``, ``temperature_degC``, ``frequency_model_hz``,
        ``residual`` (relative to the model), ``training``.
    records : pandas.DataFrame
        One row per record: ``record``, ``start``, ``n_modes``, ``n_tracked``,
        ``novelty``, ``threshold``, ``exceed``, ``alarm``, ``error``, ``notes``,
        ``temperature_degC``, ``training``, ``seconds``, ``path``.
    tracks : pandas.DataFrame
        ``track``, ``frequency_hz`` (median in training), ``f_low_hz``,
        ``f_high_hz``, ``presence``.
    model : dict
        The environmental model (kind, breakpoint, coefficients) and the
        novelty settings (threshold, persistence).
    out : Path or None
    report : Path or None
    n_identified, n_resumed : int
        Records identified by this call / taken from an earlier run.
    seconds : float
    """

    modes: object
    records: object
    tracks: object
    model: dict = field(default_factory=dict)
    out: Path | None = None
    report: Path | None = None
    n_identified: int = 0
    n_resumed: int = 0
    seconds: float = 0.0

    @property
    def first_alarm(self):
        """Start time of the first alarm, or None."""
        a = self.records[self.records["alarm"]]
        return None if a.empty else a["start"].iloc[0]

    def __repr__(self) -> str:
        r = self.records
        return (f"<MonitorResult: {len(r)} records ({int((r['error'] != '').sum())} failed), "
                f"{len(self.tracks)} tracks, {int(r['alarm'].sum())} alarm records, "
                f"first alarm {self.first_alarm}>")


_RECORD_SUFFIXES = (".csv", ".txt", ".tsv", ".asc", ".dat", ".mat", ".h5", ".hdf5", ".hdf",
                    ".tdms", ".uff", ".unv", ".zip", ".gz")


def resolve_records(records) -> list[Path]:
    """Record paths from a folder, a glob pattern, a path or a sequence of them (in order,
    duplicates dropped)."""
    if isinstance(records, (str, Path)):
        records = [records]
    out, seen = [], set()
    for item in records:
        s = str(item)
        if Path(s).is_dir():
            found = sorted(p for p in Path(s).iterdir()
                           if p.is_file() and p.suffix.lower() in _RECORD_SUFFIXES)
        elif any(c in s for c in "*?[") and not Path(s).exists():
            found = [Path(p) for p in sorted(glob.glob(s))]
        else:
            found = [Path(s)]
        for p in found:
            key = str(p.resolve())
            if key not in seen:
                seen.add(key)
                out.append(p)
    if not out:
        raise ValueError(f"records={records!r} names no record file; give files, a folder or a "
                         "glob pattern")
    return out


def _parse_time(value, name):
    if value is None:
        return None
    if isinstance(value, _dt.datetime):
        t = value
    else:
        try:
            t = _dt.datetime.fromisoformat(str(value))
        except ValueError:
            raise ValueError(f"{name}={value!r} is not an ISO date-time; write e.g. "
                             "2026-01-12T00:00") from None
    if t.tzinfo is not None:
        t = t.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    return t


def _check_outputs(out: Path, inputs: list[Path]) -> None:
    taken = {str(p.resolve()): p for p in inputs}
    targets = [out] + [out / n for n in OUTPUT_FILES] + [out / PARTS]
    for t in targets:
        if str(t.resolve()) in taken:
            raise ValueError(f"out={str(out)!r}: the output {t} is one of the inputs; choose "
                             "another output folder")
    if out.exists() and not out.is_dir():
        raise ValueError(f"out={str(out)!r} is a file; give a folder for the results")


def _settings_text(method, identify_options, read_options) -> dict:
    def text(d):
        return {str(k): repr(v) for k, v in sorted((d or {}).items())}

    return {"method": method, "identify_options": text(identify_options),
            "read_options": text(read_options)}


def _check_settings(folder: Path, method, identify_options, read_options, resume: bool,
                    has_todo: bool) -> None:
    """Keep the identification settings beside the parts; a resume that would identify
    more records with other settings than the stored ones is refused."""
    import json

    path = folder / PARTS / "settings.json"
    now = _settings_text(method, identify_options, read_options)
    if resume and path.is_file():
        before = json.loads(path.read_text())
        if has_todo and before != now:
            raise ValueError(f"resume: the records in {folder} were identified with {before}, "
                             f"this run asks for {now}; resume with the same method and "
                             "options, or run without resume to identify every record again")
        return
    if has_todo or not resume:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(now, indent=1))


def run(records, out=None, temperature=None, train_records=None, train_until=None,
        scheduler=None, workers=None, method: str = "ssi-cov", resume: bool = False, *,
        identify_options=None, read_options=None, progress=None, report: bool = True,
        alpha: float = 0.01, persistence=(3, 4), connect_timeout: float = 3.0,
        tracking_options=None) -> MonitorResult:
    """Monitor a bridge over many records: modes per record, tracks, environment, alarms.

    Every record is read and identified in a Dask worker (never all records in
    this process: only their modes come back), the results are streamed to
    Parquet parts in ``out`` as they arrive, and then the training records
    define the mode tracks, the environmental model and the novelty threshold.

    Parameters
    ----------
    records : path, glob pattern, folder or sequence of them
        Record files in any format :func:`oma.io.read` reads.  The start of each
        is its time stamps / ``t0``, else the date-time in its file name
        (``2026-01-10T04-00.csv.gz``).
    out : path, optional
        Output folder (created): ``modes.parquet``, ``records.parquet``,
        ``report.html`` and its figures as PNG, the parts in ``parts/``.  None:
        nothing is written (the parts go to a temporary folder).
    temperature : path, optional
        CSV with ``time`` (ISO) and ``temperature_degC``.  Without it the
        environmental model is output-only (principal components).
    train_records : int, optional
        The first N records (in time) are the training records.
    train_until : datetime or ISO str, optional
        Records starting up to this time are the training records.  Default
        (neither): the first quarter of the records.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``), or
        ``'inprocess'`` (threads in this process).  Default: a local cluster.
    workers : int, optional
        Local worker processes (default one per core).
    method : str
        Identification method (default 'ssi-cov').
    resume : bool
        Records already identified in ``out`` are not identified again.
    identify_options : dict, optional
        Keyword arguments of :func:`oma.identify.identify` (default: its defaults).
    read_options : dict, optional
        Keyword arguments of :func:`oma.io.read`.
    progress : callable(done, total, failed, elapsed_s), optional
        Called after every record.
    report : bool
        Write ``report.html`` and the PNG figures (when ``out`` is given).
    alpha : float
        Tail probability of the novelty threshold (F-based limit, default 1 %).
    persistence : (k, m)
        An alarm needs ``k`` of the last ``m`` records above the threshold.
    connect_timeout : float
        Seconds to wait for a scheduler, s.
    tracking_options : dict, optional
        ``df`` (relative frequency gate, 0.05), ``mac_min`` (0.8),
        ``min_presence`` (0.5) of the tracks.

    Returns
    -------
    MonitorResult

    Raises
    ------
    ValueError
        Bad arguments, an output that is an input, too few training records.
    SchedulerUnreachable
        The scheduler does not answer within ``connect_timeout``.
    """
    from ..identify import METHODS
    from .._validation import check_option
    from .execute import dask_client, map_records, warm_workers
    from .worker import identify_record

    t_begin = time.perf_counter()
    paths = resolve_records(records)
    check_option(method, METHODS, "method")
    if train_records is not None and train_until is not None:
        raise ValueError("give train_records or train_until, not both")
    if train_records is not None:
        train_records = check_positive_int(train_records, "train_records", minimum=3)
    train_until = _parse_time(train_until, "train_until")
    if workers is not None:
        workers = check_positive_int(workers, "workers")
    table = None
    inputs = list(paths)
    if temperature is not None:
        inputs.append(Path(temperature))
    if out is not None:
        out = Path(out)
        _check_outputs(out, inputs)
    if temperature is not None:
        table = read_temperature(temperature)
    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="oma-monitor-")
        folder = Path(tmp.name)
    else:
        folder = out
        folder.mkdir(parents=True, exist_ok=True)
    try:
        if not resume:
            clear_parts(folder)
        done = done_paths(folder) if resume else set()
        todo = [str(p) for p in paths if str(p) not in done]
        n_resumed = len(paths) - len(todo)
        _check_settings(folder, method, identify_options, read_options, resume, bool(todo))
        writer = PartWriter(folder)
        state = {"done": n_resumed, "failed": 0}

        def on_result(res):
            writer.add(res)
            state["done"] += 1
            state["failed"] += bool(res["error"])
            if progress is not None:
                progress(state["done"], len(paths), state["failed"],
                         time.perf_counter() - t_begin)

        if todo:
            try:
                with dask_client(scheduler, workers, connect_timeout=connect_timeout) as client:
                    with warm_workers(client, method, identify_options):
                        map_records(client, identify_record, todo,
                                    args=(method, identify_options, read_options),
                                    on_result=on_result)
            finally:
                writer.flush()
        wanted = {str(p) for p in paths}
        rows = read_parts(folder)
        rows = rows[rows["path"].isin(wanted)].drop_duplicates("path", keep="last")
        modes, recs, tracks, model = analyse(
            rows, table, train_records=train_records, train_until=train_until, alpha=alpha,
            persistence=persistence, **(tracking_options or {}))
    finally:
        if tmp is not None:
            tmp.cleanup()
    model["method"] = method
    result = MonitorResult(modes, recs, tracks.to_frame(), model, out, None, len(todo),
                           n_resumed, 0.0)
    if out is not None:
        modes.to_parquet(out / "modes.parquet", index=False)
        recs.to_parquet(out / "records.parquet", index=False)
        if report:
            from .report import write_report

            result.report = write_report(out, result)
    result.seconds = time.perf_counter() - t_begin
    return result


def _shape_matrix(row, n_ch):
    re = np.asarray(row["shape_re"], float)
    im = np.asarray(row["shape_im"], float)
    n = len(row["frequency_hz"])
    return (re + 1j * im).reshape(n, n_ch) if n else np.empty((0, n_ch), complex)


def analyse(rows, temperature_table=None, *, train_records=None, train_until=None,
            alpha: float = 0.01, persistence=(3, 4), df: float = 0.05, mac_min: float = 0.8,
            min_presence: float = 0.5):
    """The campaign's tables from the per-record results (the parts).

    Parameters
    ----------
    rows : pandas.DataFrame
        One row per record as :func:`oma.monitor.worker.identify_record` returns.
    temperature_table : pandas.DataFrame, optional
        From :func:`oma.monitor.timebase.read_temperature`.
    train_records, train_until, alpha, persistence
        See :func:`run`.
    df, mac_min, min_presence
        Tracking gates (see :func:`oma.monitor.tracking.define_tracks`).

    Returns
    -------
    (modes, records, tracks, model)
        Two DataFrames, the :class:`Tracks` and the model description.
    """
    import pandas as pd

    df_rows = rows.copy().reset_index(drop=True)
    df_rows["error"] = df_rows["error"].fillna("").astype(str)
    df_rows["notes"] = df_rows["notes"].fillna("").astype(str)
    df_rows["start"] = pd.to_datetime(df_rows["start"])
    no_start = df_rows["start"].isna() & (df_rows["error"] == "")
    df_rows.loc[no_start, "error"] = ("no start time: no time stamps or t0 in the file and no "
                                      "date-time in its name (e.g. 2026-01-10T04-00.csv.gz)")
    df_rows = df_rows.sort_values(["start", "record"], kind="stable",
                                  na_position="last").reset_index(drop=True)
    n = len(df_rows)
    ok = (df_rows["error"] == "").to_numpy().copy()
    counts = Counter(tuple(c) for c, good in zip(df_rows["channels"], ok) if good)
    if not counts:
        raise ValueError(f"none of the {n} records could be identified; see the errors in "
                         "records.parquet (first: "
                         f"{df_rows['error'].iloc[0] if n else 'no record'})")
    ref_channels = list(counts.most_common(1)[0][0])
    for i in np.flatnonzero(ok):
        ch = list(df_rows.at[i, "channels"])
        if ch != ref_channels:
            miss = [c for c in ref_channels if c not in ch]
            extra = [c for c in ch if c not in ref_channels]
            why = "; ".join(x for x in (f"missing {', '.join(miss)}" if miss else "",
                                        f"extra {', '.join(extra)}" if extra else "",
                                        "other order" if not miss and not extra else "") if x)
            df_rows.at[i, "error"] = (f"different channel set ({why}); the campaign's channels "
                                      f"are {', '.join(ref_channels)}")
            ok[i] = False
    has_start = df_rows["start"].notna().to_numpy()
    if train_until is not None:
        train = has_start & (df_rows["start"] <= pd.Timestamp(train_until)).to_numpy()
    else:
        n_train = (train_records if train_records is not None
                   else max(3, math.ceil(has_start.sum() / 4)))
        train = np.zeros(n, bool)
        train[np.flatnonzero(has_start)[:n_train]] = True
    train_ok = train & ok
    if train_ok.sum() < 3:
        raise ValueError(f"only {int(train_ok.sum())} training record(s) were identified (of "
                         f"{int(train.sum())} training records); the tracks need 3 or more: give "
                         "more training records (train_records / train_until)")
    n_ch = len(ref_channels)
    fr, sh, ri = [], [], []
    for j, i in enumerate(np.flatnonzero(train_ok)):
        row = df_rows.iloc[i]
        fr.extend(row["frequency_hz"])
        sh.append(_shape_matrix(row, n_ch))
        ri.extend([j] * len(row["frequency_hz"]))
    tracks = define_tracks(np.array(fr), np.vstack(sh), np.array(ri), int(train_ok.sum()),
                           ref_channels, df=df, mac_min=mac_min, min_presence=min_presence)
    k = tracks.n_tracks
    F = np.full((n, k), np.nan)
    Z, FS, ZS, MAC = (np.full((n, k), np.nan) for _ in range(4))
    Q = np.full((n, k), "", dtype=object)
    n_modes = np.zeros(n, int)
    for i in np.flatnonzero(ok):
        row = df_rows.iloc[i]
        f = np.asarray(row["frequency_hz"], float)
        n_modes[i] = f.size
        if f.size == 0:
            continue
        tr, mc = assign_modes(f, _shape_matrix(row, n_ch), tracks, df=df, mac_min=mac_min)
        for m in np.flatnonzero(tr):
            t = tr[m] - 1
            F[i, t], MAC[i, t] = f[m], mc[m]
            Z[i, t] = row["damping_ratio"][m]
            FS[i, t] = row["frequency_std"][m]
            ZS[i, t] = row["damping_std"][m]
            Q[i, t] = row["quality"][m] if len(row["quality"]) > m else ""
    n_tracked = np.isfinite(F).sum(axis=1)
    notes = df_rows["notes"].tolist()
    for i in np.flatnonzero(ok & (n_tracked < k)):
        missed = [str(t + 1) for t in range(k) if not np.isfinite(F[i, t])]
        notes[i] = "; ".join(x for x in (notes[i], f"track {', '.join(missed)} not found") if x)
    if temperature_table is not None:
        temp = match_temperature(df_rows["start"].tolist(), temperature_table)
        for i in np.flatnonzero(~np.isfinite(temp) & has_start):
            notes[i] = "; ".join(x for x in ("no temperature: no reading near the start",
                                             notes[i]) if x)
        model = fit_temperature_model(temp[train_ok], F[train_ok], Z[train_ok])
        pred = model.predict(temp)
        pred_z = model.predict_damping(temp)
        resid = F / pred - 1.0
        loc, cov, n_used = fit_covariance(resid[train_ok])
        novelty = hotelling_t2(resid, loc, cov)
        threshold = f_limit(n_used, k, alpha)
        desc = dict(model.description)
    else:
        temp = np.full(n, np.nan)
        model = fit_pca_model(F[train_ok])
        pred = model.reconstruct(F)
        pred_z = np.full((n, k), np.nan)
        resid = F / pred - 1.0
        z = model.minor_scores(F)
        novelty = np.sum(z ** 2, axis=1)
        n_used = int(np.all(np.isfinite(F[train_ok]), axis=1).sum())
        threshold = f_limit(n_used, k - model.n_environment, alpha)
        desc = dict(model.description)
    novelty = np.where(ok, novelty, np.nan)
    kk, mm = persistence
    exceed, alarm = persistent_alarms(novelty, threshold, k=int(kk), m=int(mm))
    desc.update(threshold=float(threshold), alpha=float(alpha),
                persistence={"k": int(kk), "m": int(mm)}, n_training=int(train_ok.sum()),
                n_covariance=int(n_used),
                training_until=str(df_rows.loc[train, "start"].max()) if train.any() else None,
                channels=ref_channels)
    records = pd.DataFrame({
        "record": df_rows["record"].astype(str), "start": df_rows["start"],
        "n_modes": n_modes, "n_tracked": n_tracked.astype(int), "novelty": novelty,
        "threshold": float(threshold), "exceed": exceed, "alarm": alarm,
        "error": df_rows["error"].astype(str), "notes": notes,
        "temperature_degC": temp, "training": train,
        "seconds": df_rows["seconds"].astype(float), "path": df_rows["path"].astype(str)})
    ii, tt = np.nonzero(np.isfinite(F))
    modes = pd.DataFrame({
        "record": records["record"].to_numpy()[ii], "start": records["start"].to_numpy()[ii],
        "track": tt + 1, "frequency_hz": F[ii, tt], "damping_ratio": Z[ii, tt],
        "frequency_std": FS[ii, tt], "damping_std": ZS[ii, tt],
        "quality": Q[ii, tt].astype(str), "mac": MAC[ii, tt], "temperature_degC": temp[ii],
        "frequency_model_hz": pred[ii, tt], "damping_model": pred_z[ii, tt],
        "residual": resid[ii, tt], "training": train[ii]})
    return modes, records, tracks, desc
