"""pLSCF (PolyMAX) pole estimation: closed forms, a brute-force reference, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from ema.errors import InputError
from ema.frf import FRF
from ema.identify import StabilityCriteria, estimate_poles
from ema.identify.lscf import _companion_eigvals
from ema.testing import make_frf, make_frf_from_matrices, random_modal_model, table1_modal_model, roving_hammer_frf


def nearest(poles: np.ndarray, target: complex) -> complex:
    return complex(poles[np.argmin(np.abs(poles - target))])


def test_single_dof_pole_is_the_closed_form():
    # m x'' + c x' + k x = f: ω_n = √(k/m), ζ = c / (2√(km)) (any vibration text, e.g.
    # Ewins, Modal Testing, 2nd ed., §2.2). m = 2 kg, k = 8e3 N/m → 10.066 Hz; c → ζ = 2 %.
    m, k = 2.0, 8.0e3
    wn = np.sqrt(k / m)
    c = 2 * 0.02 * np.sqrt(k * m)
    # The z-domain model only approximates a continuous-time FRF (it is periodic in ω), so
    # even noise-free data give a small bias at the minimal order (8e-4 at order 2), which
    # the extra poles of higher orders absorb: below 1e-7 from order 16 on.
    frf = make_frf_from_matrices([[m]], [[c]], [[k]], np.arange(0.0, 30.0, 0.05), dofs=["1+Z"], outputs=["1+Z"], inputs=["1+Z"])
    st = estimate_poles(frf, max_order=24)
    for p in (16, 24):
        lam = nearest(st.poles[st.order == p], complex(-0.02 * wn, wn))
        assert abs(abs(lam) - wn) / wn < 1e-7 and abs(-lam.real / abs(lam) - 0.02) < 1e-6


def test_two_dof_poles_are_the_quadratic_eigenvalues():
    # Poles of M x'' + C x' + K x = f are the eigenvalues of the first-order (Duncan) form
    # [[0, I], [-M⁻¹K, -M⁻¹C]]; non-proportional C, so complex modes.
    M = np.diag([1.0, 1.5])
    K = np.array([[3.0e4, -1.0e4], [-1.0e4, 1.5e4]])
    C = np.array([[6.0, -1.0], [-1.0, 2.0]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    truth = np.sort_complex(np.linalg.eigvals(A)[np.linalg.eigvals(A).imag > 0])
    frf = make_frf_from_matrices(M, C, K, np.arange(0.0, 60.0, 0.1), dofs=["1+X", "2+X"], outputs=["1+X", "2+X"], inputs=["1+X"], quantity="mobility")
    st = estimate_poles(frf, max_order=24, reference="inputs")
    found = st.poles[st.order == 24]
    for lam in truth:
        assert abs(nearest(found, lam) - lam) / abs(lam) < 1e-7


def test_one_pass_orders_match_a_brute_force_least_squares_at_each_order():
    # The running-sum construction of every order's reduced normal equations must give the
    # same denominator as the plain linear least-squares problem of Peeters et al. (2004),
    # eq. 5 (numerators and denominator together, real coefficients, α_p = I), solved
    # directly for one order.
    rng = np.random.default_rng(5)
    truth = random_modal_model([8.0, 13.0, 21.0], [0.02, 0.03, 0.015], dofs=["1+X", "2+X", "3+X", "4+X"], references=["1+X", "2+X"], seed=3)
    frf = make_frf(truth, np.arange(2.0, 30.0, 0.5), noise=0.05, seed=int(rng.integers(1 << 30)))
    p = 5
    st = estimate_poles(frf, max_order=7, reference="inputs")
    H = frf.data  # (d, k, f); references are the inputs here
    n_d, m, n_f = H.shape
    dt = 1 / (2 * frf.frequency[-1])
    Om = np.exp(-1j * np.outer(2 * np.pi * frf.frequency * dt, np.arange(p + 1)))  # (f, p+1)
    scale = np.sqrt(np.mean(np.abs(H) ** 2))
    alpha = np.zeros(((p + 1) * m, m))
    for j in range(m):
        # unknowns: β_oj (p+1 each, all DOFs), α_{0..p-1}[:, j] (p m); α_p[:, j] = e_j
        n_beta = n_d * (p + 1)
        rows, rhs = [], []
        for o in range(n_d):
            X = np.zeros((n_f, n_beta + p * m), dtype=complex)
            X[:, o * (p + 1) : (o + 1) * (p + 1)] = Om
            hk = H[o] / scale  # (m, f)
            for r in range(p):
                X[:, n_beta + r * m : n_beta + (r + 1) * m] = -Om[:, r : r + 1] * hk.T
            rows.append(X)
            rhs.append(Om[:, p] * hk[j])  # move the fixed α_p column to the right
        X = np.vstack(rows)
        y = np.concatenate(rhs)
        sol = np.linalg.lstsq(np.vstack([X.real, X.imag]), np.concatenate([y.real, y.imag]), rcond=None)[0]
        alpha[: p * m, j] = sol[n_beta:]
        alpha[p * m :, j] = np.eye(m)[j]
    x = _companion_eigvals(alpha[: p * m], m)
    lam = -np.log(x.astype(complex)) / dt
    lam = lam[(lam.imag > 0) & (lam.real < 0) & (np.abs(lam) / (2 * np.pi) >= 2.0) & (np.abs(lam) / (2 * np.pi) <= frf.frequency[-1])]
    ours = st.poles[st.order == p]
    assert ours.size == lam.size
    for a in lam:
        assert abs(nearest(ours, a) - a) / abs(a) < 1e-7


def test_roving_hammer_set_takes_the_accelerometers_as_references():
    model, hammer, sensors = table1_modal_model(n_hammer=12, seed=1)
    frf = roving_hammer_frf(model, np.arange(0.0, 40.0, 0.25), hammer_dofs=hammer)
    st = estimate_poles(frf, max_order=12)
    assert st.references == sensors and st.dofs == hammer and st.metadata["reference_axis"] == "outputs"
    assert st.participation.shape == (st.n_poles, 3)


def test_high_orders_stay_stable_and_finite():
    # Orders up to 60 with 3 references (180 poles per order, 9× the 20 of the 10 modes):
    # no NaN, and the nine well-excited modes of Table 1 are still there at the top order.
    model, hammer, _ = table1_modal_model(seed=0)
    frf = roving_hammer_frf(model, np.arange(0.0, 40.0 + 1e-9, 0.25), hammer_dofs=hammer, noise=0.01, seed=2)
    st = estimate_poles(frf, max_order=60)
    assert np.all(np.isfinite(st.poles)) and np.all(np.isfinite(st.participation))
    top = st.poles[st.order == 60]
    for lam in model.poles[model.damping < 0.2]:
        assert abs(nearest(top, lam) - lam) / abs(lam) < 2e-3


def test_exponential_window_decay_is_removed_from_the_poles():
    # w(t) = exp(−t/τ) shifts every pole by −1/τ (ALGORITHMS.md, "Exponential window");
    # the identified poles must be the structure's. τ = 0.5 s doubles ζω_n of an 8 Hz,
    # 1 % mode's real part several times over.
    truth = random_modal_model([8.0, 19.0], [0.01, 0.02], dofs=["1+Z", "2+Z", "3+Z"], references=["1+Z"], seed=0)
    frf = make_frf(truth, np.arange(0.0, 30.0, 0.1), window_tau=0.5)
    assert frf.exponential_decay == pytest.approx(2.0)
    st = estimate_poles(frf, max_order=24)
    found = st.poles[st.order == 24]
    for lam in truth.poles:
        assert abs(nearest(found, lam) - lam) / abs(lam) < 1e-7
        # without the correction the real part would be off by 2 rad/s
        assert abs(nearest(found, lam).real - lam.real) < 1e-3
    assert st.decay == pytest.approx(2.0)


def test_chunked_assembly_and_weighting_give_consistent_poles():
    truth = random_modal_model([8.0, 13.0, 21.0], [0.02, 0.03, 0.015], dofs=[f"{n}+X" for n in range(1, 12)], references=["1+X", "2+X"], seed=4)
    frf = make_frf(truth, np.arange(1.0, 30.0, 0.25), noise=0.02, seed=9)
    a = estimate_poles(frf, max_order=10, reference="inputs")
    b = estimate_poles(frf, max_order=10, reference="inputs", chunk_size=3)
    assert a.n_poles == b.n_poles and np.allclose(a.poles, b.poles, rtol=1e-9, atol=0)
    # uniform user weights are the unweighted problem
    c = estimate_poles(frf, max_order=10, reference="inputs", weighting=np.full(frf.shape, 7.0))
    assert c.n_poles == a.n_poles and np.allclose(c.poles, a.poles, rtol=1e-8, atol=0)
    # coherence weighting finds the same three modes
    d = estimate_poles(frf, max_order=10, reference="inputs", weighting="coherence")
    for lam in truth.poles:
        assert abs(nearest(d.poles[d.order == 10], lam) - lam) / abs(lam) < 1e-3


def test_too_few_lines_for_the_order_is_an_input_error():
    truth = random_modal_model([8.0], [0.02], dofs=["1+Z"], references=["1+Z"], seed=0)
    frf = make_frf(truth, np.linspace(5.0, 11.0, 20))
    with pytest.raises(InputError, match="holds 20 spectral lines; max_order=40 needs at least 41"):
        estimate_poles(frf, max_order=40)


def test_all_zero_frfs_are_an_input_error():
    frf = FRF(np.arange(0.0, 10.0, 0.1), np.zeros((2, 3, 100)), ["1+X", "2+X"], ["3+X", "4+X", "5+X"])
    with pytest.raises(InputError, match="every FRF in the set is zero"):
        estimate_poles(frf, max_order=10)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_order": 0}, "need 1 <= min_order <= max_order"),
        ({"max_order": 5, "min_order": 6}, "need 1 <= min_order <= max_order"),
        ({"weighting": "inverse"}, "weighting must be 'none', 'coherence' or an array"),
        ({"weighting": np.ones((2, 2))}, "do not broadcast"),
        ({"reference": "shaker"}, "reference must be 'auto', 'outputs' or 'inputs'"),
    ],
)
def test_bad_options_are_input_errors(kwargs, message):
    truth = random_modal_model([8.0], [0.02], dofs=["1+Z", "2+Z"], references=["1+Z"], seed=0)
    frf = make_frf(truth, np.arange(0.0, 20.0, 0.1))
    with pytest.raises(InputError, match=message):
        estimate_poles(frf, **kwargs)


def test_coherence_weighting_without_coherence_is_an_input_error():
    truth = random_modal_model([8.0], [0.02], dofs=["1+Z", "2+Z"], references=["1+Z"], seed=0)
    frf = FRF(np.arange(0.0, 20.0, 0.1), make_frf(truth, np.arange(0.0, 20.0, 0.1)).data, ["1+Z", "2+Z"], ["1+Z"])
    with pytest.raises(InputError, match="needs the FRF set's coherence"):
        estimate_poles(frf, weighting="coherence")


def test_criteria_reclassify_without_recomputing():
    truth = random_modal_model([8.0, 13.0], [0.02, 0.03], dofs=[f"{n}+X" for n in range(1, 6)], references=["1+X"], seed=2)
    frf = make_frf(truth, np.arange(0.0, 30.0, 0.1), noise=0.03, seed=1)
    st = estimate_poles(frf, max_order=20, reference="inputs")
    strict = st.with_criteria(StabilityCriteria(frequency=1e-5, damping=1e-4, mac=0.999999))
    assert np.array_equal(strict.poles, st.poles)
    assert strict.stable.sum() < st.stable.sum()
    assert set(np.unique(st.status)) <= {"o", "f", "d", "v", "s"}
    # 'd' and 'v' and 's' imply frequency stability
    assert np.all(st.stable_frequency[np.isin(st.status, ["d", "v", "s"])])


def test_the_orders_give_the_same_poles_on_any_number_of_threads_and_the_bar_is_quiet(capsys):
    # The orders are independent (one set of normal equations, then one eigenproblem each): a
    # thread pool must not change a bit of the result; with progress=True and no terminal
    # (the tests), tqdm writes nothing.
    model, hammer, _ = table1_modal_model(n_hammer=12, seed=0)
    frf = roving_hammer_frf(model, np.arange(0.0, 30.0, 0.25), hammer_dofs=hammer, noise=0.01, seed=1)
    one = estimate_poles(frf, max_order=30, workers=1)
    many = estimate_poles(frf, max_order=30, workers=3, progress=True)
    assert np.array_equal(one.poles, many.poles) and np.array_equal(one.participation, many.participation)
    assert np.array_equal(one.order, many.order) and np.array_equal(one.stable_vector, many.stable_vector)
    assert capsys.readouterr().err == ""


def test_a_band_from_the_first_line_gives_the_poles_of_a_band_from_0_hz():
    # Issue 16 reported PolyMAX's worst frequency error as 2.2 % with the band from 0.25 Hz
    # against 0.21 % from 0 Hz; the two figures came from different campaigns (the 0.21 % from
    # benchmarks/results/identify.txt of an earlier truth, without the ζ = 20 % modes at
    # 32.9 and 34.2 Hz). On one set the band's start does not matter: on the default campaign
    # 2.202 % from 0 Hz and 2.198 % from 0.25 Hz, both at 34.205 Hz (the merged mode of
    # tests/identify/test_default_campaign.py). Here on Table 1's modes, 138 FRFs at 0.25 Hz:
    # the modes above 1 Hz from either band agree to 1e-5 in frequency (measured 9.9e-6) and
    # 2e-4 in damping (1.5e-4), the worst frequency error 0.077 % either way.
    from ema.identify import select_poles

    model, hammer, _ = table1_modal_model(n_hammer=46, seed=0)
    frf = roving_hammer_frf(model, np.arange(0.0, 40.0 + 1e-9, 0.25), hammer_dofs=hammer, noise=0.01, seed=1)
    order = np.argsort(model.frequency)
    f_true, z_true = model.frequency[order][1:], model.damping[order][1:]  # above 1 Hz (the 0.49 Hz, ζ 55 % mode apart)
    assert np.all(f_true > 1.0)
    found = {}
    for lo in (0.0, 0.25):
        sel = select_poles(estimate_poles(frf, max_order=40, band=(lo, 40.0)))
        j = [int(np.argmin(np.abs(sel.frequency - f))) for f in f_true]
        found[lo] = (sel.frequency[j], sel.damping[j])
        assert np.all(np.abs(sel.frequency[j] / f_true - 1) < 0.001)  # every mode there, none swapped
        assert np.max(np.abs(sel.frequency[j] / f_true - 1)) == pytest.approx(0.00077, abs=0.00003)
    (f0, z0), (f1, z1) = found[0.0], found[0.25]
    assert np.max(np.abs(f1 / f0 - 1)) < 1e-5 and np.max(np.abs(z1 / z0 - 1)) < 2e-4
