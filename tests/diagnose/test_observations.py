"""The test side: noise model, robust likelihood, uncertainties of identified shapes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from ema import InputError
from correlation.diagnose.observations import NoiseModel, observations_from_model, shape_uncertainty


def test_robust_residuals_are_the_student_t_log_density():
    # r̃² = −2 log t_ν(r) + const (Lange, Little & Taylor 1989): differences of squares equal
    # differences of −2 log densities of the standardised Student-t
    n = NoiseModel(nu=4.0)
    r = np.array([0.0, 0.5, 1.0, 3.0, 30.0])
    rt2 = n.robust(r) ** 2
    logpdf = stats.t.logpdf(r, df=4.0)
    assert np.allclose(rt2 - rt2[0], -2 * (logpdf - logpdf[0]), rtol=1e-12)
    assert np.all(np.sign(n.robust(-r)) <= 0) and n.robust(np.array([0.0]))[0] == 0.0


def test_noise_model_refuses_negative_floors():
    with pytest.raises(InputError, match="frequency_overlap"):
        NoiseModel(frequency_overlap=-1.0)
    with pytest.raises(InputError, match="nu"):
        NoiseModel(nu=0.0)


def test_sigmas_grow_with_overlap_window_and_scale(lab):
    from diag_helpers import synthetic_test

    obs = observations_from_model(synthetic_test(lab))
    base = obs.frequency_sigma.copy()
    wider = obs.with_overlap(np.full(obs.n_modes, 2.0))
    assert np.all(wider.frequency_sigma >= base) and np.all(wider.shape_sigma > obs.shape_sigma)
    assert np.allclose(obs.with_scale(10.0).damping_sigma, 10 * obs.damping_sigma)


def test_shape_uncertainty_scales_with_the_frf_noise():
    # Fisher: the standard deviation of an LSFD shape is proportional to the FRF noise level
    from ema.identify.lscf import estimate_poles
    from ema.identify.lsfd import fit_shapes
    from ema.identify.selection import select_poles
    from ema.testing import random_modal_model, roving_hammer_frf

    dofs = [f"{n}+Z" for n in range(1, 13)]
    truth = random_modal_model([10.0, 25.0, 40.0], [0.01, 0.02, 0.01], dofs=dofs, references=["1+Z", "7+Z"], seed=1)
    medians = []
    for level in (0.002, 0.02):
        frf = roving_hammer_frf(truth, np.arange(0.5, 60.0, 0.1), hammer_dofs=dofs, noise=level, seed=2)
        ident = fit_shapes(frf, select_poles(estimate_poles(frf, max_order=20))).model
        s, p = shape_uncertainty(frf, ident)
        medians.append(float(np.nanmedian(s / np.abs(ident.shapes))))
    assert 5.0 < medians[1] / medians[0] < 20.0  # 10× the noise: ≈ 10× the standard deviation
