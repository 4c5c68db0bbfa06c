"""Mode tracks: defined on the training records, every record's modes assigned to them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Tracks", "mac_nan", "define_tracks", "assign_modes"]


def mac_nan(a: np.ndarray, b: np.ndarray) -> float:
    """MAC of two complex shapes on the components both know (NaN left out).

    Returns NaN when fewer than two components are shared.
    """
    m = np.isfinite(a) & np.isfinite(b)
    if m.sum() < 2:
        return float("nan")
    x, y = a[m], b[m]
    den = np.vdot(x, x).real * np.vdot(y, y).real
    return float(abs(np.vdot(x, y)) ** 2 / den) if den > 0 else float("nan")


def _mac_rows(shapes: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """MAC of each row of ``shapes`` (n, n_ch) to each row of ``ref`` (k, n_ch)."""
    out = np.empty((shapes.shape[0], ref.shape[0]))
    for i, s in enumerate(shapes):
        for k, r in enumerate(ref):
            out[i, k] = mac_nan(s, r)
    return out


@dataclass(frozen=True)
class Tracks:
    """The tracks of a campaign.

    Attributes
    ----------
    frequency_hz : ndarray, shape (k,)
        Median training frequency of each track, Hz (ascending: track 1 first).
    f_low, f_high : ndarray, shape (k,)
        Lowest and highest training frequency of each track, Hz.
    shapes : ndarray of complex, shape (k, n_channels)
        Reference shape of each track (unit norm).
    presence : ndarray, shape (k,)
        Fraction of the training records in which the track's mode was found.
    channels : tuple of str
    """

    frequency_hz: np.ndarray
    f_low: np.ndarray
    f_high: np.ndarray
    shapes: np.ndarray
    presence: np.ndarray
    channels: tuple

    @property
    def n_tracks(self) -> int:
        return int(self.frequency_hz.size)

    def to_frame(self):
        import pandas as pd

        return pd.DataFrame({"track": np.arange(1, self.n_tracks + 1),
                             "frequency_hz": self.frequency_hz, "f_low_hz": self.f_low,
                             "f_high_hz": self.f_high, "presence": self.presence})


def _principal_shape(shapes: np.ndarray) -> np.ndarray:
    """Dominant direction of a set of complex shapes (rows), phase and sign free."""
    full = shapes[np.all(np.isfinite(shapes), axis=1)]
    use = full if full.shape[0] >= 2 else np.where(np.isfinite(shapes), shapes, 0)
    norms = np.linalg.norm(use, axis=1, keepdims=True)
    use = use / np.where(norms > 0, norms, 1)
    _, _, vh = np.linalg.svd(use, full_matrices=False)
    v = vh[0].conj()
    k = int(np.argmax(np.abs(v)))
    v = v * np.exp(-1j * np.angle(v[k]))
    return v / np.linalg.norm(v)


def define_tracks(frequency: np.ndarray, shapes: np.ndarray, record_index: np.ndarray,
                  n_records: int, channels, *, df: float = 0.05, mac_min: float = 0.8,
                  min_presence: float = 0.5) -> Tracks:
    """Cluster the training modes by frequency and MAC into tracks.

    Two modes are neighbours when their frequencies differ by less than ``df``
    (relative) and their MAC is at least ``mac_min``; clusters are the single
    linkage components of that relation (scipy.cluster.hierarchy), so a
    frequency that drifts with temperature from record to record stays one
    track.  A cluster found in at least ``min_presence`` of the training
    records becomes a track; tracks are numbered by frequency.

    Parameters
    ----------
    frequency : ndarray, shape (m,)
        Frequencies of all training modes, Hz.
    shapes : ndarray of complex, shape (m, n_channels)
        Their shapes (NaN where a channel was left out).
    record_index : ndarray of int, shape (m,)
        Training record of each mode.
    n_records : int
        Number of training records that were identified.
    channels : sequence of str
    df, mac_min, min_presence : float

    Returns
    -------
    Tracks

    Raises
    ------
    ValueError
        No mode is found often enough to make a track.
    """
    from scipy.cluster.hierarchy import fcluster, linkage
    from scipy.spatial.distance import squareform

    f = np.asarray(frequency, float)
    m = f.size
    if m == 0:
        raise ValueError("the training records gave no mode; check the records or give more "
                         "training records (--train-records)")
    if m > 3000:  # keep the pairwise matrix small: a spread subsample of the training modes
        pick = np.linspace(0, m - 1, 3000).round().astype(int)
        f, shapes, record_index = f[pick], shapes[pick], record_index[pick]
        m = f.size
    rel = np.abs(f[:, None] - f[None, :]) / np.minimum(f[:, None], f[None, :])
    s = np.nan_to_num(shapes)  # a left-out channel counts as 0 in the pairwise MAC
    nrm = np.sum(np.abs(s) ** 2, axis=1)
    den = np.outer(nrm, nrm)
    with np.errstate(invalid="ignore", divide="ignore"):
        mac = np.where(den > 0, np.abs(s.conj() @ s.T) ** 2 / den, 0.0)
    dist = np.maximum(rel / df, (1 - mac) / (1 - mac_min))
    np.fill_diagonal(dist, 0.0)
    if m == 1:
        labels = np.array([1])
    else:
        labels = fcluster(linkage(squareform(dist, checks=False), "single"), t=1.0,
                          criterion="distance")
    tracks = []
    for lab in np.unique(labels):
        sel = labels == lab
        presence = np.unique(record_index[sel]).size / max(n_records, 1)
        if presence < min_presence:
            continue
        fs = f[sel]
        tracks.append((float(np.median(fs)), float(fs.min()), float(fs.max()),
                       _principal_shape(shapes[sel]), presence))
    if not tracks:
        raise ValueError(f"no mode was found in {min_presence:.0%} or more of the {n_records} "
                         "training records; give more training records or check the "
                         "identification")
    tracks.sort(key=lambda t: t[0])
    return Tracks(np.array([t[0] for t in tracks]), np.array([t[1] for t in tracks]),
                  np.array([t[2] for t in tracks]), np.array([t[3] for t in tracks]),
                  np.array([t[4] for t in tracks]), tuple(channels))


def assign_modes(frequency: np.ndarray, shapes: np.ndarray, tracks: Tracks, *,
                 df: float = 0.05, mac_min: float = 0.8):
    """Assign the modes of one record to the tracks (Hungarian assignment with a gate).

    The cost of mode i on track k is its relative distance to the track's
    training frequency band over ``df`` plus ``(1 - MAC) / (1 - mac_min)``
    plus a small pull towards the track's median frequency; pairs outside the
    gate (band distance above ``df`` or MAC below ``mac_min``) are forbidden.
    :func:`scipy.optimize.linear_sum_assignment` gives the cheapest one-to-one
    assignment.  A track without a mode is missed; a mode without a track is
    extra.

    Returns
    -------
    (track_of_mode, mac_of_mode)
        ``track_of_mode[i]`` is the track number (1-based) of mode i or 0 (extra);
        ``mac_of_mode[i]`` its MAC to that track's reference shape (NaN if extra).
    """
    from scipy.optimize import linear_sum_assignment

    f = np.asarray(frequency, float)
    n, k = f.size, tracks.n_tracks
    track = np.zeros(n, dtype=int)
    macs = np.full(n, np.nan)
    if n == 0:
        return track, macs
    ref = tracks.frequency_hz
    band = np.maximum(0.0, np.maximum(tracks.f_low[None, :] - f[:, None],
                                      f[:, None] - tracks.f_high[None, :])) / ref[None, :]
    mac = np.nan_to_num(_mac_rows(shapes, tracks.shapes), nan=0.0)
    cost = band / df + (1 - mac) / (1 - mac_min) + 0.1 * np.abs(f[:, None] / ref[None, :] - 1)
    allowed = (band <= df) & (mac >= mac_min)
    big = 1e6
    rows, cols = linear_sum_assignment(np.where(allowed, cost, big))
    for i, j in zip(rows, cols):
        if allowed[i, j]:
            track[i] = j + 1
            macs[i] = mac[i, j]
    return track, macs
