"""Units of measured channels and their conversion to SI.

Accelerations are stored in m/s^2, displacements in m, velocities in m/s,
strains as a plain ratio, forces in N.  Voltage channels are converted to
acceleration with a sensitivity in V/g, mV/g, V/(m/s^2) or mV/(m/s^2).

Units are looked up with their letter case where an SI prefix depends on it
(``mV`` millivolt, ``MV`` refused; ``mg`` milli-g, ``Mg`` refused; ``m`` metre,
``M`` refused); every spelling in :data:`UNIT_FACTORS`, :data:`UNIT_ALIASES` and
:data:`VOLT_UNITS` is accepted (``cm/s²``, ``cm/s2``, ``in/s^2``, ``µε``, ``Gal``...).
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["G", "to_si", "si_unit", "parse_sensitivity", "UNIT_FACTORS", "UNIT_ALIASES",
           "VOLT_UNITS", "normalise_unit", "canonical_unit", "is_voltage"]

#: standard gravity, m/s^2
G = 9.80665

#: (SI unit, factor to SI) for each canonical spelling.  Letter case matters where an SI
#: prefix would change (M mega, m milli): 'mV' and 'MV', 'mg' and 'Mg', 'm' and 'M' differ.
UNIT_FACTORS: dict[str, tuple[str, float]] = {
    "m/s^2": ("m/s^2", 1.0),
    "mm/s^2": ("m/s^2", 1e-3),
    "cm/s^2": ("m/s^2", 1e-2),
    "um/s^2": ("m/s^2", 1e-6),
    "in/s^2": ("m/s^2", 0.0254),
    "ft/s^2": ("m/s^2", 0.3048),
    "Gal": ("m/s^2", 1e-2),
    "mGal": ("m/s^2", 1e-5),
    "g": ("m/s^2", G),
    "mg": ("m/s^2", 1e-3 * G),
    "ug": ("m/s^2", 1e-6 * G),
    "m/s": ("m/s", 1.0),
    "mm/s": ("m/s", 1e-3),
    "cm/s": ("m/s", 1e-2),
    "um/s": ("m/s", 1e-6),
    "in/s": ("m/s", 0.0254),
    "m": ("m", 1.0),
    "mm": ("m", 1e-3),
    "cm": ("m", 1e-2),
    "um": ("m", 1e-6),
    "in": ("m", 0.0254),
    "N": ("N", 1.0),
    "kN": ("N", 1e3),
    "MN": ("N", 1e6),
    "strain": ("strain", 1.0),
    "ustrain": ("strain", 1e-6),
    "rad": ("rad", 1.0),
    "mrad": ("rad", 1e-3),
    "urad": ("rad", 1e-6),
    "deg": ("rad", np.pi / 180.0),
    "degC": ("degC", 1.0),
    "Pa": ("Pa", 1.0),
    "kPa": ("Pa", 1e3),
    "MPa": ("Pa", 1e6),
    "": ("", 1.0),
}

#: other spellings -> canonical spelling (looked up after spaces, '²', '**', 'µ'/'μ' -> 'u'
#: and 's2' -> 's^2' are normalised; case-sensitive)
UNIT_ALIASES: dict[str, str] = {
    "ms^-2": "m/s^2", "m.s^-2": "m/s^2", "m*s^-2": "m/s^2", "m/sec^2": "m/s^2",
    "mms^-2": "mm/s^2", "cms^-2": "cm/s^2", "gal": "Gal", "G": "g", "mG": "mg", "uG": "ug",
    "m/sec": "m/s", "mm/sec": "mm/s", "ips": "in/s",
    "n": "N", "kn": "kN", "KN": "kN",
    "microstrain": "ustrain", "uε": "ustrain", "ue": "ustrain", "ustr": "ustrain",
    "um/m": "ustrain", "ε": "strain", "m/m": "strain", "mm/mm": "strain",
    "Rad": "rad", "mRad": "mrad",
    "°": "deg", "degrees": "deg", "degree": "deg", "Deg": "deg",
    "°C": "degC", "degc": "degC", "C": "degC", "DegC": "degC",
    "pa": "Pa", "kpa": "kPa",
    "none": "", "-": "", "1": "",
    "meter": "m", "metre": "m", "meters": "m", "metres": "m", "millimetre": "mm",
    "millimeter": "mm", "millimetres": "mm", "millimeters": "mm",
}

#: voltages (need a sensitivity) and their factor to V
VOLT_UNITS: dict[str, float] = {"V": 1.0, "mV": 1e-3, "uV": 1e-6}
_VOLT_ALIASES = {"v": "V", "volt": "V", "volts": "V", "Volt": "V", "Volts": "V", "mv": "mV",
                 "millivolt": "mV", "millivolts": "mV", "mvolts": "mV", "uv": "uV"}


def _normalise_spelling(unit) -> str:
    u = str(unit).strip().replace(" ", "").replace("²", "^2").replace("**", "^")
    u = u.replace("µ", "u").replace("μ", "u").replace("−", "-")
    if u.endswith("s2") and "/" in u and not u.endswith("^2"):
        u = u[:-1] + "^2"          # cm/s2 -> cm/s^2
    if u.startswith("(") and u.endswith(")"):
        u = u[1:-1]
    return u


def canonical_unit(unit) -> str:
    """The canonical spelling of ``unit`` (a key of UNIT_FACTORS or VOLT_UNITS).

    Letter case is kept where an SI prefix depends on it: ``'mV'`` is millivolt
    and ``'MV'`` is refused (megavolt), ``'mg'`` is milli-g and ``'Mg'`` refused,
    ``'m'`` is metre and ``'M'`` refused.  Spellings without that ambiguity are
    accepted in any case (``'STRAIN'``, ``'Volts'``, ``'DEG'``).

    Raises
    ------
    ValueError
        For a unit not understood, with the nearest unit when only the case differs.
    """
    if unit is None:
        raise ValueError(_unknown(unit))
    u = _normalise_spelling(unit)
    for table in (UNIT_FACTORS, VOLT_UNITS):
        if u in table:
            return u
    if u in UNIT_ALIASES:
        return UNIT_ALIASES[u]
    if u in _VOLT_ALIASES:
        return _VOLT_ALIASES[u]
    low = u.lower()
    # letters without a prefix ambiguity may come in any case
    words = {k.lower(): k for k in ("strain", "ustrain", "microstrain", "rad", "mrad", "deg",
                                    "degrees", "degc", "volt", "volts", "millivolt", "millivolts",
                                    "meter", "metre", "meters", "metres", "none", "gal")}
    if low in words:
        w = words[low]
        return UNIT_ALIASES.get(w, _VOLT_ALIASES.get(w, w if w in UNIT_FACTORS else
                                                      {"degc": "degC", "gal": "Gal"}.get(w, w)))
    near = [k for k in list(UNIT_FACTORS) + list(VOLT_UNITS) + list(UNIT_ALIASES)
            if k and k.lower() == low]
    if near:
        raise ValueError(f"unit {unit!r} is not understood: unit prefixes are case-sensitive "
                         f"(M mega, m milli; G is taken as g), so {unit!r} is not "
                         f"{near[0]!r}; write {near[0]!r} if that is meant")
    raise ValueError(_unknown(unit))


def normalise_unit(unit: str) -> str:
    """Canonical spelling of ``unit`` (see :func:`canonical_unit`); the input when unknown.

    ``'m/s²'``, ``'m s^-2'`` and ``'m/s2'`` -> ``'m/s^2'``; ``'µε'`` -> ``'ustrain'``.
    """
    try:
        return canonical_unit(unit)
    except ValueError:
        return _normalise_spelling(unit)


def is_voltage(unit: str) -> bool:
    """True for ``'V'``, ``'mV'`` or ``'uV'`` (any accepted spelling)."""
    return normalise_unit(unit) in VOLT_UNITS


def si_unit(unit: str) -> str:
    """SI unit that ``unit`` converts to; ValueError when it is not understood."""
    u = canonical_unit(unit)
    if u in VOLT_UNITS:
        return "m/s^2"
    return UNIT_FACTORS[u][0]


def _unknown(unit) -> str:
    known = sorted(k for k in UNIT_FACTORS if k)
    return (f"unit {unit!r} is not understood; use one of {', '.join(known)}, or 'V'/'mV' "
            "with a sensitivity (e.g. sensitivity='10 V/g')")


def parse_sensitivity(sensitivity) -> float:
    """Sensitivity in V per (m/s^2).

    Parameters
    ----------
    sensitivity : str or float
        ``'10 V/g'``, ``'100 mV/g'``, ``'1.02 V/(m/s^2)'``, ``'102 mV/(m/s^2)'``; a bare
        number is read as V/g.
    """
    if isinstance(sensitivity, (int, float, np.floating)) and not isinstance(sensitivity, bool):
        value, unit = float(sensitivity), "v/g"
    else:
        m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*(.*)", str(sensitivity))
        if not m:
            raise ValueError(f"sensitivity={sensitivity!r} is not understood; write e.g. '10 V/g' "
                             "or '102 mV/(m/s^2)'")
        try:
            value = float(m.group(1))
        except ValueError:
            raise ValueError(f"sensitivity={sensitivity!r}: {m.group(1)!r} is not a number") from None
        raw_unit = m.group(2).replace(" ", "")
        if raw_unit[:2] in ("MV", "Mv"):
            raise ValueError(f"sensitivity={sensitivity!r}: 'MV' would be megavolt (unit prefixes "
                             "are case-sensitive); write 'mV' for millivolt, e.g. '100 mV/g'")
        unit = raw_unit.lower().replace("(", "").replace(")", "") or "v/g"
        unit = unit.replace("m/s2", "m/s^2").replace("ms^-2", "m/s^2")
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"sensitivity={sensitivity!r} must be > 0")
    table = {"v/g": 1.0 / G, "mv/g": 1e-3 / G, "v/m/s^2": 1.0, "mv/m/s^2": 1e-3}
    if unit not in table:
        raise ValueError(f"sensitivity={sensitivity!r}: unit {unit!r} is not understood; use V/g, "
                         "mV/g, V/(m/s^2) or mV/(m/s^2)")
    return value * table[unit]


def to_si(values: np.ndarray, unit: str, sensitivity=None) -> tuple[np.ndarray, str]:
    """Convert ``values`` in ``unit`` to SI; returns ``(values_si, si_unit)``.

    Voltage channels (``'V'``, ``'mV'``) need ``sensitivity`` (see
    :func:`parse_sensitivity`) and become accelerations in m/s^2.
    """
    u = canonical_unit(unit)
    values = np.asarray(values, dtype=np.float64)
    if u in VOLT_UNITS:
        if sensitivity is None:
            raise ValueError(f"unit {unit!r} is a voltage: give the sensor sensitivity "
                             "(e.g. sensitivity='10 V/g') to convert it to m/s^2")
        return values * (VOLT_UNITS[u] / parse_sensitivity(sensitivity)), "m/s^2"
    si, factor = UNIT_FACTORS[u]
    return (values * factor if factor != 1.0 else values), si
