"""Maximum-likelihood refinement of a modal model (MLMM).

El-Kafafy, Peeters, Guillaume & De Troyer 2016 (MSSP 73, 1–24, "Constrained maximum
likelihood modal parameter identification applied to structural dynamics") estimate the
modal model directly by minimising the variance-weighted frequency-domain error

    J(θ) = Σ_{d,k,f} |H_dk(ω_f) − Ĥ_dk(ω_f, θ)|² / var H_dk(ω_f),

the maximum-likelihood cost for circular complex Gaussian FRF noise, over
``θ = (λ_i, l_i, ψ_i, LR, UR)``. Here:

- the variance comes from the coherence and the number of averages of the H1 estimate,
  ``var Ĥ ≈ (1 − γ²)|Ĥ|²/(γ² n_avg)`` with ``Ĥ`` the FRF the coherence was estimated with
  (Bendat & Piersol, *Random Data*, §9.2.4), or is taken as constant when the set has no
  coherence (``weighting="auto"``). The product is ``(Ĝ_yy − |Ĝ_xy|²/Ĝ_xx)/(n_avg Ĝ_xx)``, the
  output power the H1 regression leaves unexplained: smooth through the anti-resonances and,
  for Gaussian noise, independent of ``Ĥ``'s error (the residual of a least-squares fit is
  independent of its coefficients). The ratio must not be multiplied by another ``|H|``
  (an earlier version used the starting model's): at the anti-resonances, where the model's
  and the data's zeros differ, that variance was wrong by ``|H_model|²/|Ĥ|²``, 1 % of the
  lines held 84 % of the cost of the ten-mode set at 5 % noise, ``s²`` came out 2.1 instead
  of ½ and the standard deviations 0.6–2× off, mode by mode;
- the shapes and residual terms, which enter linearly and belong to one DOF each, are
  eliminated (variable projection with the Schur complement of the normal equations,
  Golub & Pereyra 2003, Inverse Problems 19, R1–R26), and Levenberg–Marquardt steps are
  taken on the poles and participation factors only; one component of each participation
  vector is held fixed to remove the ψ–l scale freedom;
- a step is taken only if it lowers the cost and keeps every pole within a trust region
  around its start (``max_pole_shift`` half-power half-bandwidths), and the refined model is
  returned only if its cost is below that of the starting model (else the start, with
  ``accepted=False``);
- a per-mode adequacy guard: the ML estimate is unbiased only where the model describes the
  data to within the noise. Where the weighted residual around a mode's resonance stays
  above ``adequacy`` times the noise variance after refinement, model errors (not noise)
  set that pole, and it is held at its start while the others are refined again. On the
  default campaign the residual is 26–1300 times the coherence's variance around every mode
  (leakage, out-of-band modes, the unmodelled suspension and the merged 34.2 Hz mode), and
  even without noise MLMM moved exact poles by up to 4 %; there every mode is held;
- the standard deviations of frequency and damping come from the pole block of
  ``s² (JᵀJ)⁻¹`` (``s²`` the residual cost over the degrees of freedom), which is the
  inverse of the Schur complement, propagated to ``|λ|/2π`` and ``−Re λ/|λ|``. ``J`` is the
  Jacobian of the ``2 N`` real residuals (real and imaginary parts of the ``N`` weighted
  complex ones) and the degrees of freedom are ``2 N`` minus the real parameters: with
  weights ``1/σ`` and circular noise each real residual has variance ½, and so has ``s²``
  (measured: 0.4996 ± 0.006 over 100 seeds). On H1 estimates of ``n_avg`` averages the
  weights are themselves estimates (``2(n_avg − 1)`` real degrees of freedom per line):
  ``s²`` is then ``½ · n_avg/(n_avg − 2)`` (0.83 for 5 averages, measured 0.83) and the
  reported σ about 1.2 times smaller than the scatter (measured on line-by-line H1
  simulations of the ten-mode set, 30 seeds, 5 averages), the cost of weights estimated from
  a few averages ("sample maximum likelihood").

The exponential window is handled as in :mod:`ema.identify.lsfd`: the model is evaluated at
``s = σ + iω`` with the structure's poles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Mapping

import numpy as np

from .._validate import frozen_array, frozen_mapping
from ..errors import InputError, NumericalError
from ..frf import FRF
from ..modal import ModalModel
from ..synthesis import pole_factors
from ..threads import serial_blas
from ._common import ReferenceAxis, band_of, band_weights, orient
from .lsfd import check_model_dofs, drop_dc, evaluate, fit_quality, fit_shapes_fixed, laplace

__all__ = ["Refinement", "refine_model", "pole_uncertainty", "shape_uncertainty"]


@dataclass(frozen=True, eq=False)
class Refinement:
    """Result of :func:`refine_model`.

    Parameters
    ----------
    model
        The refined model (or the starting one if no improvement was found), with
        ``frequency_std`` (Hz) and ``damping_std``.
    initial_cost, final_cost
        The weighted cost of the starting model and of the returned one.
    cost_history
        Cost after each accepted iteration (first entry: the start with its shapes and
        residuals re-fitted under the same weighting).
    iterations
        Number of Levenberg–Marquardt iterations taken.
    accepted
        True if the refined model lowered the cost and was returned.
    converged
        True if the relative cost change fell below the tolerance.
    frac, relative_error
        Fit quality of the returned model per FRF, as in :class:`ShapeFit`.
    metadata
        Weighting, band, the noise scale ``s²`` …
    """

    model: ModalModel
    initial_cost: float
    final_cost: float
    cost_history: np.ndarray
    iterations: int
    accepted: bool
    converged: bool
    frac: np.ndarray
    relative_error: np.ndarray
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "cost_history", frozen_array(self.cost_history, dtype=float, field="cost_history", ndim=1))
        set_(self, "frac", frozen_array(self.frac, dtype=float, field="frac", ndim=2))
        set_(self, "relative_error", frozen_array(self.relative_error, dtype=float, field="relative_error", ndim=2))
        set_(self, "metadata", frozen_mapping(self.metadata))

    def __repr__(self) -> str:
        state = "accepted" if self.accepted else "not accepted"
        return (
            f"Refinement({self.model.n_modes} modes, cost {self.initial_cost:.6g} → {self.final_cost:.6g}, "
            f"{self.iterations} iterations, {state})"
        )


def refine_model(
    frf: FRF,
    model: ModalModel,
    *,
    band: tuple[float, float] | None = None,
    weighting: Literal["auto", "coherence", "none"] | Any = "auto",
    reference: ReferenceAxis = "auto",
    max_iterations: int = 30,
    tolerance: float = 1e-9,
    max_pole_shift: float = 1.0,
    adequacy: float = 4.0,
    chunk_size: int = 32,
    progress: bool = False,
) -> Refinement:
    """Maximum-likelihood refinement of ``model`` on ``frf`` (MLMM).

    Parameters
    ----------
    frf
        The FRF set the model was identified from.
    model
        Start, e.g. ``fit_shapes(frf, select_poles(estimate_poles(frf))).model``; it must
        have shapes at the FRF set's shape DOFs and participation at its references.
    band
        Band in Hz; default the band recorded by :func:`fit_shapes`, else the whole axis.
    weighting
        ``"auto"`` (``"coherence"`` when the set has coherence, else ``"none"``),
        ``"coherence"``, ``"none"`` or weights (1/σ) broadcastable to ``frf.data``.
    reference
        Reference axis, as in :func:`ema.identify.estimate_poles`.
    max_iterations, tolerance
        Stop after that many iterations or when the relative cost decrease is below
        ``tolerance``.
    max_pole_shift
        Trust region: no pole moves farther from its start than this many times its
        ``|Re λ|`` (the half-power half-bandwidth, rad/s). Keeps poles of badly fitted modes
        from drifting onto a neighbour's.
    adequacy
        Per-mode guard: a mode whose residual around its resonance (``|f − f_i| ≤ 2 ζ_i
        f_i``), after refining every mode, still exceeds this many times the noise variance
        (from the coherence; without it, the cost per degree of freedom) is held at its start
        and the others are refined again (``metadata["held_modes"]``,
        ``metadata["local_cost"]``): there model errors, not the noise, set the ML estimate.
        ``inf`` turns it off.
    chunk_size
        Most shape DOFs processed together when assembling the normal equations (fewer
        when the Jacobian of a chunk would exceed about 50 MB).
    progress
        A tqdm bar over the Levenberg–Marquardt iterations (on a terminal only); off by default.

    Returns
    -------
    Refinement
    """
    from tqdm.auto import tqdm

    bar = tqdm(desc="MLMM", unit="it", leave=False, disable=None if progress else True)
    try:
        with serial_blas():
            return _refine_model(frf, model, band, weighting, reference, max_iterations, tolerance, max_pole_shift, adequacy, chunk_size, bar)
    finally:
        bar.close()


def _refine_model(
    frf: FRF,
    model: ModalModel,
    band: tuple[float, float] | None,
    weighting: Any,
    reference: ReferenceAxis,
    max_iterations: int,
    tolerance: float,
    max_pole_shift: float,
    adequacy: float,
    chunk_size: int,
    bar: Any,
) -> Refinement:
    if model.n_modes == 0:
        raise NumericalError("the model has no modes to refine")
    pb = _problem(frf, model, band, weighting, reference)
    weighting, data, rows, cols, s, q, use_lr, use_ur = pb.weighting, pb.data, pb.rows, pb.cols, pb.s, pb.q, pb.use_lr, pb.use_ur
    H, freq = data.H, data.frequency
    n_d, m, n_f = H.shape
    n = model.n_modes
    lam0 = model.poles.copy()
    part0 = model.participation[cols].copy()
    psi_in = model.shapes[rows]
    LR_in, UR_in = pb.LR_in, pb.UR_in
    calibrated = isinstance(weighting, str) and weighting == "coherence" and data.weight is not None
    w, weight_arg = pb.w, pb.weight_arg

    def cost_of(lam: np.ndarray, part: np.ndarray, psi: np.ndarray, LR: np.ndarray, UR: np.ndarray) -> float:
        Hm = evaluate(s, lam, psi, part, LR if use_lr else None, UR if use_ur else None, q)
        return float(np.sum(np.abs(w * (H - Hm)) ** 2))

    def locals_for(lam: np.ndarray, part: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return fit_shapes_fixed(H, s, lam, part, q, use_lr, use_ur, weight_arg)

    initial_cost = cost_of(lam0, part0, psi_in, LR_in, UR_in)
    if not np.isfinite(initial_cost):
        raise NumericalError("the starting model's cost is not finite; check the weights and the model")
    fixed = np.argmax(np.abs(part0), axis=0)  # the participation component held fixed per mode
    # Each pole stays within max_pole_shift half-power half-bandwidths |Re λ| of its start:
    # without it, poles of modes the model cannot fit well (edge modes, unmodelled
    # suspension modes) drift onto a neighbour and two poles end up sharing one mode.
    reach = float(max_pole_shift) * np.abs((model.poles).real)
    psi0, LR0, UR0 = locals_for(lam0, part0)
    cost0 = cost_of(lam0, part0, psi0, LR0, UR0)

    def lm(frozen: np.ndarray) -> tuple:
        """Levenberg–Marquardt from the start with the modes in ``frozen`` held at it."""
        lam, part, psi, LR, UR, cost = lam0.copy(), part0.copy(), psi0, LR0, UR0, cost0
        history = [cost]
        free = _free_parameters(part.shape[0], n, fixed, frozen)
        mu = 1e-3
        converged = False
        it = 0
        for it in range(1, int(max_iterations) + 1):
            S, grad = _reduced_normal_equations(H, w, s, q, lam, part, psi, LR, UR, use_lr, use_ur, fixed, chunk_size)
            S, grad = S[np.ix_(free, free)], grad[free]
            d = np.sqrt(np.maximum(np.diag(S), 1e-300))
            Sn = S / d[:, None] / d[None, :]
            gn = grad / d
            improved = False
            for _ in range(12):
                try:
                    step_free = np.linalg.solve(Sn + mu * np.eye(Sn.shape[0]), gn) / d
                except np.linalg.LinAlgError:
                    mu *= 10
                    continue
                step = np.zeros(free.size)
                step[free] = step_free
                lam_t, part_t = _apply(lam, part, step, fixed)
                if np.any(lam_t.real >= 0) or np.any(lam_t.imag <= 0) or np.any(np.abs(lam_t - lam0) > reach):
                    mu *= 10
                    continue
                psi_t, LR_t, UR_t = locals_for(lam_t, part_t)
                cost_t = cost_of(lam_t, part_t, psi_t, LR_t, UR_t)
                if np.isfinite(cost_t) and cost_t < cost:
                    improved = True
                    break
                mu *= 10
            if not improved:
                converged = True
                it -= 1
                break
            rel = (cost - cost_t) / cost
            lam, part, psi, LR, UR, cost = lam_t, part_t, psi_t, LR_t, UR_t, cost_t
            history.append(cost)
            bar.update(1)
            bar.set_postfix(cost=f"{cost:.4g}")
            mu = max(mu / 10, 1e-12)
            if rel < tolerance:
                converged = True
                break
        return lam, part, psi, LR, UR, cost, history, it, converged

    # Per-mode guard (model adequacy). With the variance from the coherence the weighted
    # residual |w r|² has mean 1 where the modal model describes the data to within the
    # noise. It is measured around each mode's resonance (|f − f_i| ≤ 2 ζ_i f_i, at least
    # 3 lines) after a refinement of all modes; where it still exceeds ``adequacy`` the
    # residual there is dominated by what the model cannot describe (leakage, the residual
    # terms' approximation of out-of-band modes, a missing or merged neighbour), the ML
    # estimate of that pole is biased by it (measured on the default campaign without noise:
    # poles exact at the start move by up to 4 %), and the mode is held at its start while
    # the others are refined again. Without coherence the noise variance is unknown and the
    # cost per degree of freedom of the refined model stands for it.
    lam, part, psi, LR, UR, cost, history, it, converged = lm(np.zeros(n, dtype=bool))
    r_fit = np.abs(w * (H - evaluate(s, lam, psi, part, LR if use_lr else None, UR if use_ur else None, q))) ** 2
    n_par = n_d * (2 * n + m * (int(use_lr) + int(use_ur))) + 2 * n + 2 * int(_free_mask(m, n, fixed).sum())
    noise_level = 1.0 if calibrated else 2.0 * float(np.sum(r_fit)) / max(2 * H.size - n_par, 1)
    local = _local_cost(r_fit, freq, lam) / noise_level
    frozen = local > float(adequacy)
    held = [int(i) for i in np.flatnonzero(frozen)]
    if frozen.all():
        lam, part, psi, LR, UR, cost = lam0.copy(), part0.copy(), psi0, LR0, UR0, cost0
        history, it, converged = [cost0], 0, True
    elif frozen.any():
        lam, part, psi, LR, UR, cost, history, it, converged = lm(frozen)

    accepted = cost < initial_cost
    if accepted:
        S, _ = _reduced_normal_equations(H, w, s, q, lam, part, psi, LR, UR, use_lr, use_ur, fixed, chunk_size)
        n_eq = 2 * H.size
        n_par = S.shape[0] + n_d * (2 * n + m * (int(use_lr) + int(use_ur)))
        s2 = cost / max(n_eq - n_par, 1)
        f_std, z_std = _pole_std(S, s2, lam, n)
        out = ModalModel(
            lam,
            _put_rows(model.shapes, rows, psi),
            model.dofs,
            _put_rows(model.participation, cols, part),
            model.references,
            lower_residual=_put_block(model.lower_residual, rows, cols, LR) if use_lr else None,
            upper_residual=_put_block(model.upper_residual, rows, cols, UR) if use_ur else None,
            frequency_std=f_std,
            damping_std=z_std,
            metadata={**dict(model.metadata), "method": "MLMM", "band_hz": (float(freq[0]), float(freq[-1]))},
        )
        final = cost
    else:
        out = model
        final = initial_cost
        s2 = float("nan")
    frac, err = fit_quality(pb.sub, out, reference=data.reference_axis)
    return Refinement(
        model=out,
        initial_cost=initial_cost,
        final_cost=final,
        cost_history=np.array(history),
        iterations=it,
        accepted=bool(accepted),
        converged=bool(converged),
        frac=frac,
        relative_error=err,
        metadata={
            "weighting": weighting if isinstance(weighting, str) else "user",
            "band_hz": (float(freq[0]), float(freq[-1])),
            "noise_scale_s2": s2,
            "n_equations": 2 * H.size,
            "held_modes": tuple(held),
            "local_cost": tuple(float(x) for x in local),
        },
    )


def pole_uncertainty(
    frf: FRF,
    model: ModalModel,
    *,
    band: tuple[float, float] | None = None,
    weighting: Literal["auto", "coherence", "none"] | Any = "auto",
    reference: ReferenceAxis = "auto",
    chunk_size: int = 32,
) -> tuple[np.ndarray, np.ndarray]:
    """The standard deviations of natural frequency (Hz) and damping ratio that MLMM reports,
    evaluated at ``model`` itself (no refinement step): the pole block of ``s² (JᵀJ)⁻¹`` of the
    maximum-likelihood cost, with the shapes and residual terms re-fitted at the model's poles
    and participation factors, ``s²`` the cost over the degrees of freedom.

    Use it to attach uncertainties to a PolyMAX + LSFD model that one prefers not to move.
    """
    with serial_blas():
        if model.n_modes == 0:
            raise NumericalError("the model has no modes")
        pb = _problem(frf, model, band, weighting, reference)
        H, s, q, use_lr, use_ur, w, weight_arg = pb.data.H, pb.s, pb.q, pb.use_lr, pb.use_ur, pb.w, pb.weight_arg
        n_d, m, n_f = H.shape
        n = model.n_modes
        lam = model.poles.copy()
        part = model.participation[pb.cols].copy()
        psi, LR, UR = fit_shapes_fixed(H, s, lam, part, q, use_lr, use_ur, weight_arg)
        Hm = evaluate(s, lam, psi, part, LR if use_lr else None, UR if use_ur else None, q)
        cost = float(np.sum(np.abs(w * (H - Hm)) ** 2))
        fixed = np.argmax(np.abs(part), axis=0)
        S, _ = _reduced_normal_equations(H, w, s, q, lam, part, psi, LR, UR, use_lr, use_ur, fixed, chunk_size)
        n_par = S.shape[0] + n_d * (2 * n + m * (int(use_lr) + int(use_ur)))
        s2 = cost / max(2 * H.size - n_par, 1)
        return _pole_std(S, s2, lam, n)


# --------------------------------------------------------------------- helpers
def shape_uncertainty(frf: FRF, model: ModalModel) -> tuple[np.ndarray, np.ndarray | None]:
    """Standard deviations of the shapes and of the participation factors of an identified model.

    From the Fisher information of the FRF fit with the poles held (each real and imaginary
    component): ``σ(ψ_dr)² = s_d² / (2 Σ_{k,f} |q l_kr / (s − λ_r)|²)`` with ``s_d²`` the mean squared
    fit residual of the FRFs at DOF d, and the same with the roles of shapes and participation
    swapped. The FRFs are evaluated as the identification did (the exponential window's decay
    and the quantity factor ``q``). Returns ``(shape_std (n_dofs × n), participation_std
    (n_ref × n) or None)``, in the model's shape and participation units.

    The sibling of :func:`pole_uncertainty` for the shapes: a cheap diagonal estimate (each
    shape entry alone, the rest held), not MLMM's joint covariance.
    """
    if model.participation is None:
        raise InputError("the identified model has no participation factors", field="participation")
    lo, hi = model.metadata.get("band_hz", (float(frf.frequency[0]), float(frf.frequency[-1])))
    lo = max(float(lo), float(frf.frequency[frf.frequency > 0][0]))
    sub = frf.select(band=(lo, float(hi)))
    s, q = laplace(sub)
    # orientation: shapes at the FRF inputs (roving hammer) or at the outputs
    if set(model.dofs) >= set(sub.inputs) and set(model.references) >= set(sub.outputs):
        H = np.transpose(sub.data, (1, 0, 2))
        rows, refs = sub.inputs, sub.outputs
    elif set(model.dofs) >= set(sub.outputs) and set(model.references) >= set(sub.inputs):
        H = sub.data
        rows, refs = sub.outputs, sub.inputs
    else:
        raise InputError("the identified model's DOFs and references do not match the FRF set's inputs and outputs", field="dofs")
    ri = [model.dofs.index(d) for d in rows]
    ci = [model.references.index(r) for r in refs]
    psi = model.shapes[ri]
    part = model.participation[ci]
    LR = None if model.lower_residual is None else model.lower_residual[np.ix_(ri, ci)]
    UR = None if model.upper_residual is None else model.upper_residual[np.ix_(ri, ci)]
    Hm = evaluate(s, model.poles, psi, part, LR, UR, q)
    res = np.abs(H - Hm) ** 2
    s2_row = res.mean(axis=(1, 2))  # per shape DOF
    s2_ref = res.mean(axis=(0, 2))  # per reference
    g = np.abs(q[None, :] / (s[None, :] - model.poles[:, None])) ** 2  # (n, f)
    G = g.sum(axis=1)  # (n,)
    info_psi = np.einsum("kr,r->r", np.abs(part) ** 2, G)  # Σ_k |l_kr|² Σ_f |g|²
    info_l = np.einsum("dr,r->r", np.abs(psi) ** 2, G)
    shape_std = np.full(model.shapes.shape, np.nan)
    shape_std[ri] = np.sqrt(s2_row[:, None] / (2.0 * info_psi[None, :]))
    part_std = np.full(model.participation.shape, np.nan)
    part_std[ci] = np.sqrt(s2_ref[:, None] / (2.0 * info_l[None, :]))
    return shape_std, part_std


@dataclass(frozen=True, eq=False)
class _Problem:
    """The data of an ML fit: the oriented band, the model's rows/columns, the Laplace
    variable, the starting residual terms and the weights ``w`` (1/σ, scaled)."""

    weighting: Any
    sub: FRF
    data: Any
    rows: list[int]
    cols: list[int]
    s: np.ndarray
    q: np.ndarray
    use_lr: bool
    use_ur: bool
    LR_in: np.ndarray
    UR_in: np.ndarray
    w: np.ndarray
    weight_arg: np.ndarray | None


def _problem(frf: FRF, model: ModalModel, band: tuple[float, float] | None, weighting: Any, reference: ReferenceAxis) -> _Problem:
    if band is None and "band_hz" in model.metadata:
        band = tuple(model.metadata["band_hz"])  # type: ignore[assignment]
    if isinstance(weighting, str):
        if weighting == "auto":
            weighting = "coherence" if frf.coherence is not None else "none"
        elif weighting not in ("coherence", "none"):
            raise InputError(f"weighting must be 'auto', 'coherence', 'none' or an array; got {weighting!r}", field="weighting")
    sub = drop_dc(band_of(frf, band))
    data = orient(sub, reference, band_weights(frf, sub, weighting))
    check_model_dofs(model, data.dofs, data.references)
    rows = [model.dofs.index(d) for d in data.dofs]
    cols = [model.references.index(r) for r in data.references]
    n_d, m, n_f = data.H.shape
    s, q = laplace(sub)
    use_lr = model.lower_residual is not None
    use_ur = model.upper_residual is not None
    LR_in = np.zeros((n_d, m)) if not use_lr else model.lower_residual[np.ix_(rows, cols)].real
    UR_in = np.zeros((n_d, m)) if not use_ur else model.upper_residual[np.ix_(rows, cols)].real
    # Scale so that the unweighted cost is O(number of equations).
    if data.weight is None:
        w = np.full((n_d, m, n_f), 1.0 / float(np.sqrt(np.mean(np.abs(data.H) ** 2))))
        weight_arg = None
    else:
        w = data.weight
        weight_arg = w
    return _Problem(weighting, sub, data, rows, cols, s, q, use_lr, use_ur, LR_in, UR_in, w, weight_arg)


def _local_cost(r2: np.ndarray, freq: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Mean of ``r2 (n_d, m, n_f)`` over the lines within two half-power bandwidths of each
    pole (at least the 3 nearest lines)."""
    fn = np.abs(lam) / (2 * np.pi)
    zeta = -lam.real / np.abs(lam)
    out = np.empty(lam.size)
    per_line = np.mean(r2, axis=(0, 1))
    for i in range(lam.size):
        near = np.abs(freq - fn[i]) <= 2 * zeta[i] * fn[i]
        if near.sum() < 3:
            near = np.zeros(freq.size, dtype=bool)
            near[np.argsort(np.abs(freq - fn[i]))[:3]] = True
        out[i] = float(np.mean(per_line[near]))
    return out


def _free_parameters(m: int, n: int, fixed: np.ndarray, frozen: np.ndarray) -> np.ndarray:
    """Boolean mask over the global parameters (Re λ, Im λ, Re l, Im l free entries) that are
    free: those of the modes not in ``frozen``."""
    mask = _free_mask(m, n, fixed)
    modes_of_l = np.nonzero(mask)[1]  # mode of each free participation entry, in order
    return np.concatenate([~frozen, ~frozen, ~frozen[modes_of_l], ~frozen[modes_of_l]])


def _apply(lam: np.ndarray, part: np.ndarray, step: np.ndarray, fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = lam.size
    m = part.shape[0]
    lam_t = lam + step[:n] + 1j * step[n : 2 * n]
    mask = _free_mask(m, n, fixed)  # (m, n)
    k = int(mask.sum())
    dre = np.zeros((m, n))
    dim = np.zeros((m, n))
    dre[mask] = step[2 * n : 2 * n + k]
    dim[mask] = step[2 * n + k : 2 * n + 2 * k]
    return lam_t, part + dre + 1j * dim


def _free_mask(m: int, n: int, fixed: np.ndarray) -> np.ndarray:
    mask = np.ones((m, n), dtype=bool)
    mask[fixed, np.arange(n)] = False
    return mask


def _reduced_normal_equations(
    H: np.ndarray,
    w: np.ndarray,
    s: np.ndarray,
    q: np.ndarray,
    lam: np.ndarray,
    part: np.ndarray,
    psi: np.ndarray,
    LR: np.ndarray,
    UR: np.ndarray,
    use_lr: bool,
    use_ur: bool,
    fixed: np.ndarray,
    chunk_size: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Schur complement of the Gauss–Newton normal equations on the global parameters.

    Global parameters, in order: Re λ (n), Im λ (n), Re l (free entries), Im l (free
    entries). Local (per DOF): Re ψ (n), Im ψ (n), LR (m), UR (m).

    Every Jacobian column of a DOF/reference pair (d, k) is ``α X + β Y`` with ``X, Y``
    two of the frequency functions ``B = [q g², q ḡ², q g, q ḡ, q/s², q]`` (``g = 1/(s − λ)``,
    the same for every pair) and complex coefficients that depend on the pair only
    (``α = A_dki`` for ``Re λ_i``, ``ψ_di`` for ``Re l_ki``, ``l_ki`` for ``Re ψ_di`` …). So
    the pair's real Gram matrix ``Re(J̃ᴴJ̃)`` (``J̃ = wJ``) follows from the weighted Gram
    matrix of ``B``, ``K_dk = Bᴴ diag(w²_dk) B``, and all the ``K_dk`` are one product
    ``W² (pairs × f) · E (f × nb²)`` with ``E_f = conj(B_f) B_fᵀ``: one matrix product
    instead of a dense Jacobian per pair, whose participation columns are mostly zero.
    """
    n_d, m, n_f = H.shape
    n = lam.size
    g, gc = pole_factors(s, lam)  # (f, n)
    basis = [q[:, None] * g**2, q[:, None] * gc**2, q[:, None] * g, q[:, None] * gc]
    if use_lr:
        basis.append((q / s**2)[:, None])
    if use_ur:
        basis.append(q[:, None].astype(complex))
    B = np.concatenate(basis, axis=1)  # (f, nb)
    nb = B.shape[1]
    mask = _free_mask(m, n, fixed)
    kf = int(mask.sum())
    n_g = 2 * n + 2 * kf
    n_res = int(use_lr) + int(use_ur)
    n_l = 2 * n + m * n_res
    T = n_g + n_l  # per-DOF parameters; index T collects the fixed participation entries
    # Columns of a pair: Re λ, Re l_k, Re ψ (n each), LR, UR (the "base" columns α X + β Y),
    # then Im λ, Im l_k, Im ψ (i(α X − β Y), the same X, Y, α, β as their Re columns).
    i_n = np.arange(n)
    X = np.concatenate([i_n, 2 * n + i_n, 2 * n + i_n, 4 * n + np.arange(n_res)])
    Y = np.concatenate([n + i_n, 3 * n + i_n, 3 * n + i_n, 4 * n + np.arange(n_res)])
    n_b = X.size  # 3n + n_res
    n_c = n_b + 3 * n
    pos = np.full((m, n), -1)
    pos[mask] = np.arange(kf)  # position of each free participation entry (row-major, as in _apply)
    target = np.empty((m, n_c), dtype=int)
    for k in range(m):
        re_l = np.where(pos[k] >= 0, 2 * n + pos[k], T)
        im_l = np.where(pos[k] >= 0, 2 * n + kf + pos[k], T)
        res = [n_g + 2 * n + j * m + k for j in range(n_res)]
        target[k] = np.concatenate([i_n, re_l, n_g + i_n, res, n + i_n, im_l, n_g + n + i_n])
    flat = (target[:, :, None] * (T + 1) + target[:, None, :]).reshape(m, n_c * n_c)
    loc = np.concatenate([2 * n + i_n, 3 * n + np.arange(n_res), n_b + 2 * n + i_n])  # local columns of a pair
    flat_loc = ((target[:, loc] - n_g)[:, :, None] * (T + 1) + target[:, None, :]).reshape(m, loc.size * n_c)
    # E chunks over frequency, at most ~3e6 complex entries each.
    f_chunk = max(1, int(3e6 // (nb * nb)))
    f_slices = [slice(a, min(n_f, a + f_chunk)) for a in range(0, n_f, f_chunk)]

    def e_of(fs: slice) -> np.ndarray:
        Bf = B[fs]
        return np.ascontiguousarray((Bf.conj()[:, :, None] * Bf[:, None, :]).reshape(Bf.shape[0], nb * nb)).view(float)

    E_all = e_of(f_slices[0]) if len(f_slices) == 1 else None
    S = np.zeros((n_g, n_g))
    grad = np.zeros(n_g)
    # Chunk of DOFs: the gathered Gram matrices (c m, nb, n_c) and (c m, n_c, n_c) near 3e6 entries.
    chunk = max(1, min(int(chunk_size), int(3e6 // max(1, m * n_b * max(nb, n_b)))))
    for start in range(0, n_d, chunk):
        sl = slice(start, min(n_d, start + chunk))
        c = sl.stop - sl.start
        P = c * m
        wc = w[sl].reshape(P, n_f)
        Hm = evaluate(s, lam, psi[sl], part, LR[sl] if use_lr else None, UR[sl] if use_ur else None, q)
        rw = (wc * wc) * (H[sl] - Hm).reshape(P, n_f)  # w² (H − Ĥ)
        W2 = wc * wc
        Kr = np.zeros((P, 2 * nb * nb))
        for fs in f_slices:
            Kr += W2[:, fs] @ (E_all if E_all is not None else e_of(fs))
        K = Kr.view(complex).reshape(P, nb, nb)  # K[p] = Bᴴ diag(w²_p) B
        z = rw @ B.conj()  # (P, nb): Bᴴ w² (H − Ĥ)
        # Coefficients of the pair's columns on X and on Y: (P, n_c).
        ps = np.repeat(psi[sl], m, axis=0)  # (P, n): ψ_d for pair (d, k)
        lk = np.tile(part, (c, 1))  # (P, n): l_k for pair (d, k)
        A = ps * lk
        # β = conj α for the families, 0 for the residual terms (a single function each).
        a = np.concatenate([A, ps, lk, np.ones((P, n_res))], axis=1)  # (P, n_b)
        b = np.concatenate([A.conj(), ps.conj(), lk.conj(), np.zeros((P, n_res))], axis=1)
        KXa = K[:, :, X] * a[:, None, :]  # (P, nb, n_b)
        KYb = K[:, :, Y] * b[:, None, :]
        ac, bc = a.conj()[:, :, None], b.conj()[:, :, None]
        Pm = ac * KXa[:, X, :]  # ᾱ_i α_j K[X_i, X_j]
        Rm = ac * KYb[:, X, :]  # ᾱ_i β_j K[X_i, Y_j]
        Sm = bc * KXa[:, Y, :]  # β̄_i α_j K[Y_i, X_j]
        Qm = bc * KYb[:, Y, :]  # β̄_i β_j K[Y_i, Y_j]
        # Re⟨u, v⟩ for u, v ∈ {αX + βY, i(αX − βY)}:
        G = np.empty((P, n_c, n_c))
        h = 3 * n
        G[:, :n_b, :n_b] = np.real(Pm + Qm + Rm + Sm)
        G[:, :n_b, n_b:] = -np.imag((Pm + Sm) - (Qm + Rm))[:, :, :h]
        G[:, n_b:, :n_b] = np.imag((Pm + Rm) - (Qm + Sm))[:, :h, :]
        G[:, n_b:, n_b:] = np.real((Pm + Qm) - (Rm + Sm))[:, :h, :h]
        za, zb = z[:, X], z[:, Y]
        zc = np.concatenate([np.real(a.conj() * za + b.conj() * zb), np.imag(a.conj() * za - b.conj() * zb)[:, :h]], axis=1)
        G = G.reshape(c, m, n_c, n_c)
        zc = zc.reshape(c, m, n_c)
        # Global rows summed over the chunk's DOFs before they are placed; local rows per DOF.
        Mg = np.zeros((T + 1) * (T + 1))
        Ml = np.zeros((c, n_l * (T + 1)))
        v = np.zeros((c, T + 1))
        for k in range(m):
            Mg[flat[k]] += G[:, k].sum(axis=0).reshape(n_c * n_c)
            Ml[:, flat_loc[k]] += G[:, k][:, loc, :].reshape(c, loc.size * n_c)
            v[:, target[k]] += zc[:, k]
        Agg = Mg.reshape(T + 1, T + 1)[:n_g, :n_g]
        Ml = Ml.reshape(c, n_l, T + 1)
        Alg = Ml[:, :, :n_g]
        All = Ml[:, :, n_g:T]
        bg = v[:, :n_g].sum(axis=0)
        bl = v[:, n_g:T]
        # Solved with Jacobi scaling and a ridge of 1e-12 on the scaled matrix: scale-free,
        # unlike a ridge of 1e-12 × mean diagonal, which the residual terms' columns (|q|
        # or |q/s²| against |l q g|, up to 1e9 larger) made a relative 1e-3 on the shapes'.
        dl = np.sqrt(np.diagonal(All, axis1=1, axis2=2))
        dl = np.where(dl > 0, dl, 1.0)
        rhs = np.concatenate([Alg, bl[:, :, None]], axis=2) / dl[:, :, None]
        Aln = All / dl[:, :, None] / dl[:, None, :] + 1e-12 * np.eye(n_l)
        Xs = np.linalg.solve(Aln, rhs) / dl[:, :, None]  # (c, n_l, n_g+1): All⁻¹ [Alg, bl]
        S += Agg - Alg.reshape(c * n_l, n_g).T @ Xs[:, :, :n_g].reshape(c * n_l, n_g)
        grad += bg - Alg.reshape(c * n_l, n_g).T @ Xs[:, :, n_g].reshape(c * n_l)
    return S, grad


def _pole_std(S: np.ndarray, s2: float, lam: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        cov = s2 * np.linalg.pinv(S, rcond=1e-12, hermitian=True)
    except np.linalg.LinAlgError:
        return np.full(n, np.nan), np.full(n, np.nan)
    a, b = lam.real, lam.imag
    r = np.abs(lam)
    f_std = np.empty(n)
    z_std = np.empty(n)
    for i in range(n):
        C = cov[np.ix_([i, n + i], [i, n + i])]
        jf = np.array([a[i], b[i]]) / (2 * np.pi * r[i])
        jz = np.array([-(b[i] ** 2), a[i] * b[i]]) / r[i] ** 3
        f_std[i] = np.sqrt(max(jf @ C @ jf, 0.0))
        z_std[i] = np.sqrt(max(jz @ C @ jz, 0.0))
    return f_std, z_std


def _put_rows(full: np.ndarray, rows: list[int], values: np.ndarray) -> np.ndarray:
    out = np.array(full, dtype=complex)
    out[rows] = values
    return out


def _put_block(full: np.ndarray | None, rows: list[int], cols: list[int], values: np.ndarray) -> np.ndarray:
    out = np.array(full, dtype=complex)
    out[np.ix_(rows, cols)] = values
    return out
