"""Complex modes by modal reduction of the Duncan form, against the full problem and the exact FRF."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as la

from ema import DOF, frf_from_matrices, synthesize_frf
from correlation.fe.damped import complex_modes, duncan_modes_dense


def chain(n=6, k=1e4, m=1.0):
    M = np.diag(np.full(n, m))
    K = np.zeros((n, n))
    for i in range(n):
        K[i, i] += k
        if i + 1 < n:
            K[i, i] += k
            K[i, i + 1] = K[i + 1, i] = -k
    return M, K


def normal_modes(M, K):
    w2, phi = la.eigh(K, M)
    return np.sqrt(w2) / (2 * np.pi), phi  # eigh with M gives φᵀMφ = I


def test_reduction_with_the_full_basis_equals_the_dense_duncan_problem():
    M, K = chain()
    C = 2e-4 * K + 0.3 * M
    C[2, 2] += 15.0  # a localised damper to ground: non-proportional, complex modes
    dofs = tuple(DOF(k + 1, 1) for k in range(6))
    f, phi = normal_modes(M, K)
    red = complex_modes(f, phi, C, dofs)
    full = duncan_modes_dense(M, C, K, dofs)
    assert np.allclose(red.poles, full.poles, rtol=1e-10)
    # same residues φφᵀ (shapes are defined up to sign)
    assert np.allclose(np.einsum("ir,jr->ijr", red.shapes, red.shapes), np.einsum("ir,jr->ijr", full.shapes, full.shapes), rtol=1e-8, atol=1e-14)
    # the modes really are complex: the damper makes them non-proportional
    from ema.complexity import mpc

    assert mpc(red.shapes).min() < 0.999


def test_receptance_from_complex_modes_is_the_exact_frf():
    M, K = chain()
    C = 1e-4 * K
    C[0, 0] += 8.0
    dofs = tuple(DOF(k + 1, 1) for k in range(6))
    f, phi = normal_modes(M, K)
    modes = complex_modes(f, phi, C, dofs)
    model = modes.to_modal_model(dofs, dofs[:2])
    freq = np.linspace(0.5, 60, 400)
    exact = frf_from_matrices(M, C, K, freq, dofs=dofs, outputs=dofs, inputs=dofs[:2])
    assert np.allclose(synthesize_frf(model, freq).data, exact.data, rtol=1e-9, atol=1e-15)


def test_proportional_damping_gives_the_normal_mode_poles():
    M, K = chain()
    alpha, beta = 0.5, 2e-4
    dofs = tuple(DOF(k + 1, 1) for k in range(6))
    f, phi = normal_modes(M, K)
    modes = complex_modes(f, phi, alpha * M + beta * K, dofs)
    w = 2 * np.pi * f
    zeta = 0.5 * (alpha / w + beta * w)  # ζ = ½(α/ω + βω), Lisitano et al. Appendix B
    assert np.allclose(modes.frequency, f, rtol=1e-12) and np.allclose(modes.damping, zeta, rtol=1e-10)


def test_overdamped_mode_gives_two_real_poles_with_half_residues():
    # a single DOF with ζ = 2: poles s = ω(−ζ ± √(ζ²−1)), both real
    M, K, C = np.eye(1), np.eye(1) * 100.0, np.eye(1) * 40.0
    modes = complex_modes(np.array([10 / (2 * np.pi)]), np.eye(1), C, (DOF(1, 1),))
    assert np.all(modes.poles.imag == 0) and modes.poles.size == 2
    assert np.allclose(sorted(modes.poles.real), sorted(10 * (-2 + np.array([-1, 1]) * np.sqrt(3))))
    model = modes.to_modal_model([DOF(1, 1)], [DOF(1, 1)])
    freq = np.linspace(0.1, 10, 50)
    exact = frf_from_matrices(M, C, K, freq, dofs=["1+X"], outputs=["1+X"], inputs=["1+X"])
    assert np.allclose(synthesize_frf(model, freq).data, exact.data, rtol=1e-10)


def test_truncated_basis_converges_to_the_full_poles():
    M, K = chain(n=12)
    C = 1e-4 * K
    C[5, 5] += 20.0
    dofs = tuple(DOF(k + 1, 1) for k in range(12))
    f, phi = normal_modes(M, K)
    full = duncan_modes_dense(M, C, K, dofs, count=3)
    errors = [np.max(np.abs(complex_modes(f[:m], phi[:, :m], C, dofs, count=3).poles - full.poles) / np.abs(full.poles)) for m in (4, 8, 12)]
    assert errors[0] > errors[1] > errors[2] and errors[2] < 1e-10


def test_duncan_in_basis_is_the_solver_of_modes_in_basis():
    # The coordinate-level solver (what a Ritz model calls) gives the same poles and, mapped by
    # the basis, the same shapes as the global one; its residues equal the full Duncan problem's.
    from correlation.fe.damped import duncan_in_basis

    M, K = chain()
    C = 2e-4 * K + 0.3 * M
    C[2, 2] += 15.0
    dofs = tuple(DOF(k + 1, 1) for k in range(6))
    f, phi = normal_modes(M, K)
    Cr = phi.T @ C @ phi
    sol = duncan_in_basis(2 * np.pi * f, 0.5 * (Cr + Cr.T))
    glob = complex_modes(f, phi, C, dofs)
    full = duncan_modes_dense(M, C, K, dofs)
    # complex_modes runs on one BLAS thread: equal to round-off, not bit for bit
    assert np.allclose(sol.poles, glob.poles, rtol=1e-13, atol=0) and np.allclose(phi @ sol.coordinates, glob.shapes, rtol=1e-10, atol=1e-14)
    assert sol.free.shape == (6, 0) and sol.a_check < 1e-10
    shapes = phi @ sol.coordinates
    assert np.allclose(np.einsum("ir,jr->ijr", shapes, shapes), np.einsum("ir,jr->ijr", full.shapes, full.shapes), rtol=1e-8, atol=1e-14)


def _clusters_pairwise(lam, scale, rtol=1e-7):
    """The reference grouping: every pole, by increasing |λ|, compared with every group's first."""
    groups = []
    for i in np.argsort(np.abs(lam), kind="stable"):
        for g in groups:
            if abs(lam[i] - lam[g[0]]) <= rtol * max(abs(lam[g[0]]), scale):
                g.append(int(i))
                break
        else:
            groups.append([int(i)])
    return groups


def test_pole_clusters_are_those_of_the_pairwise_comparison():
    # the fast grouping (isolated poles at once) gives the groups, in the order, of comparing
    # every pole with every group: rigid-body zeros, a repeated real pole (α on six rigid modes),
    # near-equal conjugate pairs within and just beyond the tolerance, a chain of near poles
    from correlation.fe.damped import _clusters

    rng = np.random.default_rng(3)
    for trial in range(40):
        w = np.sort(rng.uniform(1.0, 400.0, 30))
        lam = -0.01 * w + 1j * w
        lam = np.concatenate([lam, lam.conj(), np.zeros(3), np.full(4, -0.7 + 0j)])
        if trial % 2:
            lam[5] = lam[4] * (1 + 0.5e-7)  # within the tolerance of lam[4]
            lam[9] = lam[8] * (1 + 3e-7)  # beyond it
            lam[12] = lam[11] * (1 + 0.6e-7)
            lam[13] = lam[12] * (1 + 0.6e-7)  # near lam[12], not within lam[11]'s reach of both
        lam = rng.permutation(lam)
        got = [list(map(int, g)) for g in _clusters(lam, 400.0)]
        assert got == _clusters_pairwise(lam, 400.0)
        assert any(len(g) > 1 for g in got)
