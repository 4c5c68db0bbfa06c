"""Fast FFT lengths without importing :mod:`scipy.fft` (a quarter of a second of start-up)."""

from __future__ import annotations

import numpy as np

__all__ = ["fast_len"]


def fast_len(n: int) -> int:
    """Smallest 2^a 3^b 5^c >= n: a length numpy's FFT transforms quickly."""
    n = int(n)
    if n <= 1:
        return 1
    best = 1 << int(np.ceil(np.log2(n)))
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35
            while m < n:
                m *= 2
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best
