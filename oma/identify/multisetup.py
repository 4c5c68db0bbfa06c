"""Merge modes identified in several setups that share reference sensors.

Each setup is identified on its own (post-separate estimation).  The modes of
the first setup are the base; in every other setup the partner of a base mode
is the mode with the nearest frequency (within ``max_frequency_error``) whose
shape on the reference channels has a MAC of at least ``min_mac`` with the
base.  Its shape is rescaled by the least-squares factor that maps its
reference components onto the base's,

    alpha = (phi_ref,k^H phi_ref,0) / (phi_ref,k^H phi_ref,k),

and its roving channels are appended.  The merged frequency and damping are
the means over setups, their standard deviations go in ``frequency_std`` /
``damping_std``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .._validation import check_fraction, check_positive
from ..core import ModalSet
from ..modal.criteria import mpc as _mpc
from ..modal.criteria import mpd as _mpd
from ._common import normalise_shapes

__all__ = ["merge_setups"]


def merge_setups(setups: Sequence[ModalSet], references: Sequence[Sequence[str]] | None = None,
                 *, min_mac: float = 0.8, max_frequency_error: float = 0.05,
                 channel_names: Sequence[Sequence[str]] | None = None) -> ModalSet:
    """One ModalSet from the ModalSets of several setups sharing reference sensors.

    Parameters
    ----------
    setups : sequence of ModalSet
        One per setup (at least 2).
    references : sequence of sequence of str, optional
        For each setup, its channel names of the reference sensors, in the
        same (physical) order for every setup.  Default: the channel names
        common to all setups.
    min_mac : float
        Smallest MAC on the references for two setups' modes to be one mode.
    max_frequency_error : float
        Largest relative frequency difference to the base mode.
    channel_names : sequence of sequence of str, optional
        Names of the roving channels in the merged set, per setup (default:
        the setup's own names).

    Returns
    -------
    ModalSet
        Modes found in every setup; rows: the references (named as in the
        first setup), then each setup's roving channels.  ``meta['scale']``
        holds the rescaling factors, ``meta['reference_mac']`` the MACs;
        ``quality`` is the worst class of the mode over the setups, ``mpc`` /
        ``mpd`` those of the merged shape.

    Raises
    ------
    ValueError
        Fewer than 2 setups, or references that are not channels of their setup.
    """
    setups = list(setups)
    if len(setups) < 2:
        raise ValueError(f"merge_setups needs at least 2 setups, got {len(setups)}")
    min_mac = check_fraction(min_mac, "min_mac", closed_right=True)
    max_frequency_error = check_positive(max_frequency_error, "max_frequency_error")
    if references is None:
        common = [c for c in setups[0].channels if all(c in s.channels for s in setups[1:])]
        if not common:
            raise ValueError("the setups share no channel name; give references=[[...], ...] "
                             "with each setup's reference channel names")
        references = [common] * len(setups)
    references = [list(r) for r in references]
    if len(references) != len(setups):
        raise ValueError(f"references has {len(references)} lists for {len(setups)} setups")
    n_ref = len(references[0])
    if n_ref == 0 or any(len(r) != n_ref for r in references):
        raise ValueError("every setup needs the same number (>= 1) of reference channels; got "
                         f"{[len(r) for r in references]}")
    for k, (s, r) in enumerate(zip(setups, references)):
        for c in r:
            if c not in s.channels:
                raise ValueError(f"reference {c!r} is not a channel of setup {k} "
                                 f"(channels {list(s.channels)})")
    ref_rows = [[s.channels.index(c) for c in r] for s, r in zip(setups, references)]
    rov_rows = [[i for i in range(len(s.channels)) if i not in rr]
                for s, rr in zip(setups, ref_rows)]
    if channel_names is None:
        channel_names = [[s.channels[i] for i in rows] for s, rows in zip(setups, rov_rows)]
    names = list(references[0])
    for k, cn in enumerate(channel_names):
        names += list(cn)
    if len(set(names)) != len(names):
        raise ValueError("merged channel names are not unique; give channel_names=[[...], ...]")

    base = setups[0]
    merged_f, merged_z, f_std, z_std, shapes, scales, macs = [], [], [], [], [], [], []
    quality = []
    rank = {"": 0, "certain": 1, "uncertain": 2, "suspect": 3}
    for m in range(base.n_modes):
        phi0 = base.shapes[:, m]
        r0 = phi0[ref_rows[0]]
        parts = [phi0[ref_rows[0]], phi0[rov_rows[0]]]
        fs_, zs_, sc, mc = [base.frequency_hz[m]], [base.damping_ratio[m]], [1.0 + 0j], [1.0]
        qs = [base.quality[m]]
        ok = True
        for k in range(1, len(setups)):
            s = setups[k]
            best, best_d = None, np.inf
            for j in range(s.n_modes):
                d = abs(s.frequency_hz[j] / base.frequency_hz[m] - 1)
                if d > max_frequency_error:
                    continue
                rk = s.shapes[ref_rows[k], j]
                mac = np.abs(np.vdot(rk, r0)) ** 2 / (np.vdot(rk, rk).real * np.vdot(r0, r0).real)
                if mac >= min_mac and d < best_d:
                    best, best_d, best_mac = j, d, mac
            if best is None:
                ok = False
                break
            rk = s.shapes[ref_rows[k], best]
            alpha = np.vdot(rk, r0) / np.vdot(rk, rk)
            parts.append(alpha * s.shapes[rov_rows[k], best])
            fs_.append(s.frequency_hz[best])
            zs_.append(s.damping_ratio[best])
            qs.append(s.quality[best])
            sc.append(alpha)
            mc.append(float(best_mac))
        if not ok:
            continue
        merged_f.append(np.mean(fs_))
        merged_z.append(np.mean(zs_))
        f_std.append(np.std(fs_, ddof=1))
        z_std.append(np.std(zs_, ddof=1))
        shapes.append(np.concatenate(parts))
        scales.append([[float(np.real(a)), float(np.imag(a))] for a in sc])
        macs.append(mc)
        quality.append(max(qs, key=lambda q: rank.get(q, 0)))      # the worst of the setups
    shp = (normalise_shapes(np.stack(shapes, axis=1)) if shapes
           else np.zeros((len(names), 0), dtype=complex))
    pos, dirs = [], []
    for k, s in enumerate(setups):
        rows = ref_rows[0] + rov_rows[0] if k == 0 else rov_rows[k]
        pos += [s.positions[i] for i in rows]
        dirs += [s.directions[i] for i in rows]
    return ModalSet(np.array(merged_f), np.array(merged_z), shp, names, np.array(pos), dirs,
                    np.array(f_std), np.array(z_std), None, None,
                    method=f"merged:{base.method}", mpc=_mpc(shp), mpd=_mpd(shp),
                    quality=tuple(quality),
                    meta={"n_setups": len(setups), "references": references, "scale": scales,
                          "reference_mac": macs})
