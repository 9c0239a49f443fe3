"""FRF estimation from impact records: H1, H2 and Hv with coherence, averaged over hits.

For each input DOF the auto- and cross-spectra of its accepted hits are summed
(one-sided, from ``scipy.fft.rfft``; the common scale cancels in every ratio):

    H1 = G_xf / G_ff      H2 = G_xx / G_fx      |Hv| = √(|H1|·|H2|), phase of H1
    γ² = |G_xf|² / (G_ff G_xx)

with G_xf = Σ X·conj(F). Under noise on the response only H1 is unbiased; under noise on
the force only H2 is; Hv lies between (Bendat & Piersol, *Random Data*, ch. 9).

Windows: an optional force window (keep the pulse, cut the noise after it) on the force
channel, and an optional exponential window applied to force *and* response. Applied to
both, the exponential window turns the measured FRF into H(s + 1/τ) exactly, i.e. every
pole moves by −1/τ: the window is recorded on the FRF set so identification can move the
poles back (``FRF.exponential_decay``).

Hits are processed one input DOF at a time (the accumulators are the size of the FRF result),
so any iterable of hits can be streamed from disk: the consecutive hits at one DOF are held
until the hammer moves on (at most one DOF's hits in memory), stacked into one block
``(hits, 1 + outputs, samples)``, checked (double hits, clipped channels, weak hits against the
DOF's median) and transformed by one batched ``scipy.fft.rfft`` (``workers`` threads); the
spectra are summed over the block's hits without a Python loop.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, Literal

import numpy as np
from scipy import fft as sp_fft

from ..dof import DOF
from ..errors import InputError, ModalcorrWarning, NumericalError
from ..frf import FRF, Window
from ..records import RESPONSE_QUANTITY, Hit
from .hits import HitChecks, block_problems, low_force_problems
from .windows import exponential_window, force_window

__all__ = ["estimate_frf", "FRFEstimate", "HitRejection"]

Estimator = Literal["H1", "H2", "Hv"]


@dataclass(frozen=True)
class HitRejection:
    """A hit left out of the averages, and why."""

    source: str
    input: DOF
    reason: str


@dataclass(frozen=True, eq=False)
class FRFEstimate:
    """The FRF set and the report of the hits that were rejected."""

    frf: FRF
    rejected: tuple[HitRejection, ...]
    missing_inputs: tuple[DOF, ...]

    def rejected_frame(self) -> Any:
        """The rejections as a table: ``source``, ``input``, ``reason``."""
        import pandas as pd

        return pd.DataFrame(
            {"source": [r.source for r in self.rejected], "input": [str(r.input) for r in self.rejected], "reason": [r.reason for r in self.rejected]},
            columns=["source", "input", "reason"],
        )


def _runs(hits: Iterable[Hit]) -> Iterator[list[Hit]]:
    """Consecutive hits at the same input DOF, as lists."""
    run: list[Hit] = []
    for hit in hits:
        if not isinstance(hit, Hit):
            raise InputError(f"expected Hit objects; got {type(hit).__name__}", field="hits")
        if run and hit.input != run[0].input:
            yield run
            run = []
        run.append(hit)
    if run:
        yield run


def estimate_frf(
    hits: Iterable[Hit],
    *,
    estimator: Estimator = "H1",
    force_window: float | None = None,
    force_taper: float | None = None,
    exp_window: float | None = None,
    checks: HitChecks | None = HitChecks(),
    progress: bool = False,
    workers: int | None = -1,
) -> FRFEstimate:
    """FRFs with coherence from impact hits.

    Parameters
    ----------
    hits
        The hits, any iterable (streamed); all with the same sampling rate, record length,
        outputs and response unit. Hits at the same input DOF are averaged.
    estimator
        ``"H1"`` (default, as the paper), ``"H2"`` or ``"Hv"``.
    force_window
        Width in s after the trigger of the force window (none if None).
    force_taper
        Its cosine taper in s (default 10 % of the width).
    exp_window
        Time constant τ in s of the exponential window on force and response (none if None).
    checks
        Hit-quality checks; None turns them off.
    progress
        Show a progress bar (tqdm).
    workers
        Threads of the FFTs (:func:`scipy.fft.rfft`'s ``workers``; -1: one per CPU, None: one).

    Returns
    -------
    FRFEstimate
        ``frf`` with outputs = response DOFs, inputs = hammer DOFs (first-seen order),
        quantity from the response unit (m → receptance, m/s → mobility, m/s² → inertance),
        coherence, the number of accepted hits per input and the applied windows; and the
        rejected hits with their reasons.
    """
    if estimator not in ("H1", "H2", "Hv"):
        raise InputError(f"estimator must be 'H1', 'H2' or 'Hv'; got {estimator!r}", field="estimator")
    checks = checks or HitChecks(enabled=False)
    if progress:
        from tqdm.auto import tqdm

        hits = tqdm(hits, desc="FRF estimation", unit="hit", leave=False, disable=None)

    first: Hit | None = None
    order: list[DOF] = []
    acc: dict[DOF, list[Any]] = {}  # input -> [G_ff, G_xf, G_xx, n]
    rejected: list[HitRejection] = []
    window_cache: dict[float, np.ndarray] = {}
    buffer = work = np.empty((0, 0, 0))  # the block of one DOF's hits, reused from one DOF to the next

    for run in _runs(hits):
        if first is None:
            first = run[0]
        for hit in run:
            for name in ("sampling_rate", "n_samples", "outputs", "response_unit"):
                value, expected = getattr(hit, name), getattr(first, name)
                if value is not expected and value != expected:  # a shared outputs tuple: no element-wise DOF comparison
                    raise InputError(f"{name} {value!r} differs from the first hit's {expected!r}", record=hit.source, field=name)
        if buffer.shape[0] < len(run) or buffer.shape[1:] != (1 + len(first.outputs), first.n_samples):
            buffer = np.empty((len(run), 1 + len(first.outputs), first.n_samples))
            work = np.empty_like(buffer)  # |block| for the checks, its pages reused likewise
        block = buffer[: len(run)]
        for i, h in enumerate(run):
            block[i, 0] = h.force
            block[i, 1:] = h.response
        if checks.enabled:
            peaks = np.empty(len(run))
            problems = block_problems(block, run, checks, force_peaks=peaks, work=work[: len(run)])
            weak = low_force_problems(peaks, checks)
        else:
            problems, weak = [[] for _ in run], [None] * len(run)
        keep = []
        for i, (h, low) in enumerate(zip(run, weak)):
            reasons = problems[i] + ([low] if low else [])
            if reasons:
                rejected.append(HitRejection(h.source, h.input, "; ".join(reasons)))
            else:
                keep.append(i)
        if not keep:
            continue
        block = block[keep] if len(keep) < len(run) else block
        if force_window is not None or exp_window is not None:
            for i, k in enumerate(keep):  # one window pair per pretrigger (in practice one per set)
                t0 = run[k].pretrigger
                w = window_cache.get(t0)
                if w is None:
                    w = window_cache.setdefault(t0, _windows(run[k], force_window, force_taper, exp_window))
                block[i] *= w
        Y = sp_fft.rfft(block, axis=-1, workers=workers)  # (hits, 1 + outputs, lines)
        F, X = Y[:, 0], Y[:, 1:]
        # auto-spectra of every channel at once: Σ_h (Re² + Im²) on the complex array seen as floats
        Yv = Y.view(float)
        squares = np.einsum("hcf,hcf->cf", Yv, Yv)  # (channels, 2 lines): re², im² interleaved
        auto = squares[:, 0::2] + squares[:, 1::2]
        # cross-spectra Σ_h X F̄ in Y's own memory (Y is not needed after this): no temporaries
        np.conjugate(F, out=F)
        np.multiply(X, F[:, None, :], out=X)
        cross = X.sum(axis=0)
        dof = run[0].input
        slot = acc.get(dof)
        if slot is None:  # the DOF's first run (usually its only one): the sums are the accumulators
            order.append(dof)
            acc[dof] = [auto[0], cross, auto[1:], len(keep)]
        else:
            slot[0] += auto[0]
            slot[1] += cross
            slot[2] += auto[1:]
            slot[3] += len(keep)

    if first is None:
        raise InputError("no hits given", field="hits")
    seen_inputs = tuple(dict.fromkeys(r.input for r in rejected))
    missing = tuple(d for d in seen_inputs if d not in acc)
    if missing:
        warnings.warn(f"every hit at {', '.join(map(str, missing))} was rejected; those inputs have no FRF", ModalcorrWarning, stacklevel=2)
    if not acc:
        raise InputError(f"all {len(rejected)} hits were rejected (first reason: {rejected[0].reason})", field="hits")

    n_f = first.n_samples // 2 + 1
    n_o = len(first.outputs)
    H = np.empty((n_o, len(order), n_f), dtype=complex)
    coherence = np.empty((n_o, len(order), n_f))
    n_avg = np.empty(len(order), dtype=int)
    frequency = np.fft.rfftfreq(first.n_samples, 1.0 / first.sampling_rate)
    for j, dof in enumerate(order):
        Gff, Gxf, Gxx, n = acc.pop(dof)  # freed as the result fills
        if np.any(Gff <= 0):
            line = int(np.flatnonzero(Gff <= 0)[0])
            raise NumericalError(f"force auto-spectrum at {dof} is zero at {frequency[line]:g} Hz; H cannot be formed")
        zero = Gxx <= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            if estimator == "H1":
                H1 = H[:, j]  # written in place, real and imaginary parts over the real G_ff
                np.divide(Gxf.real, Gff, out=H1.real)  # (a complex / real division casts G_ff to
                np.divide(Gxf.imag, Gff, out=H1.imag)  # complex and costs twice as much)
            else:
                H1 = Gxf / Gff
                H2 = np.where(zero, 0.0, Gxx / np.conj(np.where(zero, 1.0, Gxf)))
                H[:, j] = H2 if estimator == "H2" else H1 * np.sqrt(np.abs(H2) / np.where(H1 == 0, 1.0, np.abs(H1)))
            # γ² = |G_xf|² / (G_ff G_xx), in place in the result (0 where G_xx = 0)
            g = coherence[:, j]
            np.multiply(Gxf.real, Gxf.real, out=g)
            g += Gxf.imag * Gxf.imag
            Gxx[zero] = 1.0
            Gxx *= Gff
            g /= Gxx
            g[zero] = 0.0
            np.clip(g, 0.0, 1.0, out=g)
        n_avg[j] = n
    windows = []
    if force_window is not None:
        windows.append(Window("force", {"start": first.pretrigger, "width": force_window, "taper": _taper(force_window, force_taper)}, "force"))
    if exp_window is not None:
        windows.append(Window("exponential", {"start": first.pretrigger, "tau": exp_window}, "both"))
    for array in (H, coherence, n_avg):
        array.setflags(write=False)  # made here and handed over: the container keeps them without a copy
    frf = FRF(
        frequency,
        H,
        first.outputs,
        tuple(order),
        RESPONSE_QUANTITY[first.response_unit],  # type: ignore[arg-type]
        coherence=coherence,
        n_averages=n_avg,
        windows=tuple(windows),
        metadata={"estimator": estimator, "sampling_rate_hz": first.sampling_rate, "n_samples": first.n_samples},
    )
    return FRFEstimate(frf, tuple(rejected), missing)


def _taper(width: float, taper: float | None) -> float:
    return 0.1 * width if taper is None else float(taper)


def _windows(hit: Hit, width: float | None, taper: float | None, tau: float | None) -> np.ndarray:
    """The window of every channel of a hit, ``(1 + outputs, samples)``: the force window times
    the exponential one on the force (row 0), the exponential one on the responses."""
    n, fs, t0 = hit.n_samples, hit.sampling_rate, hit.pretrigger
    wf = np.ones(n)
    wx = np.ones(n)
    if width is not None:
        wf = wf * force_window(n, fs, start=t0, width=width, taper=_taper(width, taper))
    if tau is not None:
        e = exponential_window(n, fs, start=t0, tau=tau)
        wf, wx = wf * e, wx * e
    return np.vstack([wf[None, :], np.broadcast_to(wx, (len(hit.outputs), n))])
