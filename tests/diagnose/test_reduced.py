"""Ritz models of the nominal structure against the sparse eigen-solution, and the complex modes
against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from correlation.diagnose.reduced import Direction, build_space, damped_modes, exact_modes, proportional_modes, undamped_modes


def _leaves(lab, region):
    v = lab.engine.variant(())
    return [l for l in lab.nominal.structure.expand_region(region) if l in v.K]


@pytest.mark.parametrize("region, scale", [("left_leg", 0.8), ("left_leg", 1.3), ("top_beam", 0.6), ("upper_module_right", 0.9)])
def test_ritz_frequencies_match_the_sparse_solution(lab, region, scale):
    # Rayleigh–Ritz with the nominal modes and their static corrections: the band's frequencies of
    # the changed model within 1e-4 of the exact ones (measured 1e-7 … 3e-5; tolerance 3× the worst)
    variant = lab.engine.variant(())
    leaves = _leaves(lab, region)
    space = build_space(variant, [Direction("K", tuple((l, 1.0) for l in leaves))], band_hz=46.0)
    mult = {"K": {l: scale for l in leaves}}
    K, M, _ = space.matrices(mult)
    ritz = undamped_modes(K, M).frequency[:30]
    w2, _ = exact_modes(variant, mult, count=30)
    exact = np.sqrt(w2) / (2 * np.pi)
    band = (exact > 0.3) & (exact < 46.0)
    assert np.max(np.abs(ritz[band] - exact[band]) / exact[band]) < 1e-4


def test_rayleigh_damping_gives_the_closed_form_poles_and_residues(lab):
    # ζ = α/(2ω) + βω/2 (Lisitano et al. 2021, Appendix B) and the residue of a real mode
    # φφᵀ/(2iω_d) (ModalModel.from_normal_modes): the Duncan solution equals the closed form
    variant = lab.engine.variant(())
    space = build_space(variant, [])
    K, M, _ = space.matrices({})
    und = undamped_modes(K, M)
    keep = np.flatnonzero((und.frequency > 0.3) & (und.frequency < 60))
    alpha, beta = 0.7, 9e-4
    dm = damped_modes(und, alpha * M + beta * K, keep)
    pm = proportional_modes(und, alpha, beta, keep)
    w = 2 * np.pi * und.frequency[keep]
    zeta = alpha / (2 * w) + beta * w / 2
    assert np.allclose(dm.damping, zeta, rtol=1e-8, atol=1e-12) and np.allclose(pm.damping, zeta, rtol=1e-12)
    assert np.allclose(dm.poles, pm.poles, rtol=1e-9)
    # residues φ_d φ_k (any component pair) agree: the shapes agree up to a sign
    r_d = np.einsum("ir,ir->r", dm.shapes[:5], dm.shapes[:5])
    r_p = np.einsum("ir,ir->r", pm.shapes[:5], pm.shapes[:5])
    assert np.allclose(r_d, r_p, rtol=1e-7)


def test_a_localized_damper_makes_complex_modes(lab):
    # a damper across a module: non-proportional damping, so the shapes are complex (MPC < 1)
    from ema.complexity import mpc

    c = lab.candidate("damper:knee_left-hip_left")
    pred = lab.engine.predict([(c, 20.0)], 0.5, 5e-4)
    plain = lab.engine.predict([], 0.5, 5e-4)
    assert np.min(np.atleast_1d(mpc(pred.shapes))) < 0.99 < np.min(np.atleast_1d(mpc(plain.shapes)))
