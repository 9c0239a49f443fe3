"""The fit of a set of candidate effects to the test data, and the ingredients of its evidence.

:func:`fit_effects` fits the parameters of a set of effects (and the Rayleigh α, β, nuisance
parameters of every model, the null model included: a change of distributed damping is never
read as a gap) by a grid over the newest effect's prior range, then bounded least squares
(:func:`scipy.optimize.least_squares`, trust-region reflective, with a forward-difference
Jacobian that holds the mode pairing, and the exact one for α, β under proportional damping)
under a continuation of the uncertainty scale (× 25, × 4, × 1: the robust likelihood is
multimodal at gaps of many standard deviations). It returns a :class:`Fit`: the misfit, the
Laplace evidence (Beck & Yuen 2004), BIC, the standard errors and 90 % intervals.

Priors: uniform in the internal coordinate of each parameter (log for scales, masses,
stiffnesses, dampers; the grid for spires, a sign or an axis); α ∈ [0, 30] rad/s, β ∈ [0, 5e-3] s/rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares, minimize_scalar, nnls

from .engine import Engine
from .library import Candidate
from .observations import Observations
from .residuals import Prediction, Residuals, residuals

__all__ = ["Fit", "fit_effects", "SCHEDULE", "profiled", "profile_gain", "linear_scale", "SCALE_TYPES", "rayleigh_design", "rayleigh_solve"]

_TWO_PI = 2.0 * math.pi
#: Rayleigh nuisance parameters: scales and prior upper bounds (rad/s; s/rad).
_ALPHA_SCALE, _ALPHA_MAX = 1.0, 30.0
_BETA_SCALE, _BETA_MAX = 1.0e-3, 5.0e-3



@dataclass(frozen=True, eq=False)
class Fit:
    """A fitted set of effects (with Rayleigh α, β).

    Attributes
    ----------
    effects
        ``(candidate, value)`` pairs, physical units.
    alpha, beta
        Rayleigh damping (rad/s, s/rad).
    chi2
        Misfit (sum of squared normalised residuals) over the modes fitted.
    n_residuals
        Length of the residual vector.
    log_evidence
        Laplace approximation of ``log p(data | model class)`` (up to the constant shared by all
        models): ``−χ²/2 + log prior(θ̂) + (P/2) log 2π − ½ log det H`` (H = JᵀJ), or the grid
        marginal for a spires candidate.
    bic
        ``χ² + P ln n`` (for comparison).
    std
        Standard error of each effect's value (physical units; from the internal coordinate).
    interval
        90 % interval of each effect's value (from the Laplace posterior in the internal coordinate).
    at_bound
        Whether each effect's value ended on its prior's bound.
    residuals
        The residuals at the optimum.
    prediction
        The model's modes at the optimum.
    fisher
        The Gauss-Newton information ``JᵀJ`` over the free parameters ``free`` (indices into the
        effects followed by α, β; internal coordinates): what the data fix jointly
        (:mod:`.identifiable`).
    """

    effects: tuple[tuple[Candidate, float], ...]
    alpha: float
    beta: float
    chi2: float
    n_residuals: int
    log_evidence: float
    bic: float
    std: tuple[float, ...]
    interval: tuple[tuple[float, float], ...]
    at_bound: tuple[bool, ...]
    residuals: Residuals
    prediction: Prediction
    evaluations: int = 0
    modes: tuple[int, ...] | None = None
    fisher: np.ndarray | None = None
    free: tuple[int, ...] = ()

    @property
    def candidates(self) -> tuple[Candidate, ...]:
        return tuple(c for c, _ in self.effects)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.candidates)

    @property
    def n_parameters(self) -> int:
        return len(self.effects) + 2

    def holds_null(self, k: int) -> bool:
        """Whether effect ``k``'s 90 % interval holds its null value: the null itself (a scale's
        1, a spring's model spires), or the prior's end on the null's side where the null lies
        beyond the range (a joint's ∞: its stiff bound; a damper's or a lossy region's 0: the
        lower bound) — the test cannot tell the effect from its absence."""
        c = self.effects[k][0]
        lo, hi = self.interval[k]
        if c.scale == "grid":
            return bool(lo <= c.null <= hi)
        a, b = c.to_unit(lo), c.to_unit(hi)
        edge = 1e-4 * (c.unit_bounds[1] - c.unit_bounds[0])  # the interval is clipped to the range
        if c.null <= c.lower:
            return bool(a <= c.unit_bounds[0] + edge)
        if c.null >= c.upper:
            return bool(b >= c.unit_bounds[1] - edge)
        return bool(a <= c.to_unit(c.null) <= b)


#: The continuation of a fit: every standard deviation × these factors in turn (the likelihood of
#: precise frequencies is narrow; a wide one first finds the basin, then it is narrowed).
SCHEDULE: tuple[float, ...] = (25.0, 4.0, 1.0)


def _rayleigh_profile(obs: Observations, pred: Prediction, res: Residuals, alpha: float, beta: float, modes: Sequence[int] | None) -> tuple[float, float]:
    """(α, β) ≥ 0 minimising the damping residuals, linearised at the prediction: ∂ζ/∂α = 1/2ω,
    ∂ζ/∂β = ω/2 (exact for the Rayleigh part, first order with localised damping)."""
    ti = [i for i in res.pairs if modes is None or i in modes]
    if len(ti) < 2:
        return alpha, beta
    mj = [res.pairs[i] for i in ti]
    w = _TWO_PI * pred.undamped_frequency[mj]
    s = obs.damping_sigma[ti]
    A = rayleigh_design(w, s)
    rhs = (obs.damping[ti] - pred.damping[mj]) / s + A[:, 0] * alpha / _ALPHA_SCALE + A[:, 1] * beta / _BETA_SCALE
    return rayleigh_solve(A, rhs)


def rayleigh_design(omega: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """The Rayleigh damping's columns, ``ζ = α/(2ω) + βω/2`` (ω in rad/s), in units of ``sigma``
    per mode and of the fit's scales of α (rad/s) and β (s/rad): the design matrix of every
    (α, β) least-squares fit (:func:`rayleigh_solve`)."""
    return np.column_stack([1.0 / (2 * omega) * _ALPHA_SCALE / sigma, omega / 2 * _BETA_SCALE / sigma])


def rayleigh_solve(A: np.ndarray, rhs: np.ndarray, *, bounded: bool = True) -> tuple[float, float]:
    """(α, β) ≥ 0 (rad/s, s/rad) minimising ``|A x − rhs|²`` for the design ``A`` of
    :func:`rayleigh_design`; each at most the fits' prior bound (α 30 rad/s, β 5e-3 s/rad)
    unless ``bounded`` is false (what Rayleigh damping can reproduce at all)."""
    x, _ = nnls(A, rhs)
    if not bounded:
        return float(x[0]) * _ALPHA_SCALE, float(x[1]) * _BETA_SCALE
    return min(float(x[0]) * _ALPHA_SCALE, _ALPHA_MAX), min(float(x[1]) * _BETA_SCALE, _BETA_MAX)


def _evaluate(engine: Engine, obs: Observations, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float, modes: Sequence[int] | None,
              pairs: Mapping[int, int] | None = None, clusters: Sequence[Sequence[int]] | None = None) -> tuple[Prediction, Residuals]:
    pred = engine.predict(effects, alpha, beta)
    res = residuals(obs, pred, modes=modes, pairs=pairs, clusters=clusters)
    return pred, res


def profiled(engine: Engine, obs: Observations, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float,
              modes: Sequence[int] | None, iterations: int = 2) -> tuple[Prediction, Residuals, float, float]:
    """Evaluate with (α, β) re-fitted to the damping (exactly for proportional damping).

    Under proportional damping the re-fitted α, β change the poles' damping only: the modes
    kept, their frequencies (|λ| = ω) and their shapes up to a factor per mode (which no MAC
    sees) stay, so the re-evaluation keeps the pairing it had (:func:`_same_modes`) instead of
    pairing again."""
    proportional = not any(c.damping for c, _ in effects)
    pred, res = _evaluate(engine, obs, effects, alpha, beta, modes)
    for _ in range(1 if proportional else iterations):
        a2, b2 = _rayleigh_profile(obs, pred, res, alpha, beta, modes)
        if abs(a2 - alpha) < 1e-9 and abs(b2 - beta) < 1e-12:
            break
        alpha, beta = a2, b2
        if proportional:
            pred2 = engine.predict(effects, alpha, beta)
            same = _same_modes(pred, pred2)
            pred, res = pred2, residuals(obs, pred2, modes=modes, pairs=res.pairs if same else None, clusters=res.clusters if same else None)
        else:
            pred, res = _evaluate(engine, obs, effects, alpha, beta, modes)
    return pred, res, alpha, beta


def _same_modes(a: Prediction, b: Prediction) -> bool:
    """Whether two predictions of one undamped model under proportional damping hold the same
    modes (the same undamped frequencies, none dropped as overdamped)."""
    fa, fb = a.undamped_frequency, b.undamped_frequency
    return fa.shape == fb.shape and bool(np.all(np.abs(fa - fb) <= 1e-12 * np.maximum(fa, 1.0)))


def _to_x(effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float) -> np.ndarray:
    return np.array([c.to_unit(v) for c, v in effects] + [alpha / _ALPHA_SCALE, beta / _BETA_SCALE])


def _from_x(cands: Sequence[Candidate], x: np.ndarray) -> tuple[list[tuple[Candidate, float]], float, float]:
    effects = [(c, c.from_unit(float(u))) for c, u in zip(cands, x[:-2])]
    return effects, float(x[-2]) * _ALPHA_SCALE, float(x[-1]) * _BETA_SCALE


def _bounds(cands: Sequence[Candidate]) -> tuple[np.ndarray, np.ndarray]:
    lo = [c.unit_bounds[0] for c in cands] + [0.0, 0.0]
    hi = [c.unit_bounds[1] for c in cands] + [_ALPHA_MAX / _ALPHA_SCALE, _BETA_MAX / _BETA_SCALE]
    return np.array(lo), np.array(hi)


def _robust_slope(obs: Observations, raw: np.ndarray) -> np.ndarray:
    """d r̃ / d r of the robust pseudo-residual."""
    nu = obs.noise.nu
    rt = obs.noise.robust(raw)
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.where(np.abs(raw) > 1e-12, (nu + 1.0) * raw / ((nu + raw * raw) * rt), math.sqrt((nu + 1.0) / nu))
    return slope


def _rayleigh_jacobian(obs: Observations, pred: Prediction, res: Residuals) -> np.ndarray:
    """∂r̃/∂(α/α_s, β/β_s) under Rayleigh damping only: only the damping residuals move,
    ζ = α/2ω + βω/2 exactly."""
    n = len(res.modes)
    J = np.zeros((n, 4, 2))
    for a, i in enumerate(res.modes):
        j = res.pairs.get(i)
        if j is None:
            continue
        w = _TWO_PI * pred.undamped_frequency[j]
        s = obs.damping_sigma[i]
        slope = float(_robust_slope(obs, np.array([res.raw[a, 1]]))[0])
        J[a, 1, 0] = slope * _ALPHA_SCALE / (2 * w) / s
        J[a, 1, 1] = slope * _BETA_SCALE * w / 2 / s
    return J.reshape(n * 4, 2)



def _jacobian(engine: Engine, obs: Observations, cands: Sequence[Candidate], x: np.ndarray, free: np.ndarray, res: Residuals, pred: Prediction,
              modes: Sequence[int] | None, hi: np.ndarray) -> np.ndarray:
    """Forward differences with the pairing and the close-mode clusters of ``res`` held (a
    re-pairing would make the residuals jump); under proportional damping the exact α, β columns."""
    proportional = not any(c.damping for c in cands)
    steps = np.where(np.arange(x.size) < len(cands), 1e-4, 1e-3)
    J = np.zeros((res.vector.size, x.size))
    for k in np.flatnonzero(free):
        if proportional and k >= len(cands):
            continue
        h = steps[k] if x[k] + steps[k] <= hi[k] else -steps[k]
        x2 = x.copy()
        x2[k] += h
        eff, a, b = _from_x(cands, x2)
        _, r2 = _evaluate(engine, obs, eff, a, b, modes, res.pairs, res.clusters)
        J[:, k] = (r2.vector - res.vector) / h
    if proportional:
        J[:, len(cands):] = _rayleigh_jacobian(obs, pred, res)
    return J


def _bounded_fit(engine: Engine, obs: Observations, cands: Sequence[Candidate], x0: np.ndarray, free: np.ndarray, modes: Sequence[int] | None,
                 *, max_iterations: int = 12, tolerance: float = 1e-5) -> tuple[np.ndarray, Residuals, Prediction, np.ndarray]:
    """Bounded least squares on the free coordinates (:func:`scipy.optimize.least_squares`,
    ``trf``); returns the optimum, its residuals and prediction and the Jacobian there."""
    lo, hi = _bounds(cands)
    x = np.clip(x0.astype(float), lo, hi)
    fi = np.flatnonzero(free)
    memo: dict[bytes, tuple[np.ndarray, Prediction, Residuals]] = {}

    def point(xf: np.ndarray) -> tuple[np.ndarray, Prediction, Residuals]:
        key = np.asarray(xf, dtype=float).tobytes()
        hit = memo.get(key)
        if hit is None:
            xv = x.copy()
            xv[fi] = xf
            eff, a, b = _from_x(cands, xv)
            pred, res = _evaluate(engine, obs, eff, a, b, modes)
            hit = (xv, pred, res)
            memo[key] = hit
        return hit

    def fun(xf: np.ndarray) -> np.ndarray:
        return point(xf)[2].vector

    def jac(xf: np.ndarray) -> np.ndarray:
        xv, pred, res = point(xf)
        return _jacobian(engine, obs, cands, xv, free, res, pred, modes, hi)[:, fi]

    if fi.size == 0:
        xv, pred, res = point(x[fi])
        return xv, res, pred, np.zeros((res.vector.size, x.size))
    r = least_squares(fun, x[fi], jac=jac, bounds=(lo[fi], hi[fi]), method="trf", ftol=tolerance, xtol=1e-9, gtol=1e-10,
                      max_nfev=2 * max_iterations, x_scale="jac")
    xv, pred, res = point(r.x)
    J = np.zeros((res.vector.size, x.size))
    J[:, fi] = r.jac
    return xv, res, pred, J


def fit_effects(
    engine: Engine,
    obs: Observations,
    effects: Sequence[Candidate],
    *,
    start: Sequence[float] | None = None,
    alpha: float = 0.5,
    beta: float = 5e-4,
    search: Sequence[int] = (),
    modes: Sequence[int] | None = None,
    grid_points: int = 9,
    schedule: Sequence[float] = SCHEDULE,
) -> Fit:
    """Fit the parameters of ``effects`` (and α, β) to the observations.

    Parameters
    ----------
    engine, obs
        The model side and the test side.
    effects
        The candidates of the model (none: the null model, α and β only).
    start
        Starting values (physical units; default each candidate's :meth:`~Candidate.start`).
    search
        Indices of effects whose parameter is first searched on a grid over its prior range (the
        others start at ``start``): the newly added effect in a stepwise step.
    modes
        Test modes fitted (indices into ``obs``; default all): the rest are held out.
    grid_points
        Points of the grid search (log-spaced over the prior range).
    schedule
        The continuation: the fit is made with every standard deviation × each factor in turn
        (the grid search at the first), the last being 1.
    """
    cands = list(effects)
    n0 = engine.n_evaluations
    values = [float(start[k]) if start is not None and start[k] is not None else c.start() for k, c in enumerate(cands)]
    schedule = tuple(schedule) or (1.0,)
    grid_idx = [k for k in search if cands[k].scale == "grid"]
    if grid_idx:
        return _fit_grid(engine, obs, cands, values, alpha, beta, grid_idx[0], search, modes, grid_points, n0, schedule)
    return _fit_continuous(engine, obs, cands, values, alpha, beta, search, modes, grid_points, n0, schedule)


def _fit_continuous(engine, obs, cands, values, alpha, beta, search, modes, grid_points, n0, schedule, *, log_prior_extra: float = 0.0) -> Fit:
    values = list(values)
    wide = obs.with_scale(schedule[0])
    free_idx = [k for k, c in enumerate(cands) if c.scale != "grid"]
    one_d = len(free_idx) == 1 and list(search) == free_idx
    # 1. grid over the searched parameters (one at a time, the others held), α, β profiled, wide
    for k in search:
        c = cands[k]
        if c.scale == "grid":
            continue
        lo, hi = c.unit_bounds
        best = None
        for u in np.linspace(lo, hi, grid_points):
            trial = list(values)
            trial[k] = c.from_unit(u)
            _, res, a, b = profiled(engine, wide, list(zip(cands, trial)), alpha, beta, modes)
            if best is None or res.chi2 < best[0]:
                best = (res.chi2, trial[k], a, b)
        values[k], alpha, beta = best[1], best[2], best[3]  # type: ignore[index]
    if not cands or not search:
        _, _, alpha, beta = profiled(engine, wide, list(zip(cands, values)), alpha, beta, modes)
    free = np.array([c.scale != "grid" for c in cands] + [True, True])
    if one_d:
        # 2a. one parameter: a bounded scalar search of the profiled misfit at each width
        k = free_idx[0]
        c = cands[k]
        lo, hi = c.unit_bounds
        half = 1.5 * (hi - lo) / max(grid_points - 1, 1)
        u = c.to_unit(values[k])
        ab = [alpha, beta]
        for factor in schedule:
            scaled = obs.with_scale(factor)

            def objective(uv: float) -> float:
                trial = list(values)
                trial[k] = c.from_unit(uv)
                return profiled(engine, scaled, list(zip(cands, trial)), ab[0], ab[1], modes, iterations=1)[1].chi2

            a_, b_ = max(lo, u - half), min(hi, u + half)
            # to 1e-4 of the range at the last width: the bounded least squares after it polishes
            tol = (1e-3 if factor > 1.0 else 1e-4) * (hi - lo)
            r = minimize_scalar(objective, bounds=(a_, b_), method="bounded", options={"xatol": tol, "maxiter": 12})
            if r.fun <= objective(u):
                u = float(r.x)
            trial = list(values)
            trial[k] = c.from_unit(u)
            _, _, ab[0], ab[1] = profiled(engine, scaled, list(zip(cands, trial)), ab[0], ab[1], modes)
            half = max(half / 4.0, 1e-4 * (hi - lo))
        values[k] = c.from_unit(u)
        x = _to_x(list(zip(cands, values)), ab[0], ab[1])
        x, res, pred, J = _bounded_fit(engine, obs, cands, x, free, modes, max_iterations=4)
    else:
        # 2b. bounded least squares on everything, narrowing the likelihood step by step
        x = _to_x(list(zip(cands, values)), alpha, beta)
        for factor in schedule:
            x, res, pred, J = _bounded_fit(engine, obs.with_scale(factor), cands, x, free, modes, max_iterations=12 if factor <= 1.0 else 5)
    eff, a, b = _from_x(cands, x)
    return _finish(cands, eff, a, b, x, res, pred, J, free, engine.n_evaluations - n0, modes, log_prior_extra)


def _finish(cands, eff, a, b, x, res, pred, J, free, n_eval, modes, log_prior_extra=0.0) -> Fit:
    lo, hi = _bounds(cands)
    fi = np.flatnonzero(free)
    H = J[:, fi].T @ J[:, fi]
    widths = (hi - lo)[fi]
    # Laplace: prior density uniform in the internal coordinates (a box); in the box's unit
    # coordinates the posterior's widths are √(2π/λ_i) along the eigenvectors of the Hessian, and
    # no direction is wider than the prior: log Occam = Σ_i min(0, ½ log(2π/λ_i)). This is the
    # joint determinant when every direction is informative, and it still charges the thin
    # direction of two parameters the data pin only in a combination (two look-alike effects).
    D = np.diag(widths)
    lam = np.linalg.eigvalsh(D @ H @ D) if fi.size else np.zeros(0)
    log_occam = float(np.sum(np.minimum(0.0, 0.5 * np.log(2 * np.pi / np.maximum(lam, 1e-300)))))
    floor = (2 * np.pi) / widths**2
    Hf = H + np.diag(floor * 1e-3)
    try:
        cov = np.linalg.inv(Hf)
    except np.linalg.LinAlgError:
        cov = np.diag(1.0 / np.diag(Hf))
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    chi2 = res.chi2
    log_z = -0.5 * chi2 + log_occam + log_prior_extra
    n = res.vector.size
    bic = chi2 + len(fi) * math.log(max(n, 1))
    std, interval, at_bound = [], [], []
    pos = {int(k): j for j, k in enumerate(fi)}
    for k, (c, v) in enumerate(eff):
        if k in pos:
            su = float(sd[pos[k]])
            u = float(x[k])
            # the 90 % interval, within the prior's range
            ua, ub = max(u - 1.645 * su, lo[k]), min(u + 1.645 * su, hi[k])
            if c.scale == "log":
                std.append(v * su)
                interval.append((c.from_unit(ua), c.from_unit(ub)))
            else:
                std.append(su)
                interval.append((ua, ub))
            edge = 1e-4 * (hi[k] - lo[k])
            at_bound.append(bool(x[k] <= lo[k] + edge or x[k] >= hi[k] - edge))
        else:
            std.append(float("nan"))
            interval.append((float(v), float(v)))
            at_bound.append(False)
    return Fit(tuple(eff), a, b, chi2, n, log_z, bic, tuple(std), tuple(interval), tuple(at_bound), res, pred, n_eval,
               None if modes is None else tuple(int(m) for m in modes), H, tuple(int(k) for k in fi))


def _fit_grid(engine, obs, cands, values, alpha, beta, k, search, modes, grid_points, n0, schedule) -> Fit:
    """A discrete parameter (spires, a sign, an axis): the misfit at every grid value with α, β
    profiled (and the other effects held); the two best grid values fitted fully (with the other
    parameters). The evidence is the grid marginal ``log Σ_n (1/K) Z_n`` (the values not fitted
    fully use their profiled misfit and the best fit's Occam factor); the value is the best grid
    point and its uncertainty the posterior standard deviation over the grid."""
    c = cands[k]
    K = len(c.grid)
    others = [j for j in search if j != k]
    prof = []
    for g in c.grid:
        trial = list(values)
        trial[k] = g
        _, res, _, _ = profiled(engine, obs, list(zip(cands, trial)), alpha, beta, modes)
        prof.append(res.chi2)
    top = list(np.argsort(prof)[:2])
    fits = {}
    for t in top:
        trial = list(values)
        trial[k] = c.grid[t]
        fits[t] = _fit_continuous(engine, obs, cands, trial, alpha, beta, others, modes, grid_points, n0, schedule, log_prior_extra=-math.log(K))
    best_t = min(fits, key=lambda t: -fits[t].log_evidence)
    best = fits[best_t]
    occam = best.log_evidence + 0.5 * best.chi2
    logz = np.array([fits[t].log_evidence if t in fits else -0.5 * prof[t] + occam for t in range(K)])
    m = float(logz.max())
    total = m + math.log(float(np.sum(np.exp(logz - m))))
    post = np.exp(logz - total)
    grid = np.array(c.grid)
    mean = float(post @ grid)
    sd = float(math.sqrt(max(post @ (grid - mean) ** 2, 0.0)))
    order = np.argsort(grid)
    cum = np.cumsum(post[order])
    g_sorted = grid[order]
    lo90 = float(g_sorted[min(int(np.searchsorted(cum, 0.05)), K - 1)])
    hi90 = float(g_sorted[min(int(np.searchsorted(cum, 0.95)), K - 1)])
    std, interval, at_bound = list(best.std), list(best.interval), list(best.at_bound)
    std[k] = sd
    interval[k] = (lo90, hi90)
    far = max(abs(g - c.null) for g in c.grid)
    # a spires value at the grid's far end is on its prior's bound; a sign or an axis has no bound
    at_bound[k] = bool(c.type == "spires" and abs(c.grid[best_t] - c.null) >= far - 1e-9)
    return replace(best, log_evidence=total, std=tuple(std), interval=tuple(interval), at_bound=tuple(at_bound), evaluations=engine.n_evaluations - n0)


def linear_scale(fit: Fit) -> float:
    """The widening of the standard deviations at which first-order sensitivities mean something
    for ``fit``'s residuals: ×25, or twice the median normalised residual if larger (the bulk of
    the residuals in the near-Gaussian range of the robust likelihood)."""
    raw = np.abs(fit.residuals.raw)
    raw = raw[np.isfinite(raw)]
    return float(max(SCHEDULE[0], 2.0 * float(np.median(raw)) if raw.size else 0.0))


#: Types whose parameter is a scale or a factor (1 at the null, either way).
SCALE_TYPES = ("stiffness", "mass", "bands", "hammer_calibration", "sensor_gain")


def profile_base(engine: Engine, obs: Observations, current: Fit, *, modes: Sequence[int] | None = None) -> Residuals:
    """``current``'s residuals as :func:`profile_gain` measures every candidate's gain from
    (the standard deviations widened, α and β profiled once): the same for every candidate of
    a screen, which makes it once."""
    _, r0, _, _ = profiled(engine, obs.with_scale(SCHEDULE[0]), list(current.effects), current.alpha, current.beta, modes, iterations=1)
    return r0


def profile_gain(engine: Engine, obs: Observations, current: Fit, cand: Candidate, *, points: int = 7, modes: Sequence[int] | None = None,
                 base: Residuals | None = None) -> float:
    """The misfit reduction adding ``cand`` to ``current`` buys on a coarse grid of its prior
    range (the other effects held, α and β profiled), with the standard deviations widened as at
    the start of a fit's continuation: a cheap, nonlinear screen (a first-order score test says
    nothing when the gap is several standard deviations wide, which precise frequencies make
    the rule). ``base``: :func:`profile_base` of ``current``, when already made."""
    wide = obs.with_scale(SCHEDULE[0])
    effects = list(current.effects)
    r0 = profile_base(engine, obs, current, modes=modes) if base is None else base
    if cand.scale == "grid":
        values = list(cand.grid)
    else:
        lo, hi = cand.unit_bounds
        values = [cand.from_unit(u) for u in np.linspace(lo, hi, points)]
        if cand.type in SCALE_TYPES:  # small changes too, either way
            values += [cand.null * 0.97, cand.null * 1.03]
    best = r0.chi2
    for v in values:
        _, r, _, _ = profiled(engine, wide, effects + [(cand, v)], current.alpha, current.beta, modes, iterations=1)
        best = min(best, r.chi2)
    return float(r0.chi2 - best)
