"""The test side of the diagnosis: identified modes with their uncertainties.

Every residual of the diagnosis is divided by an uncertainty, so that noise is not read as a gap.
Two sources make it up (Kennedy & O'Hagan 2001: measurement error plus model discrepancy):

- the identification's own uncertainty: MLMM's standard deviations of frequency and damping
  (``ModalModel.frequency_std``/``damping_std``), and, for shapes and participation factors,
  the Fisher information of the least-squares fit of the FRFs with the poles held
  (:func:`shape_uncertainty`: ``var ψ_dr = σ_d² / Σ_{k,f} |∂H_dk/∂ψ_dr|²``, ``σ_d²`` the fit's
  residual variance at hammer DOF d, and likewise for the participation at each sensor);
- floors (:class:`NoiseModel`) for what neither sees: identification bias of overlapping modes,
  leakage, the truncated modal basis of the model. The floors are calibrated on null campaigns
  (no effect; seeds disjoint from the blind suite's) so that the normalised residuals of a
  correct model have unit variance (``docs/diagnosis.md``, ``benchmarks/calibrate_noise.py``).

A test shape is compared after normalisation to unit length, so its uncertainty is carried by
the normalised shape ``u = ψ/‖ψ‖``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, Sequence

import numpy as np

from ema import DOF, ModalModel
from ema.complexity import mpc
from ema.errors import InputError
from ema.identify.mlmm import shape_uncertainty  # its home since issue 16, beside pole_uncertainty

__all__ = ["NoiseModel", "Observations", "observations_from_model", "shape_uncertainty"]


@dataclass(frozen=True)
class NoiseModel:
    """Uncertainty floors (model discrepancy) added in quadrature to the identification's own,
    and the robust likelihood's tail.

    Each test mode carries four scalar residuals — frequency, damping, shape (``√(1 − MAC)``) and
    participation (relative error of the sensors' participation factors, which carry the modal
    scaling) — each divided by a standard deviation made of the identification's own
    (MLMM, Fisher) and floors that grow with what makes identification biased:

    - ``overlap``: the modal overlap M of the mode with the nominal model's other modes (0 for an
      isolated mode, 1 for a twin at the same frequency, more in a dense, heavily damped
      cluster: its poles and shapes are estimated jointly and mix);
    - the exponential window's damping ``ζ_w = decay/ω`` (a mode whose peak the window
      dominates spans few spectral lines);
    - the mode's damping ζ (a wide peak).

    Attributes
    ----------
    frequency, frequency_overlap, frequency_window, frequency_damping
        Relative frequency floor ``√(a² + (a_M M)² + (a_w ζ_w³)² + (a_ζ ζ²)²)``.
    damping, damping_overlap, damping_window, damping_damping, damping_abs
        Relative damping floor ``√(a² + (a_M M)² + (a_w ζ_w²)² + (a_ζ ζ)²)``, and an absolute one.
    shape, shape_overlap, shape_window, shape_damping
        Floor of ``√(1 − MAC)``: ``√(a² + (a_M M)² + (a_w ζ_w)² + (a_ζ ζ)²)``.
    participation, participation_overlap, participation_window, participation_damping
        Floor of the relative participation error, same form as the shape's.
    nu
        Degrees of freedom of the Student-t likelihood of each scalar residual (heavy tails: an
        outlier mode counts logarithmically; Lange, Little & Taylor 1989).
    unpaired
        Normalised residual charged to each scalar of a test mode the model leaves unpaired: more
        than any pairing costs, so that a model never gains by losing a pair (test modes the
        nominal model cannot pair at all are left out of the diagnosis beforehand).

    The floors' defaults are the maximum-likelihood values on 32 calibration campaigns (null,
    single- and two-effect cases of calibration seed 9001, disjoint from the blind suite's seeds)
    compared with their true models (``benchmarks/calibrate_noise.py``), except the constant
    terms, which the calibration puts at 0 and which are held at the reduced model's own accuracy
    (frequency 2e-5: the Ritz bases against the sparse solution; 1e-3 relative damping, 2e-3
    shape and participation: the truncated basis of the complex modes).
    """

    frequency: float = 2.0e-5
    frequency_overlap: float = 2.2e-4
    frequency_window: float = 0.63
    frequency_damping: float = 0.0
    damping: float = 1.0e-3
    damping_overlap: float = 5.2e-3
    damping_window: float = 1.41
    damping_damping: float = 0.0148
    damping_abs: float = 1.0e-4
    shape: float = 2.0e-3
    shape_overlap: float = 0.0486
    shape_window: float = 0.647
    shape_damping: float = 0.0
    participation: float = 2.0e-3
    participation_overlap: float = 0.0304
    participation_window: float = 0.177
    participation_damping: float = 0.0
    nu: float = 4.0
    unpaired: float = 1000.0

    def __post_init__(self) -> None:
        for key in self.__dataclass_fields__:
            v = float(getattr(self, key))
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"noise model {key} must be finite and >= 0; got {v}", field=key)
            object.__setattr__(self, key, v)
        if self.nu <= 0:
            raise InputError(f"noise model nu must be > 0; got {self.nu}", field="nu")

    def robust(self, r: np.ndarray) -> np.ndarray:
        """Pseudo-residuals ``sign(r)·√((ν+1) log(1 + r²/ν))``: their squares are −2 log of the
        Student-t density up to a constant, so least squares on them is the robust fit."""
        r = np.asarray(r, dtype=float)
        return np.sign(r) * np.sqrt((self.nu + 1.0) * np.log1p(r * r / self.nu))


@dataclass(frozen=True, eq=False)
class Observations:
    """Identified modes ready for the diagnosis (one column per test mode, by frequency).

    Attributes
    ----------
    frequency, damping
        Hz; ratios.
    frequency_std, damping_std
        The identification's standard deviations (MLMM; 0 when unknown).
    shapes
        Unit-length shapes at ``dofs`` (complex, ``n_dofs × n``); ``raw_shapes`` as identified
        (their scale carries the residues).
    shape_noise
        Expected ``1 − MAC`` of each shape from the FRF noise alone (Fisher).
    participation, references
        Participation factors at the sensors (``n_ref × n``).
    participation_noise
        Expected relative squared error of each participation vector from the FRF noise alone.
    window_damping
        ``ζ_w = decay/ω``: the damping the exponential window added to each mode.
    overlap
        N, the nominal model's other modes within ±2ζf of each mode (set by :meth:`with_overlap`).
    mpc
        Modal phase collinearity of each shape.
    modes
        Indices into the identified model.
    noise
        The floors.

    The standard deviations (``frequency_sigma`` …) are computed once per object (it is frozen;
    :meth:`with_scale` and the like make a new one) and are read-only arrays.
    """

    frequency: np.ndarray
    frequency_std: np.ndarray
    damping: np.ndarray
    damping_std: np.ndarray
    shapes: np.ndarray
    raw_shapes: np.ndarray
    shape_noise: np.ndarray
    dofs: tuple[DOF, ...]
    participation: np.ndarray | None
    participation_noise: np.ndarray | None
    references: tuple[DOF, ...]
    window_damping: np.ndarray
    overlap: np.ndarray
    mpc: np.ndarray
    modes: np.ndarray
    noise: NoiseModel = field(default_factory=NoiseModel)
    scale: float = 1.0

    @property
    def n_modes(self) -> int:
        return int(self.frequency.size)

    @cached_property
    def frequency_sigma(self) -> np.ndarray:
        n = self.noise
        floor = np.sqrt(n.frequency**2 + (n.frequency_overlap * self.overlap) ** 2 + (n.frequency_window * self.window_damping**3) ** 2
                        + (n.frequency_damping * self.damping**2) ** 2)
        return _read_only(self.scale * np.hypot(self.frequency_std, floor * self.frequency))

    @cached_property
    def damping_sigma(self) -> np.ndarray:
        n = self.noise
        floor = np.sqrt(n.damping**2 + (n.damping_overlap * self.overlap) ** 2 + (n.damping_window * self.window_damping**2) ** 2
                        + (n.damping_damping * self.damping) ** 2)
        return _read_only(self.scale * np.sqrt(self.damping_std**2 + (floor * self.damping) ** 2 + n.damping_abs**2))

    @cached_property
    def shape_sigma(self) -> np.ndarray:
        """Standard deviation of ``√(1 − MAC)``."""
        n = self.noise
        floor = np.sqrt(n.shape**2 + (n.shape_overlap * self.overlap) ** 2 + (n.shape_window * self.window_damping) ** 2
                        + (n.shape_damping * self.damping) ** 2)
        return _read_only(self.scale * np.sqrt(self.shape_noise + floor**2))

    @cached_property
    def participation_sigma(self) -> np.ndarray:
        """Standard deviation of the relative participation error."""
        n = self.noise
        floor = np.sqrt(n.participation**2 + (n.participation_overlap * self.overlap) ** 2 + (n.participation_window * self.window_damping) ** 2
                        + (n.participation_damping * self.damping) ** 2)
        base = np.zeros(self.n_modes) if self.participation_noise is None else self.participation_noise
        return _read_only(self.scale * np.sqrt(base + floor**2))

    def with_noise(self, noise: NoiseModel) -> "Observations":
        return replace(self, noise=noise)

    def with_scale(self, scale: float) -> "Observations":
        """Every standard deviation × ``scale`` (the continuation of the fits starts wide)."""
        return replace(self, scale=float(scale))

    def with_overlap(self, overlap: Sequence[float]) -> "Observations":
        o = np.asarray(overlap, dtype=float)
        if o.shape != self.frequency.shape:
            raise InputError(f"overlap has shape {o.shape}; expected {self.frequency.shape}", field="overlap")
        return replace(self, overlap=o)

    def select(self, keep: Sequence[int]) -> "Observations":
        """A subset of the modes (indices into this object)."""
        k = np.asarray(list(keep), dtype=int)
        return replace(
            self,
            frequency=self.frequency[k], frequency_std=self.frequency_std[k], damping=self.damping[k], damping_std=self.damping_std[k],
            shapes=self.shapes[:, k], raw_shapes=self.raw_shapes[:, k], shape_noise=self.shape_noise[k],
            participation=None if self.participation is None else self.participation[:, k],
            participation_noise=None if self.participation_noise is None else self.participation_noise[k],
            window_damping=self.window_damping[k], overlap=self.overlap[k], mpc=self.mpc[k], modes=self.modes[k],
        )


def _read_only(x: np.ndarray) -> np.ndarray:
    """``x`` made read-only: the standard deviations are computed once per (frozen) object and
    shared by every caller, so none may change them in place."""
    x.setflags(write=False)
    return x


def _phase_aligned(psi: np.ndarray) -> np.ndarray:
    """Unit-length shapes rotated so that their largest component is real and positive."""
    norm = np.linalg.norm(psi, axis=0)
    u = psi / np.where(norm > 0, norm, 1.0)[None, :]
    k = np.argmax(np.abs(u), axis=0)
    ph = u[k, np.arange(u.shape[1])]
    return u * (np.abs(ph) / np.where(np.abs(ph) > 0, ph, 1.0))[None, :]


def observations_from_model(
    model: ModalModel,
    *,
    frf: Any = None,
    noise: NoiseModel | None = None,
    band_hz: tuple[float, float] | None = None,
    exclude: Sequence[int] = (),
) -> Observations:
    """Test observations from an identified model.

    Parameters
    ----------
    model
        Identified modes: shapes at the test (hammer) DOFs, participation at the sensors; MLMM
        standard deviations used when present.
    frf
        The FRF set it was identified from: gives the shape and participation uncertainties
        (:func:`shape_uncertainty`); without it only the floors count.
    noise
        The floors (:class:`NoiseModel`).
    band_hz
        Keep modes in this band (Hz).
    exclude
        Indices of modes to leave out (e.g. the identification's low-confidence modes).
    """
    noise = noise or NoiseModel()
    if model.n_modes == 0:
        raise InputError("the identified model has no modes", field="modes")
    f = model.frequency
    keep = np.ones(f.size, dtype=bool)
    keep[list(exclude)] = False
    keep &= f > 0
    keep &= model.damping < 0.5
    if band_hz is not None:
        keep &= (f >= band_hz[0]) & (f <= band_hz[1])
    idx = np.flatnonzero(keep)
    idx = idx[np.argsort(f[idx], kind="stable")]
    if idx.size == 0:
        raise InputError("no identified mode left in the band after the exclusions", field="modes")
    fstd = np.zeros(f.size) if model.frequency_std is None else np.nan_to_num(np.asarray(model.frequency_std, dtype=float), nan=0.0)
    zstd = np.zeros(f.size) if model.damping_std is None else np.nan_to_num(np.asarray(model.damping_std, dtype=float), nan=0.0)
    raw = model.shapes
    norm = np.linalg.norm(raw, axis=0)
    u = _phase_aligned(raw)
    part = model.participation
    shape_noise = np.zeros(f.size)
    part_noise = None if part is None else np.zeros(f.size)
    decay = 0.0
    if frf is not None and part is not None:
        sstd, pstd = shape_uncertainty(frf, model)
        # E[1 − MAC] from independent noise ≈ the error's squared norm relative to the shape's
        rel = np.nan_to_num(sstd / np.where(norm > 0, norm, 1.0)[None, :], nan=0.0)
        shape_noise = 2.0 * np.sum(rel**2, axis=0)
        if pstd is not None:
            pn = np.sum(np.abs(part) ** 2, axis=0)
            part_noise = 2.0 * np.sum(np.nan_to_num(pstd, nan=0.0) ** 2, axis=0) / np.where(pn > 0, pn, 1.0)
        decay = float(getattr(frf, "exponential_decay", 0.0))
    omega = 2 * np.pi * f
    m_mpc = np.atleast_1d(mpc(raw))
    return Observations(
        frequency=f[idx],
        frequency_std=fstd[idx],
        damping=model.damping[idx],
        damping_std=zstd[idx],
        shapes=u[:, idx],
        raw_shapes=raw[:, idx],
        shape_noise=shape_noise[idx],
        dofs=tuple(model.dofs),
        participation=None if part is None else part[:, idx],
        participation_noise=None if part_noise is None else part_noise[idx],
        references=tuple(model.references),
        window_damping=decay / omega[idx],
        overlap=np.zeros(idx.size),
        mpc=m_mpc[idx],
        modes=idx,
        noise=noise,
    )
