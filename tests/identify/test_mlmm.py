"""MLMM refinement: never worse than its start, better damping at 5 % noise, calibrated
uncertainties, window correction."""

from __future__ import annotations

import numpy as np
import pytest
from synth import HAMMER, TEN_F, TEN_Z, match, ten_mode_set

from ema.errors import InputError, NumericalError
from ema.identify import estimate_poles, fit_shapes, refine_model, select_poles
from ema.testing import make_frf, random_modal_model


@pytest.fixture(scope="module")
def runs_5pct():
    out = []
    for seed in (0, 1, 2):
        truth, frf = ten_mode_set(seed, 0.05)
        start = fit_shapes(frf, select_poles(estimate_poles(frf, max_order=40))).model
        out.append((truth, frf, start, refine_model(frf, start)))
    return out


def errors(model):
    j = match(model.frequency, TEN_F)
    return j, np.abs(model.frequency / TEN_F[j] - 1), np.abs(model.damping / TEN_Z[j] - 1)


def test_mlmm_lowers_the_cost_and_the_damping_error_at_5pct_noise(runs_5pct):
    # Issue 5 target: MLMM never worse than PolyMAX on the same data (its cost is guarded)
    # and better on damping at 5 % noise. The numbers (3 seeds × 10 modes) are printed.
    pm_f, pm_z, ml_f, ml_z = [], [], [], []
    for truth, frf, start, ref in runs_5pct:
        assert ref.accepted and ref.final_cost < ref.initial_cost
        # the model describes these data to within the noise: the adequacy guard holds no mode
        assert ref.metadata["held_modes"] == () and max(ref.metadata["local_cost"]) < 2.0
        assert np.all(np.diff(ref.cost_history) <= 0)
        assert start.n_modes == ref.model.n_modes == 10
        _, f0, z0 = errors(start)
        _, f1, z1 = errors(ref.model)
        pm_f += list(f0)
        pm_z += list(z0)
        ml_f += list(f1)
        ml_z += list(z1)
    print(
        f"\n5 % noise, 30 modes: mean |Δζ/ζ| PolyMAX {100 * np.mean(pm_z):.2f} % → MLMM {100 * np.mean(ml_z):.2f} %; "
        f"max {100 * np.max(pm_z):.2f} % → {100 * np.max(ml_z):.2f} %; "
        f"mean |Δf/f| {100 * np.mean(pm_f):.4f} % → {100 * np.mean(ml_f):.4f} %"
    )
    assert np.mean(ml_z) < 0.5 * np.mean(pm_z) and np.max(ml_z) < np.max(pm_z)
    assert np.mean(ml_f) <= np.mean(pm_f) and np.max(ml_f) < 1e-3 and np.max(ml_z) < 0.05


def _error_over_std(runs):
    zf, zz = [], []
    for truth, frf, start, ref in runs:
        m = ref.model
        j = match(m.frequency, TEN_F)
        zf += list((m.frequency - TEN_F[j]) / m.frequency_std)
        zz += list((m.damping - TEN_Z[j]) / m.damping_std)
    return np.asarray(zf), np.asarray(zz)


def _rms_window(n: int) -> tuple[float, float]:
    """Where the RMS of n standard normal samples lies with 95 % probability: n·RMS² is χ²(n)
    (for n = 30: 0.75 … 1.25)."""
    from scipy.stats import chi2

    return float(np.sqrt(chi2.ppf(0.025, n) / n)), float(np.sqrt(chi2.ppf(0.975, n) / n))


#: Measured 2026-12-16 (3 seeds × 10 modes, 5 % noise): RMS of error/σ. Before the weights
#: were paired with the data they came from (see ``test_mlmm_standard_deviations_over_noise_seeds``)
#: the frequency's was 0.67 and the damping's 1.18.
FREQUENCY_RMS = 0.87
DAMPING_RMS = 0.90


def _rms_and_window(z: np.ndarray, what: str) -> tuple[float, float, float]:
    assert z.size == 30
    lo, hi = _rms_window(z.size)
    rms = float(np.sqrt(np.mean(z**2)))
    print(f"\nRMS of error/std: {what} {rms:.2f} (window {lo:.2f} … {hi:.2f})")
    return rms, lo, hi


def test_mlmm_damping_standard_deviations_match_the_observed_scatter(runs_5pct):
    # With the variance from coherence the ML covariance must be about right: the errors
    # against the truth divided by the reported standard deviations should have an RMS of 1,
    # within what 30 samples allow (χ², 95 %: 0.75 … 1.25).
    rz, lo, hi = _rms_and_window(_error_over_std(runs_5pct)[1], "damping")
    assert rz == pytest.approx(DAMPING_RMS, abs=0.03) and lo < rz < hi


def test_mlmm_frequency_standard_deviations_match_the_observed_scatter(runs_5pct):
    rf, lo, hi = _rms_and_window(_error_over_std(runs_5pct)[0], "frequency")
    assert rf == pytest.approx(FREQUENCY_RMS, abs=0.03) and lo < rf < hi


#: Measured 2026-12-16 (100 noise seeds of one truth): RMS of error/σ per mode, frequency
#: and damping. With the coherence ratio multiplied by the start model's |H|² instead of
#: the data's (the former weighting), this test fails: held modes, s² off; from PolyMAX +
#: LSFD starts that weighting gave s² 1.83 ± 4.3 (up to 40) and RMS 0.75–0.95 per mode.
SEEDS_RMS_F = (0.98, 0.89, 1.00)
SEEDS_RMS_Z = (1.04, 1.12, 0.93)


def test_mlmm_standard_deviations_over_noise_seeds():
    # Monte Carlo on a known answer: one truth (3 modes, 6 DOFs, 2 references, mobility),
    # 100 draws of 5 % additive noise, each refined from the truth's poles moved by 0.3 of
    # their half-power half-bandwidth (a start that is not the answer, as PolyMAX's is not).
    # With weights 1/σ and circular noise every real residual has variance ½, so the
    # residual cost over the degrees of freedom s² is ½ on every draw (El-Kafafy et al.
    # 2016; the spread of s² over 2N ≈ 14 000 real residuals is √(1/N)/2 ≈ 0.006), and the
    # errors against the truth over the reported σ have an RMS of 1 per mode within what
    # 100 draws allow (χ²(100), 95 %: 0.86 … 1.14).
    from dataclasses import replace

    f_true, z_true = np.array([8.0, 14.0, 21.0]), np.array([0.02, 0.01, 0.03])
    dofs = [f"{n}+Z" for n in range(1, 7)]
    truth = random_modal_model(f_true, z_true, dofs=dofs, references=dofs[:2], seed=3)
    axis = np.arange(0.05, 30.0, 0.05)
    rng = np.random.default_rng(0)
    zf, zz, s2 = [], [], []
    for k in range(100):
        frf = make_frf(truth, axis, quantity="mobility", noise=0.05, seed=100 + k)
        moved = truth.poles + 0.3 * np.abs(truth.poles.real) * np.exp(2j * np.pi * rng.uniform(size=3))
        ref = refine_model(frf, replace(truth, poles=moved), reference="inputs")
        assert ref.accepted and ref.metadata["held_modes"] == ()
        m = ref.model
        assert np.all(np.abs(m.frequency / f_true - 1) < 0.01)  # the modes in order, none lost
        zf.append((m.frequency - f_true) / m.frequency_std)
        zz.append((m.damping - z_true) / m.damping_std)
        s2.append(ref.metadata["noise_scale_s2"])
    s2 = np.asarray(s2)
    assert abs(np.mean(s2) - 0.5) < 0.002 and np.all(np.abs(s2 - 0.5) < 0.03)
    lo, hi = _rms_window(100)
    rms_f = np.sqrt(np.mean(np.square(zf), axis=0))
    rms_z = np.sqrt(np.mean(np.square(zz), axis=0))
    print(f"\nRMS of error/σ over 100 seeds: frequency {np.round(rms_f, 2)}, damping {np.round(rms_z, 2)}; s² {np.mean(s2):.4f} ± {np.std(s2):.4f}")
    assert np.all((lo < rms_f) & (rms_f < hi)) and np.all((lo < rms_z) & (rms_z < hi))
    assert np.allclose(rms_f, SEEDS_RMS_F, atol=0.03) and np.allclose(rms_z, SEEDS_RMS_Z, atol=0.03)


def test_h1_variance_from_coherence_is_that_of_the_estimate_it_is_paired_with():
    # Bendat & Piersol, Random Data, §9.2.4, on H1 estimates simulated line by line: n
    # averages of an input spectrum x ~ CN(0, 1) and y = H x + e, e ~ CN(0, σ_e²);
    # Ĥ = Ĝ_xy/Ĝ_xx, γ̂² = |Ĝ_xy|²/(Ĝ_xx Ĝ_yy). Given x, var Ĥ = σ_e²/Ĝ_xx, and
    # (1 − γ̂²)|Ĥ|²/(γ̂² n) = (Ĝ_yy − |Ĝ_xy|²/Ĝ_xx)/(n Ĝ_xx) is the residual power of the
    # regression over n Ĝ_xx: its mean is (n − 1)/n of var Ĥ and it is independent of
    # Ĥ − H (Cochran). The same ratio times the noise-free |H|² is not: at an
    # anti-resonance (|H|² ≪ var Ĥ) it is mostly too small and falls as the error grows
    # (measured: median 0.16 against 0.73, log-correlation with the error −0.59).
    from ema.identify._common import noise_ratio

    n, lines = 5, 200_000
    rng = np.random.default_rng(1)
    H = np.where(np.arange(lines) % 2 == 0, 1.0 + 0.5j, 0.02)  # resonance-like and anti-resonance-like lines
    cn = lambda *shape: (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)  # noqa: E731
    x = cn(n, lines)
    y = H * x + 0.1 * cn(n, lines)
    gxx, gyy, gxy = np.sum(np.abs(x) ** 2, 0), np.sum(np.abs(y) ** 2, 0), np.sum(x.conj() * y, 0)
    h1 = gxy / gxx
    coherence = np.abs(gxy) ** 2 / (gxx * gyy)
    var = 0.01 / gxx  # var(Ĥ | x)
    paired = noise_ratio(coherence, n) * np.abs(h1) ** 2 / var
    unpaired = noise_ratio(coherence, n) * np.abs(H) ** 2 / var
    err = np.abs(h1 - H) ** 2 / var
    for line in (0, 1):  # resonance-like, anti-resonance-like
        sel = slice(line, None, 2)
        assert abs(np.mean(paired[sel]) - (n - 1) / n) < 0.01
        assert abs(np.corrcoef(paired[sel], err[sel])[0, 1]) < 0.01
    assert abs(np.median(unpaired[0::2]) / np.median(paired[0::2]) - 1) < 0.01  # resonance: |Ĥ| ≈ |H|
    # anti-resonance: |H|² = 4e-4 against var Ĥ ≈ 2e-3
    assert np.median(unpaired[1::2]) < 0.3 * np.median(paired[1::2])
    assert np.corrcoef(np.log(unpaired[1::2]), np.log(err[1::2]))[0, 1] < -0.5


def test_refining_again_does_not_accept_a_worse_model(runs_5pct):
    truth, frf, start, ref = runs_5pct[0]
    again = refine_model(frf, ref.model)
    assert again.final_cost <= ref.final_cost * (1 + 1e-9)
    if not again.accepted:
        assert again.model is ref.model and again.final_cost == again.initial_cost


def test_a_start_that_cannot_be_improved_is_returned_unchanged():
    # Noise-free data and the true model as start: the cost is at round-off and no step
    # lowers it, so the guard hands back the start.
    truth = random_modal_model([7.0, 15.0], [0.02, 0.01], dofs=[f"{n}+Z" for n in range(1, 7)], references=["1+Z", "4+Z"], seed=3)
    frf = make_frf(truth, np.arange(0.5, 25.0, 0.1))
    ref = refine_model(frf, truth, reference="inputs")
    assert ref.final_cost <= ref.initial_cost
    if not ref.accepted:
        assert ref.model is truth


def test_mlmm_with_window_returns_the_structures_poles():
    truth = random_modal_model([8.0, 19.0], [0.01, 0.02], dofs=[f"{n}+Z" for n in range(1, 9)] + ["101+Z"], references=["101+Z"], seed=0)
    frf = make_frf(truth, np.arange(0.0, 30.0, 0.05), orientation="dofs-in", inputs=[f"{n}+Z" for n in range(1, 9)], quantity="inertance", noise=0.02, seed=4, window_tau=1.0)
    start = fit_shapes(frf, select_poles(estimate_poles(frf, max_order=20))).model
    ref = refine_model(frf, start)
    j = match(ref.model.frequency, truth.frequency)
    # the window adds 1/(τω) = 2 % to ζ at 8 Hz; after correction the damping is the truth's
    assert np.abs(ref.model.damping / truth.damping[j] - 1).max() < 0.05
    assert np.abs(ref.model.frequency / truth.frequency[j] - 1).max() < 1e-3


def test_model_without_the_sets_dofs_is_an_input_error(runs_5pct):
    truth, frf, start, ref = runs_5pct[0]
    with pytest.raises(InputError, match="has no shape at DOF"):
        refine_model(frf, start.select(dofs=HAMMER[:5]))
    with pytest.raises(NumericalError, match="no modes"):
        refine_model(frf, start.select(modes=[]))
