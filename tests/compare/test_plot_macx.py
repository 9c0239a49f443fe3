"""The MACX plot (Figure 5 layout) and the rule that correlation.compare never imports matplotlib."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from correlation.compare import PairingResult
from correlation.plot import plot_macx


def test_importing_compare_and_update_does_not_import_matplotlib():
    # STYLE.md: plots live in correlation/plot.py only; a fresh interpreter shows what an import pulls in.
    code = "import sys, correlation.compare, correlation.update, correlation.cli; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


@pytest.fixture
def result() -> PairingResult:
    # three test and three FE modes, FE modes 1 and 2 swapped in frequency order
    macx = np.array([[0.95, 0.10, 0.05], [0.05, 0.20, 0.90], [0.10, 0.85, 0.20]])
    return PairingResult(
        test_frequency=[2.0, 5.0, 9.0],
        test_damping=[0.01, 0.02, 0.03],
        test_mpc=[1.0, 0.9, 0.8],
        fe_frequency=[2.2, 7.0, 6.0],
        macx=macx,
        mac=macx,
        test_indices=[0, 2, 1],
        fe_indices=[0, 1, 2],
    )


def test_plot_macx_draws_the_figure5_layout(result):
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    ax = plot_macx(result)
    try:
        mesh = ax.collections[0]
        # cells ordered by frequency on both axes: FE rows sorted 2.2, 6.0, 7.0 Hz (modes 1, 3, 2)
        expected = result.macx[:, [0, 2, 1]].T
        assert np.allclose(np.asarray(mesh.get_array()).reshape(3, 3), expected)
        # cell edges at the midpoints between mode frequencies (proportional spacing)
        xs = np.unique(mesh.get_coordinates()[..., 0])
        assert np.allclose(xs, [0.5, 3.5, 7.0, 11.0])
        iso = [line for line in ax.get_lines() if line.get_linestyle() == "-."]
        assert len(iso) == 1 and np.allclose(iso[0].get_xdata(), iso[0].get_ydata())
        assert "[Hz]" in ax.get_xlabel() and "[Hz]" in ax.get_ylabel()
        assert len(ax.patches) == result.n_pairs
    finally:
        plt.close(ax.figure)


def test_plot_macx_uses_the_given_axes(result):
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    fig, given = plt.subplots()
    try:
        assert plot_macx(result, ax=given, colorbar=False, annotate=False) is given
        assert len(given.texts) == 0
    finally:
        plt.close(fig)



def _overlaps(texts, renderer) -> list[tuple[str, str]]:
    """Pairs of drawn texts whose boxes intersect (pixels)."""
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in texts if t.get_visible() and t.get_text()]
    return [(a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[i + 1:] if ba.overlaps(bb)]


def test_the_frequency_spaced_view_writes_no_value_or_mode_number_on_another():
    # Rollo-like spacing: many modes below 8 Hz, a few up to 47 Hz (issue 18: the view was
    # unreadable below 8 Hz, values and mode numbers on top of each other)
    from matplotlib.figure import Figure

    from correlation.report.records import MACXMatrix

    rng = np.random.default_rng(0)
    ft = np.array([0.49, 1.2, 1.9, 2.8, 3.3, 4.7, 5.3, 6.2, 7.4, 7.96, 8.7, 11.9, 14.0, 17.9, 22.0, 28.7, 33.0, 36.5, 41.0, 44.8, 47.0])
    ff = np.array([0.53, 1.7, 2.1, 4.06, 4.15, 6.47, 7.36, 8.0, 8.18, 10.05, 12.64, 15.0, 19.0, 23.99, 27.0, 31.0, 35.0, 39.0, 43.0, 46.0])
    macx = rng.uniform(0, 0.4, (ft.size, ff.size))
    pt, pf = np.array([0, 2, 3, 5, 6, 7, 8, 9, 11, 12, 13, 15, 16, 17]), np.array([0, 2, 3, 4, 5, 7, 6, 8, 9, 10, 12, 13, 14, 15])
    macx[pt, pf] = rng.uniform(0.7, 1.0, pt.size)
    matrix = MACXMatrix(ft, ff, macx, pt, pf, np.arange(1, ft.size + 1), np.arange(1, ff.size + 1))
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    for size in ((5.2, 5.0), (7.0, 6.5)):
        fig = Figure(figsize=size, layout="constrained")
        ax = plot_macx(matrix, ax=fig.subplots())
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        assert len(ax.texts) > 40  # the wide cells keep their values
        assert _overlaps(ax.texts, renderer) == []
        numbers = [t for sec in ax.child_axes for t in sec.get_xticklabels() + sec.get_yticklabels()]
        assert len(numbers) >= 12 and _overlaps(numbers, renderer) == []
