"""Look at the report as a user would: render ``report.html`` in headless Chromium to a PNG.

    python benchmarks/render_report.py modalcorr-out/report.html [--png out.png]

Skips (exit 0, says so) when Debian's ``chromium`` is not installed. The test
``tests/report/test_render.py`` runs the same check on a small run.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--hide-scrollbars"]


def chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def render(html: Path, png: Path, *, width: int = 1200, height: int = 6000) -> Path:
    exe = chromium()
    if exe is None:
        raise FileNotFoundError("chromium is not installed")
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([exe, *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}", f"--screenshot={png}", html.resolve().as_uri()],
                       check=True, capture_output=True, timeout=120)
    return png


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("html", type=Path)
    parser.add_argument("--png", type=Path, default=None)
    args = parser.parse_args()
    if chromium() is None:
        print("chromium not installed: skipped")
        print(json.dumps({"rendered": False}))
        return 0
    png = render(args.html, args.png or args.html.with_suffix(".png"))
    from matplotlib import image

    pixels = image.imread(png)
    print(f"rendered {args.html} → {png} ({pixels.shape[1]} × {pixels.shape[0]} px)")
    print(json.dumps({"rendered": True, "png": str(png), "width_px": int(pixels.shape[1]), "height_px": int(pixels.shape[0])}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
