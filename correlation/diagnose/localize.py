"""Where the gap lies: per mode, per DOF, per region and per frequency band — from the nominal
model and the test data only (no candidate is fitted here).

- **Modes**: each paired mode's Δf/f, Δζ, 1 − MACX, change of complexity (MPC) and
  participation (scaling) error, each also divided by its uncertainty
  (:class:`~correlation.diagnose.observations.Observations`), so that noise is not read as a
  gap; modes are ranked by their robust normalised misfit.
- **DOFs**: CoMAC and eCoMAC over the paired modes (Lieven & Ewins 1988; Hunt 1992), per test DOF
  and per test point.
- **Regions**: (1) sensitivity-based localisation (Lallement & Piranda 1990; Friswell,
  Mottershead & Ahmadian 2001), made nonlinear: for each part the library names, the misfit
  reduction a one-parameter change of its stiffness, of its mass and of its damping alone buys
  at the nominal (the best over its range, :class:`_RegionGain`; every frequency follows the
  mode's strain-energy fraction in the region, every damping its dissipation fraction),
  evaluated with the standard deviations widened (×25, or more, until the bulk of the
  residuals is in the robust likelihood's near-Gaussian range). A first-order ``(gᵀr)²/(gᵀg)``
  is not used: the shapes of close modes turn wildly over any finite step. (2) the
  residual energy of the modal force residual ``(K − ω²M)φ̂`` with SEREP-expanded test shapes
  (O'Callahan et al. 1989), split by region as ``|φ̂ᴴK_rφ̂ − ω²φ̂ᴴM_rφ̂|``, as a share; (3) the
  mean 1 − CoMAC of the test DOFs in the region. Regions are ranked by (1); (2) and (3) are
  shown beside it (the expanded residual smears over the regions its basis modes share).
- **Bands**: the relative error between the measured FRFs and the FRFs the nominal model
  synthesises (same exponential window), per frequency band and per sensor.
- **Points**: the same misfit reduction for a mass at each named point of the library.
- **Sensors**: the median over the modes of each sensor's participation ratio test/model (its
  modal scaling): a sensor's calibration error is one ratio in every mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .engine import Engine
from .fit import Fit, linear_scale
from .library import Candidate
from .observations import Observations
from .residuals import cluster_of, residuals

__all__ = ["Localization", "localize", "mode_table", "frf_errors", "channel_gains", "DEFAULT_BANDS_HZ"]

#: Frequency bands of the FRF comparison (Hz): suspension and first leg modes, the bending and
#: torsion cluster, axial and higher bending, and the dense cluster above 20 Hz.
DEFAULT_BANDS_HZ: tuple[tuple[float, float], ...] = ((0.5, 2.0), (2.0, 5.0), (5.0, 10.0), (10.0, 20.0), (20.0, 40.0))


@dataclass(frozen=True, eq=False)
class Localization:
    """The "where" evidence: tables as lists of dicts (JSON-ready), ranked."""

    modes: tuple[dict, ...]
    regions: tuple[dict, ...]
    dofs: tuple[dict, ...]
    bands: tuple[dict, ...]
    sensors: tuple[dict, ...] = ()
    points: tuple[dict, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"modes": list(self.modes), "regions": list(self.regions), "points": list(self.points), "dofs": list(self.dofs), "bands": list(self.bands),
                "sensors": list(self.sensors)}


def _mpc(v: np.ndarray) -> float:
    from ema.complexity import mpc

    return float(np.atleast_1d(mpc(np.asarray(v)[:, None]))[0])


def mode_table(obs: Observations, fit: Fit) -> list[dict]:
    """One row per test mode: the gap between the test and the fitted model ``fit``."""
    from correlation.compare.mac import macx

    pred, res = fit.prediction, fit.residuals
    rows = []
    vec = res.vector.reshape(-1, 4)
    for a, i in enumerate(res.modes):
        j = res.pairs.get(i)
        row: dict[str, Any] = {"test_mode": int(obs.modes[i]) + 1, "frequency_hz": float(obs.frequency[i]), "damping_ratio": float(obs.damping[i]),
                               "paired": j is not None, "misfit": float(np.sum(vec[a] ** 2))}
        if j is not None:
            members = cluster_of(res.clusters, j)
            u = obs.raw_shapes[:, i]
            l_t = obs.participation[:, i] if obs.participation is not None else None
            # the participation the residuals charged (a cluster's from its residue, shared out
            # among every test mode paired into it)
            l_hat = None if res.participation is None else res.participation[:, a]
            # against the cluster's span where the model's modes there are closer than the test
            # separates: the projection on its orthonormal basis (residuals.span_fits)
            b = res.fits.of(j) if res.fits is not None else -1
            Q = res.fits.bases[b][0] if b >= 0 else None
            v = Q @ (Q.conj().T @ u) if Q is not None else pred.shapes[:, j]
            row.update({
                "model_frequency_hz": float(pred.frequency[j]),
                "df_pct": float(100 * (pred.frequency[j] - obs.frequency[i]) / obs.frequency[i]),
                "model_damping_ratio": float(pred.damping[j]),
                "dzeta_pct": float(100 * (pred.damping[j] - obs.damping[i]) / obs.damping[i]),
                "one_minus_macx": float(1.0 - macx(u, v)),
                "cluster": [int(m) + 1 for m in members] if len(members) > 1 else [],
                "mpc_test": float(obs.mpc[i]),
                "mpc_model": _mpc(v),
                "participation_error_pct": float(100 * np.linalg.norm(l_t - l_hat) / np.linalg.norm(l_t)) if l_hat is not None else float("nan"),
                "z_frequency": float(res.raw[a, 0]),
                "z_damping": float(res.raw[a, 1]),
                "z_shape": float(res.raw[a, 2]),
                "z_participation": float(res.raw[a, 3]),
            })
        rows.append(row)
    return rows


def channel_gains(obs: Observations, fit: Fit, *, share: float = 0.2, min_modes: int = 3) -> list[dict]:
    """Per sensor, the median over the paired modes of ``log |l_test| / |l_model|`` (the
    participation factors, i.e. the modal scaling the sensor sees), over the modes in which the
    sensor holds at least ``share`` of the participation vector's norm: a calibration error of a
    sensor is the same ratio in every mode, which no change of the structure produces."""
    if obs.participation is None:
        return []
    res = fit.residuals
    if res.participation is None:
        return []
    logs: list[list[float]] = [[] for _ in obs.references]
    for a, i in enumerate(res.modes):
        if i not in res.pairs:
            continue
        l_t = obs.participation[:, i]
        l_hat = res.participation[:, a]
        norm = float(np.linalg.norm(l_t))
        for k in range(l_t.size):
            if abs(l_t[k]) >= share * norm and abs(l_hat[k]) > 0:
                logs[k].append(float(np.log(abs(l_t[k]) / abs(l_hat[k]))))
    out = []
    for k, d in enumerate(obs.references):
        vals = logs[k]
        out.append({"sensor": str(d), "n_modes": len(vals), "log_gain": float(np.median(vals)) if len(vals) >= min_modes else None,
                    "gain": float(np.exp(np.median(vals))) if len(vals) >= min_modes else None})
    return out


def frf_errors(engine: Engine, fit: Fit, frf: Any, *, bands: Sequence[tuple[float, float]] = DEFAULT_BANDS_HZ, band_hz: tuple[float, float] | None = None) -> dict[str, Any]:
    """Relative error ``‖H_model − H_test‖/‖H_test‖`` of the model FRFs (inertance, the test's
    window applied) overall (within ``band_hz``), per band and per sensor."""
    lo, hi = band_hz or engine.band_hz
    f = np.asarray(frf.frequency, dtype=float)
    sel = (f >= max(lo, bands[0][0] if bands else lo)) & (f <= hi) & (f > 0)
    freq = f[sel]
    out_idx = [frf.outputs.index(d) for d in engine.sensor_dofs]
    in_idx = [frf.inputs.index(d) for d in engine.test_dofs]
    data = frf.with_quantity("inertance").data if frf.quantity != "inertance" else frf.data
    Ht = data[np.ix_(out_idx, in_idx, np.flatnonzero(sel))]
    Hm = engine.inertance(list(fit.effects), fit.alpha, fit.beta, freq, decay=float(frf.exponential_decay))

    def err(mask_f: np.ndarray, rows: Any = slice(None)) -> float:
        t = Ht[rows][..., mask_f]
        m = Hm[rows][..., mask_f]
        den = float(np.sum(np.abs(t) ** 2))
        return float(math.sqrt(np.sum(np.abs(m - t) ** 2) / den)) if den > 0 else float("nan")

    every = np.ones(freq.size, dtype=bool)
    per_band = [{"band_hz": [float(a), float(b)], "error": err((freq >= a) & (freq < b))} for a, b in bands if np.any((freq >= a) & (freq < b))]
    per_sensor = [{"sensor": str(d), "error": err(every, k)} for k, d in enumerate(engine.sensor_dofs)]
    return {"overall": err(every), "bands": per_band, "sensors": per_sensor}


def _regions(engine: Engine, candidates: Sequence[Candidate]) -> list[str]:
    """The parts (level ``region``) the library names: where a gap can lie."""
    names = []
    for c in candidates:
        if c.type in ("stiffness", "mass", "region_damping") and c.level == "region" and c.target not in names:
            names.append(c.target)
    return names


class _RegionGain:
    """The misfit reduction a one-parameter change of a candidate alone buys at the nominal —
    the best over a grid of its range (then refined by a bounded scalar search for the most
    promising), α and β held — with the standard deviations widened (×25, or more until the
    bulk of the residuals is in the robust likelihood's near-Gaussian range). Nonlinear on
    purpose: a first-order sensitivity of the shapes of close modes (the pairs a few 0.1 % apart)
    is wild over any finite step, and would rank a part that only stirs them above the part that
    changed."""

    def __init__(self, engine: Engine, obs: Observations, null: Fit) -> None:
        self.engine, self.null = engine, null
        self.wide = obs.with_scale(linear_scale(null))
        self.modes = null.residuals.modes
        self.base = residuals(self.wide, null.prediction, modes=self.modes, pairs=null.residuals.pairs).chi2

    def range(self, cand: Candidate) -> tuple[float, float]:
        return (math.log(0.5), math.log(2.0)) if cand.type in ("stiffness", "mass") else cand.unit_bounds

    def chi2(self, cand: Candidate, u: float) -> float:
        pred = self.engine.predict([(cand, cand.from_unit(u))], self.null.alpha, self.null.beta)
        return residuals(self.wide, pred, modes=self.modes).chi2

    def coarse(self, cand: Candidate) -> tuple[float, np.ndarray, list[float]]:
        lo, hi = self.range(cand)
        grid = np.linspace(lo, hi, 7 if cand.type in ("stiffness", "mass") else 5)
        if cand.type in ("stiffness", "mass"):
            grid = np.union1d(grid, np.log([0.98, 0.99, 1.01, 1.02]))
        values = [self.chi2(cand, float(u)) for u in grid]
        return float(max(self.base - min(values), 0.0)), grid, values

    def refine(self, cand: Candidate, grid: np.ndarray, values: Sequence[float]) -> float:
        from scipy.optimize import minimize_scalar

        lo, hi = self.range(cand)
        k = int(np.argmin(values))
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        best = float(values[k])
        if b > a:
            r = minimize_scalar(lambda u: self.chi2(cand, u), bounds=(a, b), method="bounded", options={"xatol": 1e-3 * (hi - lo), "maxiter": 8})
            best = min(best, float(r.fun))
        return float(max(self.base - best, 0.0))


def _gains(engine: Engine, obs: Observations, null: Fit, candidates: Sequence[Candidate], *, refine: int = 8) -> dict[str, float]:
    """:class:`_RegionGain` of every candidate: a grid for all, the ``refine`` best refined."""
    rg = _RegionGain(engine, obs, null)
    coarse = {c.name: (c, *rg.coarse(c)) for c in candidates}
    out = {name: v[1] for name, v in coarse.items()}
    for name in sorted(out, key=lambda n: -out[n])[:refine]:
        c, _, grid, values = coarse[name]
        out[name] = rg.refine(c, grid, values)
    return out


def _force_residual_energy(engine: Engine, obs: Observations, null: Fit, regions: Sequence[str]) -> dict[str, float]:
    """Share of the modal force residual energy ``|φ̂ᴴ(K_r − ω²M_r)φ̂|`` per region, SEREP-expanded
    test shapes (basis: the nominal's flexible modes, no more than the test DOFs)."""
    variant = engine.variant(())
    S = variant.selection(engine.mapping_test)
    phi = variant.phi
    w2 = variant.omega2
    flexible = np.flatnonzero(w2 > (2 * np.pi * 0.35) ** 2)
    m = min(flexible.size, max(len(engine.test_dofs) - 2, 1))
    basis = phi[:, flexible[:m]]
    SB = np.asarray(S @ basis)
    E = basis @ np.linalg.pinv(SB, rcond=1e-8)
    out = {r: 0.0 for r in regions}
    leaves = {r: engine.leaves(r, variant.K) for r in regions}
    mleaves = {r: engine.leaves(r, variant.M) for r in regions}
    for i in null.residuals.pairs:
        x = E @ obs.shapes[:, i]
        w = (2 * np.pi * obs.frequency[i]) ** 2
        k_total = float(np.real(np.vdot(x, variant.K0 @ x)))
        if k_total <= 0:
            continue
        for r in regions:
            kr = sum(float(np.real(np.vdot(x, variant.K[l] @ x))) for l in leaves[r])
            mr = sum(float(np.real(np.vdot(x, variant.M[l] @ x))) for l in mleaves[r])
            out[r] += abs(kr - w * mr) / k_total
    total = sum(out.values())
    return {r: (v / total if total > 0 else 0.0) for r, v in out.items()}


def localize(engine: Engine, obs: Observations, null: Fit, candidates: Sequence[Candidate], *, frf: Any = None) -> Localization:
    """The "where" evidence for a test against the nominal model (``null``: its Rayleigh fit)."""
    from correlation.compare.comac import comac, ecomac

    modes = mode_table(obs, null)
    ranked_modes = sorted(modes, key=lambda r: -r["misfit"])
    for k, r in enumerate(ranked_modes, 1):
        r["rank"] = k
    # DOFs
    pairs = null.residuals.pairs
    dofs: list[dict] = []
    if len(pairs) >= 1:
        ti = sorted(pairs)
        a = obs.shapes[:, ti]
        b = null.prediction.shapes[:, [pairs[i] for i in ti]]
        cm = comac(a, b)
        ec = ecomac(a, b)
        for d, c1, c2 in zip(obs.dofs, cm, ec):
            dofs.append({"dof": str(d), "node": int(d.node), "comac": float(c1), "ecomac": float(c2)})
    node_region: dict[int, list[str]] = {}
    names = _regions(engine, candidates)
    structure = engine.prepared.structure
    for r in names:
        for n in structure.region_nodes(r):
            node_region.setdefault(int(n), []).append(r)
    # regions
    by_region: dict[str, dict[str, Any]] = {r: {"region": r, "stiffness": 0.0, "mass": 0.0, "damping": 0.0} for r in names}
    parts = [c for c in candidates if c.type in ("stiffness", "mass", "region_damping") and c.target in by_region]
    masses = [c for c in candidates if c.type in ("added_mass", "sensor_mass")]
    gains = _gains(engine, obs, null, parts)
    gains.update(_gains(engine, obs, null, masses, refine=3))
    for c in parts:
        key = {"stiffness": "stiffness", "mass": "mass", "region_damping": "damping"}[c.type]
        by_region[c.target][key] = gains[c.name]
    energy = _force_residual_energy(engine, obs, null, names)
    comac_by_region: dict[str, list[float]] = {}
    for row in dofs:
        for r in node_region.get(row["node"], []):
            comac_by_region.setdefault(r, []).append(1.0 - row["comac"])
    regions = []
    for r, row in by_region.items():
        score = max(row["stiffness"], row["mass"], row["damping"])
        kind = max(("stiffness", "mass", "damping"), key=lambda k: row[k])
        regions.append({
            "region": r, "score": float(score), "dominant": kind,
            "evidence": {
                "sensitivity_stiffness": float(row["stiffness"]), "sensitivity_mass": float(row["mass"]), "sensitivity_damping": float(row["damping"]),
                "force_residual_share": float(energy.get(r, 0.0)),
                "one_minus_comac": float(np.mean(comac_by_region[r])) if r in comac_by_region else None,
                "test_dofs": len(comac_by_region.get(r, [])),
            },
        })
    regions.sort(key=lambda x: -x["score"])
    for k, r in enumerate(regions, 1):
        r["rank"] = k
    bands: list[dict] = []
    if frf is not None:
        err = frf_errors(engine, null, frf)
        bands = [dict(b, sensors=None) for b in err["bands"]]
        for b in bands:
            b.pop("sensors")
        bands.append({"band_hz": list(engine.band_hz), "error": err["overall"], "per_sensor": err["sensors"]})
    sensors = channel_gains(obs, null)
    points = [{"point": c.target, "score": gains[c.name], "kind": "mass"} for c in masses]
    points.sort(key=lambda x: -x["score"])
    for k, r in enumerate(points, 1):
        r["rank"] = k
    return Localization(tuple(ranked_modes), tuple(regions), tuple(dofs), tuple(bands), tuple(sensors), tuple(points))
