"""Why the on-floor head mode sits where it does: each assumption of the walking model changed
alone, with the head mode it gives (issue 17, item 1).

The walking configuration of ``data/models/rollo.toml`` (every wheel supported and gripping
sideways, the wheels rolling along z, the paper's C_np as z dampers at the driving wheels) is the
reference. Each row changes one thing — the boundary conditions the paper describes and their
alternatives, the contact dampers, the robot's weight on its legs (P–Δ), the legs' bending
stiffness, the top's mass — and reports the undamped head mode (the mode of smallest effective
mass at the head point along z; ``m_eff = 1/φ_z²``, ``k_eff = m_eff ω²``), the damped head pole
at the reference's calibrated contacts, and, for the structural rows, Table 1's fore–aft bending
modes 8 and 9 of the free–free model (10.05 and 12.64 Hz in the paper).

    python docs/floor_head_mode.py            # rewrites the table in docs/absorber.md
    python docs/floor_head_mode.py --stdout   # prints it
"""

from __future__ import annotations

import argparse
import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np

from ema import DOF
from correlation.absorber.design import calibrate_contact_damping, default_beta, find_head_mode
from correlation.absorber.statespace import WalkingDamping, duncan_modes, walking_model
from correlation.fe.assembly import Damper, LumpedMass
from correlation.fe.eigen import solve_modes
from correlation.fe.model import FEModel, load_model
from correlation.fe.reference import compare_table1

DOC = Path(__file__).resolve().parent / "absorber.md"
BEGIN, END = "<!-- BEGIN docs/floor_head_mode.py -->", "<!-- END docs/floor_head_mode.py -->"
G = 9.81
#: Paper, Section 4.2: the head mode and the absorber it was tuned with. Den Hartog's f_a = f/(1 + μ)
#: with m_a = 0.3 kg and k_a = 158.2 N/m gives the effective mass the paper's model must have had.
PAPER_HZ, PAPER_MA, PAPER_KA = 4.1, 0.3, 158.2


def paper_implied() -> tuple[float, float]:
    """Effective mass (kg) and stiffness (N/m) of the paper's head mode implied by its absorber."""
    f_a = math.sqrt(PAPER_KA / PAPER_MA) / (2 * math.pi)
    mu = PAPER_HZ / f_a - 1.0
    m = PAPER_MA / mu
    return m, m * (2 * math.pi * PAPER_HZ) ** 2


def head_mode(model: FEModel, mass_scale: dict[str, float] | None = None):
    """Undamped head mode: frequency (Hz), m_eff (kg), shape (global), the modes."""
    modes = solve_modes(model.assemble(), count=12, suspension=(), mass_scale=mass_scale, describe=lambda *_: "")
    phi = modes.shapes[modes.dofs.index(DOF(model.point("head_point").node, 3))]
    ok = (modes.frequency > 0.2) & (np.abs(phi) > 1e-9)
    meff = np.where(ok, 1.0 / np.maximum(phi**2, 1e-300), np.inf)
    k = int(np.argmin(meff))
    return float(modes.frequency[k]), float(meff[k]), modes.shapes[:, k], modes


def damped_head(model: FEModel, wheel_c: float, beta: float, mass_scale: dict[str, float] | None = None) -> tuple[float, float]:
    """Damped head pole (|s|/2π Hz, ζ) with contact dampers ``wheel_c`` and β K_g."""
    w = walking_model(model)
    if mass_scale:
        w = replace(w, mass_scale=dict(mass_scale))
    dm = duncan_modes(w, WalkingDamping(0.0, beta, wheel_c), count=20, basis=60)
    k = find_head_mode(dm, w.point_dof("head_point", 3))
    return float(dm.frequency[k]), float(dm.damping[k])


def gravity_estimate(model: FEModel, shape: np.ndarray, omega: float, mass_scale=None) -> float:
    """The head mode's frequency (Hz) with the robot's weight on its legs, by Rayleigh's quotient:
    ``ω² − Σ P (Δφ_h)² / L`` over the chord segments between the stations of each leg (the model
    file's ``[description]`` stations, hip to foot), ``P`` the weight above the segment's middle
    shared by the two legs, ``Δφ_h`` the horizontal (x, z) change of the mass-normalised shape
    along it. The chords miss the curvature between stations: an estimate, not an element."""
    s = model.structure
    M = model.assemble().mass(mass_scale).tocsr()
    y = s.coords[:, 1]
    rows = np.arange(len(y)) * 6 + 1
    nodal = np.asarray(M[rows][:, rows].sum(axis=1)).ravel()  # mass moving with a unit uy of each node
    desc = model.description
    k_geo = 0.0
    for side in desc["sides"]:
        names = [desc["top"], *desc["stations"]]
        nodes = [model.point(n.replace("{side}", side)).node for n in names]
        for a, b in zip(nodes[:-1], nodes[1:]):
            ia, ib = s.index[a], s.index[b]
            L = abs(y[ia] - y[ib])
            if L < 1e-6:
                continue
            P = G * nodal[y > 0.5 * (y[ia] + y[ib])].sum() / len(desc["sides"])
            dh = shape[[6 * ia, 6 * ia + 2]] - shape[[6 * ib, 6 * ib + 2]]
            k_geo += P * float(dh @ dh) / L
    return math.sqrt(max(omega**2 - k_geo, 0.0)) / (2 * math.pi)


def table1_89(overrides: dict[str, float], mass_scale=None) -> str:
    model = load_model(config="free", overrides=overrides)
    rows = compare_table1(solve_modes(model.assemble(), count=30, mass_scale=mass_scale, describe=model.describe))
    return " | ".join(f"{c.model_hz[0]:.2f}" if c.paired else "–" for c in rows[7:9])


def contact_nodes(model: FEModel) -> tuple[list[int], list[int]]:
    """Driving-wheel contacts (those with dampers) and the other supported contacts."""
    driving = sorted({d.a.node for d in model.structure.dampers})
    other = sorted({d.node for d in model.structure.fixed} - set(driving))
    return driving, other


def with_support(model: FEModel, fixed: list[DOF], dampers: list[Damper] | None = None, masses=()) -> FEModel:
    s = model.structure
    s = replace(s, fixed=tuple(fixed), dampers=tuple(s.dampers if dampers is None else dampers), masses=s.masses + tuple(masses))
    return replace(model, structure=s)


def rows() -> list[tuple[str, str, tuple]]:
    """(group, assumption, (f, m_eff, f_damped, ζ, f_gravity, table1_8_9))."""
    ref = load_model(config="walking")
    beta = default_beta(walking_model(ref))
    cal = calibrate_contact_damping(walking_model(ref)).wheel_c
    driving, other = contact_nodes(ref)
    p = ref.parameters
    out: list[tuple[str, str, tuple]] = []

    def add(group, label, model, *, c=cal, overrides=None, mass_scale=None, gravity=False):
        f, m, shape, _ = head_mode(model, mass_scale)
        fd, z = damped_head(model, c, beta, mass_scale)
        fg = gravity_estimate(model, shape, 2 * math.pi * f, mass_scale) if gravity else None
        t1 = table1_89(overrides or {}, mass_scale) if overrides is not None else None
        out.append((group, label, (f, m, fd, z, fg, t1)))

    add("reference", f"the walking configuration (contacts calibrated: `wheel_c` = {cal:.2f} N·s/m)", ref, overrides={}, gravity=True)
    both = [DOF(n, d) for n in driving + other for d in (1, 2)]
    # the walking model scales the contact dampers from the file's `wheel_c` to the calibrated value
    lit_dampers = [Damper(DOF(n, d), None, p["wheel_c"], "wheel_contacts", name=f"lit:{n}:{d}") for n in driving for d in (1, 3)]
    add("contacts", "paper's wording: vertical support only, x and z dampers at the driving wheels (no lateral grip)",
        with_support(ref, [DOF(n, 2) for n in driving + other], lit_dampers))
    add("contacts", "lateral grip at the driving wheels only (stability wheels slide sideways)",
        with_support(ref, [DOF(n, 1) for n in driving] + [DOF(n, 2) for n in driving + other]))
    add("contacts", "driving wheels held by motor and gearbox (no rolling: uz fixed too)",
        with_support(ref, both + [DOF(n, 3) for n in driving]))
    for m_r in (5.0, 50.0):
        add("contacts", f"drivetrain's reflected inertia J N²/r² = {m_r:g} kg per driving wheel (a z mass at its contact)",
            with_support(ref, both, masses=[LumpedMass(n, m_r, region="drivetrain", name=f"rotor:{n}") for n in driving]))
    add("contacts", "stability wheels lifted (the feet may pitch on the axles)", with_support(ref, [DOF(n, d) for n in driving for d in (1, 2)]))
    for c in (0.0, 80.0, 1e4):
        add("contacts", f"contact dampers `wheel_c` = {c:g} N·s/m" + (" (the model file's)" if c == 80 else ""), ref, c=c)
    for scale in (2.0, 4.0):
        add("legs", f"springs' modulus × {scale:g} (every coil {scale:g}× stiffer)", load_model(config="walking", overrides={"spring_E": 206e9 * scale}),
            overrides={"spring_E": 206e9 * scale})
    for name in ("d_upper", "d_lower"):
        o = {name: p[name] * 1.1}
        add("legs", f"`{name}` + 10 % ({1e3 * p[name]:.2f} → {1.1e3 * p[name]:.2f} mm)", load_model(config="walking", overrides=o), overrides=o)
    for name, factor in (("plate_t", 0.5), ("head_h", 0.5), ("head_mass", 2.0)):
        o = {name: p[name] * factor}
        add("top", f"`{name}` × {factor:g} ({p[name]:.4g} → {p[name] * factor:.4g})", load_model(config="walking", overrides=o), overrides=o)
    top = {"top_beam": 0.5, "head": 0.5, "attachments_upper_left": 0.5, "attachments_upper_right": 0.5}
    add("top", "the top's mass × 0.5 (top beam, head holder, upper attachments)", ref, overrides={}, mass_scale=top)
    head = ref.point("head_point").node
    add("top", "the accessories' 6.5 kg (30 − 23.5 kg) on the top beam's middle",
        ref.with_elements(masses=[LumpedMass(head, 6.5, region="accessories", name="accessories")]))
    return out


def table() -> str:
    m_p, k_p = paper_implied()
    lines = [
        "| group | assumption changed (alone) | head mode f (Hz) | m_eff (kg) | k_eff (N/m) | damped f (Hz) | ζ (%) | with P–Δ (Hz) | Table 1 mode 8, 9 (Hz) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
        f"| paper | Section 4.2; m_eff and k_eff implied by its absorber (Den Hartog) | {PAPER_HZ:.2f} | {m_p:.2f} | {k_p:.0f} | {PAPER_HZ:.2f} | 2.2 | – | 10.05, 12.64 |",
    ]
    for group, label, (f, m, fd, z, fg, t1) in rows():
        lines.append(f"| {group} | {label} | {f:.3f} | {m:.2f} | {m * (2 * math.pi * f) ** 2:.0f} | {fd:.3f} | {100 * z:.2f} | "
                     f"{'–' if fg is None else f'{fg:.3f}'} | {'–' if t1 is None else t1.replace(' | ', ', ')} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stdout", action="store_true", help="print the table instead of rewriting docs/absorber.md")
    args = parser.parse_args()
    text = table()
    if args.stdout:
        print(text)
        return
    doc = DOC.read_text(encoding="utf-8")
    if BEGIN not in doc or END not in doc:
        raise SystemExit(f"{DOC}: the markers {BEGIN} … {END} are missing")
    DOC.write_text(re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: f"{BEGIN}\n{text}\n{END}", doc, flags=re.S), encoding="utf-8")
    print(f"wrote the table into {DOC}")


if __name__ == "__main__":
    main()
