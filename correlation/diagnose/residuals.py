"""A model's prediction of the test modes, its pairing with them and the normalised residuals.

:class:`Prediction` holds the model's complex modes in the search band at the test DOFs and at
the sensors; :func:`pair_prediction` pairs test and model modes (MAC with a frequency penalty,
Hungarian assignment); :func:`residuals` turns a paired prediction into the four normalised
residuals per test mode that every likelihood of the diagnosis is made of (frequency, damping,
``√(1 − MAC)``, participation), and their robust (Student-t) pseudo-residuals.

**Close modes.** Model modes closer than the test separates (:func:`mode_clusters`: adjacent
modes less than :data:`CLUSTER_SIGMA` standard deviations of the difference of the identified
frequencies there apart, that σ holding the modes' half-power overlap through the observations'
overlap floor) are compared as one subspace: an identification returns any two combinations of
a pair it cannot separate, and a model whose pair is a little less or more split rotates its
shapes within that span, neither of which is a gap. A test mode paired into such a cluster is
charged its distance from the cluster's span (the higher-order MAC,
:func:`ema.mac.subspace_correlation`) and the participation the cluster's residue predicts for
it, shared out among the test modes paired into the cluster given their shapes
(:func:`_participation`); the cluster's frequencies and damping ratios are compared as a set,
by the assignment of its test modes to its model modes that fits them best (the best
"rotation" of the identified poles onto the model's).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from itertools import permutations
from typing import Mapping, Sequence

import numpy as np

from correlation.compare.pairing import assign_modes
from ema.mac import correlation_matrix

from .observations import Observations
from .reduced import PoleSet

__all__ = ["Prediction", "Residuals", "pair_prediction", "residuals", "mode_clusters", "cluster_of", "paired_fit", "paired_into", "span_fits", "CLUSTER_SIGMA",
           "MIXTURE_MAC"]

#: Adjacent model modes closer than this many standard deviations of the difference of the test's
#: frequencies nearest to them are one cluster (the identification does not separate them).
CLUSTER_SIGMA = 3.0
#: ... counting only model modes within this relative distance of a test mode (the diagnosis'
#: pairing window, :func:`pair_prediction`'s ``max_df``): the test says nothing of the others.
CLUSTER_REACH = 0.15
#: A test mode whose shape lies this much (squared projection) in the span of close model modes
#: is a mixture of them (an identification artefact), not a mode of its own.
MIXTURE_MAC = 0.8


@dataclass(frozen=True, eq=False)
class Prediction(PoleSet):
    """The model's modes in the search band: undamped frequency (Hz), complex poles, damping,
    shapes at the test DOFs and at the sensors (complex, scaled ``ψᵀAψ = 1``), and at every axis
    of each sensor's node (``axes``: ``(n_sensors, 3, n_modes)``, or None)."""

    poles: np.ndarray
    shapes: np.ndarray
    outputs: np.ndarray
    undamped_frequency: np.ndarray
    axes: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Residuals:
    """Normalised residuals of a prediction against the observations.

    ``raw`` holds, per test mode, the four normalised scalars ``(r_f, r_ζ, r_s, r_l)`` (frequency,
    damping, ``√(1 − MAC)``, participation; NaN for an unpaired mode); ``vector`` their robust
    pseudo-residuals (:meth:`NoiseModel.robust`), an unpaired test mode charged a constant;
    ``pairs`` maps test mode → model mode; ``clusters`` the model's close modes compared as one
    subspace (:func:`mode_clusters`; ``mac`` is then a test shape's MAC with their span);
    ``fits`` every test mode against those clusters' spans (:func:`span_fits`, the bases the
    residuals were measured on); ``participation`` the participation at the sensors the model
    predicts for each test mode of ``modes`` (columns, NaN for an unpaired one; a clustered
    mode's from its cluster's residue, :func:`_participation`), the one that ``r_l`` charges;
    None without sensors.
    """

    vector: np.ndarray
    raw: np.ndarray
    pairs: Mapping[int, int]
    mac: np.ndarray
    modes: tuple[int, ...]
    clusters: tuple[tuple[int, ...], ...] = ()
    fits: SpanFits | None = None
    participation: np.ndarray | None = None

    @property
    def chi2(self) -> float:
        return float(self.vector @ self.vector)

    def block(self, k: int) -> np.ndarray:
        """The robust pseudo-residuals of one kind (0 frequency, 1 damping, 2 shape, 3 participation)."""
        return self.vector.reshape(-1, 4)[:, k]


def mode_clusters(obs: Observations, pred: Prediction) -> tuple[tuple[int, ...], ...]:
    """The model's modes that the test does not separate, in groups of two or more (model mode
    indices, ascending): adjacent modes (in frequency) whose difference is below
    :data:`CLUSTER_SIGMA` × ``√(σ_a² + σ_b²)``, ``σ_a``, ``σ_b`` the frequency standard deviations
    of the test modes nearest to each (the identification's own and the floors, the
    overlap floor counting the model modes within each test mode's half-power band; unscaled,
    so that the continuation's widening does not merge the spectrum); chains join. Only modes
within :data:`CLUSTER_REACH` of their nearest test mode take part (the pairing's window)."""
    f = pred.frequency
    if f.size < 2 or obs.n_modes == 0:
        return ()
    sigma = np.asarray(obs.frequency_sigma) / obs.scale
    d = np.abs(f[:, None] - obs.frequency[None, :])
    near = np.argmin(d, axis=1)
    s = sigma[near]
    # a mode no test mode is near (beyond the pairing's reach) takes part in no cluster
    seen = d[np.arange(f.size), near] <= CLUSTER_REACH * obs.frequency[near]
    order = np.argsort(f, kind="stable")
    linked = (np.diff(f[order]) < CLUSTER_SIGMA * np.hypot(s[order[:-1]], s[order[1:]])) & seen[order[:-1]] & seen[order[1:]]
    groups, current = [], [int(order[0])]
    for b, link in zip(order[1:], linked):
        if link:
            current.append(int(b))
        else:
            groups.append(current)
            current = [int(b)]
    groups.append(current)
    return tuple(tuple(sorted(g)) for g in groups if len(g) >= 2)


def cluster_of(clusters: Sequence[Sequence[int]], j: int) -> tuple[int, ...]:
    """The model modes compared with mode ``j`` as one subspace: its cluster, or ``(j,)``."""
    return next((tuple(c) for c in clusters if j in c), (int(j),))


def paired_into(pairs: Mapping[int, int], members: Sequence[int]) -> list[int]:
    """The test modes that ``pairs`` (test mode → model mode) pairs into ``members``, ascending."""
    at = set(int(j) for j in members)
    return sorted(int(i) for i, j in pairs.items() if int(j) in at)


@dataclass(frozen=True, eq=False)
class SpanFits:
    """Every test mode against every cluster's span (:func:`span_fits`): ``members`` the
    clustered model modes, cluster by cluster; ``block`` each one's cluster (index into
    ``clusters``); ``bases`` each cluster's span as ``(Q, T)``, its modes at the test DOFs
    ``V = Q T`` (QR: ``Q`` orthonormal, ``T`` upper triangular); ``share`` the test shapes' MAC
    with each cluster's span, ``‖Qᴴu‖²/‖u‖²`` (``n_clusters × n_test``)."""

    clusters: tuple[tuple[int, ...], ...]
    members: np.ndarray
    block: np.ndarray
    share: np.ndarray
    bases: tuple[tuple[np.ndarray, np.ndarray], ...] = ()

    def of(self, j: int) -> int:
        """The cluster of model mode ``j`` (index into ``clusters``), −1 for none."""
        hit = np.flatnonzero(self.members == j)
        return int(self.block[hit[0]]) if hit.size else -1


def span_fits(obs: Observations, pred: Prediction, clusters: Sequence[Sequence[int]]) -> SpanFits:
    """:class:`SpanFits`: one QR of each cluster's modes at the test DOFs, the test shapes
    projected on it (the share is :func:`ema.mac.subspace_correlation`'s, from the orthonormal
    basis instead of the Gram matrix)."""
    clusters = tuple(tuple(int(j) for j in c) for c in clusters)
    n = obs.n_modes
    if not clusters:
        return SpanFits((), np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros((0, n)))
    members = np.array([j for c in clusters for j in c])
    block = np.repeat(np.arange(len(clusters)), [len(c) for c in clusters])
    bases = tuple(tuple(np.linalg.qr(pred.shapes[:, list(c)])) for c in clusters)
    norms = np.sum(np.abs(obs.shapes) ** 2, axis=0)
    inside = np.array([np.sum(np.abs(Q.conj().T @ obs.shapes) ** 2, axis=0) for Q, _ in bases])
    share = np.minimum(np.where(norms > 0, inside / np.where(norms > 0, norms, 1.0), 0.0), 1.0)
    return SpanFits(clusters, members, block, share, bases)


def _participation(obs: Observations, pred: Prediction, fits: SpanFits, b: int, tests: Sequence[int]) -> np.ndarray:
    """The participation at the sensors (columns, one per test mode of ``tests``) that the model's
    modes of cluster ``b`` of ``fits`` predict for the test modes paired into them, taken together.

    The model's residue of its modes at the test DOFs and the sensors is ``V_t V_sᵀ`` (modes
    scaled ``ψᵀAψ = 1``), the same for any rotation of them; the test's modes share it out,
    ``Σ_i r_i L_iᵀ`` over its modes there. Given the identified (raw) shapes ``R = [r_1 … r_m]``,
    the participations are the least-squares solution of ``(P R) Lᵀ = V_t V_sᵀ`` in the span of
    ``V_t`` (``P`` its orthogonal projector; what leaves the span is the shape's residual):
    with ``V_t = Q T`` (QR) and ``Y = Qᴴ R``, ``Lᵀ = Y⁺ T V_sᵀ``. No inverse of ``V_t``'s Gram
    matrix, so modes nearly parallel at the test DOFs cost nothing in conditioning. It is the
    exact dual ``V_s A⁻ᵀ`` when ``m = k`` test modes are the combinations ``R = V_t A`` of the
    ``k`` modes (any ``A``, not only a rotation), ``V_s conj(V_tᴴ r)/‖P r‖²`` for one test
    mode, and ``ψ_s/c`` (its outputs over its scale, ``r = c ψ_t``) for one model mode.
    Directions in which the test modes' shapes within the span are parallel to within their
    noise (singular values of ``Y``, its columns scaled to unit shapes, below the largest shape
    σ of ``tests`` before the continuation's widening) are not resolved by the test and left
    out (the least-norm split; the strongest is always kept)."""
    Q, T = fits.bases[b]
    R = obs.raw_shapes[:, list(tests)]
    norm = np.linalg.norm(R, axis=0)
    U, s, Wh = np.linalg.svd((Q.conj().T @ R) / norm[None, :], full_matrices=False)
    keep = s > float(np.max(obs.shape_sigma[list(tests)])) / obs.scale
    keep[0] = True  # the test sees the cluster: its strongest direction at least
    # Y⁺ = diag(1/‖r‖) (Y/‖r‖)⁺, truncated to the resolved directions
    Y_pinv = (Wh[keep].conj().T / s[keep][None, :]) @ U[:, keep].conj().T / norm[:, None]
    return (Y_pinv @ T @ pred.outputs[:, list(fits.clusters[b])].T).T


def _clustered(fits: SpanFits, ti: np.ndarray, mj: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs ``ti → mj`` whose model mode is in a cluster: their positions, MAC with the
    cluster's span and the cluster (index into ``fits.clusters``)."""
    at = {int(j): int(b) for j, b in zip(fits.members, fits.block)}
    pos = np.array([a for a, j in enumerate(mj) if int(j) in at], dtype=int)
    blocks = np.array([at[int(mj[a])] for a in pos], dtype=int)
    return pos, fits.share[blocks, ti[pos]], blocks


def paired_fit(obs: Observations, pred: Prediction, tests: Sequence[int], members: Sequence[int]) -> tuple[np.ndarray, np.ndarray | None]:
    """Test modes ``tests`` (those paired into ``members``) against the model modes ``members``
    taken together: each shape's MAC with their span (the MAC with the one mode for a single
    one; :func:`span_fits`) and the participation at the sensors (columns; None without
    sensors) that the model's residue of them predicts given the test modes' shapes
    (:func:`_participation`)."""
    fits = span_fits(obs, pred, [tuple(members)])
    ti = list(tests)
    if obs.participation is None or pred.outputs.shape[0] == 0:
        return fits.share[0, ti], None
    return fits.share[0, ti], _participation(obs, pred, fits, 0, ti)


def pair_prediction(obs: Observations, pred: Prediction, *, min_mac: float = 0.4, max_df: float = 0.15, frequency_weight: float = 0.5,
                    clusters: Sequence[Sequence[int]] = (), fits: SpanFits | None = None) -> dict[int, int]:
    """Test mode → model mode: the one Hungarian pairing of :func:`correlation.compare.pairing.assign_modes`
    on the MAC (:func:`ema.mac.correlation_matrix`) with a frequency penalty of ``frequency_weight``
    per 100 % of difference; a pair needs MAC ≥ ``min_mac`` and a relative frequency difference
    within ``max_df``.

    As many pairs as possible first: every admissible pair is worth one more than its score
    (``MAC − w·|Δf|``), as an unpaired test mode costs the likelihood more than any pair does —
    given to :func:`assign_modes` as the measure ``(MAC + 1)/2`` with the threshold and weight
    halved, which ranks every assignment as ``Σ (1 + MAC − w·|Δf|)/2``.

    A member of one of ``clusters`` (:func:`mode_clusters`) is measured by the test shape's MAC
    with the cluster's span (:func:`span_fits`, or ``fits`` when already made;
    :func:`ema.mac.subspace_correlation`), alike for all its members: which test mode of a
    cluster takes which of its modes is left to the frequencies here and to the fit in
    :func:`residuals`."""
    if pred.frequency.size == 0 or obs.n_modes == 0:
        return {}
    mac = correlation_matrix(obs.shapes, pred.shapes)
    if clusters:
        fits = span_fits(obs, pred, clusters) if fits is None else fits
        mac[:, fits.members] = fits.share[fits.block].T
    rows, cols = assign_modes(0.5 * (mac + 1.0), obs.frequency, pred.frequency, min_measure=0.5 * (min_mac + 1.0),
                              frequency_weight=0.5 * frequency_weight, frequency_window=100.0 * max_df)
    return {int(r): int(c) for r, c in zip(rows, cols)}


def _cluster_assignment(obs: Observations, pred: Prediction, pairs: dict[int, int], clusters: Sequence[Sequence[int]]) -> dict[int, int]:
    """Within each cluster, its paired test modes re-assigned to its modes so that their
    frequency and damping residuals cost least (robust misfit): the cluster's poles compared as
    a set, the best of the assignments that the shapes (alike for every member) leave open."""
    out = dict(pairs)
    for c in clusters:
        members = set(c)
        tests = sorted(i for i, j in pairs.items() if j in members)
        if not tests or len(c) > 6:
            continue
        nu = obs.noise.nu
        ft, fs = obs.frequency[tests].tolist(), obs.frequency_sigma[tests].tolist()
        zt, zs = obs.damping[tests].tolist(), obs.damping_sigma[tests].tolist()
        fm, zm = pred.frequency.tolist(), pred.damping.tolist()
        # the robust misfit (ν + 1) ln(1 + r²/ν) of each assignment (:meth:`NoiseModel.robust`)
        best = min(permutations(c, len(tests)), key=lambda perm: sum(
            math.log1p(((fm[j] - ft[a]) / fs[a]) ** 2 / nu) + math.log1p(((zm[j] - zt[a]) / zs[a]) ** 2 / nu) for a, j in enumerate(perm)))
        out.update({i: int(j) for i, j in zip(tests, best)})
    return out


def _mixed_pairs(obs: Observations, pred: Prediction, pairs: Mapping[int, int], clusters: tuple[tuple[int, ...], ...],
                 idx: Sequence[int]) -> tuple[tuple[int, ...], ...]:
    """``clusters`` with the adjacent model modes a test mode left unpaired is a mixture of
    (its shape :data:`MIXTURE_MAC` or more in their span; the two modes nearest it in frequency,
    within the pairing's reach): a pair the identification separates in frequency (3 σ or more
    apart) but not in shape. Two modes 0.095 Hz apart at 28.2 Hz, ζ 6 % (a half-power band of
    3.5 Hz), identified 0.078 Hz apart as two mixtures (MAC 0.64 and 0.32 with the pair's modes):
    paired one by one, one test mode could pair with neither — charged as unpaired, 4 × 62 of
    χ², more than the whole gain of the effect that moved the pair apart (a sensor 90 g heavier
    on the top beam, fitted alone at its truth 23 below the nominal's evidence). Not where more
    test modes are nearest the pair than it has modes: one of them is a mode the model lacks (a
    resonator tuned into the pair, :func:`.diagnosis.crowded`)."""
    f = pred.frequency
    if f.size < 2:
        return clusters
    order = np.argsort(f, kind="stable")
    nearest = np.argmin(np.abs(f[:, None] - obs.frequency[None, :]), axis=0)  # each test mode's
    extra = []
    for i in idx:
        if i in pairs:
            continue
        k = int(np.searchsorted(f[order], obs.frequency[i]))
        for a in (k - 1, k):  # the adjacent pairs of model modes around the test mode
            if a < 0 or a + 1 >= f.size:
                continue
            pair = (int(order[a]), int(order[a + 1]))
            if max(abs(f[j] - obs.frequency[i]) for j in pair) > CLUSTER_REACH * obs.frequency[i]:
                continue
            if np.isin(nearest, pair).sum() > len(pair):
                continue  # more test modes than model modes there: one is a mode the model lacks
            Q, _ = np.linalg.qr(pred.shapes[:, list(pair)])
            u = obs.shapes[:, i]
            if np.linalg.norm(Q.conj().T @ u) ** 2 / np.vdot(u, u).real >= MIXTURE_MAC:
                extra.append(pair)
                break
    if not extra:
        return clusters
    # join the new pairs with the clusters (and each other) they share a mode with
    groups = [set(c) for c in clusters] + [set(p) for p in extra]
    merged: list[set[int]] = []
    for g in groups:
        for m in [m for m in merged if m & g]:
            g |= m
            merged.remove(m)
        merged.append(g)
    return tuple(sorted(tuple(sorted(g)) for g in merged))


def residuals(obs: Observations, pred: Prediction, *, modes: Sequence[int] | None = None, pairs: Mapping[int, int] | None = None,
              clusters: Sequence[Sequence[int]] | None = None) -> Residuals:
    """The normalised residuals of ``pred`` against ``obs`` (all test modes, or ``modes``).

    ``pairs`` held (as given) or made (:func:`pair_prediction`, then the best assignment within
    each cluster); ``clusters`` held (those whose modes ``pred`` still has) or made
    (:func:`mode_clusters`)."""
    idx = tuple(range(obs.n_modes)) if modes is None else tuple(int(m) for m in modes)
    n_model = pred.frequency.size
    # held clusters of a prediction that kept fewer modes in the band: those still there
    made = clusters is None
    clusters = mode_clusters(obs, pred) if made else tuple(tuple(int(j) for j in c) for c in clusters if max(c) < n_model)
    fits = span_fits(obs, pred, clusters)
    if pairs is None:
        pairs = _cluster_assignment(obs, pred, pair_prediction(obs, pred, clusters=clusters, fits=fits), clusters)
        mixed = _mixed_pairs(obs, pred, pairs, clusters, idx) if made else clusters
        if mixed != clusters:
            clusters, fits = mixed, span_fits(obs, pred, mixed)
            pairs = _cluster_assignment(obs, pred, pair_prediction(obs, pred, clusters=clusters, fits=fits), clusters)
    raw = np.full((len(idx), 4), np.nan)
    macs = np.full(len(idx), np.nan)
    sensed = obs.participation is not None and pred.outputs.shape[0] > 0
    part = np.full((pred.outputs.shape[0], len(idx)), np.nan, dtype=complex) if sensed else None
    rows = [a for a, i in enumerate(idx) if i in pairs]
    if rows:
        ti = np.array([idx[a] for a in rows])
        mj = np.array([pairs[int(i)] for i in ti])
        V = pred.shapes[:, mj]
        vv = np.sum(np.abs(V) ** 2, axis=0)
        uv = np.sum(V.conj() * obs.shapes[:, ti], axis=0)
        mac = np.minimum(np.abs(uv) ** 2 / vv, 1.0)
        # the test modes paired into a cluster: against the cluster's span
        grouped, share, blocks = _clustered(fits, ti, mj)
        mac[grouped] = share
        r_f = (pred.frequency[mj] - obs.frequency[ti]) / obs.frequency_sigma[ti]
        r_z = (pred.damping[mj] - obs.damping[ti]) / obs.damping_sigma[ti]
        r_s = np.sqrt(np.maximum(1.0 - mac, 0.0)) / obs.shape_sigma[ti]
        if sensed:
            c_raw = np.sum(V.conj() * obs.raw_shapes[:, ti], axis=0) / vv
            L = obs.participation[:, ti]
            L_hat = pred.outputs[:, mj] / c_raw[None, :]
            # the test modes paired into a cluster: its residue shared out among all of them
            for b in np.unique(blocks):
                tests = paired_into(pairs, fits.clusters[b])
                at = grouped[blocks == b]
                L_hat[:, at] = _participation(obs, pred, fits, int(b), tests)[:, [tests.index(int(i)) for i in ti[at]]]
            err = np.linalg.norm(L - L_hat, axis=0) / np.linalg.norm(L, axis=0)
            r_l = err / obs.participation_sigma[ti]
            part[:, rows] = L_hat
        else:
            r_l = np.zeros(ti.size)
        raw[rows] = np.column_stack([r_f, r_z, r_s, r_l])
        macs[rows] = mac
    vec = obs.noise.robust(np.where(np.isnan(raw), obs.noise.unpaired, raw))
    return Residuals(vec.ravel(), raw, dict(pairs), macs, idx, clusters, fits, part)
