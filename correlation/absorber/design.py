"""The absorber study end to end: the walking model, its head mode, the design, the constraints,
and the proof on the truth model (Lisitano et al. 2021, Sections 4.1–4.3).

The chain, every step a function of the model it is given:

1. :func:`walking_study` — the model in its service configuration with a damping model
   (:func:`calibrate_contact_damping` by default: the contact dampers set so that the target
   mode has the damping the model file declares, Rollo's head mode the paper's ζ = 2.2 %), its
   ``R`` complex modes, the modal state space from the excitation points and the target to the
   target and the excitation points, and the target ("head") mode (:class:`TargetMode`).

What is particular to the structure — the configuration, the target point and direction, the
excitation points by foot, the contact dampers, the reference mass — is its model file's
``[absorber]`` table (:class:`~correlation.fe.model.AbsorberDeclaration`); "head" in the names
below is the paper's word for the target.
2. :func:`design_absorber` — Den Hartog from the head mode's effective mass, the objective map
   over ``k_a × c_a`` (Figure 9a), its refined optimum, the FRF before/after (Figure 9b), the
   split poles.
3. :func:`walk` — the mission with and without the absorber (Figures 7, 8, 10, 11), the head RMS,
   the stroke and the change of the wheels' motion; :func:`check_constraints`.
4. :func:`truth_study` and :func:`evaluate` — the absorber designed on one model, evaluated on
   another (the campaign's truth): the peak reduction and the RMS it really achieves.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Mapping

import numpy as np

from ema import DOF, InputError, ModalcorrWarning, NumericalError
from correlation.fe.eigen import Modes, solve_modes
from correlation.fe.model import load_model, read_absorber_declaration

from .statespace import (
    declared_rayleigh,
    DuncanModes,
    ModalSystem,
    WalkingDamping,
    WalkingModel,
    duncan_modes,
    modal_system,
    walking_model,
)
from .tmd import (
    TARGET,
    Absorber,
    DenHartog,
    HeadTransfer,
    ObjectiveMap,
    couple_absorber,
    coupled_response,
    den_hartog,
    head_transfer,
    modal_mass,
    objective_map,
    optimise_absorber,
    resonance_sum,
    split_poles,
)
from .reference import Reference, read_reference
from .walking import Mission, PiecewiseLinear, Response, declared_mission, mission_forces, rms, simulate

__all__ = [
    "DEFAULT_BAND_RATIO",
    "TargetMode",
    "WalkingStudy",
    "walking_study",
    "calibrate_contact_damping",
    "find_head_mode",
    "AbsorberDesign",
    "default_band",
    "default_beta",
    "design_absorber",
    "WalkComparison",
    "walk",
    "Constraints",
    "check_constraints",
    "centre_of_gravity",
    "truth_study",
    "Evaluation",
    "evaluate",
]

#: The objective band of a model that cites no reference band, as multiples of its target
#: mode's frequency: from an octave below it to half again above (the split modes of a 1 % absorber
#: lie well inside; Rollo's file cites the paper's 2–6 Hz around 4.1 Hz, 0.49–1.46 ×).
DEFAULT_BAND_RATIO = (0.5, 1.5)


@dataclass(frozen=True)
class TargetMode:
    """The mode that swings the target (the head) along the declared direction: the underdamped
    mode of smallest effective mass there (the one a force there moves most).

    ``modal_mass`` (kg) is ``1/(2 ω_d |φ_z|²)``; ``description`` that of the undamped mode it
    mostly is.
    """

    index: int
    pole: complex
    modal_mass: float
    description: str

    @property
    def frequency(self) -> float:
        return abs(self.pole) / (2 * math.pi)

    @property
    def zeta(self) -> float:
        return -self.pole.real / abs(self.pole)


@dataclass(frozen=True, eq=False)
class WalkingStudy:
    """A model ready for the walking and absorber studies.

    ``system`` has the inputs of the excitation points (their names; force along the declared
    direction) and :data:`~correlation.absorber.tmd.TARGET` (force at the target point), and the
    outputs ``TARGET`` (displacement, velocity, acceleration) and each excitation point's
    displacement and velocity.
    """

    walking: WalkingModel
    damping: WalkingDamping
    modes: DuncanModes
    system: ModalSystem
    target: TargetMode
    label: str = ""

    @property
    def total_mass(self) -> float:
        """The model's mass, kg."""
        return self.walking.total_mass

    @property
    def reference_mass(self) -> float:
        """The mass an absorber's mass fraction refers to, kg: the ``reference_mass`` of the model
        file's ``[absorber]`` table where it declares one (e.g. the robot with the accessories the
        FE model leaves out), else the model's own mass."""
        value = self.walking.declaration.reference_mass
        return self.total_mass if value is None else float(value)

    @property
    def feet(self) -> Mapping[str, tuple[str, ...]]:
        """The excitation inputs by foot (the model's declared groups)."""
        return self.walking.feet

    @property
    def mission(self) -> Mission:
        """The mission the model file declares (``[absorber]`` ``mission``; Rollo's is the paper's).

        Raises
        ------
        InputError
            If the file declares none (then pass ``mission=`` to :func:`walk` and the others).
        """
        mission = declared_mission(self.walking.declaration)
        if mission is None:
            raise InputError("the model file declares no [absorber] mission (steps by foot); pass mission=", file=self.walking.model.file, field="mission")
        return mission


def find_head_mode(modes: DuncanModes, head: DOF, *, min_frequency: float = 0.2) -> int:
    """Index of the underdamped mode of smallest effective mass at ``head`` (above ``min_frequency`` Hz)."""
    phi = modes.at([head])[0]
    ok = (modes.poles.imag > 0) & (modes.frequency > min_frequency) & (np.abs(phi) > 0)
    if not ok.any():
        raise NumericalError(f"no underdamped mode above {min_frequency} Hz moves the target point {head}")
    meff = np.full(modes.count, np.inf)
    meff[ok] = 1.0 / (2 * modes.poles.imag[ok] * np.abs(phi[ok]) ** 2)
    return int(np.argmin(meff))


def _basis(walking: WalkingModel, basis: int) -> Modes:
    return solve_modes(
        walking.assembly, count=basis, stiffness_scale=walking.stiffness_scale, mass_scale=walking.mass_scale,
        suspension=(), describe=lambda *_: "",
    )


def default_beta(walking: WalkingModel) -> float:
    """The walking damping's β (s/rad): the model file's ``[absorber]`` ``damping``, its ``beta``
    or the β of the Rayleigh fit it names (:func:`~correlation.absorber.statespace.declared_rayleigh`);
    0 where it declares none (the contacts then carry all the damping)."""
    declared = walking.declaration.damping
    if declared is not None and "beta" in declared:
        return float(declared["beta"])
    fit = declared_rayleigh(walking.declaration)
    return 0.0 if fit is None else fit[1]


def calibrate_contact_damping(
    walking: WalkingModel,
    *,
    target_zeta: float | None = None,
    alpha: float = 0.0,
    beta: float | None = None,
    count: int = 20,
    basis: int | Modes = 60,
    c_max: float = 1.0e4,
) -> WalkingDamping:
    """The contact damper coefficient that gives the target ("head") mode the damping ``target_zeta``
    (default the model file's ``[absorber]`` ``target.zeta``; Rollo: the paper's 2.2 %).

    The distributed damping is ``α M_g + β K_g`` (default: no mass-proportional term on the
    floor, β of the model file's declared fit, :func:`default_beta`); the dampers of the declared contact region
    (Rollo: z at the four driving-wheel contacts, the paper's C_np "tuned on the experimental
    evidence") are the one free coefficient, found by root bracketing on the smallest value that
    reaches the target.

    Raises
    ------
    InputError
        If neither ``target_zeta`` nor the model file gives the target damping.
    NumericalError
        If the distributed damping alone already exceeds the target, or no value up to ``c_max`` reaches it.
    """
    from scipy.optimize import brentq

    if target_zeta is None:
        target_zeta = walking.declaration.target_zeta
    if target_zeta is None:
        raise InputError("no target damping to calibrate the contacts on: give target_zeta or declare [absorber] target.zeta", file=walking.model.file, field="zeta")
    beta = default_beta(walking) if beta is None else float(beta)
    modes = basis if isinstance(basis, Modes) else _basis(walking, basis)
    head = walking.target_dof

    def zeta(c: float) -> float:
        dm = duncan_modes(walking, WalkingDamping(alpha, beta, c), count=count, basis=modes)
        return float(dm.damping[find_head_mode(dm, head)])

    z0 = zeta(1e-6)
    if z0 >= target_zeta:
        raise NumericalError(
            f"the distributed damping alone (α = {alpha:g} rad/s, β = {beta:g} s/rad) gives the head mode "
            f"ζ = {100 * z0:.2f} % ≥ the target {100 * target_zeta:.2f} %: no contact damping can meet it"
        )
    lo, hi = 1e-6, 1.0
    while zeta(hi) < target_zeta:
        lo, hi = hi, 2 * hi
        if hi > c_max:
            raise NumericalError(f"no contact damping up to {c_max:g} N·s/m gives the head mode ζ = {100 * target_zeta:.2f} %")
    c = brentq(lambda x: zeta(x) - target_zeta, lo, hi, xtol=1e-8, rtol=1e-10)
    return WalkingDamping(alpha, beta, float(c), name=f"calibrated: ζ_head = {100 * target_zeta:.1f} %", calibrated_zeta=float(target_zeta))


def walking_study(
    source: Any,
    damping: WalkingDamping | Literal["calibrated"] = "calibrated",
    *,
    count: int = 20,
    basis: int = 60,
    target_zeta: float | None = None,
    label: str | None = None,
) -> WalkingStudy:
    """A model (FEModel or TruthModel in the service configuration its file declares, or a
    :class:`WalkingModel`) with its damping, ``count`` complex modes, modal state space and head mode.

    ``damping="calibrated"`` runs :func:`calibrate_contact_damping` on ``target_zeta`` (default the
    model file's ``target.zeta``); a file that declares none keeps its contact coefficient.
    """
    walking = source if isinstance(source, WalkingModel) else walking_model(source)
    modes_u = _basis(walking, basis)
    if damping == "calibrated":
        if target_zeta is None and walking.declaration.target_zeta is None:
            damping = WalkingDamping(0.0, default_beta(walking), None, name="the model file's contacts (no target damping declared)")
        else:
            damping = calibrate_contact_damping(walking, target_zeta=target_zeta, count=count, basis=modes_u)
    elif not isinstance(damping, WalkingDamping):
        raise InputError(f"damping must be a WalkingDamping or 'calibrated'; got {damping!r}", field="damping")
    modes = duncan_modes(walking, damping, count=count, basis=modes_u)
    head, wheels, names = walking.target_dof, walking.excitation_dofs, walking.excitation_labels
    system = modal_system(
        modes,
        [*wheels, head],
        [(head, "displacement"), (head, "velocity"), (head, "acceleration"), *[(w, "displacement") for w in wheels], *[(w, "velocity") for w in wheels]],
        input_labels=[*names, TARGET],
        output_labels=[TARGET, TARGET, TARGET, *names, *names],
    )
    k = find_head_mode(modes, head)
    dominant = int(np.argmax(np.abs(modes.participation[:, k])))
    description = walking.model.describe(walking.assembly, modes_u.shapes[:, dominant], float(modes_u.frequency[dominant]))
    target = TargetMode(k, complex(modes.poles[k]), modal_mass(modes.poles[k], modes.at([head])[0, k]), description)
    return WalkingStudy(walking, damping, modes, system, target, label or walking.label)


# ---------------------------------------------------------------------------------------------
# Design


@dataclass(frozen=True, eq=False)
class AbsorberDesign:
    """An optimised absorber and the evidence for it.

    Attributes
    ----------
    absorber
        The optimum (k_a, c_a) for ``m_a`` (refined from the best grid point).
    den_hartog
        Den Hartog's single-DOF optimum from the head mode's effective mass.
    map
        The objective on the ``k_a × c_a`` grid (Figure 9a).
    transfer
        The structure's transfer functions on a fine grid of the band (Figure 9b).
    band
        The objective's frequency band (Hz).
    peak_before, peak_after
        Largest summed wheel→head inertance in the band without / with the absorber (m/s²/N).
    objective_before, objective_after
        The objective (sum of the resonance peaks).
    split
        The two poles that carry the absorber's motion (rad/s), by frequency.
    mass_fraction
        ``m_a`` over the mass it was taken from (the reference mass by default).
    """

    study: WalkingStudy
    absorber: Absorber
    den_hartog: DenHartog
    map: ObjectiveMap
    transfer: HeadTransfer
    band: tuple[float, float]
    peak_before: float
    peak_after: float
    objective_before: float
    objective_after: float
    split: np.ndarray
    mass_fraction: float

    @property
    def peak_reduction(self) -> float:
        return self.peak_before / self.peak_after

    def inertance(self, absorber: Absorber | None = None) -> np.ndarray:
        """Summed wheel→head inertance on :attr:`transfer`'s grid, with ``absorber`` (default the design's)."""
        a = self.absorber if absorber is None else absorber
        return coupled_response(self.transfer, a.mass, a.stiffness, a.damping)["inertance"]


def default_band(target_frequency: float, reference: Reference | None = None) -> tuple[float, float]:
    """The objective band (Hz): the reference's band around its target mode (``band_hz``,
    ``target_hz`` of the model file's ``[absorber.reference]``) scaled to the model's target mode,
    else :data:`DEFAULT_BAND_RATIO` × the target mode's frequency."""
    if reference is not None and reference.band_hz is not None and reference.target_hz is not None:
        r = target_frequency / reference.target_hz
        return (reference.band_hz[0] * r, reference.band_hz[1] * r)
    return (DEFAULT_BAND_RATIO[0] * target_frequency, DEFAULT_BAND_RATIO[1] * target_frequency)


def design_absorber(
    study: WalkingStudy,
    *,
    mass_fraction: float = 0.01,
    total_mass: float | None = None,
    band: tuple[float, float] | None = None,
    grid: tuple[int, int] = (100, 100),
    stiffness_range: tuple[float, float] = (0.4, 2.5),
    damping_range: tuple[float, float] = (0.1, 5.0),
    map_points: int = 400,
    fine_points: int = 4000,
) -> AbsorberDesign:
    """Optimise ``k_a`` and ``c_a`` of an absorber of ``mass_fraction × total_mass`` at the head.

    Parameters
    ----------
    study
        The model (:func:`walking_study`).
    mass_fraction, total_mass
        ``m_a = mass_fraction × total_mass`` (kg); ``total_mass`` defaults to
        :attr:`WalkingStudy.reference_mass` (the model file's ``reference_mass``, else the model's mass).
    band
        Objective band (Hz); default :func:`default_band` (Rollo: the paper's 2–6 Hz scaled to the
        head mode, ``(2, 6) × f_head / 4.1 Hz``: the band holds the head resonance as in the paper).
    grid, stiffness_range, damping_range
        The map: ``grid[0]`` stiffnesses geometrically spaced over ``stiffness_range × k_DH``,
        ``grid[1]`` dampings over ``damping_range × c_DH`` (Den Hartog's values).
    map_points, fine_points
        Frequency lines in the band for the map and for the refined optimum.
    """
    if not 0 < mass_fraction < 1:
        raise InputError(f"mass_fraction must lie in (0, 1); got {mass_fraction}", field="mass_fraction")
    m_tot = study.reference_mass if total_mass is None else float(total_mass)
    m_a = mass_fraction * m_tot
    target = study.target
    if band is None:
        band = default_band(target.frequency, read_reference(study.walking.declaration.reference, file=study.walking.model.file))
    band = (float(band[0]), float(band[1]))
    if not 0 < band[0] < target.frequency < band[1]:
        warnings.warn(f"the band {band[0]:.3g}–{band[1]:.3g} Hz does not hold the head mode ({target.frequency:.3g} Hz)", ModalcorrWarning, stacklevel=2)
    dh = den_hartog(m_a, target.modal_mass, target.frequency)
    k_grid = dh.absorber.stiffness * np.geomspace(*stiffness_range, grid[0])
    c_grid = dh.absorber.damping * np.geomspace(*damping_range, grid[1])
    wheels = study.walking.excitation_labels
    coarse = head_transfer(study.system, np.linspace(*band, map_points), wheels=wheels)
    omap = objective_map(coarse, m_a, k_grid, c_grid)
    fine = head_transfer(study.system, np.linspace(*band, fine_points), wheels=wheels)
    absorber, value = optimise_absorber(fine, m_a, omap.best)
    omap = replace(omap, optimum=(absorber.stiffness, absorber.damping), optimum_value=value)
    before = np.abs(fine.inertance)
    after = np.abs(coupled_response(fine, m_a, absorber.stiffness, absorber.damping)["inertance"])
    coupled = couple_absorber(study.system, absorber)
    split = split_poles(coupled, wheels=wheels)
    return AbsorberDesign(
        study, absorber, dh, omap, fine, band, float(before.max()), float(after.max()),
        float(resonance_sum(before, refine=True)), value, split, m_a / m_tot,
    )


# ---------------------------------------------------------------------------------------------
# Walking with and without the absorber


@dataclass(frozen=True, eq=False)
class WalkComparison:
    """The mission simulated without (``before``) and with (``after``) the absorber; ``feet``:
    the excitation inputs by foot."""

    forces: PiecewiseLinear
    before: Response
    after: Response | None
    feet: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def rms_before(self) -> float:
        return rms(self.before.get(TARGET, "acceleration"))

    @property
    def rms_after(self) -> float:
        if self.after is None:
            raise InputError("no absorber was simulated", field="absorber")
        return rms(self.after.get(TARGET, "acceleration"))

    @property
    def stroke_max(self) -> float:
        """Largest absorber spring elongation |x_a − x_z| (m)."""
        return float(np.max(np.abs(self.after.get("stroke", "displacement")))) if self.after is not None else 0.0

    def wheel_difference(self) -> dict[str, np.ndarray]:
        """Excitation-point displacement with minus without the absorber (m), per point (Rollo: per wheel)."""
        return {w: self.after.get(w, "displacement") - self.before.get(w, "displacement") for points in self.feet.values() for w in points}

    @property
    def locomotion_change(self) -> float:
        """Largest |wheel displacement difference| over the wheels and the mission (m)."""
        if self.after is None:
            return 0.0
        return float(max(np.max(np.abs(d)) for d in self.wheel_difference().values()))


def walk(
    study: WalkingStudy,
    absorber: Absorber | None = None,
    *,
    forces: PiecewiseLinear | None = None,
    mission: Mission | None = None,
    dt: float = 0.002,
) -> WalkComparison:
    """Simulate the mission (default :attr:`WalkingStudy.mission`) on ``study`` without and with ``absorber``.

    ``forces`` default to :func:`~correlation.absorber.walking.mission_forces` calibrated on
    ``study`` without the absorber; pass the forces of another model to drive a different robot
    with the same motor torques (the paper's Figure 11a comparison, the proof on the truth).
    """
    mission = study.mission if mission is None else mission
    F = mission_forces(study.system, mission, feet=study.feet) if forces is None else PiecewiseLinear(forces.time, forces.values, study.system.inputs)
    duration = max(mission.duration, float(F.time[-1]))
    before = simulate(study.system, F, duration=duration, dt=dt)
    after = None
    if absorber is not None:
        coupled = couple_absorber(study.system, absorber)
        after = simulate(coupled, PiecewiseLinear(F.time, F.values, coupled.inputs), duration=duration, dt=dt)
    return WalkComparison(F, before, after, study.feet)


# ---------------------------------------------------------------------------------------------
# Constraints (paper, Section 2.1 and 4.2)


def centre_of_gravity(walking: WalkingModel) -> tuple[float, np.ndarray]:
    """Total mass (kg) and centre of gravity (m) from the global mass matrix (exact for
    consistent beam masses: the rigid-body first moments)."""
    s = walking.model.structure
    Mg = walking.mass()
    N = Mg.shape[0]
    xyz = s.coords
    trans = [np.zeros(N) for _ in range(3)]
    for a in range(3):
        trans[a][a::6] = 1.0
    # rotation θ about axis z: u_x = −θ y, u_y = θ x, rz = 1 (and about x: u_y = −θ z, u_z = θ y, rx = 1)
    rot_z = np.zeros(N)
    rot_z[0::6], rot_z[1::6], rot_z[5::6] = -xyz[:, 1], xyz[:, 0], 1.0
    rot_x = np.zeros(N)
    rot_x[1::6], rot_x[2::6], rot_x[3::6] = -xyz[:, 2], xyz[:, 1], 1.0
    m = float(trans[0] @ (Mg @ trans[0]))
    y_from_x = -float(trans[0] @ (Mg @ rot_z)) / m  # Σ m y
    x_from_y = float(trans[1] @ (Mg @ rot_z)) / m  # Σ m x
    z_from_y = -float(trans[1] @ (Mg @ rot_x)) / m  # Σ m z
    return m, np.array([x_from_y, y_from_x, z_from_y])


@dataclass(frozen=True)
class Constraints:
    """The admissible-modification constraints and where the design stands (SI units). A limit
    the model file does not declare is None, and its ``*_ok`` is None: not judged."""

    added_mass: float
    total_mass: float
    mass_fraction: float
    mass_limit: float | None
    cog_height_before: float
    cog_height_after: float
    cog_rise_limit: float | None
    stroke: float
    stroke_limit: float | None
    locomotion_change: float
    locomotion_limit: float

    @property
    def cog_rise(self) -> float:
        return self.cog_height_after - self.cog_height_before

    @property
    def mass_ok(self) -> bool | None:
        return None if self.mass_limit is None else self.mass_fraction <= self.mass_limit * (1 + 1e-12)

    @property
    def cog_ok(self) -> bool | None:
        return None if self.cog_rise_limit is None else self.cog_rise <= self.cog_rise_limit

    @property
    def stroke_ok(self) -> bool | None:
        return None if self.stroke_limit is None else self.stroke <= self.stroke_limit

    @property
    def locomotion_ok(self) -> bool:
        return self.locomotion_change <= self.locomotion_limit

    @property
    def all_ok(self) -> bool:
        """Every declared limit met (the undeclared ones are not judged)."""
        return all(v is not False for v in (self.mass_ok, self.cog_ok, self.stroke_ok, self.locomotion_ok))


def check_constraints(
    design: AbsorberDesign,
    comparison: WalkComparison,
    *,
    absorber_height: float | None = None,
    mass_limit: float | None = None,
    cog_rise_limit: float | None = None,
    stroke_limit: float | None = None,
    locomotion_limit: float | None = None,
    total_mass: float | None = None,
    mission: Mission | None = None,
) -> Constraints:
    """The added mass (fraction of the total), the centre of gravity's rise (m) and the absorber's
    stroke (m) against the limits given, else those of the model file's ``[absorber]`` ``limits``
    (Rollo: the paper's 1 %, 3 cm, 3 mm, Sections 2.1 and 4.3), else not judged; the locomotion
    unchanged (default limit: 1 % of the mission's distance).

    ``absorber_height`` (m above the floor) defaults to the target point's (Rollo: the beam axis,
    an upper bound for a box hung under the beam); ``total_mass`` (kg, the mass limit's reference) to the
    mass the design's ``m_a`` was taken from.
    """
    walking = design.study.walking
    m, cog = centre_of_gravity(walking)
    m_tot = design.absorber.mass / design.mass_fraction if total_mass is None else float(total_mass)
    y_a = walking.model.point(walking.declaration.target).coords[1] if absorber_height is None else float(absorber_height)
    m_a = design.absorber.mass
    after = (m * cog[1] + m_a * y_a) / (m + m_a)
    mission = design.study.mission if mission is None else mission
    distance = max(float(v[-1]) for v in mission.targets().values())
    loco_limit = 0.01 * distance if locomotion_limit is None else float(locomotion_limit)
    declared = walking.declaration.limits or {}
    pick = lambda given, key: float(given) if given is not None else (float(declared[key]) if key in declared else None)
    mass_limit, cog_rise_limit, stroke_limit = pick(mass_limit, "mass_fraction"), pick(cog_rise_limit, "cog_rise"), pick(stroke_limit, "stroke")
    return Constraints(
        m_a, m_tot, m_a / m_tot, mass_limit, float(cog[1]), float(after), cog_rise_limit,
        comparison.stroke_max, stroke_limit, comparison.locomotion_change, loco_limit,
    )


# ---------------------------------------------------------------------------------------------
# Proof on the truth


def truth_study(
    campaign: Any = None,
    *,
    wheel_c: float,
    keep_alpha: bool = False,
    count: int = 20,
    basis: int = 60,
) -> WalkingStudy:
    """The campaign's truth ("the real robot") on the floor, as a :class:`WalkingStudy`.

    The campaign's effects are applied to its model in the service configuration the model file
    declares (``[absorber]``; band effects, which have no meaning on the floor, are dropped). Damping: the campaign's β, its
    localised dampers and region damping, and the wheel contacts at ``wheel_c`` (the campaign
    declares no floor contact; design and truth share the contact model). The campaign's α is
    dropped on the floor like the design's (a dashpot to the ground), unless ``keep_alpha``.
    Never use this to *design*: it is the truth.
    """
    from correlation.virtual.campaign import load_campaign
    from correlation.virtual.effects import BandStiffness, apply_effects

    camp = load_campaign(campaign) if campaign is None or not hasattr(campaign, "effects") else campaign
    declared = read_absorber_declaration(camp.model_file)
    if declared is None:
        raise InputError("the campaign's model file declares no [absorber] table", file=str(camp.model_file), field="absorber")
    nominal = load_model(camp.model_file, config=declared.configuration)
    effects = [e for e in camp.effects if not isinstance(e, BandStiffness)]
    truth = apply_effects(nominal, effects, rayleigh=camp.rayleigh)
    alpha, beta = camp.rayleigh
    damping = WalkingDamping(alpha if keep_alpha else 0.0, beta, wheel_c, name=f"truth of {camp.name}")
    return walking_study(walking_model(truth, label=f"truth: {camp.name}"), damping, count=count, basis=basis)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """An absorber on a model it may not have been designed on."""

    study: WalkingStudy
    absorber: Absorber
    band: tuple[float, float]
    peak_before: float
    peak_after: float
    split: np.ndarray
    comparison: WalkComparison

    @property
    def peak_reduction(self) -> float:
        return self.peak_before / self.peak_after

    @property
    def rms_before(self) -> float:
        return self.comparison.rms_before

    @property
    def rms_after(self) -> float:
        return self.comparison.rms_after


def evaluate(
    study: WalkingStudy,
    absorber: Absorber,
    *,
    band: tuple[float, float],
    forces: PiecewiseLinear,
    points: int = 4000,
    dt: float = 0.002,
    mission: Mission | None = None,
) -> Evaluation:
    """Peak reduction of the summed wheel→head inertance in ``band`` and the head RMS on the
    mission driven by ``forces`` (the designer's motor torques), with ``absorber`` on ``study``."""
    wheels = study.walking.excitation_labels
    transfer = head_transfer(study.system, np.linspace(*band, points), wheels=wheels)
    before = np.abs(transfer.inertance)
    after = np.abs(coupled_response(transfer, absorber.mass, absorber.stiffness, absorber.damping)["inertance"])
    split = split_poles(couple_absorber(study.system, absorber), wheels=wheels)
    comparison = walk(study, absorber, forces=forces, mission=mission, dt=dt)
    return Evaluation(study, absorber, band, float(before.max()), float(after.max()), split, comparison)
