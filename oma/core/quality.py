"""Quality flags of a record's channels: dead, clipped, NaN, spikes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._stats import median, unique

__all__ = ["QualityFlag", "QualityReport", "assess_quality"]


@dataclass(frozen=True)
class QualityFlag:
    """One problem found in one channel.

    Attributes
    ----------
    channel : str
        Channel name.
    kind : {'dead', 'clipped', 'nan', 'spike'}
        What is wrong.
    detail : str
        Plain words with the numbers behind the flag.
    samples : tuple of int
        Sample indices the flag is about (the spikes; empty for other kinds).
    """

    channel: str
    kind: str
    detail: str
    samples: tuple = ()

    def to_dict(self) -> dict:
        out = {"channel": self.channel, "kind": self.kind, "detail": self.detail}
        if self.samples:
            out["samples"] = [int(i) for i in self.samples]
        return out

    def __str__(self) -> str:
        return f"{self.channel}: {self.kind} ({self.detail})"


@dataclass(frozen=True)
class QualityReport:
    """The flags of a record; empty when every channel looks sound."""

    flags: tuple[QualityFlag, ...] = ()

    def __bool__(self) -> bool:  # truthy when there are problems
        return bool(self.flags)

    def __iter__(self):
        return iter(self.flags)

    def __len__(self) -> int:
        return len(self.flags)

    def channels(self, kind: str | None = None) -> tuple[str, ...]:
        """Names of flagged channels (optionally only of one ``kind``)."""
        out = []
        for f in self.flags:
            if (kind is None or f.kind == kind) and f.channel not in out:
                out.append(f.channel)
        return tuple(out)

    def to_list(self) -> list[dict]:
        return [f.to_dict() for f in self.flags]


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) of the runs of True in ``mask``."""
    padded = np.concatenate(([0], mask.astype(np.int8), [0]))
    d = np.diff(padded)
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def _longest_run(mask: np.ndarray) -> int:
    if not mask.any():
        return 0
    starts, ends = _runs(mask)
    return int((ends - starts).max())


#: a spike stands out from its neighbours by more than this many robust standard deviations
SPIKE_THRESHOLD = 20.0
_SPIKE_HALF_WINDOW = 50
#: the robust scale of a long channel comes from every k-th sample, k = n // this (the
#: median absolute deviation of 32768 samples is within about 1 % of the whole channel's)
ROBUST_SCALE_SAMPLES = 1 << 15


def _robust_std(x: np.ndarray) -> float:
    med = median(x)
    return 1.4826 * float(median(np.abs(x - med)))


def find_spikes(x: np.ndarray, *, threshold: float = SPIKE_THRESHOLD) -> np.ndarray:
    """Indices of isolated spikes in one channel.

    A sample is a spike when it departs from the running median of 5 samples
    (its neighbours) by more than ``threshold`` robust standard deviations of
    the signal (1.4826 x its median absolute deviation), both of the whole
    channel and of the 50 samples before it and of the 50 after it, in a run of
    at most 2 such samples.  The local scales keep strong forced response (a
    train passage, the onset of an impact) from counting: there the neighbours
    on one side are large too.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Finite samples of one channel.
    threshold : float, optional
        In robust standard deviations (default 20).

    Returns
    -------
    ndarray of int
        Sample indices, ascending.
    """
    from numpy.lib.stride_tricks import sliding_window_view

    x = np.asarray(x, dtype=np.float64)
    n = x.size
    none = np.zeros(0, dtype=np.int64)
    if n < 16:
        return none
    step = max(1, n // ROBUST_SCALE_SAMPLES)
    scale = _robust_std(x[::step])
    if scale <= 0:
        d = np.abs(np.diff(x[: min(n, 1 << 20)]))
        d = d[d > 0]
        scale = float(d.min()) if d.size else 0.0
    if scale <= 0:
        return none
    big = threshold * scale
    # the running median lies among the neighbours, so a spike differs from one of its
    # neighbours by more than the threshold: look only there
    jump = np.flatnonzero(np.abs(np.diff(x)) > big)
    if jump.size == 0:
        return none
    near = unique(np.clip((jump[:, None] + np.arange(-1, 3)[None, :]).ravel(), 0, n - 1))
    from numpy.lib.stride_tricks import sliding_window_view as _swv

    xp5 = np.concatenate((np.full(2, x[0]), x[:near[-1] + 3], np.full(2, x[-1])))
    med5 = median(_swv(xp5, 5)[near], axis=1)
    rn = x[near] - med5
    sel = np.abs(rn) > big
    cand, rc = near[sel], rn[sel]
    if cand.size == 0:
        return none
    h = _SPIKE_HALF_WINDOW
    xp = np.concatenate((np.full(h, x[0]), x, np.full(h, x[-1])))
    windows = sliding_window_view(xp, 2 * h + 1)
    keep = []
    for a in range(0, cand.size, 4096):
        idx = cand[a:a + 4096]
        w = windows[idx]
        local = np.zeros(idx.size)
        for part in (w[:, :h], w[:, h + 1:]):  # before and after: the louder side counts
            med = median(part, axis=1)
            local = np.maximum(local, 1.4826 * median(np.abs(part - med[:, None]), axis=1))
        keep.append(idx[np.abs(rc[a:a + 4096]) > threshold * np.maximum(local, scale)])
    keep = np.concatenate(keep)
    if keep.size == 0:
        return none
    mask = np.zeros(n, dtype=bool)
    mask[keep] = True
    starts, ends = _runs(mask)
    out = [np.arange(s0, e0) for s0, e0 in zip(starts, ends) if e0 - s0 <= 2]
    return np.concatenate(out) if out else none


def _clipped(x: np.ndarray, level: float, clip_run: int) -> tuple[int, int] | None:
    """(samples at the level, longest flat run) when ``x`` is clipped at ``level``, else None.

    Clipped: at least ``clip_run`` consecutive samples sit exactly at the channel's
    extreme, and the signal runs into that plateau (or out of it) with a step
    larger than two quantisation steps, or dwells there (10 samples or more) at least
    ten times longer than at the next level.  A smooth peak resolved by a coarse
    converter stays within one quantum for a few samples and arrives there in
    single quanta; a clean signal reaches its extreme once.
    """
    at = x == level
    count = int(np.count_nonzero(at))
    if count < clip_run:
        return None
    starts, ends = _runs(at)
    lengths = ends - starts
    d = np.abs(np.diff(x))
    nz = d[d > 0]
    q = float(nz.min()) if nz.size else 0.0
    for k in np.flatnonzero(lengths >= clip_run):
        s0, e0 = int(starts[k]), int(ends[k])
        steps = []
        if s0 > 0:
            steps.append(abs(x[s0] - x[s0 - 1]))
        if e0 < x.size:
            steps.append(abs(x[e0] - x[e0 - 1]))
        if not steps or max(steps) > 2.0 * q * (1 + 1e-9):
            return count, int(lengths.max())
    # a plateau reached smoothly (a slow signal clipped by the converter, a quantised
    # record): clipped when the channel dwells at its extreme far longer than at the
    # level next to it.  A quantised peak dwells at its top level a few times longer
    # than at the level below (the signal is slowest there); a clip, hundreds of times.
    if count >= 10 and int(lengths.max()) >= clip_run:
        other = x[x < level] if level >= median(x) else x[x > level]
        if other.size:
            nxt = other.max() if level >= median(x) else other.min()
            if count >= 10 * max(int(np.count_nonzero(x == nxt)), 1):
                return count, int(lengths.max())
    return None


def assess_quality(data: np.ndarray, channels, *, clip_run: int = 3,
                   spike_threshold: float = SPIKE_THRESHOLD) -> QualityReport:
    """Flag dead, clipped, NaN and spiky channels.

    Parameters
    ----------
    data : ndarray, shape (n_channels, n_samples)
    channels : sequence of str
    clip_run : int, optional
        A channel is clipped when it sits at its own maximum or minimum for at
        least ``clip_run`` consecutive samples (default 3) and runs into or out
        of that flat run with a step larger than two quantisation steps (see
        :func:`_clipped`): a quantised signal, or a sine that reaches the same
        peak value many times, is not clipped.
    spike_threshold : float, optional
        Robust standard deviations from the running median that make an
        isolated sample a spike (default 20; see :func:`find_spikes`).  The
        flag lists the sample indices.
    """
    flags = []
    for name, x in zip(channels, data):
        n = x.size
        if n == 0:
            continue
        nan = ~np.isfinite(x)
        if nan.all():
            flags.append(QualityFlag(name, "dead", "all samples are NaN"))
            continue
        has_nan = bool(nan.any())
        if has_nan:
            flags.append(QualityFlag(name, "nan", f"{int(nan.sum())} NaN samples"))
        xf = x[~nan] if has_nan else x
        lo, hi = float(xf.min()), float(xf.max())
        if hi - lo <= 1e-12 * max(1.0, abs(hi)):
            flags.append(QualityFlag(name, "dead", f"constant value {lo:g} (zero variance)"))
            continue
        for side, level in (("max", hi), ("min", lo)):
            hit = _clipped(xf, level, clip_run)
            if hit is not None:
                flags.append(QualityFlag(
                    name, "clipped",
                    f"{hit[0]} samples at the {side} {level:g}, longest flat run {hit[1]}"))
                break
        idx = find_spikes(xf, threshold=spike_threshold)
        if idx.size:
            if has_nan:
                idx = np.flatnonzero(~nan)[idx]
            big = int(idx[np.argmax(np.abs(x[idx]))])
            shown = ", ".join(str(int(i)) for i in idx[:10]) + (" ..." if idx.size > 10 else "")
            flags.append(QualityFlag(
                name, "spike",
                f"{idx.size} isolated sample(s) more than {spike_threshold:g} robust standard "
                f"deviations from the running median, at sample(s) {shown} (largest {x[big]:g} "
                f"at sample {big})", tuple(int(i) for i in idx)))
    return QualityReport(tuple(flags))
