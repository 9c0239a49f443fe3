"""ema.testing: the synthetic data users build their own tests on."""

from __future__ import annotations

import numpy as np
import pytest

from ema.errors import InputError
from ema.synthesis import frf_from_matrices, synthesize_frf
from ema.testing import add_noise, make_frf, make_frf_from_matrices, random_modal_model, roving_hammer_frf, table1_modal_model


def test_noise_free_make_frf_is_the_synthesis():
    truth = random_modal_model([5.0, 12.0], [0.02, 0.05], dofs=["1+X", "2+Y", "3+Z"], references=["2+Y"], seed=0)
    f = np.arange(0.0, 20.0, 0.1)
    a = make_frf(truth, f, quantity="mobility")
    b = synthesize_frf(truth, f, quantity="mobility")
    assert np.array_equal(a.data, b.data) and np.all(a.coherence == 1.0) and a.quantity == "mobility"


@pytest.mark.parametrize("noise_model", ["additive", "proportional"])
def test_noise_has_the_stated_level_and_coherence(noise_model):
    # σ = 3 % of each FRF's RMS (additive) or of |H| (proportional); the coherence must
    # satisfy var Ĥ = (1 − γ²)|Ĥ|²/(γ² n_avg) (Bendat & Piersol §9.2.4) with that σ and the
    # noisy Ĥ it is reported beside, as an H1 estimate's coherence does.
    truth = random_modal_model([5.0, 12.0, 17.0], [0.02, 0.05, 0.01], dofs=[f"{n}+Z" for n in range(1, 21)], references=["1+Z", "2+Z"], seed=1)
    f = np.arange(0.5, 25.0, 0.02)
    clean = make_frf(truth, f)
    noisy = make_frf(truth, f, noise=0.03, noise_model=noise_model, n_averages=7, seed=2)
    mag = np.abs(clean.data)
    sigma = 0.03 * (np.sqrt(np.mean(mag**2, axis=-1, keepdims=True)) if noise_model == "additive" else mag)
    ratio = np.abs(noisy.data - clean.data) ** 2 / sigma**2
    assert abs(np.mean(ratio) - 1.0) < 0.02
    g2 = noisy.coherence
    var = (1 - g2) * np.abs(noisy.data) ** 2 / (g2 * 7)
    assert np.allclose(var, sigma**2 * np.ones_like(mag), rtol=1e-9) and np.all(noisy.n_averages == 7)


def test_same_seed_same_noise():
    truth = random_modal_model([5.0], [0.02], dofs=["1+Z"], references=["1+Z"], seed=1)
    a = make_frf(truth, np.arange(0, 10, 0.1), noise=0.1, seed=3)
    b = make_frf(truth, np.arange(0, 10, 0.1), noise=0.1, seed=3)
    assert np.array_equal(a.data, b.data)


def test_matrices_helper_matches_frf_from_matrices():
    M, C, K = np.diag([1.0, 2.0]), np.diag([0.5, 0.2]), np.array([[2e3, -1e3], [-1e3, 1e3]])
    f = np.arange(0.0, 15.0, 0.1)
    a = make_frf_from_matrices(M, C, K, f, dofs=["1+X", "2+X"], outputs=["1+X", "2+X"], inputs=["2+X"], quantity="inertance")
    b = frf_from_matrices(M, C, K, f, dofs=["1+X", "2+X"], outputs=["1+X", "2+X"], inputs=["2+X"], quantity="inertance")
    assert np.array_equal(a.data, b.data)


def test_real_modes_have_the_normal_mode_participation():
    # random_modal_model uses l_k = ψ_k/(2iω_d), the residue form of mass-normalised modes
    # (ModalModel.from_normal_modes): so the FRF matrix is symmetric (reciprocity).
    truth = random_modal_model([5.0, 9.0], [0.02, 0.03], dofs=["1+X", "2+X", "3+X"], references=["1+X", "3+X"], seed=4)
    H = synthesize_frf(truth, np.arange(0.5, 12.0, 0.5)).data  # outputs 1,2,3; inputs 1,3
    assert np.allclose(H[2, 0], H[0, 1], rtol=1e-12)  # H(3←1) = H(1←3)


def test_window_is_recorded_and_shifts_the_poles():
    truth = random_modal_model([10.0], [0.01], dofs=["1+Z"], references=["1+Z"], seed=0)
    f = np.arange(0.0, 20.0, 0.01)
    frf = make_frf(truth, f, window_tau=0.25, quantity="receptance")
    assert frf.exponential_decay == pytest.approx(4.0)
    shifted = synthesize_frf(type(truth)(truth.poles - 4.0, truth.shapes, truth.dofs, truth.participation, truth.references), f)
    assert np.allclose(frf.data, shifted.data)


def test_table1_roving_hammer_layout():
    # 46 hammer DOFs × 3 accelerometers = the paper's 138 FRFs (Section 3.2); frequencies
    # and damping of Table 1's "Exp." columns.
    model, hammer, sensors = table1_modal_model()
    assert len(hammer) == 46 and len(sensors) == 3
    assert model.frequency[0] == pytest.approx(0.492, rel=1e-9) and model.damping[0] == pytest.approx(0.5492, rel=1e-9)
    frf = roving_hammer_frf(model, np.arange(0.0, 40.0, 0.25), hammer_dofs=hammer)
    assert frf.shape == (3, 46, 160) and frf.outputs == sensors and frf.quantity == "inertance"


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda t: add_noise(make_frf(t, [1.0, 2.0]), -0.1), "noise must be >= 0"),
        (lambda t: add_noise(make_frf(t, [1.0, 2.0]), 0.1, noise_model="pink"), "noise_model must be"),
        (lambda t: make_frf(t, [1.0, 2.0], window_tau=0.0), "window_tau must be > 0"),
        (lambda t: random_modal_model([1.0, 2.0], [0.1], dofs=["1+X"]), "frequency has shape"),
        (lambda t: random_modal_model([1.0], [0.1], dofs=["1+X"], references=["2+X"]), "every reference must be"),
    ],
)
def test_bad_arguments_are_input_errors(call, message):
    truth = random_modal_model([5.0], [0.02], dofs=["1+Z"], references=["1+Z"], seed=1)
    with pytest.raises(InputError, match=message):
        call(truth)
