"""Plots of the model side. Each function takes data objects and an optional ``ax`` and
returns the Axes it drew on; without ``ax`` a pyplot figure is made (interactive use), while
code that writes files passes Axes of a :class:`matplotlib.figure.Figure`.

The absorber's plots live beside it (:mod:`correlation.absorber.plot`) and the diagnosis's
beside it (:mod:`correlation.diagnose.plot`), so that no lower layer imports this module; they
are re-exported here."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

    from .compare.pairing import PairingResult

#: Plots that live beside the layer they draw, re-exported here (imported on first use, so that
#: ``import correlation.plot`` does not import the diagnosis or the absorber study).
_ELSEWHERE = {
    **dict.fromkeys(
        ["plot_wheel_displacements", "plot_wheel_forces", "plot_head_acceleration", "plot_spectrogram",
         "plot_objective_map", "plot_head_inertance", "plot_wheel_difference", "plot_absorber_stroke"],
        "correlation.absorber.plot",
    ),
    **dict.fromkeys(["plot_gap_per_mode", "plot_gap_per_region"], "correlation.diagnose.plot"),
}

__all__ = ["plot_macx", "plot_macx_indexed", "macx_figure", "plot_test_setup", "plot_mode_pair", "mode_pairs_figure", *_ELSEWHERE]


def __getattr__(name: str) -> Any:
    if name in _ELSEWHERE:
        import importlib

        return getattr(importlib.import_module(_ELSEWHERE[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _cell_edges(frequency: np.ndarray) -> np.ndarray:
    """Cell boundaries around sorted frequencies: midpoints, the ends mirrored (not below 0)."""
    if frequency.size == 1:
        return np.array([0.9, 1.1]) * frequency[0]
    mid = 0.5 * (frequency[1:] + frequency[:-1])
    first = max(0.0, frequency[0] - (mid[0] - frequency[0]))
    last = frequency[-1] + (frequency[-1] - mid[-1])
    return np.concatenate([[first], mid, [last]])


def _numbers(result: Any) -> tuple[np.ndarray, np.ndarray]:
    """1-based mode numbers of the rows (test) and columns (FE) of a pairing or MACX matrix."""
    n_t, n_f = np.shape(result.macx)
    test = getattr(result, "test_numbers", None)
    fe = getattr(result, "fe_numbers", None)
    return (np.arange(1, n_t + 1) if test is None else np.asarray(test)), (np.arange(1, n_f + 1) if fe is None else np.asarray(fe))


def _thinned(positions: np.ndarray, labels: Sequence[str], min_gap: float) -> tuple[list[float], list[str]]:
    """Tick positions and labels with neighbours closer than ``min_gap`` dropped (sorted input)."""
    keep_p: list[float] = []
    keep_l: list[str] = []
    for x, label in zip(positions, labels):
        if not keep_p or x - keep_p[-1] >= min_gap:
            keep_p.append(float(x))
            keep_l.append(label)
    return keep_p, keep_l


def _points_per_unit(ax: "Axes", span: float) -> float:
    """Points per data unit of a square, equal-aspect axes showing ``span`` units: its drawn side
    (the smaller of the axes box's width and height, 85 % of it: the colour bar and the labels a
    constrained layout makes room for take the rest)."""
    fig = ax.figure
    box = ax.get_position()
    side = 0.85 * min(box.width * fig.get_figwidth(), box.height * fig.get_figheight()) * 72.0
    return side / span if span > 0 else 1.0


def _paired_limits(xe: np.ndarray, ye: np.ndarray, x_cells: Sequence[int], y_cells: Sequence[int]) -> tuple[float, float]:
    """A square frequency range holding every paired cell (the paper's Figure 5 cut to its pairs)."""
    if not len(x_cells):
        return 0.0, float(max(xe[-1], ye[-1]))
    lo = min(min(xe[k] for k in x_cells), min(ye[k] for k in y_cells))
    hi = max(max(xe[k + 1] for k in x_cells), max(ye[k + 1] for k in y_cells))
    pad = 0.03 * (hi - lo)
    return max(0.0, lo - pad), hi + pad


def plot_macx(
    result: Any,
    *,
    ax: "Axes | None" = None,
    annotate: bool = True,
    colorbar: bool = True,
    cmap: str = "viridis",
    limits: str = "paired",
) -> "Axes":
    """The MACX matrix in the layout of Figure 5 of Lisitano et al. (2021).

    Each cell is one (experimental, numerical) mode combination, centred on the two natural
    frequencies, so the spacing of the modes is proportional to their frequencies; the colour
    is MACX (0…1). The dash-dot line is the iso-frequency line f_num = f_exp: a good pair lies
    on it with a high MACX. Paired cells are outlined; the top and right axes number the modes.

    Parameters
    ----------
    result
        A pairing (:func:`correlation.compare.pair_modes`) or a
        :class:`~correlation.report.records.MACXMatrix`.
    ax
        Axes to draw on; a new figure if None.
    annotate
        Write MACX in percent in the cells wide enough for it (paired cells always).
    colorbar
        Add a colour bar labelled MACX.
    cmap
        Matplotlib colour map.
    limits
        ``"paired"``: both axes cut to the frequency range of the paired modes; ``"all"``: from
        0 Hz to the highest mode.

    Returns
    -------
    matplotlib.axes.Axes
    """
    from matplotlib.patches import Rectangle

    if limits not in ("paired", "all"):
        raise ValueError(f"limits must be 'paired' or 'all'; got {limits!r}")
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6.0, 5.0))
    test_numbers, fe_numbers = _numbers(result)
    ot = np.argsort(result.test_frequency, kind="stable")
    of = np.argsort(result.fe_frequency, kind="stable")
    ft, ff = np.asarray(result.test_frequency)[ot], np.asarray(result.fe_frequency)[of]
    xe, ye = _cell_edges(ft), _cell_edges(ff)
    values = np.asarray(result.macx)[np.ix_(ot, of)].T  # rows: numerical modes (y), columns: experimental (x)
    mesh = ax.pcolormesh(xe, ye, values, cmap=cmap, vmin=0.0, vmax=1.0, shading="flat")
    x_at = {int(t): k for k, t in enumerate(ot)}
    y_at = {int(f): k for k, f in enumerate(of)}
    cells = [(x_at[int(i)], y_at[int(j)]) for i, j in zip(result.test_indices, result.fe_indices)]
    lo, hi = (0.0, float(max(xe[-1], ye[-1]))) if limits == "all" else _paired_limits(xe, ye, [c[0] for c in cells], [c[1] for c in cells])
    ax.plot([lo, hi], [lo, hi], color="k", linestyle="-.", linewidth=1.0, label="iso-frequency")
    for x, y in cells:
        ax.add_patch(Rectangle((xe[x], ye[y]), xe[x + 1] - xe[x], ye[y + 1] - ye[y], fill=False, edgecolor="w", linewidth=1.5))
    # what fits is decided on the drawn size: points per Hz of the (square, equal-aspect) axes
    per_hz = _points_per_unit(ax, hi - lo)
    if annotate:
        # a cell gets its value (up to 3 digits at 6.5 pt) only where the value fits inside it
        need_w, need_h = 3 * 0.62 * 6.5 + 2.0, 6.5 + 2.0
        for y in range(values.shape[0]):
            for x in range(values.shape[1]):
                width, height = (xe[x + 1] - xe[x]) * per_hz, (ye[y + 1] - ye[y]) * per_hz
                if width < need_w or height < need_h or not (lo <= 0.5 * (xe[x] + xe[x + 1]) <= hi and lo <= 0.5 * (ye[y] + ye[y + 1]) <= hi):
                    continue
                v = values[y, x]
                ax.text(0.5 * (xe[x] + xe[x + 1]), 0.5 * (ye[y] + ye[y + 1]), f"{100 * v:.0f}", ha="center", va="center",
                        fontsize=6.5, color="k" if v > 0.6 else "w", clip_on=True)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("Experimental natural frequency [Hz]")
    ax.set_ylabel("Numerical natural frequency [Hz]")
    gap = (2 * 0.62 * 7 + 3.0) / per_hz  # two digits at 7 pt and a space between neighbours
    shown_t = (ft >= lo) & (ft <= hi)
    shown_f = (ff >= lo) & (ff <= hi)
    secx = ax.secondary_xaxis("top")
    secx.set_xticks(*_thinned(ft[shown_t], [str(int(k)) for k in test_numbers[ot][shown_t]], gap), fontsize=7)
    secx.set_xlabel("Experimental mode")
    secy = ax.secondary_yaxis("right")
    secy.set_yticks(*_thinned(ff[shown_f], [str(int(k)) for k in fe_numbers[of][shown_f]], gap), fontsize=7)
    secy.set_ylabel("Numerical mode")
    if colorbar:
        bar = ax.figure.colorbar(mesh, ax=ax, pad=0.12, shrink=0.8)
        bar.set_label("MACX [-]")
    return ax


def plot_macx_indexed(result: Any, *, ax: "Axes | None" = None, colorbar: bool = True, cmap: str = "viridis") -> "Axes":
    """The MACX matrix spaced by mode index, every value written to 2 decimals, the pairs framed.

    Test modes along x and FE modes along y, both in frequency order, each tick labelled with the
    mode's number and frequency (Hz): close modes stay as readable as distant ones, which the
    frequency-spaced view of :func:`plot_macx` cannot give.
    """
    from matplotlib.patches import Rectangle

    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(7.0, 6.0))
    test_numbers, fe_numbers = _numbers(result)
    ot = np.argsort(result.test_frequency, kind="stable")
    of = np.argsort(result.fe_frequency, kind="stable")
    values = np.asarray(result.macx)[np.ix_(ot, of)].T
    n_f, n_t = values.shape
    mesh = ax.imshow(values, origin="lower", cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto", interpolation="nearest")
    size = 7 if max(n_t, n_f) <= 16 else 5.5 if max(n_t, n_f) <= 26 else 4.5
    for y in range(n_f):
        for x in range(n_t):
            v = values[y, x]
            ax.text(x, y, f"{v:.2f}", ha="center", va="center", fontsize=size, color="k" if v > 0.6 else "w")
    x_at = {int(t): k for k, t in enumerate(ot)}
    y_at = {int(f): k for k, f in enumerate(of)}
    for i, j in zip(result.test_indices, result.fe_indices):
        ax.add_patch(Rectangle((x_at[int(i)] - 0.5, y_at[int(j)] - 0.5), 1, 1, fill=False, edgecolor="red", linewidth=1.8))
    ft, ff = np.asarray(result.test_frequency)[ot], np.asarray(result.fe_frequency)[of]
    ax.set_xticks(range(n_t), [f"{int(test_numbers[k])}: {f:.4g}" for k, f in zip(ot, ft)], fontsize=size + 0.5, rotation=90)
    ax.set_yticks(range(n_f), [f"{int(fe_numbers[k])}: {f:.4g}" for k, f in zip(of, ff)], fontsize=size + 0.5)
    ax.set_xlabel("test mode (number: f in Hz)")
    ax.set_ylabel("FE mode (number: f in Hz)")
    ax.set_title("MACX by mode index (red: paired)", fontsize=10, loc="left")
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, shrink=0.8).set_label("MACX [-]")
    return ax


def macx_figure(result: Any, *, figsize: tuple[float, float] = (15.0, 7.0)) -> Any:
    """A :class:`matplotlib.figure.Figure` with the two MACX views side by side: by mode index
    with values (:func:`plot_macx_indexed`) and by frequency, cut to the paired range
    (:func:`plot_macx`)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    left, right = fig.subplots(1, 2, width_ratios=[1.15, 1.0])
    plot_macx_indexed(result, ax=left)
    plot_macx(result, ax=right)
    right.set_title("by frequency (Figure 5 layout), cut to the paired range", fontsize=10, loc="left")
    return fig


# ---------------------------------------------------------------------------------------------
# Test set-up and mode shapes on the test wireframe


def _wireframe_axes(ax: "Axes | None") -> "Axes":
    if ax is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(6.5, 6.0))
        ax = fig.add_subplot(projection="3d")
    return ax


def _xyz(coords: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model axes (x lateral, y vertical, z longitudinal) → plot axes (x, z, y): vertical up.

    The swap alone would mirror the structure (x, z, y is a left-handed frame); :func:`_frame`
    reverses the plot's x axis, so that the drawing is the structure as seen, not its mirror."""
    return coords[:, 0], coords[:, 2], coords[:, 1]


def _draw_lines(ax: "Axes", geometry: Any, coords: np.ndarray, **style: Any) -> None:
    index = {int(n): i for i, n in enumerate(geometry.nodes)}
    for line in geometry.lines:
        pts = coords[[index[n] for n in line if n in index]]
        ax.plot(*_xyz(pts), **style)


def _frame(ax: "Axes", points: np.ndarray, *, axes: Any = None, ticks: bool = True) -> None:
    """Limits holding ``points`` (model axes) in true proportions, the plot's x axis reversed
    (see :func:`_xyz`), labels with the structure's sides (``axes``: the model file's
    ``[description] axes``, e.g. ``{"x": ["right", "left"]}``)."""
    words = dict(axes or {})
    x, y, z = _xyz(points)
    lo = np.array([x.min(), y.min(), z.min()])
    hi = np.array([x.max(), y.max(), z.max()])
    pad = 0.04 * max(float(np.max(hi - lo)), 1e-3)
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(hi[0], lo[0])  # reversed: a right-handed view
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(np.maximum(hi - lo, 1e-3)))

    def label(axis: str, word: str) -> str:
        side = words.get(axis)
        return f"{axis}, {word} (m)" + (f"\n+ = {side[1]}" if side else "")

    if ticks:
        ax.set_xlabel(label("x", "lateral"), fontsize=8)
        ax.set_ylabel(label("z", "longitudinal"), fontsize=8)
        ax.set_zlabel(label("y", "vertical"), fontsize=8)
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.yaxis.set_major_locator(MaxNLocator(3))
    ax.zaxis.set_major_locator(MaxNLocator(5))
    ax.tick_params(labelsize=6, pad=0)
    if not ticks:  # a small panel of a grid: the grid's figure says what the axes are
        ax.set_xticklabels([])
        ax.set_yticklabels([])
        ax.set_zticklabels([])
    ax.view_init(elev=18, azim=62)


def plot_test_setup(geometry: Any, *, sensors: Sequence[Any] = (), hammer: Sequence[Any] = (), ax: "Axes | None" = None,
                    axes: Any = None) -> "Axes":
    """The test wireframe (UFF 15/82 geometry) with the accelerometers and hammer DOFs.

    ``sensors`` and ``hammer`` are DOFs (``ema.DOF``); hammer DOFs are drawn as arrows in
    their direction, sensors as squares at their node; ``axes`` names the structure's sides.
    """
    ax = _wireframe_axes(ax)
    coords = np.asarray(geometry.coordinates, dtype=float)
    _draw_lines(ax, geometry, coords, color="0.4", lw=1.2)
    index = {int(n): i for i, n in enumerate(geometry.nodes)}
    span = float(np.ptp(coords, axis=0).max()) or 1.0
    for dof in hammer:
        if dof.node not in index or not 1 <= dof.axis <= 3:
            continue
        p = coords[index[dof.node]]
        d = np.zeros(3)
        d[dof.axis - 1] = 0.06 * span * dof.sign
        x, y, z = _xyz(p[None, :])
        dx, dy, dz = d[0], d[2], d[1]
        ax.quiver(x, y, z, -dx, -dy, -dz, color="tab:red", lw=1.0, arrow_length_ratio=0.3)
    nodes = sorted({d.node for d in sensors if d.node in index})
    if nodes:
        pts = coords[[index[n] for n in nodes]]
        ax.scatter(*_xyz(pts), marker="s", s=60, color="tab:blue", label="accelerometers", depthshade=False)
    ax.plot([], [], color="tab:red", label=f"hammer DOFs ({len(hammer)})")
    ax.legend(loc="upper left", fontsize=8)
    _frame(ax, coords, axes=axes)
    ax.set_title("test set-up")
    return ax


def _real_shape(shape: np.ndarray) -> np.ndarray:
    """A complex shape turned to its most real phase, normalised to a largest component of 1."""
    shape = np.asarray(shape, dtype=complex)
    # the phase that maximises the real part's norm: half the angle of Σ φ²
    theta = 0.5 * np.angle(np.sum(shape**2))
    real = (shape * np.exp(-1j * theta)).real
    big = np.max(np.abs(real)) or 1.0
    return real / big * np.sign(real[np.argmax(np.abs(real))])


def plot_mode_pair(geometry: Any, dofs: Sequence[Any], test: np.ndarray, fe: np.ndarray | None, *, ax: "Axes | None" = None,
                   scale: float = 0.2, title: str = "", axes: Any = None, ticks: bool = True) -> "Axes":
    """A paired test mode (solid blue) and FE mode (dashed orange) on the test wireframe, both
    scaled to a largest displacement of ``scale`` × the structure's size; the undeformed
    wireframe in grey; ``fe=None`` draws the test mode alone."""
    ax = _wireframe_axes(ax)
    coords = np.asarray(geometry.coordinates, dtype=float)
    index = {int(n): i for i, n in enumerate(geometry.nodes)}
    span = float(np.ptp(coords, axis=0).max()) or 1.0
    _draw_lines(ax, geometry, coords, color="0.75", lw=0.9)
    drawn = [coords]
    shapes = [(test, {"color": "tab:blue", "lw": 2.0, "label": "test"})]
    if fe is not None:
        shapes.append((fe, {"color": "tab:orange", "lw": 1.6, "ls": "--", "label": "FE"}))
    for shape, style in shapes:
        s = _real_shape(shape)
        if float(np.dot(s, _real_shape(test))) < 0:
            s = -s
        moved = coords.copy()
        for dof, value in zip(dofs, s):
            if dof.node in index and 1 <= dof.axis <= 3:
                moved[index[dof.node], dof.axis - 1] += scale * span * dof.sign * value
        _draw_lines(ax, geometry, moved, **{k: v for k, v in style.items() if k != "label"})
        ax.plot([], [], **style)
        drawn.append(moved)
    ax.legend(loc="upper left", fontsize=7, frameon=False)
    _frame(ax, np.vstack(drawn), axes=axes, ticks=ticks)
    ax.set_title(title, fontsize=8)
    return ax


def mode_pairs_figure(geometry: Any, test: Any, fe: Any, matrix: Any, *, columns: int = 4, axes: Any = None,
                      panel: tuple[float, float] = (3.6, 3.6)) -> Any:
    """A :class:`matplotlib.figure.Figure` with every pair of ``matrix`` (a
    :class:`~correlation.report.records.MACXMatrix`) drawn by :func:`plot_mode_pair`: test mode
    ``test_numbers[i]`` of ``test`` against FE mode ``fe_numbers[j]`` of ``fe`` (FE shapes at the
    test DOFs). None when there is no pair."""
    from matplotlib.figure import Figure

    pairs = sorted(zip(matrix.test_indices, matrix.fe_indices), key=lambda ij: matrix.test_frequency[ij[0]])
    if not pairs:
        return None
    rows = int(np.ceil(len(pairs) / columns))
    fig = Figure(figsize=(panel[0] * columns, panel[1] * rows), layout="constrained")
    fe_rows = [fe.dofs.index(d) for d in test.dofs] if fe is not None else None
    for k, (i, j) in enumerate(pairs):
        ax = fig.add_subplot(rows, columns, k + 1, projection="3d")
        t = int(matrix.test_numbers[i]) - 1
        f = int(matrix.fe_numbers[j]) - 1
        plot_mode_pair(geometry, test.dofs, test.shapes[:, t], None if fe is None else fe.shapes[fe_rows, f], ax=ax, axes=axes, ticks=False,
                       title=f"test {t + 1}: {matrix.test_frequency[i]:.4g} Hz  /  FE {f + 1}: {matrix.fe_frequency[j]:.4g} Hz\n"
                             f"MACX {matrix.macx[i, j]:.2f}")
    words = dict(axes or {})
    sides = "; ".join(f"{a} from {w[0]} to {w[1]}" for a, w in sorted(words.items()) if len(w) == 2)
    fig.supxlabel("x lateral, y vertical (up), z longitudinal; the x axis is drawn reversed so that the view is not a mirror image"
                  + (f" ({sides})" if sides else ""), fontsize=8)
    return fig
