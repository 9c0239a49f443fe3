"""The main job end to end: ``modalcorr run`` on the default campaign, time per stage.

    .venv-bench/bin/python benchmarks/pipeline.py [--out DIR] [--fresh]

``--fresh`` removes the cached campaign first (the data stage simulates it again). Target: the
whole run under 60 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from correlation.pipeline import Context, run_pipeline


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--fresh", action="store_true")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="modalcorr-pipeline-"))
    if args.fresh and (out / "campaign").exists():
        shutil.rmtree(out / "campaign")
    ctx = Context(out=out, progress=False)
    t = time.perf_counter()
    summaries = run_pipeline(ctx)
    total = time.perf_counter() - t
    for name, text in summaries.items():
        print(f"{name:10s} {ctx.timings.get(name, 0):6.1f} s  {text}")
    print(f"total {total:.1f} s (target 60 s) → {out}")
    print(json.dumps({"total_s": round(total, 2), **{f"{k}_s": round(v, 2) for k, v in ctx.timings.items()}}))


if __name__ == "__main__":
    main()
