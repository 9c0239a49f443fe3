"""Walking simulation by modal superposition with the convolution evaluated analytically.

Lisitano et al. (2021), Section 4.1 and Appendix B (A9): every modal coordinate obeys
``η̇ − s η = b(t)``, so ``η(t) = e^{st} η_0 + ∫_0^t e^{s(t−τ)} b(τ) dτ`` (the paper prints the
exponent as ``s(τ − t)``; the causal kernel is ``e^{s(t−τ)}``). For forces that are piecewise
linear in time, ``b = b_k + m_k (t − t_k)`` on each segment, the integral has the closed form

    η(t_k + τ) = e^{sτ} η_k + b_k τ φ₁(sτ) + m_k τ² φ₂(sτ),
    φ₁(z) = (e^z − 1)/z,  φ₂(z) = (e^z − 1 − z)/z²,

evaluated at every output sample of the segment at once (no time-stepping integrator, no
discretisation error: the answer is exact at any sampling). Undamped free modes (``q̈ = g(t)``)
are integrated as the cubic polynomials they are.

The mission is the model file's (``[absorber]`` ``mission``; Rollo's is the paper's, Section 4.1:
advance 40 cm and stop in 20 s with 3 right steps and 2 left, by alternating horizontal (z)
traction forces at the driving-wheel centres). :func:`mission_forces`
calibrates the pulse amplitudes (traction then braking, on every foot) on the model so that the
feet stand where the mission puts them, at rest, at the end of every step. Which inputs belong
to which foot is the model's: the excitation points of its ``[absorber]`` table, by group
(``feet``: foot name → input labels).
:func:`simulate_direct` integrates a real state space with :func:`scipy.integrate.solve_ivp`
(the reference the analytic solution is checked against).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ema import InputError, NumericalError

from .statespace import ModalSystem, RealStateSpace, read_only

__all__ = [
    "PiecewiseLinear",
    "Response",
    "simulate",
    "simulate_direct",
    "Step",
    "Mission",
    "declared_mission",
    "mission_forces",
    "foot_inputs",
    "foot_position",
    "Spectrogram",
    "rms",
    "spectrogram",
]

@dataclass(frozen=True, eq=False)
class PiecewiseLinear:
    """Input signals linear between knots (and constant outside them).

    Attributes
    ----------
    time
        Knot times ``(K,)``, s, non-decreasing (a repeated time is a jump).
    values
        ``(K, n_in)`` values at the knots (N).
    inputs
        Input labels (one per column).
    """

    time: np.ndarray
    values: np.ndarray
    inputs: tuple[Any, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.time, dtype=float).reshape(-1)
        v = np.asarray(self.values, dtype=float)
        if v.ndim == 1:
            v = v[:, None]
        if v.shape != (t.size, len(self.inputs)):
            raise InputError(f"values have shape {v.shape}; expected ({t.size}, {len(self.inputs)})", field="values")
        if t.size < 1 or np.any(np.diff(t) < 0) or not np.all(np.isfinite(t)) or not np.all(np.isfinite(v)):
            raise InputError("knot times must be finite and non-decreasing, values finite", field="time")
        object.__setattr__(self, "time", read_only(t))
        object.__setattr__(self, "values", read_only(v))
        object.__setattr__(self, "inputs", tuple(self.inputs))

    def __call__(self, t: Any) -> np.ndarray:
        """Values at times ``t``: ``(len(t), n_in)`` (right-continuous at a jump)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((t.size, self.values.shape[1]))
        k = np.searchsorted(self.time, t, side="right") - 1
        for j in range(self.values.shape[1]):
            out[:, j] = self._eval(t, k, j)
        return out

    def _eval(self, t: np.ndarray, k: np.ndarray, j: int) -> np.ndarray:
        T, V = self.time, self.values[:, j]
        out = np.where(k < 0, V[0], V[-1]).astype(float)
        inside = (k >= 0) & (k < T.size - 1)
        kk = k[inside]
        h = T[kk + 1] - T[kk]
        frac = np.divide(t[inside] - T[kk], h, out=np.zeros_like(h), where=h > 0)
        out[inside] = V[kk] + frac * (V[kk + 1] - V[kk])
        return out

    def scaled(self, factors: Sequence[float]) -> "PiecewiseLinear":
        return PiecewiseLinear(self.time, self.values * np.asarray(factors, dtype=float)[None, :], self.inputs)

    def segments(self, start: float, stop: float) -> tuple[np.ndarray, np.ndarray]:
        """Knots covering ``[start, stop]`` (with the values there), jumps kept as zero-length segments."""
        inner = (self.time > start) & (self.time < stop)
        t = np.concatenate([[start], self.time[inner], [stop]])
        v = np.vstack([self(start), self.values[inner], self(stop)])
        # a jump at an inner knot: the left limit then the right limit
        return t, v


@dataclass(frozen=True, eq=False)
class Response:
    """Outputs of a simulation: ``data[i]`` is output ``outputs[i]`` at ``time`` (SI units)."""

    time: np.ndarray
    data: np.ndarray
    outputs: tuple[tuple[Any, str], ...]
    forces: PiecewiseLinear | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", read_only(np.asarray(self.time, dtype=float)))
        object.__setattr__(self, "data", read_only(np.asarray(self.data, dtype=float)))

    def get(self, label: Any, quantity: str) -> np.ndarray:
        for i, (o, q) in enumerate(self.outputs):
            if o == label and q == quantity:
                return self.data[i]
        raise InputError(f"no output {label!r} ({quantity}); outputs: {list(self.outputs)}", field="outputs")

    @property
    def dt(self) -> float:
        return float(self.time[1] - self.time[0]) if self.time.size > 1 else 0.0


def _phi12(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``φ₁(z) = (e^z − 1)/z`` and ``φ₂(z) = (e^z − 1 − z)/z²``, by their series near z = 0.

    The series to z⁵ is accurate to ~1e-16 for |z| < 0.01, where the direct formula would
    lose digits to cancellation (relative error ~1e-16/|z|²).
    """
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 1e-2
    zs = np.where(small, 1.0, z)
    ez = np.exp(zs)
    p1 = np.where(small, 1 + z / 2 + z**2 / 6 + z**3 / 24 + z**4 / 120 + z**5 / 720, (ez - 1) / zs)
    p2 = np.where(small, 0.5 + z / 6 + z**2 / 24 + z**3 / 120 + z**4 / 720 + z**5 / 5040, (ez - 1 - zs) / zs**2)
    return p1, p2


def simulate(
    system: ModalSystem,
    forces: PiecewiseLinear,
    *,
    duration: float | None = None,
    dt: float = 0.002,
    times: Any = None,
) -> Response:
    """Response of a modal system at rest at ``t = 0`` to piecewise-linear forces (A9, analytic).

    Parameters
    ----------
    system
        The modal state space (:func:`~correlation.absorber.statespace.modal_system`).
    forces
        Forces on the system's inputs (same labels, in the same order), N.
    duration, dt
        Output samples ``0, dt, …, duration`` (s); ``duration`` defaults to the last knot.
    times
        Explicit output times (s, increasing, ≥ 0) instead of ``duration``/``dt``.
    """
    if tuple(forces.inputs) != tuple(system.inputs):
        raise InputError(f"force inputs {list(forces.inputs)} do not match the system's {list(system.inputs)}", field="inputs")
    if times is None:
        T = float(forces.time[-1] if duration is None else duration)
        if not dt > 0:
            raise InputError(f"dt must be > 0 s; got {dt}", field="dt")
        n = int(round(T / dt)) + 1
        times = np.arange(n) * dt
    times = np.asarray(times, dtype=float).reshape(-1)
    if times.size == 0 or np.any(np.diff(times) <= 0) or times[0] < 0:
        raise InputError("output times must be increasing and >= 0", field="times")
    end = float(times[-1])
    # knots: 0, the force knots inside (0, end), end; a repeated knot (jump) gives h = 0
    knots = np.concatenate([[0.0], forces.time[(forces.time > 0) & (forces.time < end)], [end]])
    values = np.vstack([forces(0.0), forces.values[(forces.time > 0) & (forces.time < end)], forces(end)])
    # at a jump the knot list holds the time twice: left value then right value
    lam = system.poles
    p = lam.size
    Bf = values @ system.B.T  # (K, p) modal forces at the knots
    q = system.free_B.shape[0]
    Gf = values @ system.free_B.T  # (K, q)
    xi = np.zeros(p, dtype=complex)
    qq = np.zeros(q)
    qv = np.zeros(q)
    Xi = np.zeros((p, times.size), dtype=complex)
    Q = np.zeros((q, times.size))
    V = np.zeros((q, times.size))
    seg = np.searchsorted(knots, times, side="right") - 1
    seg = np.clip(seg, 0, knots.size - 2)
    for k in range(knots.size - 1):
        h = knots[k + 1] - knots[k]
        b0 = Bf[k]
        g0 = Gf[k]
        if h > 0:
            mb = (Bf[k + 1] - Bf[k]) / h
            mg = (Gf[k + 1] - Gf[k]) / h
        else:
            mb = np.zeros(p, dtype=complex)
            mg = np.zeros(q)
        sel = np.flatnonzero(seg == k)
        if sel.size:
            tau = times[sel] - knots[k]
            z = lam[:, None] * tau[None, :]
            p1, p2 = _phi12(z)
            Xi[:, sel] = np.exp(z) * xi[:, None] + b0[:, None] * tau * p1 + mb[:, None] * tau**2 * p2
            if q:
                Q[:, sel] = qq[:, None] + qv[:, None] * tau + g0[:, None] * tau**2 / 2 + mg[:, None] * tau**3 / 6
                V[:, sel] = qv[:, None] + g0[:, None] * tau + mg[:, None] * tau**2 / 2
        if h > 0:
            z = lam * h
            p1, p2 = _phi12(z)
            xi = np.exp(z) * xi + b0 * h * p1 + mb * h**2 * p2
            if q:
                qq = qq + qv * h + g0 * h**2 / 2 + mg * h**3 / 6
                qv = qv + g0 * h + mg * h**2 / 2
    w = system.weights
    data = np.real((system.C * w[None, :]) @ Xi)
    f_t = forces(times)
    data += system.D @ f_t.T
    if q:
        data += system.free_Cq @ Q + system.free_Cv @ V
    if not np.all(np.isfinite(data)):
        raise NumericalError("the simulation produced non-finite values")
    return Response(times, data, system.outputs, forces)


def simulate_direct(
    system: RealStateSpace,
    forces: PiecewiseLinear,
    times: Any,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-14,
    method: str = "DOP853",
) -> Response:
    """Direct numerical integration of ``ẏ = S y + B f(t)`` from rest (reference solution).

    Integrates knot to knot with :func:`scipy.integrate.solve_ivp` so that the kinks of the
    piecewise-linear forces never fall inside a step.
    """
    from scipy.integrate import solve_ivp

    if tuple(forces.inputs) != tuple(system.inputs):
        raise InputError("force inputs do not match the system's", field="inputs")
    times = np.asarray(times, dtype=float).reshape(-1)
    end = float(times[-1])
    knots = np.unique(np.concatenate([[0.0], forces.time[(forces.time > 0) & (forces.time < end)], [end]]))
    y = np.zeros(system.S.shape[0])
    states = np.zeros((y.size, times.size))
    for a, b in zip(knots[:-1], knots[1:]):
        fa, fb = forces(a)[0], forces(np.nextafter(b, a))[0]
        slope = (fb - fa) / (b - a)

        def rhs(t, yy, fa=fa, slope=slope, a=a):
            return system.S @ yy + system.B @ (fa + slope * (t - a))

        sel = np.flatnonzero((times >= a) & ((times < b) | ((b == end) & (times <= b))))
        t_eval = np.concatenate([times[sel], [b]]) if (sel.size == 0 or times[sel[-1]] < b) else times[sel]
        sol = solve_ivp(rhs, (a, b), y, method=method, rtol=rtol, atol=atol, t_eval=t_eval)
        if not sol.success:
            raise NumericalError(f"solve_ivp failed on [{a:g}, {b:g}] s: {sol.message}")
        states[:, sel] = sol.y[:, : sel.size]
        y = sol.y[:, -1]
    data = system.C @ states + system.D @ forces(times).T
    return Response(times, data, system.outputs, forces)


# ---------------------------------------------------------------------------------------------
# The mission


@dataclass(frozen=True)
class Step:
    """One step: a foot (a name of the model's excitation groups, e.g. ``left``) and how far it advances (m)."""

    foot: str
    length: float

    def __post_init__(self) -> None:
        if not isinstance(self.foot, str) or not self.foot:
            raise InputError(f"foot must be a group name; got {self.foot!r}", field="foot")
        if not self.length > 0:
            raise InputError(f"step length must be > 0 m; got {self.length}", field="length")


@dataclass(frozen=True)
class Mission:
    """A straight walk: steps in order, one per time slot.

    In its slot a step is a traction pulse then a braking pulse, both trapezoids (rise in
    ``ramp`` s, hold ``hold`` s, fall in ``ramp`` s), the first starting ``delay`` s into the slot,
    the second right after it; each acts on every foot with its own amplitude (the stepping foot
    is driven, the stance foot held). The amplitudes are calibrated on the model
    (:func:`mission_forces`) so that at the end of every slot the feet stand where the mission
    puts them, at rest. The force of a foot is shared equally by its points (Rollo: its two driving wheels).

    A model file declares its mission (``[absorber]`` ``mission``, :func:`declared_mission`);
    Rollo's is the paper's: 40 cm in 20 s, 3 right steps and 2 left (right 10 cm, left 20, right
    20, left 20, right 10: both feet end 40 cm ahead).
    """

    steps: tuple[Step, ...]
    slot: float = 4.0
    delay: float = 0.25
    ramp: float = 0.25
    hold: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "steps", tuple(self.steps))
        for name in ("slot", "ramp", "hold"):
            if not getattr(self, name) > 0:
                raise InputError(f"{name} must be > 0 s; got {getattr(self, name)}", field=name)
        if self.delay < 0 or self.delay + 2 * (2 * self.ramp + self.hold) > self.slot:
            raise InputError(
                f"the two pulses (delay {self.delay} + 2 × (2 × ramp {self.ramp} + hold {self.hold}) s) must fit in the slot ({self.slot} s)",
                field="slot",
            )

    @property
    def duration(self) -> float:
        return self.slot * len(self.steps)

    @property
    def feet(self) -> tuple[str, ...]:
        """The feet the steps name, in order of first appearance."""
        return tuple(dict.fromkeys(s.foot for s in self.steps))

    def targets(self, feet: Sequence[str] | None = None) -> dict[str, np.ndarray]:
        """Position of each foot (default :attr:`feet`; a foot that never steps stays at 0) after every step (m)."""
        names = tuple(self.feet if feet is None else feet)
        pos = dict.fromkeys(names, 0.0)
        out: dict[str, list[float]] = {k: [] for k in names}
        for s in self.steps:
            if s.foot not in pos:
                raise InputError(f"the mission steps with the foot {s.foot!r}; the feet are {', '.join(names)}", field="feet")
            pos[s.foot] += s.length
            for k in names:
                out[k].append(pos[k])
        return {k: np.array(v) for k, v in out.items()}

    def pulse(self, k: int, phase: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Knot times and unit values of step ``k``'s traction (phase 0) or braking (1) pulse."""
        width = 2 * self.ramp + self.hold
        t0 = k * self.slot + self.delay + phase * width
        t = t0 + np.array([0.0, self.ramp, self.ramp + self.hold, width])
        return t, np.array([0.0, 1.0, 1.0, 0.0])


def declared_mission(declaration: Any) -> Mission | None:
    """The mission of a model file's ``[absorber]`` table (:class:`~correlation.fe.model.AbsorberDeclaration`), None if it gives none."""
    m = getattr(declaration, "mission", None)
    if m is None:
        return None
    return Mission(tuple(Step(foot, length) for foot, length in m["steps"]), **{k: v for k, v in m.items() if k != "steps"})


def foot_inputs(labels: Sequence[Any], feet: Mapping[str, Sequence[Any]]) -> dict[str, list[int]]:
    """Which inputs (indices into ``labels``) are each foot's (``feet``: foot → input labels)."""
    if not feet:
        raise InputError("no feet: give the excitation points by group (foot → input labels)", field="feet")
    out: dict[str, list[int]] = {}
    for foot, members in feet.items():
        lacking = [m for m in members if m not in labels]
        if lacking or not members:
            raise InputError(f"the inputs {list(labels)} lack the {foot} foot's {lacking or 'points'}", field="feet")
        out[foot] = [list(labels).index(m) for m in members]
    return out


def _unit_forces(system: ModalSystem, mission: Mission, feet: Mapping[str, Sequence[Any]]) -> list[PiecewiseLinear]:
    """Unit pulses: for every step, traction and braking, on each foot."""
    index = foot_inputs(system.inputs, feet)
    n_in = len(system.inputs)
    out = []
    for k in range(len(mission.steps)):
        for phase in (0, 1):
            t, v = mission.pulse(k, phase)
            for foot in index:
                values = np.zeros((t.size, n_in))
                for i in index[foot]:
                    values[:, i] = v / len(index[foot])
                out.append(PiecewiseLinear(t, values, system.inputs))
    return out


def _combine(parts: Sequence[PiecewiseLinear], amplitudes: Sequence[float], inputs: tuple[Any, ...]) -> PiecewiseLinear:
    t = np.unique(np.concatenate([p.time for p in parts]))
    values = sum(a * p(t) for a, p in zip(amplitudes, parts))
    return PiecewiseLinear(t, values, inputs)


def foot_position(response: Response, points: Sequence[Any], quantity: str = "displacement") -> np.ndarray:
    """Mean displacement (or velocity) of a foot's points (their outputs' labels) along the excitation direction (m, m/s)."""
    return np.mean([response.get(n, quantity) for n in points], axis=0)


def mission_forces(system: ModalSystem, mission: Mission, *, feet: Mapping[str, Sequence[Any]]) -> PiecewiseLinear:
    """Traction and braking forces that make the model walk the mission.

    The response is linear in the pulse amplitudes (:class:`Mission`: per step, traction and
    braking on each foot), so they solve a square linear system: at the end of every slot every
    foot (the mean of its points) is at its target with zero velocity. ``feet`` maps each foot
    the mission names to its input labels (the model's excitation points by group); ``system``
    must have them as inputs and their displacements and velocities as outputs.

    Raises
    ------
    NumericalError
        If the calibration system is singular.
    """
    names = tuple(feet)
    targets = mission.targets(names)
    parts = _unit_forces(system, mission, feet)
    n_steps = len(mission.steps)
    n_feet = len(names)
    ends = np.array([(k + 1) * mission.slot for k in range(n_steps)])
    G = np.zeros((2 * n_feet * n_steps, len(parts)))
    for j, part in enumerate(parts):
        r = simulate(system, part, times=ends)
        for k in range(n_steps):
            G[2 * n_feet * k : 2 * n_feet * (k + 1), j] = [
                *(foot_position(r, feet[f])[k] for f in names),
                *(foot_position(r, feet[f], "velocity")[k] for f in names),
            ]
    rhs = np.array([v for k in range(n_steps) for v in (*(targets[f][k] for f in names), *([0.0] * n_feet))])
    cond = np.linalg.cond(G)
    if not np.isfinite(cond) or cond > 1e12:
        raise NumericalError(f"the step calibration is singular (condition number {cond:.2e}): does the model stop after a step?")
    amplitudes = np.linalg.solve(G, rhs)
    return _combine(parts, amplitudes, system.inputs)


# ---------------------------------------------------------------------------------------------
# Measures


def rms(signal: Any) -> float:
    """Root mean square of a uniformly sampled signal."""
    x = np.asarray(signal, dtype=float)
    return float(np.sqrt(np.mean(x**2)))


@dataclass(frozen=True, eq=False)
class Spectrogram:
    """``power[i, j]``: power spectral density at ``frequency[i]`` (Hz), ``time[j]`` (s), (m/s²)²/Hz."""

    frequency: np.ndarray
    time: np.ndarray
    power: np.ndarray


def spectrogram(signal: Any, dt: float, *, window_s: float = 2.0, overlap: float = 0.9, fmax: float | None = 20.0) -> Spectrogram:
    """Short-time power spectral density (Hann window of ``window_s`` s)."""
    from scipy.signal import spectrogram as _sg

    x = np.asarray(signal, dtype=float)
    nper = max(8, int(round(window_s / dt)))
    nover = int(round(overlap * nper))
    f, t, S = _sg(x, fs=1.0 / dt, window="hann", nperseg=nper, noverlap=nover, scaling="density", mode="psd")
    if fmax is not None:
        keep = f <= fmax
        f, S = f[keep], S[keep]
    return Spectrogram(f, t, S)
