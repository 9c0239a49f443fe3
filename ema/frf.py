"""Frequency response function sets.

An :class:`FRF` holds complex data shaped ``(n_outputs, n_inputs, n_frequencies)`` on a
frequency axis in Hz, with the output and input DOFs, the quantity (receptance m/N,
mobility (m/s)/N or inertance (m/s²)/N, SI), optional coherence, the number of averages
per input, and the time windows that were applied when it was estimated.

Sign convention: time dependence ``exp(+iωt)``, so mobility = iω·receptance and
inertance = −ω²·receptance.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Iterable, Literal, Mapping, Sequence

import numpy as np

from ._validate import frozen_array, frozen_mapping, require_finite
from .dof import DOF, as_dofs, check_unique
from .errors import InputError, NumericalError

__all__ = ["FRF", "Window", "Quantity", "QUANTITIES", "UNITS", "quantity_factor"]

Quantity = Literal["receptance", "mobility", "inertance"]
QUANTITIES: tuple[Quantity, ...] = ("receptance", "mobility", "inertance")
#: SI unit of each quantity (translational response over force).
UNITS: Mapping[Quantity, str] = {"receptance": "m/N", "mobility": "m/s/N", "inertance": "m/s^2/N"}
_ORDER = {q: i for i, q in enumerate(QUANTITIES)}


def quantity_factor(frequency: np.ndarray, source: Quantity, target: Quantity) -> np.ndarray:
    """Factor ``(iω)**k`` that turns ``source`` into ``target`` (k = order difference).

    Raises :class:`NumericalError` where the factor is infinite (``ω = 0`` when
    integrating, e.g. inertance to receptance at 0 Hz).
    """
    for name in (source, target):
        if name not in _ORDER:
            raise InputError(f"unknown quantity {name!r}; expected one of {QUANTITIES}", field="quantity")
    k = _ORDER[target] - _ORDER[source]
    iw = 2j * np.pi * np.asarray(frequency, dtype=float)
    if k < 0 and np.any(iw == 0):
        raise NumericalError(
            f"converting {source} to {target} divides by (iω)^{-k}, which is zero at 0 Hz; "
            "select a band above 0 Hz first (FRF.select(band=…))"
        )
    return iw**k if k >= 0 else 1.0 / iw ** (-k)


@dataclass(frozen=True)
class Window:
    """A time window applied to the force or the response channels before the FFT.

    ``kind`` is ``"force"`` (1 over the pulse, a cosine taper, then 0) or ``"exponential"``
    (``exp(-(t - t0)/tau)``). ``parameters`` holds the settings in seconds
    (``width``/``taper`` for force, ``tau`` for exponential, ``start`` for both).
    ``channels`` says what it was applied to: ``"force"``, ``"response"`` or ``"both"``.
    """

    kind: Literal["force", "exponential"]
    parameters: Mapping[str, float]
    channels: Literal["force", "response", "both"]

    def __post_init__(self) -> None:
        if self.kind not in ("force", "exponential"):
            raise InputError(f"unknown window kind {self.kind!r}; expected 'force' or 'exponential'", field="kind")
        if self.channels not in ("force", "response", "both"):
            raise InputError(f"window channels must be 'force', 'response' or 'both'; got {self.channels!r}", field="channels")
        params = {str(k): float(v) for k, v in dict(self.parameters).items()}
        if self.kind == "exponential" and not params.get("tau", 0) > 0:
            raise InputError(f"exponential window needs tau > 0 s; got {params.get('tau')!r}", field="tau")
        object.__setattr__(self, "parameters", frozen_mapping(params))

    @property
    def decay_rate(self) -> float:
        """Decay rate 1/τ in 1/s added to every pole's real part (0 for a force window)."""
        return 1.0 / self.parameters["tau"] if self.kind == "exponential" else 0.0


@dataclass(frozen=True, eq=False)
class FRF:
    """A set of frequency response functions.

    Parameters
    ----------
    frequency
        Frequency axis in Hz, shape ``(n_f,)``, strictly increasing, ≥ 0.
    data
        Complex FRFs, shape ``(n_outputs, n_inputs, n_f)``, in the SI unit of ``quantity``.
    outputs, inputs
        DOFs of the rows and columns (labels such as ``'12+X'`` are accepted).
    quantity
        ``"receptance"``, ``"mobility"`` or ``"inertance"``.
    coherence
        Optional ordinary coherence, real in [0, 1], same shape as ``data``.
    n_averages
        Optional number of averages (hits) behind each input column, shape ``(n_inputs,)``.
    windows
        The windows applied during estimation (their decay must be taken out of the poles).
    metadata
        Anything a container does not model (kept through UFF round trips).
    """

    frequency: np.ndarray
    data: np.ndarray
    outputs: tuple[DOF, ...]
    inputs: tuple[DOF, ...]
    quantity: Quantity = "receptance"
    coherence: np.ndarray | None = None
    n_averages: np.ndarray | None = None
    windows: tuple[Window, ...] = ()
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        freq = frozen_array(self.frequency, dtype=float, field="frequency", ndim=1)
        require_finite(freq, field="frequency")
        if freq.size == 0:
            raise InputError("frequency axis is empty", field="frequency")
        if freq[0] < 0:
            raise InputError(f"frequencies must be >= 0 Hz; got {freq[0]}", field="frequency")
        if freq.size > 1 and np.any(np.diff(freq) <= 0):
            i = int(np.argmax(np.diff(freq) <= 0))
            raise InputError(f"frequency axis must increase strictly; index {i + 1} ({freq[i + 1]} Hz) follows {freq[i]} Hz", field="frequency")
        data = frozen_array(self.data, dtype=complex, field="data", ndim=3)
        require_finite(data, field="data")
        outputs = as_dofs(self.outputs, field="outputs")
        inputs = as_dofs(self.inputs, field="inputs")
        check_unique(outputs, field="outputs")
        check_unique(inputs, field="inputs")
        expected = (len(outputs), len(inputs), freq.size)
        if data.shape != expected:
            raise InputError(f"data has shape {data.shape}; expected {expected} (outputs, inputs, frequencies)", field="data")
        if self.quantity not in QUANTITIES:
            raise InputError(f"unknown quantity {self.quantity!r}; expected one of {QUANTITIES}", field="quantity")
        coherence = None
        if self.coherence is not None:
            coherence = frozen_array(self.coherence, dtype=float, field="coherence", ndim=3)
            require_finite(coherence, field="coherence")
            if coherence.shape != expected:
                raise InputError(f"coherence has shape {coherence.shape}; expected {expected}", field="coherence")
            if coherence.min() < -1e-9 or coherence.max() > 1 + 1e-9:
                raise InputError(f"coherence must lie in [0, 1]; got {coherence.min():.3g} … {coherence.max():.3g}", field="coherence")
            if coherence.min() < 0.0 or coherence.max() > 1.0:
                coherence = np.clip(coherence, 0.0, 1.0)
                coherence.setflags(write=False)
        n_avg = None
        if self.n_averages is not None:
            n_avg = frozen_array(self.n_averages, dtype=int, field="n_averages", ndim=1)
            if n_avg.shape != (len(inputs),) or np.any(n_avg < 1):
                raise InputError(f"n_averages must be {len(inputs)} integers >= 1; got {n_avg.tolist()}", field="n_averages")
        windows = tuple(self.windows)
        if not all(isinstance(w, Window) for w in windows):
            raise InputError("windows must be Window objects", field="windows")
        set_ = object.__setattr__
        set_(self, "frequency", freq)
        set_(self, "data", data)
        set_(self, "outputs", outputs)
        set_(self, "inputs", inputs)
        set_(self, "coherence", coherence)
        set_(self, "n_averages", n_avg)
        set_(self, "windows", windows)
        set_(self, "metadata", frozen_mapping(self.metadata))

    # ------------------------------------------------------------------ derived
    @property
    def omega(self) -> np.ndarray:
        """Circular frequency in rad/s."""
        return 2 * np.pi * self.frequency

    @property
    def unit(self) -> str:
        return UNITS[self.quantity]

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.data.shape  # type: ignore[return-value]

    @property
    def exponential_decay(self) -> float:
        """Sum of the decay rates (1/s) of the exponential windows that were applied.

        An exponential window applied to force and response shifts every pole by
        ``-decay`` (rad/s); identification adds it back.
        """
        return float(sum(w.decay_rate for w in self.windows))

    def output_index(self, dof: DOF | str) -> int:
        return _index(self.outputs, dof, "outputs")

    def input_index(self, dof: DOF | str) -> int:
        return _index(self.inputs, dof, "inputs")

    # ------------------------------------------------------------- new objects
    def with_quantity(self, quantity: Quantity) -> "FRF":
        """The same FRFs expressed as ``quantity`` (exact: multiplied by (iω)^k)."""
        if quantity == self.quantity:
            return self
        factor = quantity_factor(self.frequency, self.quantity, quantity)
        return replace(self, data=self.data * factor, quantity=quantity)

    def select(
        self,
        *,
        outputs: Iterable[DOF | str] | None = None,
        inputs: Iterable[DOF | str] | None = None,
        band: tuple[float, float] | None = None,
    ) -> "FRF":
        """A subset by output DOFs, input DOFs and a frequency band ``(lo, hi)`` in Hz (inclusive)."""
        oi = np.arange(len(self.outputs)) if outputs is None else np.array([self.output_index(d) for d in outputs], dtype=int)
        ii = np.arange(len(self.inputs)) if inputs is None else np.array([self.input_index(d) for d in inputs], dtype=int)
        if band is None:
            fi = np.arange(self.frequency.size)
        else:
            lo, hi = map(float, band)
            if not lo <= hi:
                raise InputError(f"band must be (low, high) with low <= high; got {band}", field="band")
            fi = np.flatnonzero((self.frequency >= lo) & (self.frequency <= hi))
            if fi.size == 0:
                raise InputError(
                    f"band {lo}–{hi} Hz holds no spectral line; the axis covers {self.frequency[0]}–{self.frequency[-1]} Hz",
                    field="band",
                )
        # Contiguous selections (a band, all outputs or inputs) are taken as slices: views of
        # the read-only arrays, which the new FRF keeps without a copy.
        take = (_as_slice(oi), _as_slice(ii), _as_slice(fi))
        if any(not isinstance(k, slice) for k in take):
            take = np.ix_(oi, ii, fi)
        return replace(
            self,
            frequency=self.frequency[_as_slice(fi)],
            data=self.data[take],
            outputs=tuple(self.outputs[i] for i in oi),
            inputs=tuple(self.inputs[i] for i in ii),
            coherence=None if self.coherence is None else self.coherence[take],
            n_averages=None if self.n_averages is None else self.n_averages[ii],
        )

    # ------------------------------------------------------------------ tables
    def to_frame(self) -> "Any":
        """Long table: one row per (output, input, frequency).

        Columns ``output``, ``input`` (DOF labels), ``frequency_hz``, ``real``, ``imag`` and,
        when present, ``coherence``. The quantity and unit are in ``DataFrame.attrs``.
        """
        import pandas as pd

        n_o, n_i, n_f = self.shape
        frame = pd.DataFrame(
            {
                "output": np.repeat([d.label for d in self.outputs], n_i * n_f),
                "input": np.tile(np.repeat([d.label for d in self.inputs], n_f), n_o),
                "frequency_hz": np.tile(self.frequency, n_o * n_i),
                "real": self.data.real.ravel(),
                "imag": self.data.imag.ravel(),
            }
        )
        if self.coherence is not None:
            frame["coherence"] = self.coherence.ravel()
        frame.attrs.update(quantity=self.quantity, unit=self.unit)
        return frame

    @classmethod
    def from_frame(cls, frame: "Any", *, quantity: Quantity | None = None) -> "FRF":
        """Build an FRF set from the long table of :meth:`to_frame`.

        Every (output, input) pair must be present on the same frequency axis.
        ``quantity`` defaults to ``frame.attrs['quantity']``.
        """
        required = {"output", "input", "frequency_hz", "real", "imag"}
        missing = required - set(frame.columns)
        if missing:
            raise InputError(f"table lacks column(s) {sorted(missing)}; has {list(frame.columns)}", field="columns")
        quantity = quantity or frame.attrs.get("quantity")
        if quantity is None:
            raise InputError("quantity is not given and the table's attrs do not name it", field="quantity")
        outputs = tuple(dict.fromkeys(frame["output"]))
        inputs = tuple(dict.fromkeys(frame["input"]))
        frequency = np.unique(frame["frequency_hz"].to_numpy(dtype=float))
        n_o, n_i, n_f = len(outputs), len(inputs), frequency.size
        if len(frame) != n_o * n_i * n_f:
            raise InputError(
                f"table has {len(frame)} rows; {n_o} outputs × {n_i} inputs × {n_f} frequencies need {n_o * n_i * n_f}",
                field="rows",
            )
        o = frame["output"].map({k: i for i, k in enumerate(outputs)}).to_numpy()
        i = frame["input"].map({k: j for j, k in enumerate(inputs)}).to_numpy()
        f = np.searchsorted(frequency, frame["frequency_hz"].to_numpy(dtype=float))
        flat = (o * n_i + i) * n_f + f
        if np.unique(flat).size != flat.size:
            raise InputError("table repeats an (output, input, frequency) row", field="rows")
        data = np.empty(n_o * n_i * n_f, dtype=complex)
        data[flat] = frame["real"].to_numpy(dtype=float) + 1j * frame["imag"].to_numpy(dtype=float)
        coherence = None
        if "coherence" in frame.columns:
            coherence = np.empty(n_o * n_i * n_f)
            coherence[flat] = frame["coherence"].to_numpy(dtype=float)
            coherence = coherence.reshape(n_o, n_i, n_f)
        return cls(frequency, data.reshape(n_o, n_i, n_f), outputs, inputs, quantity, coherence=coherence)

    def __repr__(self) -> str:
        n_o, n_i, n_f = self.shape
        f = self.frequency
        step = f"{f[1] - f[0]:.4g} Hz" if n_f > 1 else "-"
        extras = []
        if self.coherence is not None:
            extras.append("coherence")
        if self.windows:
            extras.append("windows: " + ", ".join(w.kind for w in self.windows))
        extra = f", {'; '.join(extras)}" if extras else ""
        return (
            f"FRF({self.quantity} [{self.unit}], {n_o} outputs × {n_i} inputs × {n_f} lines, "
            f"{f[0]:.4g}–{f[-1]:.4g} Hz step {step}{extra})"
        )


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """``index`` as a slice when it is a run of consecutive integers, else unchanged."""
    if index.size and np.all(np.diff(index) == 1):
        return slice(int(index[0]), int(index[-1]) + 1)
    return index


def _index(dofs: Sequence[DOF], dof: DOF | str, field: str) -> int:
    target = DOF.parse(dof) if isinstance(dof, str) else dof
    try:
        return dofs.index(target)
    except ValueError:
        raise InputError(f"DOF {target} is not among the {len(dofs)} {field}", field=field) from None
