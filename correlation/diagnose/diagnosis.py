"""The sim-to-real gap diagnosis: where it lies, which unmodelled effect causes it, how far it shrinks.

:func:`diagnose` takes identified test modes (a :class:`~ema.ModalModel` with shapes at the
hammer DOFs and participation at the sensors; MLMM standard deviations used), optionally the
FRF set they came from, and the nominal FE model, and returns a :class:`Diagnosis`:

1. **where** (:mod:`.localize`): the gap per mode, per DOF, per region and per band, from the
   nominal model (its Rayleigh damping fitted) and the test only;
2. **which** (:mod:`.candidates`, :mod:`.selection`): every candidate of the library fitted, the
   stepwise evidence-based selection, "no significant gap" or "unexplained" when that is what the
   data say, and the candidates they cannot tell apart; a test mode no model mode pairs, located
   at a point and sized as a mass on a spring there (:func:`lone_modes`, :mod:`.subsystem`), is
   a candidate of its own (``resonator:<DOF>``), its mode kept in the selection — also where its
   shape lies in a cluster's span but the cluster holds more test modes than model modes
   (:func:`crowded`), and for a pole the identification set aside that no model mode is near
   (:func:`set_aside_poles`; the pole left out of the likelihood); the places tried are the
   test DOFs and the named points no test DOF measures (:func:`attachment_places`);
3. **how far**: the gap before (nominal) and after (with the selected effects) per mode and
   overall — mean |Δf| %, mean 1 − MACX, mean |Δζ| %, FRF error — and on test modes held out of
   a re-fit of the selected effects (every third paired mode).

:func:`diagnose_folder` does the whole chain from a test folder (FRFs, identification), reading
only the test files and the nominal model; :func:`diagnose_test` starts from what a run already
holds (the FRF set, geometry, sensors and, optionally, the identification). ``to_dict()`` is the JSON contract of
``modalcorr diagnose --json``.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from correlation.distributed import dask_client
from ema import DOF, ModalModel
from ema.errors import InputError, NumericalError
from ema.mac import subspace_correlation
from ema.synthesis import pole_residue_frf

from .engine import Engine
from .fit import Fit, fit_effects
from .identifiable import describe_combination, joint_identifiability
from .library import Candidate, candidate_library
from .localize import Localization, frf_errors, localize, mode_table
from .observations import NoiseModel, Observations, observations_from_model
from .residuals import mode_clusters, pair_prediction, residuals
from .stepwise import Selection, SelectionSettings, select_effects, sensitivity_aliases, sensitivity_vectors
from .subsystem import fit_resonator, resonator_candidate

__all__ = ["Diagnosis", "diagnose", "diagnose_folder", "diagnose_test", "overlap_counts", "gap_summary", "MIN_MODES", "MIN_DOFS"]

#: Fewest paired test modes and test DOFs with which candidates can be discriminated at all.
MIN_MODES = 4
MIN_DOFS = 4
#: Largest relative frequency difference at which a test mode is still the nominal model's
#: (with MAC ≥ 0.4): beyond, it has no counterpart (an unmodelled subsystem).
LONE_DF = 0.5
_CACHE: dict = {}


def overlap_counts(obs: Any, pred: Any, pairs: Mapping[int, int]) -> np.ndarray:
    """The modal overlap of each test mode: ``M = Σ_k 1/(1 + ((f_k − f_j)/(ζ f_j))²)`` over the
    model's other modes k, with j the mode's partner and ζ the test's damping ratio — 0 for an
    isolated mode, 1 for a mode with a twin at the same frequency, more in a dense, heavily damped
    cluster (whose members the identification estimates jointly, and mixes)."""
    f = pred.frequency
    out = np.zeros(obs.n_modes)
    if f.size == 0:
        return out
    for i in range(obs.n_modes):
        j = pairs.get(i)
        if j is None:
            j = int(np.argmin(np.abs(f - obs.frequency[i])))
        x = (f - f[j]) / (obs.damping[i] * f[j])
        w = 1.0 / (1.0 + x * x)
        out[i] = float(np.sum(w) - 1.0)
    return out


#: A lone test mode whose shape lies this much (squared projection) in the span of the model's
#: modes near it is a mixture of close model modes (an identification artefact), not a subsystem;
#: and a subsystem's mode must be this much the model's response to a force at one test DOF.
MIXTURE_MAC = 0.8
#: ... and one whose shape lies less than this many standard deviations from that span is no
#: evidence of a subsystem (3σ), the standard deviation being the identified shape's combined in
#: quadrature with the model's own shape error in that cluster (:func:`cluster_shape_error`).
SUBSYSTEM_Z = 3.0
#: Point effects whose fit at the far end of its prior (away from its null: a mass at its
#: largest, a joint at its most flexible) signs a subsystem the library lacks there
#: (:func:`subsystem_signs`).
POINT_EFFECTS = ("added_mass", "sensor_mass", "joint")
#: Point masses nearer to each other than this fraction of the structure's largest extent
#: are "several masses at one place" (12 cm of the shipped model's 59: a sensor and a point of
#: the foot it sits on, 10 cm apart, are one place; a knee and its foot, 19 cm, are not).
NEAR_EXTENT = 0.2
#: The damping ratio a signed resonator's fit starts from (its own mode unseen).
SIGNED_DAMPING = 0.02


def cluster_shape_error(obs: Observations, pred: Any, pairs: Mapping[int, int], close: np.ndarray) -> float:
    """The model's own shape error in a cluster of close modes: the mean over the test modes
    paired to a mode of ``close`` of ``1 − MAC`` with their partner, less what their own
    identification uncertainty explains (``σ_s²``), ≥ 0. In a dense cluster a small error of the
    model (or the gap itself) rotates the close modes' shapes among each other: a lone test
    mode there is off the model's span by as much as its paired neighbours are off their
    partners, with no subsystem at all."""
    members = set(int(j) for j in close)
    excess = []
    for i, j in pairs.items():
        if int(j) not in members:
            continue
        u, v = obs.shapes[:, i], pred.shapes[: obs.shapes.shape[0], j]
        mac = abs(np.vdot(u, v)) ** 2 / max(float(np.real(np.vdot(u, u) * np.vdot(v, v))), 1e-300)
        excess.append(max(1.0 - mac - float(obs.shape_sigma[i]) ** 2, 0.0))
    return float(np.mean(excess)) if excess else 0.0


def receptance_columns(pred: Any, omega: float, rows: int | None = None) -> np.ndarray:
    """The model's receptance at its DOFs (the first ``rows``: the test DOFs) for a force at each
    of its DOFs, ``H(iω)`` (columns), from its complex modes (``ψᵀAψ = 1``):
    ``Σ_j ψ_j ψ_jᵀ/(iω − λ_j) + c.c.`` (:func:`ema.synthesis.pole_residue_frf`)."""
    psi = np.asarray(pred.shapes)
    rows = psi.shape[0] if rows is None else int(rows)
    return pole_residue_frf([1j * omega], pred.poles, psi[:rows, None, :] * psi[None, :, :])[:, :, 0]


def attachment_places(model: Any, mapping: Any) -> list[DOF]:
    """The places a subsystem may be attached where no test DOF measures: the three
    translations of every named point of the model whose FE node no test DOF of ``mapping`` is
    on (labelled by the FE node: an attachment at a foot or a wheel that the hammer never hit)."""
    measured = set(int(n) for n in mapping.fe_nodes)
    labels = {(d.node, d.axis) for d in mapping.test_dofs}
    nodes = sorted({int(p.node) for p in model.points.values()} - measured)
    return [DOF(n, a) for n in nodes for a in (1, 2, 3) if (n, a) not in labels]


def with_places(mapping: Any, model: Any, places: Sequence[DOF]) -> Any:
    """``mapping`` with the attachment ``places`` (FE node ids, :func:`attachment_places`) after
    its test DOFs."""
    from correlation.compare.geometry import map_dofs

    if not places:
        return mapping
    extra = map_dofs(list(places), model)
    return replace(mapping, test_dofs=tuple(mapping.test_dofs) + tuple(extra.test_dofs), fe_nodes=np.concatenate([mapping.fe_nodes, extra.fe_nodes]),
                   distance=np.concatenate([mapping.distance, extra.distance]), direction=np.vstack([mapping.direction, extra.direction]),
                   matrix=sp.vstack([mapping.matrix, extra.matrix]).tocsr())


def part_locator(s: Any, candidates: Sequence[Candidate]) -> Callable[[int], str | None]:
    """The library's part (level region, stiffness or mass) that names FE node ``n`` of
    structure ``s``: the smallest part holding the node's own (leaf) region — not a part that
    merely touches it: a knee node is the lower module's attachment, though the upper spring
    ends there —, the node itself first, then its nearest nodes (coincident nodes at a joint
    belong to the parts it joins)."""
    # a part of lumped masses has a mass candidate only
    parts = list(dict.fromkeys(c.target for c in candidates if c.type in ("stiffness", "mass") and c.level == "region"))
    leaves_of = {r: set(s.expand_region(r)) for r in parts if r in s.regions or r in s.groups}
    leaf_nodes = {r: set(int(n) for n in s.region_nodes(r)) for r in s.regions}
    region_of: dict[int, str] = {}
    for leaf in sorted(leaf_nodes, key=lambda r: len(leaf_nodes[r])):
        holding = [p for p, ls in leaves_of.items() if leaf in ls]
        if holding:
            part = min(holding, key=lambda p: len(leaves_of[p]))
            for n in leaf_nodes[leaf]:
                region_of.setdefault(n, part)

    def at(node: int) -> str | None:
        xyz = np.asarray(s.coords[s.index[int(node)]], dtype=float)
        near = [int(n) for n in np.asarray(s.node_ids)[np.argsort(np.linalg.norm(np.asarray(s.coords) - xyz, axis=1))[:8]]]
        return next((region_of[n] for n in [int(node)] + near if n in region_of), None)

    return at


def lone_modes(engine: Engine, obs: Observations, lone: Sequence[int], candidates: Sequence[Candidate], pred: Any,
               pairs: Mapping[int, int] | None = None, *, by_node: bool = False) -> list[dict]:
    """Each test mode without a model counterpart: whether it is a mixture of the model's close
    modes (its shape in their span, :data:`MIXTURE_MAC`; an identification artefact), how far
    its shape is from that span in standard deviations (``z_shape``: the identified shape's σ
    and the model's own shape error in the cluster, :func:`cluster_shape_error`, from the test
    modes ``pairs`` holds there) and where a force reproduces its shape best — the test DOF
    whose receptance column at the mode's frequency has the largest MAC with it
    (``force_mac``; :func:`receptance_columns`), the named point nearest to it and the part
    (level ``region``) holding that node: the place of an unmodelled subsystem (a resonator, a
    loose part) — and where it moves most (``moves_most_at``). The engine's DOFs past the test's
    (``pred``'s rows past the shapes') are places no test DOF measures (:func:`attachment_places`):
    a force there is tried too, its subsystem attached at that named point. ``by_node``: the
    place is the node whose forces (any direction: the span of its DOFs' columns) reproduce the
    shape best, ``force_mac`` that share — an isotropic subsystem's three modes at one
    frequency, which an identification that cannot separate them sees as one pole of mixed
    direction — and the DOF its best of that node's columns."""
    model = engine.prepared
    s = model.structure
    fe_nodes = engine.mapping_test.fe_nodes
    places = engine.test_dofs
    n_test = obs.shapes.shape[0]
    part_at = part_locator(s, candidates)
    total = s.total_mass()
    # by node: each node's DOF columns, the same for every lone mode
    at: dict[int, list[int]] = {}
    if by_node:
        for j, nd in enumerate(fe_nodes):
            at.setdefault(int(nd), []).append(j)
    out = []
    for i in lone:
        moves = int(np.argmax(np.abs(obs.shapes[:, i])))
        # where a force reproduces the shape: a subsystem (a resonator on a stalk, a loose part)
        # drives the structure through its attachment, so near its frequency the structure
        # moves as the model's receptance column of a force there, H(iω)·e_d — which need not
        # be where it moves most (a head swinging on its springs moves most for a force anywhere)
        cols = receptance_columns(pred, 2 * math.pi * float(obs.frequency[i]), rows=n_test)
        u = obs.shapes[:, i]
        fit = np.abs(cols.conj().T @ u) ** 2 / np.maximum(np.real(np.sum(cols.conj() * cols, axis=0)) * float(np.real(np.vdot(u, u))), 1e-300)
        k = int(np.argmax(fit))
        share = float(fit[k])
        if by_node:
            spans = {nd: float(subspace_correlation(u, cols[:, js])) for nd, js in at.items()}
            best = max(spans, key=lambda nd: spans[nd])
            k = max(at[best], key=lambda j: fit[j])
            share = spans[best]
        node = int(fe_nodes[k])
        xyz = np.asarray(s.coords[s.index[node]], dtype=float)
        point = min(model.points, key=lambda p: float(np.linalg.norm(np.asarray(model.points[p].coords) - xyz))) if model.points else None
        region = part_at(node)
        f = obs.frequency[i]
        close = np.flatnonzero(np.abs(pred.frequency - f) <= LONE_DF * 0.3 * f)
        mix = float(subspace_correlation(obs.shapes[:, i], pred.shapes[:n_test, close]))
        # the shape's distance from every combination of the close model modes (√(1 − MAC) is
        # what a shape σ measures), in standard deviations of the identified shape combined
        # with the model's own shape error in the cluster
        err = cluster_shape_error(obs, pred, pairs or {}, close)
        z = math.sqrt(max(1.0 - mix, 0.0)) / math.sqrt(float(obs.shape_sigma[i]) ** 2 + err)
        # the simplest subsystem that makes it: a mass on a spring at that DOF (its mass, frequency)
        omega, zeta = 2 * math.pi * float(f), float(obs.damping[i])
        try:
            left = engine.left_out(k, float(np.max(pred.undamped_frequency)), float(f))
        except NumericalError:  # the sparse model's modes do not reach past the band: no fit
            left = None
        resonator = None if left is None else fit_resonator(
            pred, k, omega * complex(-zeta, math.sqrt(max(1.0 - zeta**2, 0.0))), obs.raw_shapes[:, i],
            None if obs.participation is None else obs.participation[:, i], total_mass=total, left_out=left)
        out.append({"frequency_hz": float(f), "damping_ratio": float(obs.damping[i]), "dof": str(places[k]), "measured": k < n_test, "force_mac": share,
                    "moves_most_at": str(obs.dofs[moves]), "point": point,
                    "region": region, "mixture_mac": mix, "mixture_of_hz": [float(x) for x in pred.frequency[close]], "z_shape": z,
                    "cluster_shape_error": err, "resonator": resonator,
                    "fit": None if resonator is None else (f"{resonator['mass_kg']:.3g} kg on a spring tuned to {resonator['frequency_hz']:.3g} Hz "
                                                           f"(ζ {100 * resonator['damping_ratio']:.2g} %) at {places[k]}")})
    return out


def crowded(obs: Observations, pred: Any, i: int) -> tuple[int, int]:
    """The test modes and the model's modes in the close window of test mode ``i`` (the model's
    modes within :data:`LONE_DF` × 0.3 of its frequency, the window :func:`lone_modes` takes a
    mixture's span from): ``(n_test, n_model)``. An identification can mix a cluster's modes but
    does not make more of them than there are: a lone mode in a window that holds more test
    modes than model modes is a mode the model lacks even when its shape lies in the cluster's
    span — a subsystem tuned into the cluster (a resonator near a structural mode splits it:
    the coupled modes' shapes are combinations of the structural ones)."""
    f = float(obs.frequency[i])
    w = LONE_DF * 0.3 * f
    return int(np.sum(np.abs(obs.frequency - f) <= w)), int(np.sum(np.abs(pred.frequency - f) <= w))


def set_aside_poles(test: ModalModel, exclude: Sequence[int], pred: Any, *, frf: Any = None, noise: NoiseModel | None = None,
                    band_hz: tuple[float, float] | None = None) -> Observations | None:
    """The identified poles set aside (``exclude``: the identification's low-confidence modes)
    that no mode of the model is near — none within the close window of :func:`crowded` — as
    observations, or None: a mode the model lacks, seen by the identification but not trusted
    (a subsystem's own mode near the band's bottom, a few spectral lines wide, whose damping
    scatters across orders). Split poles of a kept mode lie beside a model mode and are not
    among them, nor is a pole whose window reaches past the band's top (``band_hz``), where the
    prediction holds no modes: it may be the model's next mode above the band."""
    aside = sorted(set(int(i) for i in exclude))
    if not aside:
        return None
    try:
        obs = observations_from_model(test, frf=frf, noise=noise, band_hz=band_hz, exclude=[i for i in range(test.n_modes) if i not in aside])
    except InputError:  # none in the band
        return None
    # the prediction holds the model's modes up to the band's top: a window reaching past it
    # cannot say that no model mode is near (the pole may be the model's next mode)
    top = math.inf if band_hz is None else float(band_hz[1])
    w = LONE_DF * 0.3
    far = [k for k in range(obs.n_modes) if obs.frequency[k] * (1 + w) <= top
           and not np.any(np.abs(pred.frequency - obs.frequency[k]) <= w * obs.frequency[k])]
    return obs.select(far) if far else None


def _far_bound(c: Candidate, value: float) -> bool:
    """Whether ``value`` of ``c`` sits at the end of its prior away from its null (a mass at its
    largest, a joint at its most flexible): the evidence asked for more than the prior allows."""
    far = c.upper if c.null <= c.lower else c.lower
    near = c.lower if far == c.upper else c.upper
    return abs(math.log(value / far)) < abs(math.log(value / near)) and abs(math.log(value / far)) < 0.02


def _effect_place(model: Any, c: Candidate) -> tuple[str, int] | None:
    """The named point and FE node of a point effect: its point (a mass), or the named point
    nearest to the joint's moving node (a joint)."""
    if c.type in ("added_mass", "sensor_mass") and c.points:
        return str(c.points[0]), int(model.point(c.points[0]).node)
    if c.type == "joint":
        link = next((l for l in getattr(model, "other_links", ()) if l.name == c.target), None)
        if link is None or not model.points:
            return None
        s = model.structure
        xyz = np.asarray(s.coords[s.index[int(link.slaves[0])]], dtype=float)
        name = min(model.points, key=lambda q: float(np.linalg.norm(np.asarray(model.points[q].coords) - xyz)))
        return str(name), int(model.points[name].node)
    return None


def subsystem_signs(model: Any, sel: Selection) -> list[dict[str, Any]]:
    """Where a selection signs a subsystem that the library lacks: a point effect (an added or
    sensor mass, a joint; :data:`POINT_EFFECTS`) that ends at the far end of its prior — in
    the final model, or as a step's trial whose gain reached its entry but whose value the
    prior's bound held (inadmissible) — or two point masses of the final model nearer to each
    other than :data:`NEAR_EXTENT` of the structure's largest extent. A resonator near a mode
    acts on it as a mass ``m/(1 − ω²/ω_a²)``, larger than any mass there when tuned just above
    it (and its own mode may be unseen: set aside, or beyond the band), so a point mass asked
    to be heavier than its prior allows, or several masses at one place, are its reading in the
    library. Returns ``{"point", "node", "mass_kg", "why"}`` per place (first found first; one
    per node), the mass the point effects' (0 for a joint's)."""
    out: dict[int, dict[str, Any]] = {}

    def at_point(c: Candidate) -> bool:  # a sensor's mass is the test's (level test), at its point
        return c.type in POINT_EFFECTS and (c.level == "point" or c.type == "sensor_mass")

    def sign(c: Candidate, mass: float, why: str) -> None:
        place = _effect_place(model, c)
        if place is not None and place[1] not in out:
            out[place[1]] = {"point": place[0], "node": place[1], "mass_kg": float(mass), "why": why}

    final = sel.final
    for (c, v), bound in zip(final.effects, final.at_bound):
        if at_point(c) and bound and _far_bound(c, v):
            sign(c, v if c.type != "joint" else 0.0, f"{c.name} at {v:.3g} {c.unit}, its prior's bound, in the final model")
    for k, st in enumerate(sel.steps):
        for tr in st.trials:
            c, v = tr.effects[-1]
            gain = tr.log_evidence - st.base.log_evidence
            if at_point(c) and tr.at_bound[-1] and _far_bound(c, v) and gain >= sel.needed.get(c.name, math.inf):
                sign(c, v if c.type != "joint" else 0.0, f"{c.name} at {v:.3g} {c.unit}, its prior's bound, at step {k + 1} (gain {gain:.1f}, "
                     f"{sel.needed[c.name]:.1f} needed)")
    masses = [(c, v) for c, v in final.effects if c.type in ("added_mass", "sensor_mass") and c.points]
    if len(masses) >= 2:
        s = model.structure
        coords = np.asarray(s.coords, dtype=float)
        reach = NEAR_EXTENT * float(np.max(np.ptp(coords, axis=0)))
        xyz = [np.asarray(model.point(c.points[0]).coords, dtype=float) for c, _ in masses]
        for i in range(len(masses)):
            near = [j for j in range(len(masses)) if float(np.linalg.norm(xyz[i] - xyz[j])) <= reach]
            if len(near) >= 2:
                heavy = max(near, key=lambda j: masses[j][1])
                total = sum(masses[j][1] for j in near)
                sign(masses[heavy][0], total, "masses " + " + ".join(f"{masses[j][0].name} {masses[j][1]:.3g} kg" for j in near)
                     + f" within {100 * reach:.0f} cm of each other in the final model")
    return list(out.values())


def signed_resonator(sign: Mapping[str, Any], dofs: Sequence[DOF], fe_nodes: Sequence[int], *, total_mass: float, band_hz: tuple[float, float],
                     region: str | None = None) -> Candidate:
    """The isotropic resonator candidate at a signed place (:func:`subsystem_signs`): attached
    at a test DOF on its node if one is (``dofs``, their FE nodes ``fe_nodes``), else at the
    named point; its mass starting at the point masses' (within its prior), its tuning searched
    on a grid when fitted (no test mode gives it), its damping ratio at :data:`SIGNED_DAMPING`."""
    from .subsystem import PRIOR_MASS

    at = [d for d, n in zip(dofs, fe_nodes) if int(n) == int(sign["node"])]
    dof = at[0] if at else DOF(int(sign["node"]), 1)
    lo, hi = PRIOR_MASS[0] * total_mass, PRIOR_MASS[1] * total_mass
    mass = min(max(float(sign["mass_kg"]) or 0.01 * total_mass, lo), hi)
    return resonator_candidate(dof, {"mass_kg": mass, "frequency_hz": None, "damping_ratio": SIGNED_DAMPING}, total_mass=total_mass, band_hz=band_hz,
                               point=sign["point"], region=region, isotropic=True)


def gap_summary(rows: Sequence[Mapping[str, Any]], *, frf_error: float | None = None) -> dict[str, Any]:
    """Overall gap from a mode table: means over the paired modes, the pairs count, the robust
    misfit per mode and the FRF error."""
    paired = [r for r in rows if r["paired"]]
    mean = lambda key: float(np.mean([abs(r[key]) for r in paired])) if paired else float("nan")  # noqa: E731
    return {
        "n_modes": len(rows),
        "n_paired": len(paired),
        "mean_abs_df_pct": mean("df_pct"),
        "mean_one_minus_macx": mean("one_minus_macx"),
        "mean_abs_dzeta_pct": mean("dzeta_pct"),
        "misfit_per_mode": float(np.mean([r["misfit"] for r in rows])) if rows else float("nan"),
        "frf_error": None if frf_error is None else float(frf_error),
    }


def _shrink(before: Mapping[str, Any], after: Mapping[str, Any]) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for key in ("mean_abs_df_pct", "mean_one_minus_macx", "mean_abs_dzeta_pct", "frf_error", "misfit_per_mode"):
        b, a = before.get(key), after.get(key)
        out[key] = None if b is None or a is None or not (b > 0) else float(1.0 - a / b)
    return out


def _effect_row(fit: Fit, k: int, gain: float, base: Fit, step: int, selected: bool, role: str) -> dict[str, Any]:
    c, v = fit.effects[k]
    lo, hi = fit.interval[k]
    return {
        "type": c.type,
        "region": c.target,
        "name": c.name,
        "value": float(v),
        "unit": c.unit,
        "uncertainty": float(fit.std[k]),
        "interval_90": [float(lo), float(hi)],
        "size": float(c.size(v)),
        "score": float(gain),
        "delta_bic": float(fit.bic - base.bic),
        "step": step,
        "selected": bool(selected),
        "role": role,
        "at_bound": bool(fit.at_bound[k]),
        "level": c.level,
        "description": c.description,
        "meaning": c.describe(v),
        "identifiable": True,
        "indistinguishable_from": [],
        **_companion_fields(fit, k),
    }


def _companion_fields(fit: Fit, k: int) -> dict[str, Any]:
    """A hypothesis of several parameters (a resonator): its companions' values and 90 %
    intervals (``parameters``, by type), and a resonator's attachment (DOF, point, region)."""
    c, _ = fit.effects[k]
    if not c.companions:
        return {}
    names = [x.name for x, _ in fit.effects]
    params = {}
    for x in c.companions:
        if x.name in names:
            j = names.index(x.name)
            params[x.type] = {"value": float(fit.effects[j][1]), "unit": x.unit, "uncertainty": float(fit.std[j]),
                              "interval_90": [float(v) for v in fit.interval[j]]}
    out: dict[str, Any] = {"parameters": params}
    if c.type == "resonator":
        out["attachment"] = {"dof": str(c.attachment), "point": c.points[0] if c.points else None, "region": c.members[0] if c.members != (c.target,) else None,
                             "isotropic": len(c.directions) == 3}
        tune, damp = params.get("resonator_tuning"), params.get("resonator_damping")
        if tune is not None and damp is not None:
            out["meaning"] = f"{c.describe(fit.effects[k][1])}, tuned to {tune['value']:.3g} Hz (ζ {100 * damp['value']:.2g} %)"
    return out


def _alternatives(step: Any) -> list[dict[str, Any]]:
    """The step's look-alikes of its chosen effect: the candidates whose fit, in its place, has a
    log evidence within the margin and predicts the identified modes within ``distinct`` (mean
    squared standard deviations per mode) of the chosen one's — the test cannot tell them apart."""
    out = []
    for idx, dlogz, dist in step.indistinguishable:
        fit = step.trials[idx]
        c, v = fit.effects[-1]
        out.append({"name": c.name, "type": c.type, "region": c.target, "level": c.level, "value": float(v), "unit": c.unit,
                    "meaning": c.describe(v), "delta_log_evidence": float(dlogz), "distance_sigma": float(math.sqrt(max(dist, 0.0)))})
    return out


def _member_alternatives(sel: Selection, m: Any) -> list[dict[str, Any]]:
    """A group reported in place of one selected member (:func:`.stepwise.merge_members`) is a
    look-alike of that member when the two final models predict the identified modes within
    ``distinct`` of each other (seed 21's case 52: all springs × 1.0327 beside a damper, read as
    the whole structure × 1.0325, 0.19 σ² per mode apart): the member, as :func:`_alternatives`
    lists a step's look-alikes. Several members fitted apart are no one candidate: none listed."""
    if len(m.members) != 1 or not m.distance < sel.settings.distinct:
        return []
    (name, value), = m.members
    c = next((st.chosen.effects[-1][0] for st in sel.steps if st.accepted and st.chosen.names[-1] == name), None)
    if c is None:
        return []
    return [{"name": c.name, "type": c.type, "region": c.target, "level": c.level, "value": float(value), "unit": c.unit,
             "meaning": c.describe(value), "delta_log_evidence": float(-m.split_gain), "distance_sigma": float(math.sqrt(max(m.distance, 0.0)))}]


@dataclass(frozen=True, eq=False)
class Diagnosis:
    """The result of :func:`diagnose` (see the module notes).

    Attributes
    ----------
    verdict
        ``"no significant gap"``, ``"explained"`` or ``"unexplained"``.
    where
        :class:`~correlation.diagnose.localize.Localization`.
    selection
        :class:`~correlation.diagnose.stepwise.Selection` (every fit).
    before, after
        Mode tables (lists of dicts) of the nominal model and of the model with the selected effects.
    gap
        ``{"before": summary, "after": summary, "shrinkage": …, "held_out": …}``.
    notes
        What the diagnosis wants the reader to know (too few modes, indistinguishable candidates …).
    observations
        The test side as used.
    lone_observations
        The identified test modes set aside for having no counterpart in the nominal model
        (lone modes: a subsystem's, or an artefact's; not those kept in the selection as a
        resonator candidate's), or None.
    """

    verdict: str
    where: Localization
    selection: Selection
    before: tuple[dict, ...]
    after: tuple[dict, ...]
    gap: Mapping[str, Any]
    notes: tuple[str, ...]
    observations: Observations
    indistinguishable: tuple[dict, ...] = ()
    unexplained: Mapping[str, Any] = field(default_factory=dict)
    timings: Mapping[str, float] = field(default_factory=dict)
    identification: Mapping[str, Any] = field(default_factory=dict)
    aliases: tuple[dict, ...] = ()
    subsystems: tuple[dict, ...] = ()
    engine: Any = field(default=None, repr=False)
    lone_observations: Observations | None = field(default=None, repr=False)

    @property
    def selected(self) -> tuple[tuple[Candidate, float], ...]:
        return self.selection.final.effects if self.verdict == "explained" else ()

    def effects(self) -> list[dict[str, Any]]:
        """Every candidate with its score: the final model's effects first (in the order chosen,
        with their values re-fitted together; ``role`` "selected", or "nearest" when the gap
        stays unexplained; a group that stands for selected members, :func:`.stepwise.merge_members`,
        carries ``merged_from``, ``split_gain`` and ``split_needed``, its members the role "merged
        into …"), then the effects the backward check took out (role "removed"), then
        the first step's ranking of every candidate alone by log-evidence gain over the nominal
        (role "candidate")."""
        sel = self.selection
        rows: list[dict[str, Any]] = []
        final_names = [c.name for c, _ in sel.final.effects]
        joint = {n for g in self.not_identifiable() for n in g["effects"]}
        explained = self.verdict == "explained"
        removed = {name: cost for name, cost, _ in sel.removed}
        merged_into = {n: m for m in sel.merged for n, _ in m.members}
        split_into = {x.group: x for x in sel.split}
        for s_i, step in enumerate(sel.steps):
            if not step.accepted:
                break
            fit = step.chosen
            name = fit.names[-1]
            if name in split_into:
                x = split_into[name]
                row = _effect_row(fit, len(fit.effects) - 1, step.gain, step.base, s_i + 1, False,
                                  f"split into {', '.join(n for n, _ in x.members)} (splitting gains {x.gain:.1f}, it needs {x.needed:.1f})")
            elif name in merged_into:
                m = merged_into[name]
                row = _effect_row(fit, len(fit.effects) - 1, step.gain, step.base, s_i + 1, False,
                                  f"merged into {m.group} (the members fitted apart: splitting gains {m.split_gain:.1f}, it needs {m.needed:.1f})")
                row.update(value=float(dict(m.members)[name]))
            elif name in final_names:
                role = "selected" if explained else "nearest (the gap stays unexplained)"
                row = _effect_row(fit, len(fit.effects) - 1, step.gain, step.base, s_i + 1, explained, role)
                k = final_names.index(name)
                c, v = sel.final.effects[k]
                row.update(value=float(v), uncertainty=float(sel.final.std[k]), interval_90=[float(x) for x in sel.final.interval[k]],
                           size=float(c.size(v)), meaning=c.describe(v), identifiable=name not in joint,
                           indistinguishable_from=_alternatives(step))
                row.update(_companion_fields(sel.final, k))
            else:
                row = _effect_row(fit, len(fit.effects) - 1, step.gain, step.base, s_i + 1, False,
                                  f"removed by the backward check (its removal cost {removed.get(name, float('nan')):.1f})")
            rows.append(row)
        for m in sel.merged:
            # the group in its members' place: its evidence gain is what taking it out of the final model costs
            k = final_names.index(m.group)
            c, v = sel.final.effects[k]
            role = "selected" if explained else "nearest (the gap stays unexplained)"
            row = _effect_row(sel.final, k, m.gain, sel.null, m.step, explained, role)
            row.update(identifiable=m.group not in joint, merged_from=[{"name": n, "value": float(x)} for n, x in m.members],
                       split_gain=float(m.split_gain), split_needed=float(m.needed), merge_distance=float(m.distance),
                       indistinguishable_from=_member_alternatives(sel, m))
            rows.append(row)
        for x in sel.split:
            # the members in their group's place (a member split further is its own members')
            for n, _ in x.members:
                if n not in final_names:
                    continue
                k = final_names.index(n)
                role = "selected" if explained else "nearest (the gap stays unexplained)"
                row = _effect_row(sel.final, k, x.gain, sel.null, x.step, explained, role)
                row.update(identifiable=n not in joint, split_from=x.group, split_gain=float(x.gain), split_needed=float(x.needed))
                rows.append(row)
        rows.sort(key=lambda r: (not r["role"].startswith(("selected", "nearest")), r["step"]))
        if sel.steps:
            first = sel.steps[0]
            shown = {r["name"] for r in rows}
            for fit in sorted(first.trials, key=lambda f: -f.log_evidence):
                if fit.names[-1] in shown:
                    continue
                gain = fit.log_evidence - first.base.log_evidence
                rows.append(_effect_row(fit, len(fit.effects) - 1, gain, first.base, 1, False, "candidate"))
        return rows

    def not_identifiable(self) -> list[dict[str, Any]]:
        """The final model's effects that the data fix only in combination
        (:func:`~correlation.diagnose.identifiable.joint_identifiability`), each group with the
        combination that is identified, its value and 90 % interval."""
        return joint_identifiability(self.selection.final)

    def test_faults(self) -> list[dict[str, Any]]:
        """The final model's effects that are faults of the test chain: "the test, not the model"."""
        return [r for r in self.effects() if r["level"] == "test" and r["role"] != "candidate" and not r["role"].startswith("removed")]

    def to_dict(self) -> dict[str, Any]:
        """The machine-readable result (``modalcorr diagnose --json``)."""
        sel = self.selection
        return {
            "verdict": self.verdict,
            "where": self.where.to_dict(),
            "effects": self.effects(),
            "test_faults": self.test_faults(),
            "subsystems": [dict(s) for s in self.subsystems],
            "not_identifiable": self.not_identifiable(),
            "gap": _jsonable(dict(self.gap)),
            "indistinguishable": list(self.indistinguishable),
            "aliases": list(self.aliases),
            "unexplained": _jsonable(dict(self.unexplained)),
            "notes": list(self.notes),
            "rayleigh": {"before": {"alpha": sel.null.alpha, "beta": sel.null.beta}, "after": {"alpha": sel.final.alpha, "beta": sel.final.beta}},
            "evidence": {"threshold": sel.threshold, "misfit_per_mode_null": sel.misfit_null, "misfit_per_mode_final": sel.misfit_final,
                         "unexplained_misfit": sel.settings.unexplained_misfit, "fit_check": _jsonable(dict(sel.fit_check)),
                         "steps": [{"step": k + 1, "best": st.chosen.names[-1], "gain": st.gain, "needed": st.needed, "accepted": st.accepted,
                                    "reason": st.reason} for k, st in enumerate(sel.steps)],
                         "removed": [{"name": n, "cost": c, "needed": t} for n, c, t in sel.removed],
                         "merged": [{"group": m.group, "members": [{"name": n, "value": v} for n, v in m.members], "split_gain": m.split_gain,
                                     "needed": m.needed, "gain": m.gain} for m in sel.merged],
                         "split": [{"group": x.group, "members": [{"name": n, "value": v} for n, v in x.members], "gain": x.gain,
                                    "needed": x.needed} for x in sel.split],
                         "failed_fits": [{"name": n, "error": e} for n, e in sel.failures]},
            "identification": _jsonable(dict(self.identification)),
            "timings_s": dict(self.timings),
        }

    def tables(self) -> dict[str, Any]:
        """Data frames: ``modes_before``, ``modes_after``, ``regions``, ``effects``, ``dofs``, ``bands``."""
        import pandas as pd

        regions = pd.DataFrame([{**{k: v for k, v in r.items() if k != "evidence"}, **r["evidence"]} for r in self.where.regions])
        return {
            "modes_before": pd.DataFrame(list(self.before)),
            "modes_after": pd.DataFrame(list(self.after)),
            "regions": regions,
            "effects": pd.DataFrame(self.effects()),
            "dofs": pd.DataFrame(list(self.where.dofs)),
            "bands": pd.DataFrame([{k: v for k, v in b.items() if k != "per_sensor"} for b in self.where.bands]),
        }

    def summary(self) -> str:
        """A human-readable summary: sentences and tables, numbers to sensible digits (the JSON
        keeps full precision)."""
        g = self.gap
        eff = self.effects()
        final = [e for e in eff if e["role"].startswith(("selected", "nearest"))]
        faults = [e for e in final if e["level"] == "test"]
        lines: list[str] = []
        if self.verdict == "explained":
            structural = len(final) - len(faults)
            what = []
            if structural:
                what.append(f"{structural} effect{'s' if structural > 1 else ''} of the structure")
            if faults:
                what.append(f"{len(faults)} fault{'s' if len(faults) > 1 else ''} of the test chain (the test, not the model)")
            lines.append(f"Verdict: explained — the gap is explained by {' and '.join(what)}.")
        elif self.verdict == "unexplained":
            lines.append("Verdict: unexplained — no set of candidates from the library explains the gap down to the noise; "
                         "the effects below are the nearest, not the explanation.")
        elif self.verdict == "no significant gap":
            lines.append("Verdict: no significant gap — the test and the nominal model agree within the measurement uncertainty.")
        else:
            lines.append(f"Verdict: {self.verdict} — the test has too few modes or DOFs to tell the candidates apart.")
        if final:
            lines += ["", "Effects in the final model (fitted together):", _table(
                ["step", "level", "effect", "value", "90 % interval", "evidence gain"],
                [[str(e["step"]), e["level"], e["meaning"], f"{e['value']:.4g} {e['unit']}".strip(),
                  f"{e['interval_90'][0]:.4g} – {e['interval_90'][1]:.4g}" if e["identifiable"] else "not identifiable separately",
                  f"{e['score']:.1f}"] for e in final])]
            for grp in self.not_identifiable():
                lo, hi = grp["interval_90"]
                lines.append(f"Not identifiable separately: {' and '.join(grp['effects'])} change the measured modes alike; what the test fixes "
                             f"is their combination {describe_combination(grp)} = {grp['value']:.4g} (90 %: {lo:.4g} – {hi:.4g}).")
            for e in final:
                for alt in e["indistinguishable_from"]:
                    lines.append(f"Cannot be told apart: {e['meaning']} and, in its place, {alt['meaning']} predict the measured modes within "
                                 f"{alt['distance_sigma']:.2f} standard deviations of each other (evidence {abs(alt['delta_log_evidence']):.1f} "
                                 f"{'lower' if alt['delta_log_evidence'] >= 0 else 'higher, short of what its prior asks'}): "
                                 "the test cannot say which of the two it is.")
        if faults:
            lines += ["", "The test, not the model: " + "; ".join(e["meaning"] for e in faults) + "."]
        for e in final:
            if e.get("merged_from"):
                lines.append(f"Found at the group level: {e['meaning']}, in place of " + " and ".join(
                    f"{m['name']} at {m['value']:.4g}" for m in e["merged_from"]) + f" fitted apart (splitting gains {e['split_gain']:.1f} of log "
                    f"evidence, {e['split_needed']:.1f} needed: the test does not say the members differ).")
        for e in eff:
            if e["role"].startswith("removed"):
                lines.append(f"Taken out by the backward check: {e['description']} (the other effects explain what it did).")
        if self.unexplained:
            u = self.unexplained
            lines += ["", "Why unexplained:"] + [f"  - {why}" for why in u.get("why", [])]
            if u.get("worst_modes"):
                lines += ["  The modes that carry what is left (normalised residuals):", _table(
                    ["mode", "f (Hz)", "misfit", "z freq.", "z damp.", "z shape", "z part."],
                    [[str(m["test_mode"]), f"{m['frequency_hz']:.3f}", f"{m['misfit']:.1f}"] + ["—" if z is None else f"{z:+.1f}" for z in m["z"]]
                     for m in u["worst_modes"]], indent=4)]
            if u.get("sensors"):
                lines += ["  Each sensor's median participation ratio test/model (a calibration error is one ratio in every mode):", _table(
                    ["sensor", "modes", "ratio"], [[x["sensor"], str(x["n_modes"]), f"{x['gain']:.3f}"] for x in u["sensors"]], indent=4)]
        shown = {(e["name"], a["name"]) for e in final for a in e["indistinguishable_from"]}
        for t in self.indistinguishable:
            if (t["chosen"], t["alternative"]) not in shown:
                lines.append(f"Cannot be told apart from {t['chosen']}: {t['alternative']} (evidence {t['delta_log_evidence']:.1f} lower, "
                             f"predictions {math.sqrt(t['distance']):.2f} σ apart).")
        if self.subsystems:
            lines += ["", "Test modes with no counterpart in the model (an unmodelled subsystem?):", _table(
                ["f (Hz)", "a force there reproduces it", "region", "fitted subsystem"],
                [[f"{x['frequency_hz']:.3f}", x.get("point") or "—", x.get("region") or "—", x.get("fit") or "—"] for x in self.subsystems])]
        lines += ["", "Where — regions, by the misfit a change there would remove (first order):", _table(
            ["rank", "region", "score", "dominant"], [[str(r["rank"]), r["region"], f"{r['score']:.1f}", r["dominant"]] for r in self.where.regions[:5]])]
        rows = []
        for r in self.where.modes[:5]:
            if r["paired"]:
                rows.append([str(r["test_mode"]), f"{r['frequency_hz']:.3f}", f"{r['df_pct']:+.3f}", f"{r['z_frequency']:+.1f}", f"{r['dzeta_pct']:+.1f}",
                             f"{r['one_minus_macx']:.3f}"])
            else:
                rows.append([str(r["test_mode"]), f"{r['frequency_hz']:.3f}", "unpaired", "", "", ""])
        lines += ["", "Where — modes, by misfit against the nominal model:", _table(["mode", "f (Hz)", "Δf %", "z", "Δζ %", "1 − MACX"], rows)]
        cands = [e for e in eff if e["role"] == "candidate"][:8]
        if cands:
            lines += ["", "Candidates alone (log-evidence gain over the nominal model):", _table(
                ["level", "candidate", "gain", "value"], [[e["level"], e["name"], f"{e['score']:.1f}", f"{e['value']:.4g} {e['unit']}".strip()] for e in cands])]
        b, a = g["before"], g["after"]
        sh = g.get("shrinkage", {})
        rows = []
        for key, label in (("mean_abs_df_pct", "mean |Δf| %"), ("mean_one_minus_macx", "mean 1 − MACX"), ("mean_abs_dzeta_pct", "mean |Δζ| %"),
                           ("frf_error", "FRF error"), ("misfit_per_mode", "misfit per mode")):
            if b.get(key) is not None and a.get(key) is not None:
                s_k = sh.get(key)
                rows.append([label, f"{b[key]:.4g}", f"{a[key]:.4g}", "—" if s_k is None else f"{100 * s_k:.0f} %"])
        lines += ["", "The gap, nominal model → final model:", _table(["measure", "before", "after", "shrinkage"], rows)]
        ho = g.get("held_out")
        if ho:
            lines.append(f"On the held-out modes ({', '.join(str(m) for m in ho['modes'])}), re-fitted without them: mean |Δf| "
                         f"{ho['before']['mean_abs_df_pct']:.3g} % → {ho['after']['mean_abs_df_pct']:.3g} %, misfit per mode "
                         f"{ho['before']['misfit_per_mode']:.3g} → {ho['after']['misfit_per_mode']:.3g}.")
        if self.notes:
            lines += ["", "Notes:"] + [f"  - {n}" for n in self.notes]
        return "\n".join(lines)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]], *, indent: int = 2) -> str:
    """A plain-text table with columns padded to their widest cell."""
    cells = [list(header)] + [list(r) for r in rows]
    widths = [max(len(r[k]) for r in cells) for k in range(len(header))]
    pad = " " * indent
    out = [pad + "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in cells]
    out.insert(1, pad + "  ".join("-" * w for w in widths))
    return "\n".join(out)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _held_out(engine: Engine, obs: Observations, sel: Selection, settings: SelectionSettings) -> dict[str, Any] | None:
    """Re-fit the selected effects on two thirds of the paired modes; the gap on the rest."""
    paired = sorted(sel.null.residuals.pairs)
    if len(paired) < 6 or not sel.final.effects:
        return None
    held = paired[1::3]
    fit_modes = [i for i in range(obs.n_modes) if i not in held]
    cands = [c for c, _ in sel.final.effects]
    null_fit = fit_effects(engine, obs, [], modes=fit_modes)
    refit = fit_effects(engine, obs, cands, modes=fit_modes, search=list(range(len(cands))), grid_points=settings.grid_points)
    # evaluate both fits on the held-out modes (no re-fit there)
    def table(fit: Fit) -> list[dict]:
        pred = engine.predict(list(fit.effects), fit.alpha, fit.beta)
        r = residuals(obs, pred, modes=held)
        return mode_table(obs, replace(fit, residuals=r, prediction=pred))

    tb, ta = table(null_fit), table(refit)
    return {
        "modes": [int(obs.modes[i]) + 1 for i in held],
        "refit_values": {c.name: float(v) for c, v in refit.effects},
        "before": gap_summary(tb),
        "after": gap_summary(ta),
        "shrinkage": _shrink(gap_summary(tb), gap_summary(ta)),
    }


def _unexplained_report(obs: Observations, fit: Fit, gof: Mapping[str, Any]) -> dict[str, Any]:
    raw = fit.residuals.raw
    vec = fit.residuals.vector.reshape(-1, 4)
    per_kind = {k: float(np.sum(vec[:, j] ** 2) / max(vec.shape[0], 1)) for j, k in enumerate(("frequency", "damping", "shape", "participation"))}
    worst = np.argsort(-np.sum(vec**2, axis=1))[:4]
    modes = []
    for a in worst:
        i = fit.residuals.modes[a]
        modes.append({"test_mode": int(obs.modes[i]) + 1, "frequency_hz": float(obs.frequency[i]), "misfit": float(np.sum(vec[a] ** 2)),
                      "z": [None if not np.isfinite(x) else float(x) for x in raw[a]]})
    return {"why": list(gof.get("failed", [])), "misfit_per_kind": per_kind, "worst_modes": modes,
            "sensors": [g for g in gof.get("sensors", []) if g.get("log_gain") is not None]}


def diagnose(
    test: ModalModel,
    model: Any,
    *,
    frf: Any = None,
    sensors: Sequence[tuple[str, float]] = (),
    geometry: Any = None,
    band_hz: tuple[float, float] = (0.0, 40.0),
    noise: NoiseModel | None = None,
    settings: SelectionSettings | None = None,
    exclude: Sequence[int] = (),
    candidates: Sequence[Candidate] | None = None,
    held_out: bool = True,
    cache: dict | None = None,
    progress: Callable[[str], None] | None = None,
    identification: Mapping[str, Any] | None = None,
    client: Any = None,
) -> Diagnosis:
    """Diagnose the gap between identified test modes and a nominal FE model.

    Parameters
    ----------
    test
        Identified modes: shapes at the test (hammer) DOFs, participation at the sensors (the
        references), MLMM standard deviations if available.
    model
        The nominal FE model (:func:`correlation.fe.model.load_model`).
    frf
        The FRF set the modes were identified from (shape uncertainties, FRF gap); optional.
    sensors
        ``(point, mass kg)`` of the accelerometers (their masses go into the model, as a lab knows
        them; their points carry added-mass candidates).
    geometry
        Test geometry to map test nodes onto FE nodes (default: test node ids are FE node ids).
    band_hz
        Band of the comparison, Hz.
    noise, settings
        The noise model and the selection settings (calibrated defaults).
    exclude
        Test modes (0-based indices into ``test``) to leave out.
    candidates
        The library (default :func:`candidate_library`).
    held_out
        Re-fit the selected effects without every third paired mode and report the gap on those.
    cache
        Model-side cache shared between calls with the same nominal model (variants, Ritz spaces;
        each a pure function of its key: a call's result does not depend on the calls before it).
    client
        A Dask client (:func:`correlation.distributed.dask_client`): the candidate fits of each
        selection step run on its workers; the diagnosis is that of the serial run.
    """
    from correlation.compare.geometry import map_dofs
    from ema.threads import serial_blas

    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    settings = settings or SelectionSettings()
    obs = observations_from_model(test, frf=frf, noise=noise, band_hz=band_hz, exclude=exclude)
    notes: list[str] = []
    subsystems: list[dict] = []
    selection_cands: tuple[Candidate, ...] = ()
    cands = tuple(candidates) if candidates is not None else candidate_library(model, references=obs.references, sensors=sensors, band_hz=band_hz)
    # one row per (node, axis): a sensor co-located with a hammer DOF (a driving point, 4-X beside 4+X)
    # is mapped once; the sensors' nodes on every axis too (a sensor turned records another axis)
    axes = [DOF(d.node, a) for d in obs.references for a in (1, 2, 3)]
    all_dofs = list({(d.node, d.axis): d for d in reversed([*obs.dofs, *obs.references, *axes])}.values())[::-1]
    try:
        mapping = map_dofs(all_dofs, model, geometry=geometry) if geometry is not None else map_dofs(all_dofs, model)
    except InputError:
        mapping = map_dofs(all_dofs, model)
    with serial_blas():
        engine = Engine(model, cands, sensors=sensors, mapping=mapping, test_dofs=obs.dofs, sensor_dofs=obs.references, band_hz=band_hz,
                        cache=_CACHE if cache is None else cache)
        engine.variant(())
        # the modal overlap from the nominal model sets the identification-bias floors
        pred0 = engine.predict([], 0.5, 5e-4)
        # a test mode is the model's if their shapes agree (MAC ≥ 0.4) within ± 50 % in
        # frequency: gaps of tens of % are gaps, not missing modes
        pairs0 = pair_prediction(obs, pred0, max_df=LONE_DF)
        obs = obs.with_overlap(overlap_counts(obs, pred0, pairs0))
        # a test mode of a pair of model modes closer than the test separates is that pair's
        # (its shape against their span), not a lone mode
        pairs0 = pair_prediction(obs, pred0, max_df=LONE_DF, clusters=mode_clusters(obs, pred0))
        lone = [i for i in range(obs.n_modes) if i not in pairs0]
        lone_obs = None
        made: list[Candidate] = []
        kept: set[int] = set()
        total = engine.prepared.structure.total_mass()
        # the locator's engine: the test DOFs, then the named points no test DOF measures (a
        # subsystem may hang where the hammer never hit: a wheel, a foot's corner)
        measured = mapping.select(obs.dofs)
        places = attachment_places(model, measured)
        reach = Engine(model, cands, sensors=sensors, mapping=with_places(measured, model, places), test_dofs=[*obs.dofs, *places],
                       sensor_dofs=obs.references, band_hz=band_hz, cache=_CACHE if cache is None else cache)
        pred_reach = reach.predict([], 0.5, 5e-4)

        def offer(x: Mapping[str, Any], *, node: bool = False) -> list[str]:
            # a located resonator is two candidates: along its DOF and isotropic at its node
            # (one mass on a stalk as stiff every way); where no test DOF measures, or located
            # by its node's forces, the latter only
            dofs = reach.test_dofs
            dof = dofs[[str(d) for d in dofs].index(x["dof"])]
            for iso in (False, True) if x["measured"] and not node else (True,):
                c = resonator_candidate(dof, x["resonator"], total_mass=total, band_hz=band_hz, point=x.get("point"), region=x.get("region"),
                                        isotropic=iso)
                if all(m.name != c.name for m in made):
                    made.append(c)
            return [m.name for m in made if m.attachment == dof]

        if lone:
            found = lone_modes(reach, obs, lone, cands, pred_reach, pairs0)
            for i, x in zip(lone, found):
                x["test_modes_near"], x["model_modes_near"] = crowded(obs, pred0, i)
            # more test modes than model modes in the window: a mode the model lacks, whatever its shape
            many = [x for x in found if x["test_modes_near"] > x["model_modes_near"]]
            mixed = [x for x in found if x["mixture_mac"] >= MIXTURE_MAC and x not in many]
            vague = [x for x in found if x["mixture_mac"] < MIXTURE_MAC and x["z_shape"] < SUBSYSTEM_Z and x not in many]
            # a subsystem attached at a point drives the structure through it: its mode must be
            # the structure's response to a force at a point (as much of its shape as a mixture
            # must lie in the close modes' span, MIXTURE_MAC); the best-located first
            far = [x for x in found if x["mixture_mac"] < MIXTURE_MAC and x["z_shape"] >= SUBSYSTEM_Z]
            unforced = [x for x in far + [y for y in many if y not in far] if x["force_mac"] < MIXTURE_MAC]
            subsystems = sorted([x for x in far if x["force_mac"] >= MIXTURE_MAC], key=lambda x: -x["force_mac"])
            # a subsystem tuned into a cluster: a candidate, not a claim (only its selection is)
            tuned_in = [x for x in many if x not in far and x["force_mac"] >= MIXTURE_MAC]
            notes.append(f"test modes with no counterpart in the nominal model (MAC < 0.4 or more than {100 * LONE_DF:.0f} % away), left out of the "
                         "selection: " + ", ".join(f"{obs.frequency[i]:.3f} Hz" for i in lone))
            for x in mixed:
                notes.append(f"the test mode at {x['frequency_hz']:.3f} Hz is a mixture of the model's close modes at "
                             + ", ".join(f"{f:.2f}" for f in x["mixture_of_hz"]) + f" Hz (its shape {100 * x['mixture_mac']:.0f} % in their span): "
                             "an identification artefact of a dense cluster, not an unmodelled subsystem")
            for x in unforced:
                notes.append(f"the test mode at {x['frequency_hz']:.3f} Hz matches no model mode, but neither a force at a test DOF "
                             f"(best MAC {x['force_mac']:.2f} at {x['dof']}) nor the close model modes ({x['mixture_mac']:.2f} of its shape in their "
                             f"span) reproduce {100 * MIXTURE_MAC:.0f} % of its shape: no point-attached subsystem makes it (an identification artefact?)")
            for x in vague:
                notes.append(f"the test mode at {x['frequency_hz']:.3f} Hz matches no model mode, but its shape is too close to the close model modes' span "
                             f"({x['z_shape']:.1f} standard deviations from it, under {SUBSYSTEM_Z:g}; the σ combines the identified shape's with the model's own "
                             f"shape error there, mean 1 − MAC {x['cluster_shape_error']:.2f} of the paired modes beyond their σ) to call it an "
                             "unmodelled subsystem")
            for x in tuned_in:
                notes.append(f"the test mode at {x['frequency_hz']:.3f} Hz matches no model mode, and its window holds {x['test_modes_near']} test modes "
                             f"for the model's {x['model_modes_near']}: a mode the model lacks, tuned into the cluster (its shape "
                             f"{100 * x['mixture_mac']:.0f} % in the close modes' span); a force at {x['dof']} reproduces it (MAC {x['force_mac']:.2f})")
            # each located subsystem that a resonator makes is a candidate of its own: its lone
            # mode stays in the selection (every other model is charged its being unpaired alike)
            for i, x in zip(lone, found):
                if (x in subsystems or x in tuned_in) and x["resonator"] is not None:
                    x["candidate"] = offer(x)
                    kept.add(i)
            # the lone modes set aside (not a resonator candidate's, which stay in the selection)
            lone_obs = obs.select([i for i in lone if i not in kept])
            obs = obs.select([i for i in range(obs.n_modes) if i in pairs0 or i in kept])
        # the identification's low-confidence poles that no model mode is near: a subsystem's
        # own mode seen but not trusted; located and sized like a lone mode, its resonator is a
        # candidate whose evidence is the other modes' (the pole stays out of the likelihood)
        aside = set_aside_poles(test, exclude, pred0, frf=frf, noise=noise, band_hz=band_hz)
        if aside is not None:
            for x in lone_modes(reach, aside, list(range(aside.n_modes)), cands, pred_reach, by_node=True):
                if x["resonator"] is not None:
                    names = offer(x, node=True)
                    notes.append(f"the identification set aside a pole at {x['frequency_hz']:.3f} Hz (low confidence) that no model mode is near; "
                                 f"located at the node of {x['dof']} (forces there reproduce {100 * x['force_mac']:.0f} % of its shape): its resonator is a candidate "
                                 f"({', '.join(names)}), the pole left out of the likelihood: the candidate's evidence is the other modes'")
        if made:
            selection_cands = cands + tuple(made)
            engine = Engine(model, selection_cands, sensors=sensors, mapping=mapping, test_dofs=obs.dofs, sensor_dofs=obs.references,
                            band_hz=band_hz, cache=_CACHE if cache is None else cache)
            notes.append("the subsystems' resonators are candidates of the selection (their lone test modes in it): " + ", ".join(c.name for c in made))
        timings["prepare_s"] = time.perf_counter() - t0
        if obs.n_modes < MIN_MODES or len(obs.dofs) < MIN_DOFS:
            notes.append(f"the test covers {obs.n_modes} modes at {len(obs.dofs)} DOFs: too few to tell effects apart "
                         f"(at least {MIN_MODES} modes and {MIN_DOFS} DOFs); the candidates' ranking below is not a diagnosis")
        t = time.perf_counter()
        sel = select_effects(engine, obs, selection_cands or cands, settings=settings, progress=progress, client=client)
        # a point effect at the far end of its prior, or several masses at one place, sign a
        # subsystem the library lacks: its resonator is a candidate, and the selection is made
        # again with it (the evidence decides; without it the selection is the same)
        pool = selection_cands or cands
        names = {c.name for c in pool}
        signed = []
        signs = subsystem_signs(model, sel)
        part_at = part_locator(engine.prepared.structure, cands) if signs else None
        for s in signs:
            c = signed_resonator(s, obs.dofs, mapping.select(obs.dofs).fe_nodes, total_mass=total, band_hz=band_hz, region=part_at(s["node"]))
            if c.name not in names:
                signed.append(c)
                names.add(c.name)
                notes.append(f"{s['why']}: the signature of a subsystem the library lacks at {s['point']}; an isotropic resonator there "
                             f"({c.name}, its mass and tuning fitted) is a candidate of the selection, made again with it")
        if signed:
            selection_cands = tuple(pool) + tuple(signed)
            engine = Engine(model, selection_cands, sensors=sensors, mapping=mapping, test_dofs=obs.dofs, sensor_dofs=obs.references,
                            band_hz=band_hz, cache=_CACHE if cache is None else cache)
            sel = select_effects(engine, obs, selection_cands, settings=settings, progress=progress, client=client)
        timings["select_s"] = time.perf_counter() - t
        if sel.failures:
            notes.append("candidate fits that failed numerically, left out: " + "; ".join(f"{n} ({e})" for n, e in sel.failures))
        t = time.perf_counter()
        where = localize(engine, obs, sel.null, cands, frf=frf)
        timings["localize_s"] = time.perf_counter() - t
        verdict = sel.verdict
        if obs.n_modes < MIN_MODES or len(obs.dofs) < MIN_DOFS:
            verdict = "cannot discriminate" if sel.final.effects else verdict
        before = mode_table(obs, sel.null)
        after = mode_table(obs, sel.final)
        fe_b = fe_a = None
        t = time.perf_counter()
        if frf is not None:
            fe_b = frf_errors(engine, sel.null, frf)["overall"]
            fe_a = frf_errors(engine, sel.final, frf)["overall"]
        gb, ga = gap_summary(before, frf_error=fe_b), gap_summary(after, frf_error=fe_a)
        gap: dict[str, Any] = {"before": gb, "after": ga, "shrinkage": _shrink(gb, ga),
                               "per_mode": [{"test_mode": b["test_mode"], "frequency_hz": b["frequency_hz"],
                                             "df_pct_before": b.get("df_pct"), "df_pct_after": a.get("df_pct"),
                                             "one_minus_macx_before": b.get("one_minus_macx"), "one_minus_macx_after": a.get("one_minus_macx"),
                                             "dzeta_pct_before": b.get("dzeta_pct"), "dzeta_pct_after": a.get("dzeta_pct"),
                                             "misfit_before": b["misfit"], "misfit_after": a["misfit"]} for b, a in zip(before, after)]}
        if held_out and sel.final.effects:
            ho = _held_out(engine, obs, sel, settings)
            if ho is not None:
                gap["held_out"] = ho
        timings["gap_s"] = time.perf_counter() - t
        t = time.perf_counter()
        aliases = sensitivity_aliases(sensitivity_vectors(engine, obs, sel.null, cands))
        timings["aliases_s"] = time.perf_counter() - t
    # indistinguishable candidates, at every accepted step (and at the first when none was)
    twins = []
    for k, step in enumerate(sel.steps):
        if not step.accepted and k > 0:
            break
        for idx, dlogz, dist in step.indistinguishable:
            twins.append({"step": k + 1, "chosen": step.chosen.names[-1], "alternative": step.trials[idx].names[-1],
                          "delta_log_evidence": float(dlogz), "distance": float(dist)})
    if twins:
        notes.append("some candidates cannot be told apart with these data: " + "; ".join(f"{t['chosen']} ~ {t['alternative']}" for t in twins))
    few = obs.n_modes < MIN_MODES or len(obs.dofs) < MIN_DOFS
    chosen_names = {c.name for c, _ in sel.final.effects}
    shown = aliases if few else [a for a in aliases if a["a"] in chosen_names or a["b"] in chosen_names]
    if shown:
        notes.append(("these candidates' sensitivity vectors are parallel (|cos| ≥ 0.995): the data cannot tell them apart: " if few else
                      "the selected effects have look-alikes (sensitivity vectors parallel, |cos| ≥ 0.995): ")
                     + "; ".join(f"{a['a']} ~ {a['b']}" for a in shown[:30]) + (f" and {len(shown) - 30} more pairs" if len(shown) > 30 else ""))
    unexplained = _unexplained_report(obs, sel.final, sel.fit_check) if verdict == "unexplained" else {}
    timings["total_s"] = time.perf_counter() - t0
    return Diagnosis(verdict, where, sel, tuple(before), tuple(after), gap, tuple(notes), obs, tuple(twins), unexplained, timings, dict(identification or {}),
                     tuple(aliases), tuple(subsystems), engine, lone_obs)


def diagnose_folder(
    folder: str | Path,
    *,
    model: Any = None,
    model_path: str | Path | None = None,
    band_hz: tuple[float, float] | None = None,
    max_order: int = 60,
    mlmm_iterations: int = 0,
    sensor_mass: float | None = None,
    noise: NoiseModel | None = None,
    settings: SelectionSettings | None = None,
    cache: dict | None = None,
    progress: Callable[[str], None] | None = None,
    scheduler: str | None = None,
    workers: int = 2,
) -> Diagnosis:
    """The whole chain from a test folder: H1 FRFs (:func:`.testdata.read_test_folder`), then
    :func:`diagnose_test` against the nominal model (``model``, or loaded from ``model_path``,
    default the shipped model, in the setup's configuration, else the model file's default).

    Only the folder's files and the model are read.
    """
    from correlation.fe.model import load_model

    from .testdata import read_test_folder

    t0 = time.perf_counter()
    tf = read_test_folder(folder, sensor_mass=sensor_mass)
    t_read = time.perf_counter() - t0
    if model is None:
        model = load_model(model_path, config=None if tf.setup.get("config") is None else str(tf.setup["config"]))
    d = diagnose_test(tf, model=model, band_hz=band_hz, max_order=max_order, mlmm_iterations=mlmm_iterations, noise=noise,
                      settings=settings, cache=cache, progress=progress, scheduler=scheduler, workers=workers)
    timings = {"read_frf_s": t_read, **dict(d.timings)}
    timings["total_s"] = time.perf_counter() - t0
    return replace(d, timings=timings)


def diagnose_test(
    test: Any,
    *,
    model: Any,
    band_hz: tuple[float, float] | None = None,
    identification: Any = None,
    max_order: int = 60,
    mlmm_iterations: int = 0,
    noise: NoiseModel | None = None,
    settings: SelectionSettings | None = None,
    cache: dict | None = None,
    progress: Callable[[str], None] | None = None,
    scheduler: str | None = None,
    workers: int = 2,
) -> Diagnosis:
    """Identification (unless given), correlation and diagnosis of a prepared test: the FRF
    set, geometry, sensors and setup a run already holds (:class:`.testdata.TestFolder`), so
    nothing is re-read or re-estimated.

    ``identification`` is an :class:`ema.identify.pipeline.Identification` of ``test.frf``
    (its PolyMAX poles and LSFD shapes are used, :func:`.testdata.identify_test`); None
    identifies with ``max_order`` and ``mlmm_iterations``. ``scheduler`` runs the candidate
    fits on Dask: ``"local"`` (a local cluster of ``workers`` processes) or a scheduler's
    address; None (default) in this process.

    The band's lower edge defaults to three spectral lines (a mode below spans too few lines
    to be identified), the upper to the setup's ``band_hz`` (the lab's band of interest), else
    :data:`.testdata.DEFAULT_BAND_HZ`.
    """
    from .testdata import default_band, identify_test

    t0 = time.perf_counter()
    band_hz = default_band(test) if band_hz is None else (float(band_hz[0]), float(band_hz[1]))
    ident = identify_test(test.frf, band_hz=(0.0, band_hz[1]), max_order=max_order, mlmm_iterations=mlmm_iterations, noise=noise,
                          identification=identification)
    t_ident = time.perf_counter() - t0
    model_ident = ident.model
    excluded_idx = [i for i in range(model_ident.n_modes) if i not in set(int(m) for m in ident.observations.modes)]
    info = {
        "folder": "" if test.folder is None else str(test.folder),
        "n_identified": int(model_ident.n_modes),
        "n_used": int(ident.observations.n_modes),
        "excluded": [{"frequency_hz": f, "reason": r} for f, r in ident.excluded],
        "rejected_hits": len(test.rejected),
        "band_hz": list(band_hz),
        "max_order": int(ident.identification.stabilization.orders.max()) if identification is not None else max_order,
        "mlmm_iterations": mlmm_iterations,
        "identification": "the run's (PolyMAX + LSFD)" if identification is not None else "its own",
        "frf": f"{len(test.frf.outputs)} outputs × {len(test.frf.inputs)} inputs, {test.frf.frequency.size} lines",
    }
    with contextlib.ExitStack() as stack:
        # ``scheduler``: None (this process), "local" (a local Dask cluster of ``workers``
        # processes) or a scheduler's address: where the candidate fits run
        client = None if scheduler is None else stack.enter_context(dask_client(scheduler, workers=workers))
        d = diagnose(model_ident, model, frf=test.frf, sensors=test.sensors, geometry=test.geometry, band_hz=band_hz, noise=noise,
                     settings=settings, exclude=excluded_idx, cache=cache, progress=progress, identification=info, client=client)
    timings = {"identify_s": t_ident, **dict(d.timings)}
    timings["total_s"] = time.perf_counter() - t0
    return replace(d, timings=timings)
