"""The report as a user sees it: rendered by headless Chromium (skipped where it is not installed)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
import render_report  # noqa: E402

from correlation.report.html import write_report
from ema.io.store import write_stage


@pytest.mark.skipif(render_report.chromium() is None, reason="Debian's chromium is not installed")
def test_report_renders_with_its_figures(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib import image

    sys.path.insert(0, str(Path(__file__).parents[1] / "io"))
    from samples import sample_frf

    write_stage(tmp_path / "project.h5", "frf", sample_frf())
    (tmp_path / "figures").mkdir()
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot([0, 1], [0, 1], color="red", lw=20)
    fig.savefig(tmp_path / "figures" / "frf.png")
    plt.close(fig)
    html = write_report(tmp_path / "project.h5", tmp_path)
    png = render_report.render(html, tmp_path / "shot.png", width=900, height=1400)
    pixels = image.imread(png)
    red = (pixels[..., 0] > 0.8) & (pixels[..., 1] < 0.3) & (pixels[..., 2] < 0.3)
    assert pixels.shape[1] == 900 and red.sum() > 1000  # the embedded figure is drawn
    assert np.mean(pixels < 0.5) > 0.001  # and some text
