"""A direct finite-element train-track-bridge model (numpy and scipy only).

Independent of the toolkit's own simulator: nothing here imports the toolkit.  The
whole coupled system is integrated with Newmark's average-acceleration rule:

* the **deck**: Euler-Bernoulli beam elements (Hermite cubics, 2 DOF per node) on one
  deck line, or two deck lines A and B at ``y = -b`` and ``y = +b`` coupled across the
  width.  With ``s = (w_A + w_B) / 2`` and ``a = (w_B - w_A) / 2`` the section stores
  ``EI_s s''^2 / 2 + EI_a a''^2 / 2 + GJ (a' / b)^2 / 2`` per length: in-phase bending
  (``EI_s``), anti-phase bending of the two lines (``EI_a``) and St Venant torsion
  (``GJ``).  The section mass is ``mass`` kg/m spread uniformly across ``-b <= y <= b``
  (mean square of the anti-phase shape 1/3), counting the track laid on it.  Supports
  (two abutments, any intermediate piers) fix ``w`` of both lines;
* the **track**: each track is a rail beam (the rail pair, Hermite elements) on rail
  pads, sleeper masses every ``sleeper_spacing`` and ballast springs; on the bridge the
  ballast rests on the deck at the track's ``y`` (the deck displacement there is
  interpolated linearly between the two lines), on the approach embankments on both
  sides on an elastic foundation; the rail is clamped ``approach`` m beyond each
  abutment.  So each axle load is spread over several sleepers by the rail itself;
* the **vehicles**: moving forces; axle single/double oscillators; pitch-plane cars
  (body bounce and pitch, two bogies bounce and pitch, four wheelsets).  Every wheelset
  rests on a linearised Hertz contact spring on the rail (on rigid ground beyond the
  rail ends); a rail profile (irregularity, approach dip) enters the contact;
* **damping**: modal (the ratio of each structural mode below ``modal_band`` Hz set
  individually) plus the dampers of pads, ballast and suspensions; optionally growing
  with the running modal acceleration amplitude ``zeta_j = zeta0_j + c a_j`` with
  ``a_j = omega_j^2 sqrt(q_j^2 + (qdot_j / omega_j)^2)`` (shapes of max 1 on the deck);
* **per-mode stiffness change**: ``K' = K - M Phi diag(Delta) Phi^T M`` with
  ``Delta_j = omega_j^2 (1 - s_j^2) / m_j`` lowers mode j's frequency by the factor
  ``s_j`` and leaves the other modes as they are.

The system matrix is constant except for the moving contact springs: it is factorised
once (sparse LU, with the modal damping and stiffness terms as a low-rank Woodbury
correction), and the contact springs of the wheels are added at every step as a
rank-``n_wheels`` Woodbury update through the precomputed inverse restricted to the
contact DOFs.

Units SI; ``z`` up (a load deflects the deck to negative values); ``x`` along the
girder from the entry abutment of a train running ``x+``; ``y`` to the left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy import signal

__all__ = ["G", "Track", "Bridge", "Vehicle", "moving_forces", "double_oscillator",
           "single_oscillator", "pitch_plane_car", "SpeedProfile", "Passage", "Structure",
           "build_structure", "modes", "simulate", "hertz_stiffness", "fra_profile",
           "german_profile", "cosine_dip", "ambient", "sensor_chain", "hermite"]

G = 9.81
#: Hertz constant of a wheel on a rail, m / N^(2/3) (delta = C P^(2/3))
HERTZ_C = 4.38e-8


# ============================================================================ inputs
@dataclass(frozen=True)
class Track:
    """A ballasted track (the rail pair, pads, sleepers, ballast, embankment).

    ``kind='none'`` puts the loads directly on the deck (no rail): point loads.
    """

    kind: str = "ballasted"
    rail_EI: float = 1.28e7          # N m^2, two UIC60 rails
    rail_mass: float = 120.0         # kg/m, two rails
    sleeper_spacing: float = 0.6     # m
    sleeper_mass: float = 300.0      # kg (one sleeper)
    pad_k: float = 3.0e8             # N/m per sleeper (two pads)
    pad_c: float = 4.0e4             # N s/m per sleeper
    ballast_k: float = 1.2e8         # N/m per sleeper, on the deck
    ballast_c: float = 6.0e4         # N s/m per sleeper
    embankment_k: float = 8.0e7      # N/m per sleeper, ballast and subgrade of the approach
    embankment_c: float = 6.0e4      # N s/m per sleeper
    approach: float = 12.0           # m of rail on the embankment beyond each abutment
    hanging: tuple = ()              # ((x_lo, x_hi, factor), ...): ballast stiffness x factor


@dataclass(frozen=True)
class Bridge:
    """The girder: spans, section, deck lines, damping, tracks.

    ``tracks`` are the y of the tracks laid on the deck (their mass is part of
    ``mass``); ``lines`` 1 (one deck line at y = 0) or 2 (A at -b, B at +b).
    """

    spans: tuple = (15.0,)
    mass: float = 12000.0            # kg/m of the whole section (deck, ballast, track)
    EI_s: float = 8.6e9              # N m^2, in-phase bending
    EI_a: float = 0.0                # N m^2, anti-phase bending of the two lines
    GJ: float = 0.0                  # N m^2, torsion
    half_width: float = 1.4          # m
    lines: int = 2
    tracks: tuple = (-1.4, 1.4)      # y of each track, m
    track: Track = field(default_factory=Track)
    element: float = 0.3             # m, element length (deck and rail)
    damping: tuple = (0.015, 0.02, 0.018, 0.012)   # ratios of the lowest modes
    damping_other: float = 0.02      # ratio of the other modes below modal_band
    modal_band: float = 60.0         # Hz
    frequency_scale: tuple = ()      # ((mode index, factor), ...): per-mode stiffness change
    extra_mode: tuple = ()           # ((mode index, new frequency Hz, zeta), ...)

    @property
    def length(self) -> float:
        return float(sum(self.spans))


@dataclass(frozen=True)
class Vehicle:
    """One vehicle: its DOFs (mass, damping, stiffness matrices), gravity, and the
    contacts (vehicle DOF, offset m behind the front axle (<= 0)) or, for moving forces,
    ``forces`` ((offset, load N), ...)."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    contacts: tuple = ()             # ((dof, offset, static load N), ...)
    forces: tuple = ()               # ((offset, load N), ...)
    contact_k: tuple = ()            # per contact: stiffness N/m (None: Hertz)
    contact_c: tuple = ()            # per contact: damping N s/m

    @property
    def n(self) -> int:
        return self.M.shape[0]


def hertz_stiffness(axle_load: float) -> float:
    """Linearised Hertz stiffness of one axle (two wheels), N/m."""
    p = max(axle_load / 2.0, 1.0)
    return 2.0 * 1.5 * p ** (1.0 / 3.0) / HERTZ_C


def moving_forces(offsets, loads) -> Vehicle:
    z = np.zeros((0, 0))
    return Vehicle(z, z, z, forces=tuple((float(o), float(p)) for o, p in zip(offsets, loads)))


def single_oscillator(offset, mass, k, c) -> Vehicle:
    """A sprung mass on a spring-damper that touches the rail (or deck) directly."""
    M = np.array([[mass]])
    z = np.zeros((1, 1))
    return Vehicle(M, z, z, contacts=((0, float(offset), mass * G),), contact_k=(float(k),),
                   contact_c=(float(c),))


def double_oscillator(offset, sprung, unsprung, k, c) -> Vehicle:
    """Sprung mass on a spring-damper over an unsprung mass on a Hertz contact."""
    M = np.diag([sprung, unsprung])
    K = k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    C = c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    P = (sprung + unsprung) * G
    return Vehicle(M, C, K, contacts=((1, float(offset), P),), contact_k=(hertz_stiffness(P),),
                   contact_c=(0.0,))


def pitch_plane_car(centre, car_body_mass, car_body_pitch_inertia, bogie_mass,
                    bogie_pitch_inertia, wheelset_mass, primary_stiffness_per_wheelset,
                    primary_damping_per_wheelset, secondary_stiffness_per_bogie,
                    secondary_damping_per_bogie, half_bogie_distance, half_wheelbase) -> Vehicle:
    """Car body (z, pitch), two bogies (z, pitch), four wheelsets (z): 10 DOF.

    DOFs ``[zc, tc, z1, t1, z2, t2, w1, w2, w3, w4]``; pitch positive nose up (the
    point at ``+d`` ahead of a centre rises by ``d t``); bogie 1 and wheelsets 1, 2 ahead.
    """
    a, b = half_bogie_distance, half_wheelbase
    M = np.diag([car_body_mass, car_body_pitch_inertia, bogie_mass, bogie_pitch_inertia,
                 bogie_mass, bogie_pitch_inertia] + [wheelset_mass] * 4)
    K = np.zeros((10, 10))
    C = np.zeros((10, 10))
    for i, d in enumerate((a, -a)):           # secondary: body point over bogie i
        g = np.zeros(10)
        g[0], g[1], g[2 + 2 * i] = 1.0, d, -1.0
        K += secondary_stiffness_per_bogie * np.outer(g, g)
        C += secondary_damping_per_bogie * np.outer(g, g)
    for i in range(2):                        # primary: bogie point over wheelset
        for j, d in enumerate((b, -b)):
            g = np.zeros(10)
            g[2 + 2 * i], g[3 + 2 * i], g[6 + 2 * i + j] = 1.0, d, -1.0
            K += primary_stiffness_per_wheelset * np.outer(g, g)
            C += primary_damping_per_wheelset * np.outer(g, g)
    axle = (car_body_mass / 4 + bogie_mass / 2 + wheelset_mass) * G
    offs = (centre + a + b, centre + a - b, centre - a + b, centre - a - b)
    return Vehicle(M, C, K, contacts=tuple((6 + j, float(o), axle) for j, o in enumerate(offs)),
                   contact_k=(hertz_stiffness(axle),) * 4, contact_c=(0.0,) * 4)


@dataclass(frozen=True)
class SpeedProfile:
    """Speed of the train: ``v0`` until the front axle reaches the entry abutment, then a
    constant ``acceleration`` (m/s^2), never below ``v_min`` m/s."""

    v0: float
    acceleration: float = 0.0
    v_min: float = 1.0

    def distance(self, tau):
        """Distance run by the front axle after the entry (tau s after it, may be < 0)."""
        tau = np.asarray(tau, float)
        a, v0 = self.acceleration, self.v0
        out = v0 * tau
        pos = tau > 0
        if a != 0.0:
            t_lim = (self.v_min - v0) / a if a < 0 else np.inf
            tt = np.minimum(tau[pos], t_lim)
            d = v0 * tt + 0.5 * a * tt ** 2
            d = d + np.where(tau[pos] > t_lim, self.v_min * (tau[pos] - tt), 0.0)
            out[pos] = d
        return out

    def speed(self, tau):
        tau = np.asarray(tau, float)
        return np.where(tau > 0, np.maximum(self.v0 + self.acceleration * np.maximum(tau, 0),
                                            self.v_min), self.v0)


@dataclass(frozen=True)
class Passage:
    """One crossing: the vehicles, the speed, the entry time, the direction, the track."""

    vehicles: tuple
    speed: SpeedProfile
    t_entry: float
    direction: str = "x+"
    track: int = 0                   # index into Bridge.tracks
    profile: object = None           # callable r(x) m (rail top, up positive) or None
    amplitude_coefficient: float = 0.0   # (m/s^2)^-1: zeta = zeta0 + c a
    load_scale: float = 1.0


# ============================================================================ elements
def hermite(xi, h):
    """Hermite cubic shape functions and their second derivatives at ``xi`` in [0, 1]."""
    xi = np.asarray(xi, float)
    N = np.stack([1 - 3 * xi ** 2 + 2 * xi ** 3, h * (xi - 2 * xi ** 2 + xi ** 3),
                  3 * xi ** 2 - 2 * xi ** 3, h * (-xi ** 2 + xi ** 3)], axis=-1)
    return N


def _beam_matrices(h):
    """Element bending (EI = 1), consistent mass (m = 1) and 'string' (int N'N') matrices."""
    kb = np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                   [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]]) / h ** 3
    mb = np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                   [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]]) * h / 420
    kg = np.array([[36, 3 * h, -36, 3 * h], [3 * h, 4 * h * h, -3 * h, -h * h],
                   [-36, -3 * h, 36, -3 * h], [3 * h, -h * h, -3 * h, 4 * h * h]]) / (30 * h)
    return kb, mb, kg


class _Builder:
    def __init__(self):
        self.rows, self.cols, self.k, self.m, self.c = [], [], [], [], []

    def add(self, idx, K=None, M=None, C=None):
        idx = np.asarray(idx)
        r, c = np.meshgrid(idx, idx, indexing="ij")
        n = r.size
        self.rows.append(r.ravel())
        self.cols.append(c.ravel())
        z = np.zeros(n)
        self.k.append(z if K is None else np.asarray(K, float).ravel())
        self.m.append(z if M is None else np.asarray(M, float).ravel())
        self.c.append(z if C is None else np.asarray(C, float).ravel())

    def spring(self, idx, w, k, c=0.0):
        w = np.asarray(w, float)
        o = np.outer(w, w)
        self.add(idx, K=k * o, C=c * o)

    def matrices(self, n):
        r, c = np.concatenate(self.rows), np.concatenate(self.cols)
        out = []
        for v in (self.m, self.c, self.k):
            out.append(sp.csr_matrix((np.concatenate(v), (r, c)), shape=(n, n)))
        return out


@dataclass
class Structure:
    """The assembled bridge and tracks (free DOFs only)."""

    bridge: Bridge
    M: sp.csr_matrix
    C: sp.csr_matrix
    K: sp.csr_matrix
    n: int
    deck_x: np.ndarray
    rail_x: list
    deck_dof: np.ndarray             # (n_nodes, lines, 2) -> free index or -1
    rail_dof: list                   # per track (n_rail_nodes, 2) -> free index or -1
    sleeper_dof: list

    def deck_vector(self, x, y, second=False):
        """Row vector (dense n) of deck ``w`` at (x, y): Hermite along x, linear across."""
        return self._vector(self.deck_x, self.deck_dof, x, self._line_weights(y))

    def _line_weights(self, y):
        if self.bridge.lines == 1:
            return np.array([1.0])
        b = self.bridge.half_width
        return np.array([(b - y) / (2 * b), (b + y) / (2 * b)])

    def _vector(self, xs, dof, x, lw):
        idx, w = self.point(xs, dof, x, lw)
        v = np.zeros(self.n)
        np.add.at(v, idx[idx >= 0], w[idx >= 0])
        return v

    def point(self, xs, dof, x, lw):
        """(indices, weights) of the displacement at x (rail or deck), -1 for fixed DOFs."""
        h = xs[1] - xs[0]
        e = int(np.clip(np.floor((x - xs[0]) / h), 0, len(xs) - 2))
        xi = (x - xs[e]) / h
        N = hermite(xi, h)
        idx, w = [], []
        for line, lwt in enumerate(lw):
            for k, (node, d) in enumerate(((e, 0), (e, 1), (e + 1, 0), (e + 1, 1))):
                idx.append(dof[node, line, d] if dof.ndim == 3 else dof[node, d])
                w.append(N[k] * lwt)
        return np.array(idx), np.array(w)


def _section(br: Bridge, deck_mass: float, track_points):
    """Section mass (lines x lines) of the deck alone, so that the deck plus the track
    masses concentrated at ``track_points`` (y, kg/m) is the uniform section ``br.mass``."""
    if br.lines == 1:
        return np.array([[deck_mass]])
    b = br.half_width
    # in-phase total br.mass, anti-phase br.mass / 3, no s-a coupling (uniform section)
    want = np.array([[br.mass, 0.0], [0.0, br.mass / 3.0]])
    T = np.array([[1.0, -1.0], [1.0, 1.0]])       # [w_A, w_B] = T [s, a]
    have = np.zeros((2, 2))
    for y, mt in track_points:
        u = np.array([1.0, y / b])
        have += mt * np.outer(u, u)
    Msa = want - have                              # deck mass in (s, a)
    Ti = np.linalg.inv(T)
    return Ti.T @ Msa @ Ti


def build_structure(br: Bridge, track: int | None = None) -> Structure:
    """Assemble the deck and the track(s) (``track``: only that track of ``br.tracks``
    is modelled as rail, pads and sleepers; the other tracks count in the deck's uniform
    section mass); supports and rail clamps removed."""
    h = br.element
    L = br.length
    ne = int(round(L / h))
    if abs(ne * h - L) > 1e-9:
        raise ValueError(f"spans={br.spans}: the girder length {L} m must be a multiple of "
                         f"element={h} m")
    nl = br.lines
    deck_x = np.arange(ne + 1) * h
    ndeck = (ne + 1) * nl * 2
    full = np.arange(ndeck).reshape(ne + 1, 2, nl).transpose(0, 2, 1)   # (node, line, dof)
    kb, mb, kg = _beam_matrices(h)
    tr = br.track
    has_track = tr.kind != "none"
    per_len = (tr.rail_mass + tr.sleeper_mass / tr.sleeper_spacing) if has_track else 0.0
    ys = br.tracks if track is None else (br.tracks[track],)
    Ms = _section(br, br.mass, [(y, per_len) for y in ys] if has_track else [])
    if nl == 1:
        Es = np.array([[br.EI_s]])
        Gs = np.array([[0.0]])
        if has_track:
            Ms = np.array([[br.mass - per_len * len(ys)]])
    else:
        b = br.half_width
        Es = br.EI_s / 4 * np.array([[1, 1], [1, 1.0]]) + br.EI_a / 4 * np.array([[1, -1], [-1, 1.0]])
        Gs = br.GJ / (4 * b * b) * np.array([[1, -1], [-1, 1.0]])
    B = _Builder()
    for e in range(ne):
        idx = np.concatenate([full[e, :, 0], full[e, :, 1], full[e + 1, :, 0], full[e + 1, :, 1]])
        B.add(idx, K=np.kron(kb, Es) + np.kron(kg, Gs), M=np.kron(mb, Ms))
    n = ndeck
    fixed = set()
    xs_sup = np.concatenate([[0.0], np.cumsum(br.spans)])
    for xsup in xs_sup:
        node = int(round(xsup / h))
        for line in range(nl):
            fixed.add(full[node, line, 0])
    rail_full, sleeper_full, rail_xs = [], [], []
    if has_track:
        A = tr.approach
        nr = int(round((L + 2 * A) / h))
        rx = -A + np.arange(nr + 1) * h
        for y in ys:
            rdof = n + np.arange((nr + 1) * 2).reshape(nr + 1, 2)
            n += (nr + 1) * 2
            for e in range(nr):
                idx = np.concatenate([rdof[e], rdof[e + 1]])
                B.add(idx, K=tr.rail_EI * kb, M=tr.rail_mass * mb)
            for d in (0, 1):
                fixed.add(rdof[0, d])
                fixed.add(rdof[-1, d])
            ks = int(math.ceil((-A + 0.5 * tr.sleeper_spacing) / tr.sleeper_spacing - 0.5))
            sdofs = []
            xs = 0.5 * tr.sleeper_spacing + tr.sleeper_spacing * np.arange(ks, ks + 10000)
            xs = xs[(xs > -A + 1e-9) & (xs < L + A - 1e-9)]
            lw = (np.array([1.0]) if nl == 1 else
                  np.array([(br.half_width - y) / (2 * br.half_width),
                            (br.half_width + y) / (2 * br.half_width)]))
            for xsl in xs:
                s = n
                n += 1
                sdofs.append(s)
                B.add([s], M=[[tr.sleeper_mass]])
                rn = int(round((xsl - rx[0]) / h))
                B.spring([rdof[rn, 0], s], [1.0, -1.0], tr.pad_k, tr.pad_c)
                fac = 1.0
                for lo, hi, f in tr.hanging:
                    if lo <= xsl <= hi:
                        fac = f
                if 0.0 < xsl < L:
                    dn = int(round(xsl / h))
                    idx = [s] + [full[dn, line, 0] for line in range(nl)]
                    B.spring(idx, np.concatenate([[1.0], -lw]), fac * tr.ballast_k,
                             fac * tr.ballast_c)
                else:
                    B.spring([s], [1.0], fac * tr.embankment_k, fac * tr.embankment_c)
            rail_full.append(rdof)
            sleeper_full.append(np.array(sdofs))
            rail_xs.append(rx)
    M, C, K = B.matrices(n)
    keep = np.array([i for i in range(n) if i not in fixed])
    remap = -np.ones(n, int)
    remap[keep] = np.arange(keep.size)
    sub = lambda A_: A_[keep][:, keep].tocsr()
    return Structure(br, sub(M), sub(C), sub(K), int(keep.size), deck_x, rail_xs,
                     remap[full], [remap[r] for r in rail_full], [remap[s] for s in sleeper_full])


def modes(st: Structure, fmax: float | None = None, n: int = 20):
    """Natural frequencies (Hz), shapes (n_dof, k, max |deck w| = 1) and modal masses of
    the structure (no vehicles, no modal stiffness change), lowest first."""
    k = min(n, st.n - 2)
    # a fixed start vector: the same shapes (to the last bit) on every run
    v0 = np.linspace(1.0, 2.0, st.n)
    w2, phi = spla.eigsh(st.K.tocsc(), k=k, M=st.M.tocsc(), sigma=-1.0, which="LM", v0=v0)
    order = np.argsort(w2)
    w2, phi = w2[order], phi[:, order]
    f = np.sqrt(np.maximum(w2, 0)) / (2 * np.pi)
    wdofs = st.deck_dof[:, :, 0].ravel()
    wdofs = wdofs[wdofs >= 0]
    for j in range(phi.shape[1]):
        col = phi[wdofs, j]
        i = np.argmax(np.abs(col))
        phi[:, j] /= col[i]
    mm = np.einsum("ij,ij->j", phi, st.M @ phi)
    if fmax is not None:
        keep = f <= fmax
        f, phi, mm = f[keep], phi[:, keep], mm[keep]
    return f, phi, mm


def _modal_terms(st: Structure):
    """Modal damping and per-mode stiffness change as B diag(.) B^T with B = M Phi / m."""
    br = st.bridge
    f, phi, mm = modes(st, fmax=br.modal_band, n=40)
    zeta = np.array([br.damping[j] if j < len(br.damping) else br.damping_other
                     for j in range(f.size)])
    w = 2 * np.pi * f
    wk = w.copy()
    for j, s in br.frequency_scale:
        wk[j] = w[j] * s
    for j, fnew, z in br.extra_mode:
        wk[j] = 2 * np.pi * fnew
        zeta[j] = z
    Bm = np.asarray(st.M @ phi) / mm           # n x r
    dk = mm * (wk ** 2 - w ** 2)               # K' = K + B diag(dk) B^T
    dc = 2 * zeta * wk * mm                    # C = B diag(dc) B^T
    return {"f": f, "f_loaded": wk / (2 * np.pi), "phi": phi, "mm": mm, "zeta": zeta,
            "B": Bm, "dk": dk, "dc": dc, "w": wk}


# ============================================================================ profiles
def _sample_psd(S, x, seed, wavelengths=(0.5, 80.0), n=2000):
    rng = np.random.default_rng(seed)
    om = np.linspace(2 * np.pi / wavelengths[1], 2 * np.pi / wavelengths[0], n)
    dOm = om[1] - om[0]
    amp = np.sqrt(2 * S(om) * dOm)
    ph = rng.uniform(0, 2 * np.pi, n)
    x = np.asarray(x, float)
    out = np.zeros_like(x)
    for i0 in range(0, n, 200):
        out += np.cos(np.outer(x, om[i0:i0 + 200]) + ph[i0:i0 + 200]) @ amp[i0:i0 + 200]
    return out


def fra_profile(x, seed, cls=4, wavelengths=(0.5, 80.0)):
    """FRA vertical profile (class 1-6) sampled at ``x`` m, m."""
    Av = {1: 1.2107, 2: 1.0181, 3: 0.6816, 4: 0.5376, 5: 0.2095, 6: 0.0339}[cls]
    Oc = 0.8245

    def S(om):   # cm^2/(rad/m) -> m^2/(rad/m)
        return 0.25 * Av * Oc ** 2 / (om ** 2 * (om ** 2 + Oc ** 2)) * 1e-4
    return _sample_psd(S, x, seed, wavelengths)


def german_profile(x, seed, high=False, wavelengths=(0.5, 80.0)):
    Av = 1.080e-6 if high else 4.032e-7
    Oc, Or = 0.8246, 0.0206

    def S(om):
        return Av * Oc ** 2 / ((om ** 2 + Or ** 2) * (om ** 2 + Oc ** 2))
    return _sample_psd(S, x, seed, wavelengths)


def cosine_dip(centre, depth, length):
    """A cosine dip of the rail top (r <= 0), m."""
    def r(x):
        x = np.asarray(x, float)
        u = (x - centre) / length
        return np.where(np.abs(u) < 0.5, -0.5 * depth * (1 + np.cos(2 * np.pi * u)), 0.0)
    return r


class _Profile:
    """A sampled profile (m) with its slope, linear interpolation."""

    def __init__(self, func, lo, hi, dx=0.05):
        self.x = np.arange(lo, hi + dx, dx)
        self.r = np.asarray(func(self.x), float) if func is not None else np.zeros_like(self.x)
        self.s = np.gradient(self.r, self.x)

    def __call__(self, x):
        return np.interp(x, self.x, self.r), np.interp(x, self.x, self.s)


# ============================================================================ simulation
def _solver(A_sp, Bm, D):
    """x -> (A + Bm diag(D) Bm^T)^-1 x with A sparse (LU once), Bm n x r."""
    lu = spla.splu(A_sp.tocsc())
    if Bm is None or Bm.shape[1] == 0:
        return lu.solve
    Y = lu.solve(np.asfortranarray(Bm))
    YD = Y * D
    cap = np.eye(Bm.shape[1]) + Bm.T @ YD
    capinv = np.linalg.inv(cap)
    BT = np.ascontiguousarray(Bm.T)

    def solve(x):
        y = lu.solve(x)
        if y.ndim == 1:
            return y - YD @ (capinv @ (BT @ y))
        return y - YD @ (capinv @ (BT @ y))
    return solve


def simulate(bridge: Bridge, passage: Passage, *, duration: float, dt: float = 1.0 / 512,
             sensors=(), run_in: float = 1.0, structure: Structure | None = None,
             modal=None, displacement: bool = False):
    """Integrate one passage; return ``(t, outputs)`` with outputs (n_sensors, n_steps)
    the deck accelerations (m/s^2) (or displacements, m) at ``sensors`` ((x, y), ...),
    sampled every ``dt`` from t = 0 (the run-in before t = 0 is discarded).  Also returns
    a dict with the vehicle DOF accelerations and the modal amplitude history."""
    st = structure if structure is not None else build_structure(bridge, passage.track)
    md = modal if modal is not None else _modal_terms(st)
    ns = st.n
    vehicles = passage.vehicles
    nv = sum(v.n for v in vehicles)
    n = ns + nv
    # ------------------------------------------------ assemble structure + vehicles
    blocks_M, blocks_C, blocks_K = [st.M], [st.C], [st.K]
    for v in vehicles:
        if v.n:
            blocks_M.append(sp.csr_matrix(v.M))
            blocks_C.append(sp.csr_matrix(v.C))
            blocks_K.append(sp.csr_matrix(v.K))
    M = sp.block_diag(blocks_M, format="csr")
    Csp = sp.block_diag(blocks_C, format="csr")
    Ksp = sp.block_diag(blocks_K, format="csr")
    Bm = np.zeros((n, md["B"].shape[1]))
    Bm[:ns] = md["B"]
    dc, dk = md["dc"], md["dk"]
    # gravity and contacts
    Fg = np.zeros(n)
    wheels, forces = [], []      # wheels: (global dof, offset, k, c); forces: (offset, P)
    off = ns
    sc = passage.load_scale
    for v in vehicles:
        if v.n:
            Fg[off:off + v.n] = -np.diag(v.M) * G * sc
            if v.M.shape[0] == 10:
                Fg[off + 1] = 0.0
                Fg[off + 3] = 0.0
                Fg[off + 5] = 0.0
            for (dof, o, P), kc, cc in zip(v.contacts, v.contact_k, v.contact_c):
                wheels.append((off + dof, o, kc, cc))
        for o, P in v.forces:
            forces.append((o, P * sc))
        off += v.n
    nw = len(wheels)
    w_dof = np.array([w[0] for w in wheels], int)
    w_off = np.array([w[1] for w in wheels])
    w_k = np.array([w[2] for w in wheels])
    w_c = np.array([w[3] for w in wheels])
    f_off = np.array([f[0] for f in forces])
    f_P = np.array([f[1] for f in forces])
    # ------------------------------------------------ the surface the wheels run on
    br = st.bridge
    L = br.length
    y_tr = br.tracks[passage.track] if br.track.kind != "none" else br.tracks[passage.track]
    if br.track.kind != "none":
        sx, sdof, slw = st.rail_x[0], st.rail_dof[0][:, None, :], \
            np.array([1.0])
        lo_x, hi_x = sx[0], sx[-1]
    else:
        sx, sdof, slw = st.deck_x, st.deck_dof, st._line_weights(y_tr)
        lo_x, hi_x = 0.0, L
    surf_idx = np.unique(sdof[sdof >= 0])
    # contact set: surface DOFs + wheel DOFs
    cset = np.concatenate([surf_idx, w_dof])
    pos_in_c = -np.ones(n, int)
    pos_in_c[cset] = np.arange(cset.size)
    # ------------------------------------------------ Newmark constants
    a0, a1, a2 = 4 / dt ** 2, 2 / dt, 4 / dt
    S_sp = (Ksp + a1 * Csp + a0 * M).tocsc()
    D = dk + a1 * dc
    solve = _solver(S_sp, Bm, D)
    if nw:
        E = np.zeros((n, cset.size))
        E[cset, np.arange(cset.size)] = 1.0
        Gc = solve(E)[cset]          # n_c x n_c: S0^-1 restricted to the contact DOFs
    # ------------------------------------------------ kinematics
    t0 = -run_in
    nsteps = int(round((duration - t0) / dt)) + 1
    t = t0 + dt * np.arange(nsteps)
    s_front = passage.speed.distance(t - passage.t_entry)
    sign = 1.0 if passage.direction == "x+" else -1.0
    x_of = (lambda s: s) if sign > 0 else (lambda s: L - s)
    prof = _Profile(passage.profile, min(lo_x, -200.0) - 400, max(hi_x, L + 200) + 400)
    vel = passage.speed.speed(t - passage.t_entry)

    # element table of the surface: global indices (ne, 4 * lines) and line weights
    hs = sx[1] - sx[0]
    ne_s = len(sx) - 1
    etab = np.zeros((ne_s, 4 * slw.size), int)
    ewt = np.zeros(4 * slw.size)
    for line in range(slw.size):
        for kk, (dn, d) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
            etab[:, line * 4 + kk] = sdof[np.arange(ne_s) + dn, line, d]
            ewt[line * 4 + kk] = slw[line]

    def surface(x):
        """(global idx (k, 4 lines) with -1 for fixed/off, weights (k, 4 lines))."""
        x = np.asarray(x, float)
        on = (x > lo_x) & (x < hi_x)
        e = np.clip(np.floor((x - sx[0]) / hs).astype(int), 0, ne_s - 1)
        N = hermite((x - sx[e]) / hs, hs)                   # (k, 4)
        wts = np.tile(N, (1, slw.size)) * ewt
        idx = etab[e].copy()
        bad = (idx < 0) | ~on[:, None]
        idx[bad] = -1
        wts[bad] = 0.0
        return idx, wts

    zero_c = 0   # a harmless contact-set position for unused entries (weight 0)

    def contact_geometry(k):
        x = x_of(s_front[k] + w_off)
        gi, gw = surface(x)
        idx = np.empty((nw, 1 + gi.shape[1]), int)
        wts = np.empty((nw, 1 + gi.shape[1]))
        idx[:, 0] = pos_in_c[w_dof]
        wts[:, 0] = 1.0
        idx[:, 1:] = np.where(gi >= 0, pos_in_c[np.maximum(gi, 0)], zero_c)
        wts[:, 1:] = -gw
        r, sl = prof(x)
        return idx, wts, r, sl * (vel[k] * sign)

    def force_vector(k):
        F = Fg.copy()
        if f_P.size:
            gi, gw = surface(x_of(s_front[k] + f_off))
            ok = gi >= 0
            np.add.at(F, gi[ok], -(f_P[:, None] * gw)[ok])
        return F

    def contact_dense(idx, wts):
        """U (n x nw) dense from contact-set indices and weights."""
        U = np.zeros((n, nw))
        for i in range(nw):
            np.add.at(U[:, i], cset[idx[i]], wts[i])
        return U

    # ------------------------------------------------ static start
    F = force_vector(0)
    Ks = (Ksp.toarray() + (Bm * dk) @ Bm.T)
    if nw:
        idx, wts, r, rd = contact_geometry(0)
        U = contact_dense(idx, wts)
        Ks += (U * w_k) @ U.T
        F = F + U @ (w_k * r)
    u = np.linalg.solve(Ks, F)
    v = np.zeros(n)
    a = np.zeros(n)
    # outputs
    out_rows = [st.deck_vector(x, y) for x, y in sensors]
    O = sp.csr_matrix(np.array(out_rows)) if out_rows else sp.csr_matrix((0, n))
    if O.shape[1] < n:
        O = sp.hstack([O, sp.csr_matrix((O.shape[0], n - O.shape[1]))]).tocsr()
    first = int(round(-t0 / dt))
    nout = nsteps - first
    Y = np.zeros((O.shape[0], nout))
    veh_acc = np.zeros((nv, nout))
    phi = md["phi"]
    PhiT_M = np.zeros((phi.shape[1], n))
    PhiT_M[:, :ns] = (st.M @ phi).T
    mm, wj = md["mm"], md["w"]
    zeta0 = md["zeta"]
    coef = passage.amplitude_coefficient
    amp_hist = np.zeros((phi.shape[1], nout)) if coef else None
    if first == 0:
        Y[:, 0] = (O @ u) if displacement else (O @ a)
    keff = w_k + a1 * w_c
    for k in range(1, nsteps):
        F = force_vector(k)
        if coef:
            q = PhiT_M @ u / mm
            qd = PhiT_M @ v / mm
            amp = wj ** 2 * np.sqrt(q ** 2 + (qd / wj) ** 2)
            dz = np.minimum(zeta0 + coef * amp, 0.99) - zeta0
            F -= Bm @ (2 * dz * wj * mm * qd)
            if k - first >= 0:
                amp_hist[:, k - first] = amp
        hist_v = a1 * u + v
        rhs = F + M @ (a0 * u + a2 * v + a) + Csp @ hist_v + Bm @ (dc * (Bm.T @ hist_v))
        if nw:
            idx, wts, r, rd = contact_geometry(k)
            # contact damping history term, profile loads
            ci = cset[idx]
            g_hist = np.einsum("ia,ia->i", wts, hist_v[ci])
            load = w_c * g_hist + w_k * r + w_c * rd
            np.add.at(rhs, ci.ravel(), (wts * load[:, None]).ravel())
            x0 = solve(rhs)
            g = np.einsum("ia,ia->i", wts, x0[ci])
            Gsub = Gc[idx[:, :, None, None], idx[None, None, :, :]]
            A = np.diag(1.0 / keff) + np.einsum("ia,iajb,jb->ij", wts, Gsub, wts)
            yv = np.linalg.solve(A, g)
            z = np.zeros(n)
            np.add.at(z, ci.ravel(), (wts * yv[:, None]).ravel())
            un = x0 - solve(z)
        else:
            un = solve(rhs)
        an = a0 * (un - u) - a2 * v - a
        v = v + 0.5 * dt * (a + an)
        u, a = un, an
        j = k - first
        if j >= 0:
            Y[:, j] = (O @ u) if displacement else (O @ a)
            veh_acc[:, j] = a[ns:]
    extra = {"vehicle_acceleration": veh_acc, "amplitude": amp_hist, "modes": md}
    return t[first:], Y, extra


# ============================================================================ ambient
def ambient(bridge: Bridge, sensors, *, duration=600.0, fs=512.0, rms=1.0e-3, seed=0,
            structure=None):
    """Ambient deck accelerations at ``sensors`` by modal superposition of the FE modes
    below ``modal_band``: independent white forces at every deck node of every line,
    exact frequency response per mode (a stationary, circular record); scaled to a mean
    channel RMS of ``rms`` m/s^2.  Returns (n_sensors, n) at ``fs``."""
    st = structure if structure is not None else build_structure(bridge)
    md = _modal_terms(st)
    rng = np.random.default_rng(seed)
    nt = int(round(duration * fs))
    wdofs = st.deck_dof[:, :, 0].ravel()
    wdofs = wdofs[wdofs >= 0]
    phi = md["phi"]
    nf = nt // 2 + 1
    om = 2 * np.pi * np.fft.rfftfreq(nt, 1 / fs)
    out = np.zeros((len(sensors), nf), complex)
    rows = np.array([st.deck_vector(x, y) for x, y in sensors])
    shapes = rows @ phi                      # n_sensors x r
    for j in range(phi.shape[1]):
        # modal force spectrum: sum of independent white nodal forces times the shape
        wgt = np.sqrt(np.sum(phi[wdofs, j] ** 2))
        Fj = (rng.standard_normal(nf) + 1j * rng.standard_normal(nf)) * wgt
        wj, zj, mj = md["w"][j], md["zeta"][j], md["mm"][j]
        H = -om ** 2 / (mj * (wj ** 2 - om ** 2 + 2j * zj * wj * om))
        out += np.outer(shapes[:, j], H * Fj)
    y = np.fft.irfft(out, n=nt, axis=1)
    y *= rms / np.sqrt(np.mean(y ** 2))
    return y


# ============================================================================ sensors
def sensor_chain(clean, fs_in, fs_out, rng, *, noise_fraction=0.03, noise_floor=5e-4,
                 highpass_hz=0.15, offset_std=5e-4, invert=()):
    """The measurement chain of every channel: sensor noise (``noise_fraction`` of the
    channel's RMS, at least ``noise_floor``), a first-order high-pass at ``highpass_hz``
    (AC coupling), an anti-alias low-pass (Butterworth order 6 at 0.4 ``fs_out``),
    decimation to ``fs_out`` and a DC offset of the acquisition; channels in ``invert``
    change sign (a sensor mounted upside down).  Returns (data, noise std per channel)."""
    x = np.array(clean, float)
    rms = np.sqrt(np.mean(x ** 2, axis=1))
    std = np.maximum(noise_fraction * rms, noise_floor)
    x = x + std[:, None] * rng.standard_normal(x.shape)
    b, a = signal.butter(1, highpass_hz, btype="highpass", fs=fs_in)
    x = signal.lfilter(b, a, x, axis=1)
    q = int(round(fs_in / fs_out))
    if q > 1:
        sos = signal.butter(6, 0.4 * fs_out, output="sos", fs=fs_in)
        x = signal.sosfilt(sos, x, axis=1)[:, ::q]
    x = x + offset_std * rng.standard_normal((x.shape[0], 1))
    for i in invert:
        x[i] = -x[i]
    return x, std
