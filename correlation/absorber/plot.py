"""Plots of the head-vibration absorber study (the analogues of Figures 7–11 of Lisitano et al.
2021). Each function takes the study's data objects and an optional ``ax`` and returns the Axes
it drew on. Without ``ax`` a pyplot figure is made (interactive use); code that writes files
passes Axes of a :class:`matplotlib.figure.Figure` (:mod:`correlation.absorber.outputs`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from .tmd import TARGET

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

__all__ = [
    "plot_wheel_displacements",
    "plot_wheel_forces",
    "plot_head_acceleration",
    "plot_spectrogram",
    "plot_objective_map",
    "plot_head_inertance",
    "plot_wheel_difference",
    "plot_absorber_stroke",
]


def _new_axes(ax: "Axes | None", size: tuple[float, float] = (7.0, 3.6)) -> "Axes":
    """``ax``, or the Axes of a new pyplot figure (interactive use only)."""
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=size, layout="constrained")
    return ax


_STYLES = ("-", "--", ":", "-.")


def _by_foot(feet: Mapping[str, Sequence[str]]) -> list[tuple[str, str, str]]:
    """(foot, point, line style) for every excitation point, one style per foot."""
    return [(foot, p, _STYLES[i % len(_STYLES)]) for i, (foot, points) in enumerate(feet.items()) for p in points]


def plot_wheel_displacements(response: Any, feet: Mapping[str, Sequence[str]], *, ax: "Axes | None" = None) -> "Axes":
    """Figure 7a: displacement of the excitation points (Rollo: the four driving-wheel centres, z)
    during the walk (cm); ``feet``: the points by foot (the model's declared groups)."""
    ax = _new_axes(ax)
    for foot, w, style in _by_foot(feet):
        ax.plot(response.time, 100 * response.get(w, "displacement"), label=f"{foot}: {w}", linestyle=style)
    ax.set_xlabel("Time [s]")
    ax.set_ylabel("Wheel displacement z [cm]")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return ax


def plot_wheel_forces(forces: Any, feet: Mapping[str, Sequence[str]], *, ax: "Axes | None" = None, duration: float | None = None) -> "Axes":
    """Figure 7b: traction force on each foot (the sum over its points, N; Rollo: z, two wheels)."""
    ax = _new_axes(ax)
    end = float(forces.time[-1]) if duration is None else duration
    t = np.unique(np.concatenate([[0.0], forces.time, [end]]))
    values = forces(t)
    for i, (foot, points) in enumerate(feet.items()):
        cols = [forces.inputs.index(p) for p in points]
        ax.plot(t, values[:, cols].sum(axis=1), linestyle=_STYLES[i % len(_STYLES)], label=f"{foot} foot")
    ax.set_xlabel("Time [s]")
    ax.set_ylabel("Traction force z [N]")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return ax


def plot_head_acceleration(response: Any, *, ax: "Axes | None" = None, other: Any = None, labels: tuple[str, str] = ("original", "with absorber")) -> "Axes":
    """Figure 8a (one response) or Figure 10 (``other``: with the absorber): head z acceleration (m/s²)."""
    ax = _new_axes(ax)
    ax.plot(response.time, response.get(TARGET, "acceleration"), linewidth=0.8, label=labels[0])
    if other is not None:
        ax.plot(other.time, other.get(TARGET, "acceleration"), linewidth=0.8, label=labels[1])
        ax.legend(fontsize=8)
    ax.set_xlabel("Time [s]")
    ax.set_ylabel("Head acceleration z [m/s²]")
    ax.grid(True, alpha=0.3)
    return ax


def plot_spectrogram(spectrogram: Any, *, ax: "Axes | None" = None, colorbar: bool = True) -> "Axes":
    """Figure 8b: spectrogram of the head z acceleration (power spectral density, dB re 1 (m/s²)²/Hz)."""
    ax = _new_axes(ax)
    power = 10 * np.log10(np.maximum(spectrogram.power, 1e-30))
    top = float(power.max())
    mesh = ax.pcolormesh(spectrogram.time, spectrogram.frequency, power, shading="auto", vmin=top - 60, vmax=top, cmap="viridis")
    ax.set_xlabel("Time [s]")
    ax.set_ylabel("Frequency [Hz]")
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax).set_label("PSD [dB re 1 (m/s²)²/Hz]")
    return ax


def _plain_log_ticks(axis: Any) -> None:
    """Log-axis ticks at 1, 2, 3, 5 × 10ⁿ written as plain numbers (``20``, ``0.5``), the minor ones
    unlabelled: a range under a decade otherwise gets ``6×10¹``-style labels on every minor tick,
    which overlap."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 3.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def plot_objective_map(objective: Any, *, ax: "Axes | None" = None, colorbar: bool = True) -> "Axes":
    """Figure 9a: the objective (sum of the resonance peaks of the summed wheel→head inertance,
    m/s²/N) over the k_a × c_a grid, the grid's best point and the refined optimum marked."""
    ax = _new_axes(ax, (6.0, 4.8))
    mesh = ax.pcolormesh(objective.damping, objective.stiffness, objective.values, shading="auto", cmap="viridis_r")
    ax.contour(objective.damping, objective.stiffness, objective.values, levels=12, colors="w", linewidths=0.4, alpha=0.6)
    kb, cb = objective.best
    ax.plot(cb, kb, "s", color="orange", markersize=6, label=f"grid best ({kb:.3g} N/m, {cb:.3g} N·s/m)")
    if objective.optimum is not None:
        ko, co = objective.optimum
        ax.plot(co, ko, "o", color="lime", markeredgecolor="k", markersize=7, label=f"optimum ({ko:.3g} N/m, {co:.3g} N·s/m)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_log_ticks(ax.xaxis)
    _plain_log_ticks(ax.yaxis)
    ax.set_xlabel("Absorber damping c_a [N·s/m]")
    ax.set_ylabel("Absorber stiffness k_a [N/m]")
    ax.legend(fontsize=7, loc="upper right")
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax).set_label("Σ resonance peaks [m/s²/N]")
    return ax


def plot_head_inertance(design: Any, *, ax: "Axes | None" = None, absorbers: dict[str, Any] | None = None) -> "Axes":
    """Figure 9b: the summed wheel→head inertance in the band before and after the absorber
    (m/s²/N, log scale); ``absorbers`` adds other absorbers by label (e.g. Den Hartog's)."""
    ax = _new_axes(ax)
    f = design.transfer.frequency
    ax.semilogy(f, np.abs(design.transfer.inertance), label="original")
    ax.semilogy(f, np.abs(design.inertance()), label="optimised absorber")
    for label, absorber in (absorbers or {}).items():
        ax.semilogy(f, np.abs(design.inertance(absorber)), linestyle=":", label=label)
    ax.set_xlabel("Frequency [Hz]")
    ax.set_ylabel("|Σ wheel→head inertance| [m/s²/N]")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    return ax


def plot_wheel_difference(comparison: Any, *, ax: "Axes | None" = None) -> "Axes":
    """Figure 11a: wheel z displacement with minus without the absorber (mm)."""
    ax = _new_axes(ax)
    difference = comparison.wheel_difference()
    for foot, w, style in _by_foot(comparison.feet):
        ax.plot(comparison.after.time, 1e3 * difference[w], label=f"{foot}: {w}", linestyle=style)
    ax.set_xlabel("Time [s]")
    ax.set_ylabel("Δ wheel displacement z [mm]")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return ax


def plot_absorber_stroke(comparison: Any, *, ax: "Axes | None" = None) -> "Axes":
    """Figure 11b: elongation of the absorber spring x_a − x_z during the walk (mm)."""
    ax = _new_axes(ax)
    ax.plot(comparison.after.time, 1e3 * comparison.after.get("stroke", "displacement"), linewidth=0.8)
    ax.set_xlabel("Time [s]")
    ax.set_ylabel("Absorber elongation [mm]")
    ax.grid(True, alpha=0.3)
    return ax
