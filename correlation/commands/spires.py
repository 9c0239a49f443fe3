"""``modalcorr spires``: the number of inactive spires per spring end that fits a spring test."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "spires",
        help="best number of inactive spires per spring end against a spring test (default: the one the model file declares)",
        description=(
            "Try 0…MAX locked spires at the base and at the top end of the spring-test model (every combination), "
            "pair its modes with the spring test by description and report the candidate with the smallest sum of "
            "squared relative frequency errors, and every candidate's residuals (Lisitano et al. 2021, Appendix A)."
        ),
    )
    p.add_argument("springtest", nargs="?", metavar="SPRINGTEST.csv", default=None,
                   help="spring-test frequencies: columns description, frequency_hz (or Table A1's exp_low_hz, exp_high_hz); default the model file's [spires] test")
    p.add_argument("--model", metavar="FILE", default=None, help="model file whose [model] table names its spring-test configuration (spring_test; default the shipped Rollo model)")
    p.add_argument("--spring", choices=("declared", "own", "compact", "robot"), default="declared",
                   help="declared: the model file's [spires] overrides of the spring-test configuration, none declared: its own spring (default); "
                        "own: the model file's own spring (compact, robot: earlier names of the two)")
    p.add_argument("--max", type=float, default=4, dest="max_inactive", metavar="N", help="largest number of locked spires per end tried (default 4)")
    p.add_argument("--step", type=float, default=1.0, help="step between candidates, spires (default 1)")
    p.add_argument("--range-rule", choices=("planes", "interval"), default="planes",
                   help="planes: a range's ends are the two bending planes (default); interval: any value inside the range fits")
    p.add_argument("--json", action="store_true", help="print one JSON object (n_inactive per end, every candidate's residuals)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from correlation.update.spires import search_inactive_spires

    result = search_inactive_spires(args.springtest, model_path=args.model, overrides=args.spring, max_inactive=args.max_inactive,
                                    step=args.step, range_rule=args.range_rule)
    if args.json:
        json.dump(result.to_dict(), sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    best = result.best
    out = sys.stdout
    out.write(f"spring {result.spring!r} ({args.spring}, {result.n_total:g} spires), range rule {result.range_rule!r}, "
              f"target {result.target.source}\n")
    out.write(f"best: {best.base:g} inactive spires at the base end, {best.top:g} at the top end; rms error {100 * best.rms:.2f} %, "
              f"largest {100 * best.max_error:.2f} %{' (on the edge of the grid)' if result.at_bound else ''}\n\n")
    labels = [f"{d} {f:g}" for d, f in zip(result.target.descriptions, result.target.frequency)]
    out.write("model frequency (Hz) per measured value, best candidate:\n")
    for label, f, r, byf in zip(labels, best.frequency, best.residual, best.by_frequency):
        out.write(f"  {label:<26} {f:9.2f}  {100 * r:+7.2f} %{'  (no mode of this description; nearest used)' if byf else ''}\n")
    out.write(f"\n{'base':>4} {'top':>4} {'rms %':>8} {'max %':>8}\n")
    for c in sorted(result.candidates, key=lambda c: c.cost):
        out.write(f"{c.base:>4g} {c.top:>4g} {100 * c.rms:8.2f} {100 * c.max_error:8.2f}\n")
    return 0
