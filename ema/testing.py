"""Synthetic FRF sets with a known answer, for your own tests.

Everything here makes data from a modal model (or from mass, damping and stiffness
matrices) whose poles and shapes you know, adds noise of a stated kind and level, and
returns an :class:`~ema.frf.FRF` that looks like a measured set: coherence consistent
with the noise, the number of averages, and the exponential window if one is simulated.
modalcorr's own tests use these helpers; use them in your pytest suite the same way::

    import numpy as np
    from ema.testing import random_modal_model, make_frf
    from ema.identify import identify

    def test_my_pipeline_finds_three_modes():
        truth = random_modal_model([10.0, 25.0, 40.0], [0.01, 0.02, 0.01],
                                   dofs=[f"{n}+Z" for n in range(1, 13)],
                                   references=["1+Z", "7+Z"], seed=1)
        frf = make_frf(truth, np.arange(0.0, 60.0, 0.1), quantity="inertance",
                       noise=0.01, seed=2)
        found = identify(frf, max_order=30)
        assert np.allclose(np.sort(found.model.frequency), truth.frequency, rtol=1e-3)

Noise (``noise`` = σ relative to a reference level):

``"additive"``
    Complex circular Gaussian noise, constant over frequency, with standard deviation
    ``noise × RMS(|H|)`` of each FRF: what output (sensor) noise does to an H1 estimate
    under a flat force spectrum. Anti-resonances get a poor signal-to-noise ratio.
``"proportional"``
    Standard deviation ``noise × |H(f)|`` line by line.

The standard deviation is that of the *averaged* FRF estimate. The coherence returned is
the one an H1 estimate with ``n_averages`` averages reports beside the noisy FRF ``Ĥ`` it
returns: with ``Ĝ_yy = |Ĥ|² Ĝ_xx + n_avg σ² Ĝ_xx`` (the output power the regression leaves
unexplained, per average) ``γ² = |Ĝ_xy|²/(Ĝ_xx Ĝ_yy) = |Ĥ|² / (|Ĥ|² + n_avg σ²)``, so that
``var Ĥ = (1 − γ²)|Ĥ|² / (γ² n_avg)`` (Bendat & Piersol, *Random Data*, §9.2.4) gives back
σ² from the FRF and coherence of the set, as it does on a measured set. The coherence is
paired with ``Ĥ``, not with the noise-free ``H``: a variance formed from a ratio and a
magnitude that were not paired is wrong by ``|H|²/|Ĥ|²`` at the anti-resonances.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Iterable, Literal, Sequence

import numpy as np

from .dof import DOF, as_dofs
from .errors import InputError
from .frf import FRF, Quantity, Window
from .modal import ModalModel, poles_from_frequency_damping
from .synthesis import frf_from_matrices, synthesize_frf

__all__ = [
    "random_modal_model",
    "make_frf",
    "make_frf_from_matrices",
    "add_noise",
    "table1_modal_model",
    "roving_hammer_frf",
    "NoiseModel",
]

NoiseModel = Literal["additive", "proportional"]


def random_modal_model(
    frequency: Any,
    damping: Any,
    *,
    dofs: Iterable[DOF | str],
    references: Iterable[DOF | str] = (),
    complexity: float = 0.0,
    seed: int | np.random.Generator | None = None,
) -> ModalModel:
    """A reciprocal modal model with random shapes at given frequencies and damping.

    Parameters
    ----------
    frequency
        Undamped natural frequencies in Hz, shape ``(n_modes,)``.
    damping
        Damping ratios in [0, 1), shape ``(n_modes,)``.
    dofs
        DOFs of the shape rows.
    references
        DOFs (among ``dofs``) that get participation factors.
    complexity
        0 gives real (normal) modes; ``c > 0`` adds ``i·c`` times an independent random
        vector to each shape (complex modes, as from localized damping).
    seed
        Seed or generator for the shapes.

    Returns
    -------
    ModalModel
        Shapes ``ψ`` with unit RMS per mode, participation ``l_k = ψ_k / (2iω_d)`` (the
        reciprocal, "unity modal A" scaling: ``H = Σ ψ ψᵀ/(2iω_d (iω − λ)) + c.c.``,
        exact for mass-normalised real modes).
    """
    rng = np.random.default_rng(seed)
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    z = np.atleast_1d(np.asarray(damping, dtype=float))
    if f.shape != z.shape:
        raise InputError(f"frequency has shape {f.shape} but damping {z.shape}", field="damping")
    if np.any(f <= 0):
        raise InputError("natural frequencies must be > 0 Hz", field="frequency")
    dofs = as_dofs(dofs)
    references = as_dofs(references)
    poles = poles_from_frequency_damping(f, z)
    psi = rng.standard_normal((len(dofs), f.size)).astype(complex)
    if complexity:
        psi = psi + 1j * float(complexity) * rng.standard_normal(psi.shape)
    psi /= np.sqrt(np.mean(np.abs(psi) ** 2, axis=0, keepdims=True))
    participation = None
    if references:
        try:
            rows = [dofs.index(r) for r in references]
        except ValueError:
            raise InputError("every reference must be one of the model's dofs", field="references") from None
        participation = psi[rows] / (2j * poles.imag)[None, :]
    return ModalModel(poles, psi, dofs, participation, references, metadata={"source": "ema.testing.random_modal_model"})


def add_noise(
    frf: FRF,
    noise: float,
    *,
    noise_model: NoiseModel = "additive",
    n_averages: int = 5,
    seed: int | np.random.Generator | None = None,
) -> FRF:
    """``frf`` plus complex Gaussian noise, with the matching coherence and averages.

    ``noise`` is the relative standard deviation (see the module docstring for the two
    noise models). ``noise = 0`` returns unit coherence.
    """
    if noise < 0:
        raise InputError(f"noise must be >= 0; got {noise}", field="noise")
    if noise_model not in ("additive", "proportional"):
        raise InputError(f"noise_model must be 'additive' or 'proportional'; got {noise_model!r}", field="noise_model")
    if int(n_averages) < 1:
        raise InputError(f"n_averages must be >= 1; got {n_averages}", field="n_averages")
    rng = np.random.default_rng(seed)
    H = frf.data
    mag = np.abs(H)
    if noise_model == "additive":
        sigma = noise * np.sqrt(np.mean(mag**2, axis=-1, keepdims=True)) * np.ones_like(mag)
    else:
        sigma = noise * mag
    e = (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) * (sigma / np.sqrt(2.0))
    n_avg = int(n_averages)
    noisy = H + e
    mag2 = np.abs(noisy) ** 2  # the coherence is paired with the estimate Ĥ (module docstring)
    denom = mag2 + n_avg * sigma**2
    coherence = np.divide(mag2, denom, out=np.ones_like(mag), where=denom > 0)
    return replace(
        frf,
        data=noisy,
        coherence=coherence,
        n_averages=np.full(len(frf.inputs), n_avg),
        metadata={**dict(frf.metadata), "noise": float(noise), "noise_model": noise_model},
    )


def make_frf(
    model: ModalModel,
    frequency: Any,
    *,
    quantity: Quantity = "receptance",
    orientation: Literal["dofs-out", "dofs-in"] = "dofs-out",
    outputs: Iterable[DOF | str] | None = None,
    inputs: Iterable[DOF | str] | None = None,
    noise: float = 0.0,
    noise_model: NoiseModel = "additive",
    n_averages: int = 5,
    window_tau: float | None = None,
    seed: int | np.random.Generator | None = None,
) -> FRF:
    """A noisy FRF set of a modal model.

    Parameters
    ----------
    model
        The truth; it needs participation factors.
    frequency
        Frequency axis in Hz.
    quantity
        Receptance, mobility or inertance.
    orientation
        ``"dofs-out"``: outputs = shape DOFs, inputs = references (shaker-like);
        ``"dofs-in"``: outputs = references, inputs = shape DOFs (roving hammer).
    outputs, inputs
        Optional subsets of the output and input DOFs to keep.
    noise, noise_model, n_averages
        See :func:`add_noise`.
    window_tau
        If given (s), simulate an exponential response window ``exp(−t/τ)``: every pole
        is shifted by ``−1/τ`` in the data and the window is recorded on the FRF, so that
        identification must take the decay out again.
    seed
        Seed or generator for the noise.
    """
    source = model
    windows: tuple[Window, ...] = ()
    if window_tau is not None:
        if not window_tau > 0:
            raise InputError(f"window_tau must be > 0 s; got {window_tau}", field="window_tau")
        source = replace(model, poles=model.poles - 1.0 / float(window_tau))
        windows = (Window("exponential", {"tau": float(window_tau), "start": 0.0}, "response"),)
    frf = synthesize_frf(source, frequency, quantity=quantity, orientation=orientation)
    if outputs is not None or inputs is not None:
        frf = frf.select(outputs=outputs, inputs=inputs)
    frf = replace(frf, windows=windows)
    return add_noise(frf, noise, noise_model=noise_model, n_averages=n_averages, seed=seed)


def make_frf_from_matrices(
    M: Any,
    C: Any,
    K: Any,
    frequency: Any,
    *,
    dofs: Iterable[DOF | str],
    outputs: Iterable[DOF | str],
    inputs: Iterable[DOF | str],
    quantity: Quantity = "receptance",
    noise: float = 0.0,
    noise_model: NoiseModel = "additive",
    n_averages: int = 5,
    seed: int | np.random.Generator | None = None,
) -> FRF:
    """A noisy FRF set of a mass–spring–damper system ``(K − ω²M + iωC)⁻¹``.

    See :func:`ema.synthesis.frf_from_matrices` for the matrices and :func:`add_noise`
    for the noise.
    """
    frf = frf_from_matrices(M, C, K, frequency, dofs=dofs, outputs=outputs, inputs=inputs, quantity=quantity)
    return add_noise(frf, noise, noise_model=noise_model, n_averages=n_averages, seed=seed)


def table1_modal_model(
    *,
    n_hammer: int = 46,
    n_sensors: int = 3,
    complexity: float = 0.0,
    seed: int | np.random.Generator | None = 0,
) -> tuple[ModalModel, tuple[DOF, ...], tuple[DOF, ...]]:
    """A 10-mode model at the experimental frequencies and damping of the paper's Table 1.

    The frequencies and damping ratios are read from ``data/tables/table1.csv``
    (Lisitano et al. 2021, Table 1, "Exp." columns); the shapes are random. The model has
    ``n_hammer`` hammer DOFs (nodes 1…, cycling X/Y/Z) and ``n_sensors`` accelerometer
    DOFs (nodes 101…, or after the last hammer node), the latter being the references.

    Returns
    -------
    model, hammer_dofs, sensor_dofs
    """
    import csv

    from .resources import data_path

    with data_path("tables", "table1.csv").open() as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    f = np.array([float(r["exp_frequency_hz"]) for r in rows])
    z = np.array([float(r["exp_damping_pct"]) for r in rows]) / 100.0
    hammer = tuple(DOF(1 + i // 3, 1 + i % 3) for i in range(n_hammer))
    last = (n_hammer - 1) // 3 + 1
    base = 101 if last < 101 else last + 1
    sensors = tuple(DOF(base + i // 3, 3 - i % 3) for i in range(n_sensors))
    model = random_modal_model(f, z, dofs=hammer + sensors, references=sensors, complexity=complexity, seed=seed)
    return model, hammer, sensors


def roving_hammer_frf(
    model: ModalModel,
    frequency: Any,
    *,
    hammer_dofs: Sequence[DOF | str],
    quantity: Quantity = "inertance",
    noise: float = 0.0,
    noise_model: NoiseModel = "additive",
    n_averages: int = 5,
    window_tau: float | None = None,
    seed: int | np.random.Generator | None = None,
) -> FRF:
    """A roving-hammer FRF set: outputs = the model's references, inputs = ``hammer_dofs``."""
    return make_frf(
        model,
        frequency,
        quantity=quantity,
        orientation="dofs-in",
        inputs=hammer_dofs,
        noise=noise,
        noise_model=noise_model,
        n_averages=n_averages,
        window_tau=window_tau,
        seed=seed,
    )
