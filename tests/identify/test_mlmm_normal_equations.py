"""MLMM's reduced normal equations against a dense finite-difference Jacobian.

``_reduced_normal_equations`` builds the Schur complement ``S`` of the Gauss–Newton
matrix ``JᵀJ`` on the global parameters and the reduced gradient from Gram matrices of a
frequency basis, never forming ``J``. Here ``J`` is formed densely, column by column, by
central differences of :func:`ema.identify.lsfd.evaluate` (nothing of the function under
test is reused but the parametrisation), and the closed form of variable projection is
applied (Golub & Pereyra 2003, Inverse Problems 19, R1–R26, §2):

    S = J_gᵀ (I − P_l) J_g,   g = −J_gᵀ (I − P_l) r,

``P_l`` the orthogonal projector on the columns of the local (per-DOF) parameters and
``r`` the weighted residual ``w ⊙ (H − Ĥ)`` split into real and imaginary parts. ``g`` has
the sign of the descent direction, as ``refine_model`` uses it (``step = S⁻¹ g``).

Tolerance. The model is linear in ψ, l, LR and UR, so their central differences are exact
up to round-off. Along Re λ and Im λ the truncation error of the central difference of
``1/(s − λ)`` relative to its derivative is ``(h/|s − λ|)² ≤ (h/|Re λ|)²``: with
``h = 1e-5 |Re λ|`` at most 1e-10, and the round-off ``ε|s − λ|/h`` near resonance about
2e-11; the elimination of the locals amplifies both by the conditioning of the local
columns (checked below 1e8). The comparison is made on the scale-free form
``S_ij / √(S_ii S_jj)`` (entries of a PSD matrix are bounded by 1 in it) and
``g_i / √S_ii`` (relative to the largest). Measured: ≤ 4e-9 on all cases; with
``h = 1e-3 |Re λ|`` it grows to 3e-6 and with ``1e-4`` to 3e-8 (the h² of the truncation),
with ``1e-6`` to 3e-8 (the 1/h of the round-off). ``TOL = 1e-6`` is 250 times what the
differences leave, and far below what a wrong term gives (a dropped cross term, a sign,
a frequency chunk overwritten: errors of order 1 and more; a ridge on the local solve of
1e-12 × its mean diagonal, which the residual terms' large columns made large for the
shapes, 1e-4 … 3e-3).
"""

from __future__ import annotations

import numpy as np
import pytest

from ema.identify.lsfd import evaluate, laplace
from ema.identify.mlmm import _reduced_normal_equations
from ema.testing import make_frf, random_modal_model

#: bound on the scale-free error of S and g (see the module docstring)
TOL = 1e-6


def _problem(n_modes, n_dofs, n_lines, use_lr, use_ur, seed):
    """Noisy mobility FRFs (with an exponential window, so that s = σ + iω and q = s) of a
    random complex-mode model, non-uniform weights, and a point near but not at the truth
    (poles, participation, shapes and residual terms perturbed: the local gradient is not
    zero there, so the whole reduced gradient is exercised)."""
    rng = np.random.default_rng(seed)
    fn = np.linspace(5.0, 45.0, n_modes)
    zeta = rng.uniform(0.005, 0.04, n_modes)
    dofs = tuple(f"{i}+Z" for i in range(1, n_dofs + 1))
    truth = random_modal_model(fn, zeta, dofs=dofs, references=dofs[:2], complexity=0.3, seed=seed)
    frf = make_frf(truth, np.linspace(1.0, 50.0, n_lines), quantity="mobility", noise=0.03, window_tau=2.0, seed=seed + 100)
    s, q = laplace(frf)
    H = frf.data  # (n_d, m, n_f): outputs are the shape DOFs, inputs the references
    n_d, m, n_f = H.shape
    H0 = evaluate(s, truth.poles, truth.shapes, truth.participation, None, None, q)
    w = rng.uniform(0.5, 2.0, H.shape) / np.abs(H0)
    lam = truth.poles + 0.05 * np.abs(truth.poles.real) * (rng.standard_normal(n_modes) + 1j * rng.standard_normal(n_modes))
    part = truth.participation * (1 + 0.05 * (rng.standard_normal((m, n_modes)) + 1j * rng.standard_normal((m, n_modes))))
    psi = truth.shapes + 0.05 * (rng.standard_normal((n_d, n_modes)) + 1j * rng.standard_normal((n_d, n_modes)))
    scale = float(np.sqrt(np.mean(np.abs(H0 / q) ** 2)))  # receptance scale, m/N
    # residual terms of the size of the FRFs at the band's lower (LR/s²) and upper (UR) ends
    LR = scale * (2 * np.pi * 1.0) ** 2 * rng.standard_normal((n_d, m)) if use_lr else np.zeros((n_d, m))
    UR = scale * rng.standard_normal((n_d, m)) if use_ur else np.zeros((n_d, m))
    # held participation component per mode: both references, not what argmax would choose
    fixed = np.arange(n_modes) % m
    return H, w, s, q, lam, part, psi, LR, UR, fixed


def _dense(H, w, s, q, lam, part, psi, LR, UR, use_lr, use_ur, fixed):
    """Dense S and g from a central-difference Jacobian in the parametrisation of
    ``_reduced_normal_equations``: globals Re λ, Im λ, Re l, Im l (the free entries of
    ``part`` in row-major order, the entry ``fixed[i]`` of each mode i held), then per DOF
    Re ψ, Im ψ, LR (m), UR (m). The local columns of a DOF are zero outside its rows, so
    ``J_l`` is block diagonal and is projected out DOF by DOF."""
    n_d, m, n_f = H.shape
    n = lam.size
    free = np.ones((m, n), dtype=bool)
    free[fixed, np.arange(n)] = False

    def residual(rows, lam_, part_, psi_, LR_, UR_):
        """r = w ⊙ (H − Ĥ) of the DOFs ``rows`` (a slice), real parts then imaginary."""
        r = w[rows] * (H[rows] - evaluate(s, lam_, psi_[rows], part_, LR_[rows] if use_lr else None, UR_[rows] if use_ur else None, q))
        return np.concatenate([r.real.ravel(), r.imag.ravel()])

    def column(rows, h, perturb):
        """Central difference along ``perturb(h) = (λ, l, ψ, LR, UR)``."""
        return (residual(rows, *perturb(h)) - residual(rows, *perturb(-h))) / (2 * h)

    def unit(shape, index, value):
        e = np.zeros(shape, dtype=type(value))
        e[index] = value
        return e

    every = slice(0, n_d)
    columns_g = [
        column(every, 1e-5 * abs(lam[i].real), lambda h: (lam + h * unit(n, i, u), part, psi, LR, UR))
        for u in (1.0, 1j)
        for i in range(n)
    ]
    l_scale = float(np.sqrt(np.mean(np.abs(part) ** 2)))
    columns_g += [
        column(every, l_scale, lambda h: (lam, part + h * unit((m, n), (k, i), u), psi, LR, UR))
        for u in (1.0, 1j)
        for k, i in zip(*np.nonzero(free))  # row-major, as _apply places the step
    ]
    Jg = np.column_stack(columns_g)
    assert Jg.shape[1] == 2 * n + 2 * int(free.sum())
    r = residual(every, lam, part, psi, LR, UR)
    psi_scale = float(np.sqrt(np.mean(np.abs(psi) ** 2)))
    S = np.zeros((Jg.shape[1], Jg.shape[1]))
    g = np.zeros(Jg.shape[1])
    block = m * n_f
    for d in range(n_d):
        rows = slice(d, d + 1)
        at = np.r_[d * block : (d + 1) * block, (n_d + d) * block : (n_d + d + 1) * block]  # DOF d's rows of r
        Jl = [
            column(rows, psi_scale, lambda h: (lam, part, psi + h * unit(psi.shape, (d, i), u), LR, UR))
            for u in (1.0, 1j)
            for i in range(n)
        ]
        if use_lr:
            h_lr = float(np.sqrt(np.mean(LR**2)))
            Jl += [column(rows, h_lr, lambda h: (lam, part, psi, LR + h * unit(LR.shape, (d, k), 1.0), UR)) for k in range(m)]
        if use_ur:
            h_ur = float(np.sqrt(np.mean(UR**2)))
            Jl += [column(rows, h_ur, lambda h: (lam, part, psi, LR, UR + h * unit(UR.shape, (d, k), 1.0))) for k in range(m)]
        Q, R = np.linalg.qr(np.column_stack(Jl))
        assert np.linalg.cond(R) < 1e8  # the locals are identifiable: the projection is well posed
        Jg_perp = Jg[at] - Q @ (Q.T @ Jg[at])
        S += Jg_perp.T @ Jg_perp
        g -= Jg_perp.T @ r[at]
    return S, g


def _scale_free_errors(S, g, S_ref, g_ref):
    d = np.sqrt(np.diag(S_ref))
    e_S = np.max(np.abs(S - S_ref) / np.outer(d, d))
    gn, gn_ref = g / d, g_ref / d
    e_g = np.max(np.abs(gn - gn_ref)) / np.max(np.abs(gn_ref))
    return e_S, e_g


CASES = {
    # name: (modes, DOFs, lines, lower residual, upper residual)
    "no residuals": (3, 4, 300, False, False),
    "lower and upper residuals": (3, 5, 300, True, True),
    "lower residual only": (3, 3, 300, True, False),
    "upper residual only": (2, 4, 300, False, True),
    # nb = 4·20 + 2 = 82 basis functions: E is built in ⌈600 / ⌊3e6 / 82²⌋⌉ = 2 frequency chunks
    "frequency chunks": (20, 3, 600, True, True),
}


@pytest.mark.parametrize("case", CASES)
def test_reduced_normal_equations_equal_the_dense_schur_complement(case):
    n_modes, n_dofs, n_lines, use_lr, use_ur = CASES[case]
    H, w, s, q, lam, part, psi, LR, UR, fixed = _problem(n_modes, n_dofs, n_lines, use_lr, use_ur, seed=len(case))
    if case == "frequency chunks":  # the chunk length is a constant of the function (3e6 complex entries)
        nb = 4 * n_modes + int(use_lr) + int(use_ur)
        assert n_lines > 3_000_000 // nb**2
    S_ref, g_ref = _dense(H, w, s, q, lam, part, psi, LR, UR, use_lr, use_ur, fixed)
    results = {}
    for chunk_size in (1, 2, 1000):
        S, g = _reduced_normal_equations(H, w, s, q, lam, part, psi, LR, UR, use_lr, use_ur, fixed, chunk_size)
        assert S.shape == S_ref.shape and g.shape == g_ref.shape
        e_S, e_g = _scale_free_errors(S, g, S_ref, g_ref)
        assert e_S < TOL and e_g < TOL, f"chunk_size={chunk_size}: scale-free error of S {e_S:.2e}, of g {e_g:.2e}"
        results[chunk_size] = (S, g)
    # Chunking over DOFs only regroups sums and batches the same local solves: the same
    # results to round-off (measured ≤ 2e-12 in the scale-free form; the gradient's
    # cancellation against the eliminated locals amplifies the ε of the regrouped sums).
    S1, g1 = results[1]
    for chunk_size in (2, 1000):
        S, g = results[chunk_size]
        e_S, e_g = _scale_free_errors(S, g, S1, g1)
        assert e_S < 1e-10 and e_g < 1e-10, f"chunk_size={chunk_size} against 1: {e_S:.2e}, {e_g:.2e}"
