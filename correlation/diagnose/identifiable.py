"""What a joint fit identifies: effects the data fix only in combination.

Two look-alike effects fitted together (a group and its larger member, the springs and the legs
they are most of) change the modes along nearly one direction: the data fix one combination of
their parameters and leave the other free, and their separate 90 % intervals run to the prior's
bounds (or, where the information matrix is singular, to numbers of no meaning). A direction is
**not identified** when, in the prior box's unit coordinates, the posterior is no narrower than
the prior along it — the Fisher information's eigenvalue below 2π, where the Laplace evidence
(:func:`~correlation.diagnose.fit._finish`) charges the direction no Occam factor: the data say
nothing about it. The effects that move along such a direction are reported together as not
identifiable separately, with the best-determined combination of their parameters — in the
internal coordinates (log of a scale, the value of a linear parameter), normalised so that its
largest weight is 1: ``springs × legs^0.93 = 0.92`` — and its 90 % interval.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["joint_identifiability", "describe_combination", "INFORMATIVE", "MEMBER_WEIGHT"]

#: Fisher eigenvalue (prior box's unit coordinates) below which a direction is not identified:
#: the posterior's width √(2π/λ) there is no narrower than the prior's.
INFORMATIVE = 2 * math.pi
#: An effect takes part in an unidentified direction when its share of the unit eigenvector is
#: at least this (|component|).
MEMBER_WEIGHT = 0.2


def joint_identifiability(fit: Any) -> list[dict[str, Any]]:
    """The groups of ``fit``'s effects that the data do not fix separately (see the module notes):
    each ``{"effects": [names], "weights": {name: weight}, "value", "interval_90", "log_scale",
    "eigenvalue"}`` — ``value`` the identified combination (``Π value_k^weight_k`` when every
    member is a log-scale parameter, else ``Σ weight_k · value_k``) — empty when every effect is
    identified (or the fit holds no information matrix)."""
    H, free = fit.fisher, list(fit.free)
    n_eff = len(fit.effects)
    eff_pos = [j for j, k in enumerate(free) if k < n_eff]
    if H is None or len(eff_pos) == 0:
        return []
    cands = [c for c, _ in fit.effects]
    lo = np.array([cands[free[j]].unit_bounds[0] for j in eff_pos])
    hi = np.array([cands[free[j]].unit_bounds[1] for j in eff_pos])
    widths = np.maximum(hi - lo, 1e-300)
    # the effects' posterior covariance with α, β marginalised, with the fit's own floor (a
    # thousandth of the prior's information) keeping a singular information matrix invertible
    H = np.asarray(H, dtype=float)
    all_widths = np.ones(len(free))
    all_widths[eff_pos] = widths
    Hf = H + np.diag(1e-3 * (2 * np.pi) / all_widths**2)
    cov = np.linalg.inv(Hf)[np.ix_(eff_pos, eff_pos)]
    C = cov / np.outer(widths, widths)  # box units
    F = np.linalg.pinv(C)
    lam, V = np.linalg.eigh(0.5 * (F + F.T))
    weak = [j for j in range(lam.size) if lam[j] < INFORMATIVE]
    # effects joined by an unidentified direction (union over the directions)
    groups: list[set[int]] = []
    for j in weak:
        members = {a for a in range(lam.size) if abs(V[a, j]) >= MEMBER_WEIGHT}
        if len(members) < 2:
            continue
        joined = [g for g in groups if g & members]
        for g in joined:
            groups.remove(g)
            members |= g
        groups.append(members)
    out = []
    for g in groups:
        idx = sorted(g)
        Cg = C[np.ix_(idx, idx)]
        mu, W = np.linalg.eigh(0.5 * (Cg + Cg.T))
        w = W[:, 0] / widths[idx]  # the best-determined combination, internal coordinates
        scale = w[np.argmax(np.abs(w))]
        a = w / scale
        # the box-unit combination W[:, 0]·b has variance mu[0], and a = w/scale
        sd = math.sqrt(max(float(mu[0]), 0.0)) / abs(float(scale))
        names = [cands[free[eff_pos[a_]]].name for a_ in idx]
        u = np.array([cands[free[eff_pos[a_]]].to_unit(float(fit.effects[free[eff_pos[a_]]][1])) for a_ in idx])
        q = float(a @ u)
        log_scale = all(cands[free[eff_pos[a_]]].scale == "log" for a_ in idx)
        lo90, hi90 = q - 1.645 * sd, q + 1.645 * sd
        if log_scale:
            value, interval = math.exp(q), [math.exp(lo90), math.exp(hi90)]
        else:
            value, interval = q, [lo90, hi90]
        out.append({"effects": names, "weights": {n: float(x) for n, x in zip(names, a)}, "value": value, "interval_90": interval,
                    "log_scale": log_scale, "eigenvalue": float(min(lam[j] for j in weak))})
    return out


def describe_combination(group: dict[str, Any]) -> str:
    """``springs × legs^0.93`` (log-scale members) or ``springs + 0.93 · legs``: the identified
    combination of a group of :func:`joint_identifiability`, readable."""
    parts = []
    for name, w in group["weights"].items():
        if group["log_scale"]:
            parts.append(name if abs(w - 1.0) < 5e-3 else f"{name}^{w:.2f}")
        else:
            parts.append(name if abs(w - 1.0) < 5e-3 else f"{w:.2f}·{name}")
    return (" × " if group["log_scale"] else " + ").join(parts)
