"""Which effect: evidence, stepwise selection coarse to fine, the backward check, "unexplained",
and candidates the data cannot tell apart.

**Evidence.** Each model class (the nominal with Rayleigh damping, plus a set of candidate
effects) is scored by its Laplace-approximated log evidence (Beck & Yuen 2004; Mthembu et al.
2011; :class:`~correlation.diagnose.fit.Fit`): the best robust log-likelihood minus an Occam
factor ``log(prior width / posterior width)`` per parameter. We use it rather than BIC because
the observations are heterogeneous (frequencies known to 1e-4, damping to a few %, shapes and
participation in between) and the candidates' parameters are pinned by the data to very
different degrees: BIC charges every parameter ``½ ln n`` whatever the data say about it, while
the evidence charges each parameter what it actually costs — the log ratio of its physical prior
range to the width the data leave it — and it needs nothing beyond the Jacobian the fit already
has. BIC is reported beside it.

**Coarse to fine.** The prior probability of "one more effect" is shared equally among the
levels present in the library (whole structure, groups of like parts, one part, a point, the
test chain), then equally among the candidates of a level: a candidate's prior log odds are
``−ln(n_levels · n_in_its_level)``. A candidate enters if its log-evidence gain plus these prior
log odds reach ``ln(odds)`` (posterior odds 20 by default), and the best by that sum is taken:
when a group and one of its members explain the gap alike, the group (a level with fewer
candidates) wins, and a member is added afterwards only where the evidence says the members
differ (its own gain beside the group's effect).

**Groups after the selection** (:func:`merge_members`). The forward steps can still end on
members: the group was not among the first step's fits (its coarse screen ranked it low), or
noise let one side alone buy more than the group, after which the group cannot enter beside a
member that shares its parts (one joint twice). So once the steps and the backward check end,
every group of the library that holds selected effects of its type as its members (one hip's
joint, or both ankles'; model-file groups, sets and mirror pairs alike, :func:`.library.acts_on`)
is fitted in their place, one parameter for n, with the same priors, and the members stay only
if the posterior odds say so: splitting must gain ``Σ needed[member] − needed[group]`` of log
evidence (about one entry for two members, about nothing for one — the better of the two).
Seed 21's case 40 as drawn at commit a9ed609 (both hips' joints at 5542 N·m/rad, the group not
screened in) was one hip at 2719; it is now the group at 5458. The other way
(:func:`split_groups`): a selected group is fitted with its members in its place (one alone, or
two apart), and they replace it where the odds and the test say they differ — a group that
entered first cannot otherwise be split, its members sharing its parts (one ankle's joint at
646 N·m/rad read as both ankles' at 1260).

**Stepwise selection.** Starting from the null model, every remaining candidate is added in turn
and fitted together with the effects already chosen (and α, β) — at the first step those a
coarse screen finds most promising, plus the best few of every level (the prior is shared among
the levels, so is the first step's fitting: :func:`screened_pool`; a sensor's mass whose coarse
grid rotates a close pair of modes off their pairing was ranked 36th of 76 and never fitted). A fit that ends on its prior's
bound is not accepted (an implausibly large effect: a sign of something outside the library),
nor one that ends at its null (its predictions within one standard deviation per mode of the
model without it: a rigid "flexible joint", a zero damper). At most ``max_effects`` effects.

**Hypotheses of several parameters.** A candidate with companions (a resonator: its mass, its
tuning, :mod:`.subsystem`) enters a trial with them (companions first, the candidate last, started
where its own fit put them, with no grid search), and leaves the model with them; its prior is
the candidate's. Such candidates are few (one per lone test mode) and are always fitted, never
screened out: the evidence they carry (a test mode no other model pairs) is invisible to a
first-order screen.

**Backward check.** Once the forward steps end, each selected effect is taken out of the final
model and the rest re-fitted: an effect whose removal costs less evidence than its entry
threshold is dropped (the others explain what it did), and the check repeats.

**Unexplained.** After the selection, the final model's robust misfit per test mode is compared
with the null distribution of that statistic (calibrated on null campaigns,
``benchmarks/calibrate_noise.py``): above ``unexplained_misfit`` the gap is reported as not
explained by the library, with the modes and residual kinds that carry it, and the effects found
are reported as the nearest candidates rather than as the explanation.

**Indistinguishable candidates.** Two candidates the data cannot tell apart predict the test
modes within the measurement uncertainty of each other: at each step, an alternative whose log
evidence is within ``margin`` of the chosen one and whose fitted predictions differ from the
chosen one's by less than one standard deviation per mode on average is listed beside it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Collection, Mapping, Sequence

import numpy as np
from scipy import stats

from correlation.distributed import map_tasks
from ema.threads import serial_blas

from .engine import RITZ_TOLERANCE, Engine
from .fit import SCALE_TYPES as _SCALES
from .fit import SCHEDULE, Fit, fit_effects, profile_base, profile_gain, profiled
from .library import LEVELS, MERGEABLE_TYPES, Candidate, acts_on
from .localize import channel_gains
from .observations import Observations
from .residuals import Residuals, pair_prediction, residuals

__all__ = ["SelectionSettings", "Step", "Selection", "select_effects", "prediction_distance", "score_test", "profile_gain", "goodness_of_fit",
           "sensitivity_vectors", "sensitivity_aliases", "prior_log_odds", "backward_check", "Merge", "merge_members", "Split", "split_groups",
           "screened_pool", "pairing_only", "clustering_gain", "NUMERICAL_FAILURES", "frequency_tail"]

#: The failures of a candidate's fit that leave the candidate out (said in the notes): numerical
#: trouble only — anything else is a bug and surfaces.
NUMERICAL_FAILURES: tuple[type[BaseException], ...] = (ArithmeticError, np.linalg.LinAlgError)
#: How many times finer than an effect's grid a companion with no start is searched (a
#: resonator's tuning from 2 % of the band's top to the top: 4 × 9 points, 12 % apart — its
#: effect on a mode changes sign as the tuning crosses the mode's frequency).
COMPANION_GRID = 4


@dataclass(frozen=True)
class SelectionSettings:
    """Settings of the stepwise selection (see the module notes).

    Attributes
    ----------
    odds
        Posterior odds an added effect must reach (with the prior shared among the levels and
        the candidates of each level).
    max_effects
        Largest number of effects selected.
    unexplained_misfit, unexplained_kind, unexplained_gain
        The final model's goodness of fit: the gap is unexplained if its robust misfit per test
        mode exceeds ``unexplained_misfit``, or that of one kind (frequency, damping, shape,
        participation) exceeds its entry of ``unexplained_kind``, or a sensor's median
        participation ratio test/model is off by more than ``unexplained_gain`` in log (a
        calibration error, :func:`~correlation.diagnose.localize.channel_gains`). Defaults: 1.2 ×
        the largest value the true models (true effects and test fault, no selection) leave on 32
        calibration campaigns of the widened generator, seed 9001 (``benchmarks/calibrate_unexplained.py``:
        24.7; 5.07, 6.48, 5.71, 7.65); the gain's 0.05 is kept from issue 7's calibration, above the
        0.017 these cases leave (1.2 × would be 0.020).
    few_modes_alpha, few_modes_k, few_modes_overlap
        The few-mode test (:func:`frequency_tail`): the final model leaves a gap unexplained
        when the frequency residuals of its ``k`` (2 … ``few_modes_k``) worst paired modes are
        together less probable than ``few_modes_alpha`` under the noise model's own Student-t
        (ν), the multiplicity of the modes and of the ``k`` tried taken into account: a gap
        carried by a few modes, which the means above average away (an extra body whose own
        modes are unseen; half of a part changed, read as the whole part). A model with
        selected effects is tested on its resolved modes only, those of modal overlap M (the
        observations' ``overlap``) below ``few_modes_overlap``: on the true models of the 144
        in-library cases of calibration seeds 11, 13 and 21 (``benchmarks/calibrate_unexplained.py
        --n 48``), the frequency residuals of a fitted model's modes of M < 2.5 follow the
        Student-t in the tail (1.5 % beyond 4 σ, t₄ 1.6 %; 0.7 % beyond 6 σ, t₄ 0.4 %) and those
        of M ≥ 2.5 do not (6.3 % and 2.6 %: the dense, heavily damped band, whose close poles
        the identification mixes once effects rearrange it — the nulls' M ≥ 2.5 modes stay
        within the Student-t, none of 87 beyond 4 σ). On every mode the test called 7 of the
        117 fitted true models a gap (6.0 %; calibration seed 21's cases 6, 9 and 59 among
        them), on the resolved ones 1 (0.9 %, seed 13's case 56, P 0.0055); the nominal is
        tested on every mode (0 of the 27 nulls called a gap).
    margin
        Log-evidence margin within which an alternative may be indistinguishable.
    distinct
        Mean squared prediction difference per mode (in standard deviations) below which two
        fitted candidates are indistinguishable, and below which an effect is at its null.
    grid_points
        Grid points of a new effect's parameter search.
    refine
        How many of each step's best trials are checked against the sparse eigen-solution (and
        re-fitted in an enriched Ritz space when it is off by more than ``RITZ_TOLERANCE``).
    screen, first_screen
        At step k ≥ 2, only the candidates with the ``screen/(k−1)`` (at least 2) largest
        misfit reductions at the current model — the larger of a coarse grid over their range
        (:func:`profile_gain`, for large changes) and the score test (:func:`score_test`, for
        small ones) — and as many of the best of the first step are fitted; at the first step
        the ``first_screen`` best by the same screen (0: every candidate), and at the first
        step also the ``per_level`` best of each level (:func:`screened_pool`).
    backward
        Run the backward check (see the module notes).
    merge
        Report selected members of a group as the group unless the evidence says they differ
        (:func:`merge_members`), and a selected group as its members where it says they do
        (:func:`split_groups`).
    """

    odds: float = 20.0
    max_effects: int = 6
    unexplained_misfit: float = 29.6
    unexplained_kind: tuple[float, float, float, float] = (6.1, 7.8, 6.9, 9.2)
    unexplained_gain: float = 0.05
    few_modes_alpha: float = 0.01
    few_modes_k: int = 5
    few_modes_overlap: float = 2.5
    margin: float = 6.0
    distinct: float = 1.0
    grid_points: int = 9
    screen: int = 6
    first_screen: int = 24
    refine: int = 3
    per_level: int = 3
    backward: bool = True
    merge: bool = True

    def entry(self, prior_log_odds: float) -> float:
        """The log-evidence gain a candidate with these prior log odds needs."""
        return math.log(self.odds) - prior_log_odds


def prior_log_odds(candidates: Sequence[Candidate]) -> dict[str, float]:
    """Each candidate's prior log odds of being the one more effect: the prior shared equally
    among the levels present, then among the candidates of each level."""
    by_level: dict[str, int] = {}
    for c in candidates:
        by_level[c.level] = by_level.get(c.level, 0) + 1
    n_levels = max(len(by_level), 1)
    return {c.name: -math.log(n_levels * by_level[c.level]) for c in candidates}


@dataclass(frozen=True, eq=False)
class Step:
    """One step of the selection: the model it starts from, every trial, the best and whether it
    was accepted (``gain`` is the best trial's log-evidence gain over ``base``, ``needed`` the
    gain its prior asked for)."""

    base: Fit
    trials: tuple[Fit, ...]
    best: int
    gain: float
    accepted: bool
    reason: str
    indistinguishable: tuple[tuple[int, float, float], ...] = ()
    needed: float = 0.0

    @property
    def chosen(self) -> Fit:
        return self.trials[self.best]

    def new_candidate(self, k: int) -> Candidate:
        return self.trials[k].effects[-1][0]


@dataclass(frozen=True, eq=False)
class Merge:
    """Selected members of one group reported as the group (:func:`merge_members`): ``members``
    with their values fitted apart, the log evidence splitting the group into them gains
    (``split_gain``) and what the split needed (``needed``), the group's evidence gain in the
    final model (``gain``: what taking it out costs), the step its first member entered, and
    the prediction distance between the model with the members and the one with the group
    (``distance``, mean squared standard deviations per mode, :func:`prediction_distance`):
    below the selection's ``distinct`` the test cannot tell them apart."""

    group: str
    members: tuple[tuple[str, float], ...]
    split_gain: float
    needed: float
    gain: float
    step: int
    distance: float = math.inf


@dataclass(frozen=True, eq=False)
class Split:
    """A selected group replaced by its members (:func:`split_groups`): ``members`` with their
    values, the log evidence the split gained (``gain``) and what it needed (``needed``), the
    step the group entered."""

    group: str
    members: tuple[tuple[str, float], ...]
    gain: float
    needed: float
    step: int


@dataclass(frozen=True, eq=False)
class Selection:
    """The outcome of :func:`select_effects`.

    Attributes
    ----------
    null
        The nominal model with Rayleigh damping fitted.
    steps
        Every step, the last one being the first not accepted (or the ``max_effects``-th).
    final
        The model with the accepted effects (after the backward check).
    verdict
        ``"no significant gap"``, ``"explained"`` or ``"unexplained"``.
    threshold
        The log-evidence gain an effect of the most numerous level needed.
    misfit_null, misfit_final
        Robust misfit per test mode of the null and the final model.
    elapsed_s
        Time spent.
    removed
        Effects the backward check took out, ``(name, evidence its removal cost, needed)``.
    failures
        Candidates whose fit failed numerically, ``(name, error text)``.
    merged
        Members reported as their group (:func:`merge_members`).
    split
        Groups replaced by their members (:func:`split_groups`).
    """

    null: Fit
    steps: tuple[Step, ...]
    final: Fit
    verdict: str
    threshold: float
    misfit_null: float
    misfit_final: float
    settings: SelectionSettings = field(default_factory=SelectionSettings)
    elapsed_s: float = 0.0
    fit_check: dict = field(default_factory=dict)
    removed: tuple[tuple[str, float, float], ...] = ()
    failures: tuple[tuple[str, str], ...] = ()
    needed: Mapping[str, float] = field(default_factory=dict)
    merged: tuple[Merge, ...] = ()
    split: tuple[Split, ...] = ()

    @property
    def selected(self) -> tuple[tuple[Candidate, float], ...]:
        return self.final.effects

    @property
    def ranking(self) -> tuple[Fit, ...]:
        """The first step's trials by decreasing log evidence (every candidate alone)."""
        if not self.steps:
            return ()
        return tuple(sorted(self.steps[0].trials, key=lambda f: -f.log_evidence))


def prediction_distance(a: Fit, b: Fit) -> float:
    """Mean squared difference per test mode of two fits' normalised residuals (frequency, damping,
    shape, participation), i.e. of their predictions in units of the measurement uncertainty."""
    ra, rb = a.residuals.raw, b.residuals.raw
    both = ~(np.isnan(ra).any(axis=1) | np.isnan(rb).any(axis=1))
    if not both.any():
        return math.inf
    d = ra[both] - rb[both]
    # shape and participation residuals are magnitudes: their difference bounds the distance below
    return float(np.sum(d**2) / max(both.sum(), 1))


def _small_steps(cand: Candidate) -> list[float]:
    """Small steps of a candidate from its null value (the score test's and the sensitivity
    vectors')."""
    if cand.type in _SCALES:
        return [cand.null * 1.01]
    if cand.type == "spires":
        return [g for g in cand.grid if abs(g - cand.null) <= 0.5 + 1e-9]
    if cand.scale == "grid":
        return list(cand.grid)
    if cand.type == "joint":
        return [cand.upper]
    if cand.type == "damper":
        return [cand.lower * 5.0]
    return [cand.lower]


def score_base(obs: Observations, current: Fit) -> Residuals:
    """``current``'s residuals as :func:`score_test` measures every candidate's step from (the
    standard deviations widened, its pairing held): the same for every candidate of a screen."""
    return residuals(obs.with_scale(SCHEDULE[0]), current.prediction, modes=current.residuals.modes, pairs=current.residuals.pairs)


def score_test(engine: Engine, obs: Observations, current: Fit, cand: Candidate, *, modes: Sequence[int] | None = None,
               base: Residuals | None = None) -> float:
    """Rao's score statistic of adding ``cand`` to ``current``: ``(gᵀr)²/(gᵀg)`` with ``g`` the
    change of the residuals for a small step of the candidate from its null value (one-sided for
    effects that cannot be negative: a mass, a damper, a lossy region, a joint's compliance),
    with the standard deviations widened as at the start of a fit's continuation (×25; the
    robust likelihood is in its tails at a gap of several standard deviations, where first-order
    sensitivities say nothing: the statistic is right for small changes only). A sign or an
    axis is a jump, not a step: its statistic is the misfit reduction itself. ``base``:
    :func:`score_base` of ``current``, when already made."""
    wide = obs.with_scale(SCHEDULE[0])
    r0 = score_base(obs, current) if base is None else base
    best = 0.0
    for value in _small_steps(cand):
        pred = engine.predict(list(current.effects) + [(cand, value)], current.alpha, current.beta)
        r1 = residuals(wide, pred, modes=r0.modes, pairs=r0.pairs, clusters=r0.clusters)
        if cand.type in ("sensor_sign", "sensor_axis"):
            best = max(best, r0.chi2 - r1.chi2)
            continue
        g = r1.vector - r0.vector
        gg = float(g @ g)
        gr = float(g @ r0.vector)
        if gg <= 0:
            continue
        if cand.type in _SCALES:
            best = max(best, gr * gr / gg)
        elif gr < 0:  # one-sided: only a positive step is allowed, and it must lower the misfit
            best = max(best, min(gr * gr / gg, -2.0 * gr))
    return best


def _new_at_bound(fit: Fit) -> bool:
    """Whether the trial's new candidate, or one of its companions, ended on its prior's bound."""
    n = 1 + len(fit.effects[-1][0].companions)
    return any(fit.at_bound[-n:])


def _misfit(fit: Fit) -> float:
    return fit.chi2 / max(len(fit.residuals.modes), 1)


def _compatible(c: Candidate, chosen: Sequence[Candidate]) -> bool:
    """Whether ``c`` can join ``chosen``: not the same hypothesis, not a second value of one
    spring's spires, one joint's stiffness or one band, not two faults of one sensor's sign
    or axis, not an isotropic resonator beside another at its node."""
    for d in chosen:
        if d.name == c.name or d.name in {x.name for x in c.companions}:
            return False
        if c.type == d.type and c.type in ("bands", "spires", "joint") and set(c.members) & set(d.members):
            return False
        if {c.type, d.type} <= {"sensor_sign", "sensor_axis"} and c.sensor == d.sensor:
            return False
        if c.type == d.type == "resonator" and c.attachment.node == d.attachment.node and 3 in (len(c.directions), len(d.directions)):
            return False  # an isotropic resonator at a node is every direction's there
    return True


def _fit_trial(c: Candidate, *, engine: Engine, obs: Observations, chosen: Sequence[Candidate], current: Fit,
               modes: Sequence[int] | None, grid_points: int) -> Fit | str:
    """One step's trial: ``current``'s effects plus candidate ``c``, fitted (a pure function of
    its arguments, run here or on a Dask worker); the error text if its fit fails numerically
    (anything else is a bug and surfaces)."""
    bundle = list(c.companions) + [c]
    start = [v for _, v in current.effects] + [x.start() for x in bundle]
    # a hypothesis of several parameters starts where its own fit put it (no grid over one of
    # them) — but a companion with no start of its own (a resonator's tuning where no test
    # mode gives it) is searched on a grid COMPANION_GRID times as fine, the others held
    search = [len(chosen) + j for j, x in enumerate(c.companions) if x.initial is None] if c.companions else [len(chosen)]
    # a discrete parameter already chosen (spires) is searched on its grid again beside the new
    # effect: held, the value it took alone (absorbing what the new effect explains) stays
    search += [j for j, x in enumerate(chosen) if x.scale == "grid"]
    points = grid_points * COMPANION_GRID if c.companions and search else grid_points
    try:
        with serial_blas():  # one BLAS thread, here and on a worker: the same arithmetic
            return fit_effects(engine, obs, list(chosen) + bundle, start=start, search=search, alpha=current.alpha, beta=current.beta,
                               modes=modes, grid_points=points)
    except NUMERICAL_FAILURES as err:
        return f"{type(err).__name__}: {err}"


def _without(engine: Engine, obs: Observations, fit: Fit, k: int, modes: Sequence[int] | None) -> Fit | None:
    """``fit`` with its effect ``k`` (and its companions) taken out and the rest re-fitted (None if
    that fails numerically)."""
    out = {fit.effects[k][0].name} | {x.name for x in fit.effects[k][0].companions}
    rest = [c for c, _ in fit.effects if c.name not in out]
    start = [v for c, v in fit.effects if c.name not in out]
    try:
        with serial_blas():
            return fit_effects(engine, obs, rest, start=start, alpha=fit.alpha, beta=fit.beta, modes=modes, schedule=(4.0, 1.0))
    except NUMERICAL_FAILURES:
        return None


def _at_null(engine: Engine, obs: Observations, fit: Fit, k: int, settings: SelectionSettings, modes: Sequence[int] | None) -> bool:
    """Whether effect ``k`` of ``fit`` changes the predictions by less than ``distinct`` (mean
    squared standard deviations per mode): a rigid "flexible joint", a zero damper."""
    rest = [e for j, e in enumerate(fit.effects) if j != k]
    try:
        pred = engine.predict(rest, fit.alpha, fit.beta)
    except NUMERICAL_FAILURES:
        return False
    res = residuals(obs, pred, modes=modes, pairs=fit.residuals.pairs)
    other = replace(fit, residuals=res, prediction=pred)
    return prediction_distance(fit, other) < settings.distinct


def _common_chi2(fit: Fit, modes: set[int]) -> float:
    rows = [a for a, i in enumerate(fit.residuals.modes) if i in modes]
    return float(np.sum(fit.residuals.vector.reshape(-1, 4)[rows] ** 2))


def _adds_a_mode(trial: Fit) -> bool:
    """Whether ``trial``'s last effect adds a mode of its own (a resonator, or a candidate with
    companions): its evidence is a test mode newly paired, and its modes' indices shift."""
    return bool(trial.effects) and bool(trial.effects[-1][0].companions or trial.effects[-1][0].type == "resonator")


def pairing_only(current: Fit, trial: Fit) -> bool:
    """Whether a trial's whole gain is a test mode it newly pairs, with the modes both models
    pair fitting no better: a pairing artifact, not evidence of an effect. A test mode in a close
    model pair that the identification mixes (two model modes 0.03 Hz apart, identified as two
    poles 0.2 Hz apart with mixed shapes) may pair with neither model mode (MAC < ``min_mac``),
    and is charged as unpaired; a small change anywhere (a joint at 4e4 N·m/rad for a rigid
    one) rotates the pair's shapes past the threshold and buys the unpaired charge back while
    the other modes fit worse. An effect that adds a mode of its own (a resonator, whose
    evidence is exactly a lone mode paired) is not judged so."""
    if _adds_a_mode(trial):
        return False
    before, after = set(current.residuals.pairs), set(trial.residuals.pairs)
    fitted = set(trial.residuals.modes)
    new = (after - before) & fitted
    common = (before & after) & fitted
    # the artifact is one mixed mode (a pair's) against the many both models pair; a change that
    # brings more modes into the pairing's window than stay paired is a gap the current model
    # leaves too wide to pair (all springs × 1.52 moves every mode 23 %, past the 15 % window:
    # the nominal pairs none, and with no common mode "the others fit no better" held vacuously)
    if not new or len(new) >= len(common):
        return False
    return _common_chi2(trial, common) >= _common_chi2(current, common)


def backward_check(engine: Engine, obs: Observations, fit: Fit, needed: Mapping[str, float], *, modes: Sequence[int] | None = None,
                   progress: Callable[[str], None] | None = None) -> tuple[Fit, tuple[tuple[str, float, float], ...]]:
    """Take each effect of ``fit`` out in turn and re-fit the rest — a lone effect too: the
    effect whose 90 % interval holds its null (:meth:`.Fit.holds_null`), else the one whose
    removal costs the least evidence below what it needed to enter (``needed``: name →
    log-evidence gain; the cost without what only the close-mode clusters changing buys,
    :func:`clustering_gain`), is dropped, and the check repeats. Returns the final fit and the
    effects removed, ``(name, evidence its removal cost, needed)``."""
    say = progress or (lambda msg: None)
    removed: list[tuple[str, float, float]] = []
    while any(c.name in needed for c, _ in fit.effects):
        losses = []
        for k, (c, _) in enumerate(fit.effects):
            if c.name not in needed:  # a companion leaves with its candidate
                continue
            rest = _without(engine, obs, fit, k, modes)
            if rest is not None:
                cost = fit.log_evidence - rest.log_evidence - clustering_gain(obs, rest, fit)
                losses.append((not fit.holds_null(k), cost - needed[c.name], k, rest))
        if not losses:
            break
        off_null, margin, k, rest = min(losses, key=lambda t: t[:2])
        if off_null and margin >= 0:
            break
        name = fit.effects[k][0].name
        removed.append((name, float(margin + needed[name]), float(needed[name])))
        why = "its 90 % interval holds its null" if not off_null else f"it needed {needed[name]:.1f}"
        say(f"backward check: {name} taken out (its removal cost {margin + needed[name]:.1f}; {why})")
        fit = rest
    return fit, tuple(removed)


def _joined(a: Sequence[Sequence[int]], b: Sequence[Sequence[int]]) -> tuple[tuple[int, ...], ...]:
    """Two sets of close-mode clusters (model mode indices) joined: clusters that share a mode
    become one."""
    out: list[set[int]] = []
    for c in list(a) + list(b):
        g = {int(j) for j in c}
        for h in [h for h in out if h & g]:
            g |= h
            out.remove(h)
        out.append(g)
    return tuple(sorted(tuple(sorted(g)) for g in out))


def clustering_gain(obs: Observations, base: Fit, trial: Fit) -> float:
    """The part of ``trial``'s log-likelihood gain over ``base`` that is only the close-mode
    clusters changing (≥ 0): what comparing each model with the test under the clusters of
    both joined buys the base, less what it buys the trial.

    A cluster (:func:`.residuals.mode_clusters`) is a statement about the test — two model modes
    closer than it separates are compared as one subspace — decided by a threshold on the
    model's split: a pair just beyond it is charged each identified mixture's shape and
    participation in full, and any change that moves the split under it (a leg's mass
    × 0.9998, 1e-4 of a frequency) buys that charge back, a jump of the likelihood that no
    parameter's curvature sees (the 90 % interval then holds the null). Built on seed 21's
    null case 0 with noise seed 101: the model's modes 16/17 are clustered by every one of the
    first step's four best trials (χ² 98.8 → 73–75), the best an added mass at a foot at
    0.035 kg (gain 11.2 for 7.3 needed), two of the others with their 90 % interval at their
    null. An effect that adds a mode of its own (a resonator: the mode indices shift) is not
    judged so."""
    ca, cb = base.residuals.clusters, trial.residuals.clusters
    if set(ca) == set(cb) or base.prediction.frequency.size != trial.prediction.frequency.size:
        return 0.0
    if _adds_a_mode(trial):
        return 0.0
    joined = _joined(ca, cb)

    def bought(f: Fit) -> float:
        return max(0.0, f.chi2 - residuals(obs, f.prediction, modes=f.modes, clusters=joined).chi2)

    return max(0.0, (bought(base) - bought(trial)) / 2.0)


def _merge_options(model: Any, fit: Fit, candidates: Sequence[Candidate]) -> list[tuple[Candidate, list[int]]]:
    """The coarser candidates of the library that could stand for some of ``fit``'s effects:
    ``(group, indices)`` where the effects ``indices`` are every selected effect of the group's
    type that acts on part of it — each a proper, disjoint part, each at a finer level — and no
    other selected effect of that type overlaps it."""
    chosen = set(fit.names)
    parts = [acts_on(model, c) for c in fit.candidates]
    rank = {lv: k for k, lv in enumerate(LEVELS)}
    out = []
    for g in candidates:
        if g.type not in MERGEABLE_TYPES or g.name in chosen:
            continue
        whole = acts_on(model, g)
        same = [k for k, c in enumerate(fit.candidates) if c.type == g.type and parts[k] & whole]
        idx = [k for k in same if parts[k] < whole and rank[fit.candidates[k].level] > rank[g.level]]
        if not idx or len(idx) < len(same):
            continue
        if sum(len(parts[k]) for k in idx) == len(frozenset().union(*(parts[k] for k in idx))):
            out.append((g, idx))
    return out


def _enriched_fit(engine: Engine, obs: Observations, cands: Sequence[Candidate], start: Sequence[float], fit: Fit, modes: Sequence[int] | None, *,
                  search: Sequence[int] = (), schedule: Sequence[float] = (4.0, 1.0)) -> Fit:
    """``cands`` fitted from ``start`` (α, β from ``fit``), then re-fitted in a Ritz space enriched
    until it agrees with the sparse solution: the steps' best trials' accuracy, for a model made
    after the steps (a group in its members' place, or members in their group's)."""
    with serial_blas():
        out = fit_effects(engine, obs, cands, start=start, alpha=fit.alpha, beta=fit.beta, modes=modes, search=search, schedule=schedule)
        for _ in range(2):
            if engine.enrich(list(out.effects)) <= RITZ_TOLERANCE:
                break
            out = fit_effects(engine, obs, cands, start=[v for _, v in out.effects], alpha=out.alpha, beta=out.beta, modes=modes, schedule=(4.0, 1.0))
    return out


def merge_members(engine: Engine, obs: Observations, fit: Fit, candidates: Sequence[Candidate], needed: Mapping[str, float], *,
                  modes: Sequence[int] | None = None, steps: Mapping[str, int] | None = None,
                  progress: Callable[[str], None] | None = None) -> tuple[Fit, tuple[Merge, ...]]:
    """Coarse to fine, after the selection: each group of the library that holds selected
    effects of its type as its members (one ankle's joint, or both; one lower module, or both)
    is fitted in their place (one parameter for n) with the same priors, and the members stay
    only if the evidence says so — by the posterior odds the forward steps rank rivals with:
    splitting the group must gain at least the members' entries less the group's
    (``Σ needed[member] − needed[group]``; for two members about one entry, for one member
    about nothing: the better of the two). The forward steps can end on members when the group
    was not fitted at the first step (its screen ranked it low) or when noise lets one side alone
    buy more than the group, after which the group, sharing their parts, cannot enter: one hip's
    joint at half the stiffness reads as both hips', and two ankles fitted apart differ by their
    noise. Repeats while a group is preferred; returns the final fit and the merges."""
    say = progress or (lambda msg: None)
    steps = steps or {}
    model = engine.nominal
    merges: list[Merge] = []
    while True:
        best: tuple[float, Fit, Candidate, list[int], float] | None = None
        for g, idx in _merge_options(model, fit, candidates):
            members = [fit.effects[k] for k in idx]
            rest = [e for k, e in enumerate(fit.effects) if k not in idx]
            pos = sum(1 for k in range(idx[0]) if k not in idx)
            values = [v for _, v in members]
            if g.scale == "grid":
                start = min(g.grid, key=lambda x: abs(x - float(np.mean(values))))
            else:
                start = min(max(math.exp(float(np.mean([math.log(v) for v in values]))), g.lower), g.upper)
            cands = [c for c, _ in rest]
            cands.insert(pos, g)
            vals = [v for _, v in rest]
            vals.insert(pos, start)
            try:
                merged = _enriched_fit(engine, obs, cands, vals, fit, modes, search=[pos] if g.scale == "grid" else [])
            except NUMERICAL_FAILURES:
                continue
            if merged.at_bound[pos]:
                continue
            split = fit.log_evidence - merged.log_evidence
            need = float(sum(needed[c.name] for c, _ in members) - needed[g.name])
            if split < need and (best is None or split - need < best[0] - best[4]):
                best = (split, merged, g, idx, need)
        if best is None:
            break
        split, merged, g, idx, need = best
        members = tuple((fit.effects[k][0].name, float(fit.effects[k][1])) for k in idx)
        pos = merged.names.index(g.name)
        without = _without(engine, obs, merged, pos, modes)
        gain = merged.log_evidence - without.log_evidence if without is not None else math.nan
        merges.append(Merge(g.name, members, float(split), need, float(gain), min(steps.get(n, 0) for n, _ in members), prediction_distance(fit, merged)))
        say(f"{g.name} in place of {', '.join(n for n, _ in members)} (splitting gains {split:.1f} of log evidence, it needs {need:.1f})")
        fit = merged
    return fit, tuple(merges)


def _split_options(model: Any, fit: Fit, candidates: Sequence[Candidate], exclude: Collection[str] = ()) -> list[tuple[int, list[Candidate]]]:
    """The finer candidates that could stand for a selected group: ``(index, members)`` — each
    of the group's largest proper parts of its type at a finer level alone (one ankle's joint
    for both ankles'), and each disjoint pair of them that is all of it (both ankles' joints
    fitted apart); each compatible with the other selected effects; not the groups in
    ``exclude``."""
    chosen = set(fit.names)
    rank = {lv: k for k, lv in enumerate(LEVELS)}
    out = []
    for k, g in enumerate(fit.candidates):
        if g.type not in MERGEABLE_TYPES or g.name in exclude:
            continue
        whole = acts_on(model, g)
        rest = [c for j, c in enumerate(fit.candidates) if j != k]
        finer = [(c, acts_on(model, c)) for c in candidates
                 if c.type == g.type and c.name not in chosen and not c.companions and _compatible(c, rest)]
        finer = [(c, p) for c, p in finer if p and p < whole and rank[c.level] > rank[g.level]]
        top = [(c, p) for c, p in finer if not any(p < q for _, q in finer)]
        out += [(k, [c]) for c, _ in top]
        out += [(k, [a, b]) for i, (a, pa) in enumerate(top) for b, pb in top[i + 1:] if not pa & pb and pa | pb == whole]
    return out


def split_groups(engine: Engine, obs: Observations, fit: Fit, candidates: Sequence[Candidate], needed: Mapping[str, float], *,
                 modes: Sequence[int] | None = None, steps: Mapping[str, int] | None = None, exclude: Collection[str] = (),
                 distinct: float = 1.0, progress: Callable[[str], None] | None = None) -> tuple[Fit, tuple[Split, ...]]:
    """Coarse to fine, the other way: each selected group of a mergeable type is fitted with its
    members in its place (one member alone, or two that are all of it fitted apart,
    :func:`_split_options`), and the members replace it where the evidence says they differ —
    the split gains at least ``Σ needed[member] − needed[group]``, the posterior odds of
    :func:`merge_members` read the other way, and the test can tell the two models apart (their
    predictions ``distinct`` or more apart, :func:`prediction_distance`: of look-alikes the
    coarser is reported). Once a group has entered, its members share its
    parts and cannot enter beside it (one joint twice): one ankle's joint at 646 N·m/rad with
    the other rigid, read first as both ankles' at about twice that, stayed the group, which no
    forward step could split. Repeats while a split is preferred (a member may itself be a
    group; not the groups in ``exclude``: those :func:`merge_members` just preferred to their
    members); returns the final fit and the splits."""
    say = progress or (lambda msg: None)
    steps = steps or {}
    model = engine.nominal
    splits: list[Split] = []
    while True:
        best: tuple[float, Fit, int, list[Candidate], float, float] | None = None
        for k, members in _split_options(model, fit, candidates, exclude):
            g, value = fit.effects[k]
            cands = list(fit.candidates[:k]) + members + list(fit.candidates[k + 1:])
            vals = [v for _, v in fit.effects[:k]] + [value] * len(members) + [v for _, v in fit.effects[k + 1:]]
            pos = list(range(k, k + len(members)))
            try:
                # one member alone is searched over its range (one ankle for both is about half
                # the stiffness); two apart start at the group's value
                one = len(members) == 1
                split = _enriched_fit(engine, obs, cands, vals, fit, modes, search=pos if one else [], schedule=SCHEDULE if one else (4.0, 1.0))
            except NUMERICAL_FAILURES:
                continue
            if any(split.at_bound[j] for j in pos):
                continue
            gain = split.log_evidence - fit.log_evidence
            need = float(sum(needed[c.name] for c in members) - needed[g.name])
            if gain >= need and (best is None or gain - need > best[0] - best[4]) and prediction_distance(fit, split) >= distinct:
                best = (gain, split, k, members, need, value)
        if best is None:
            break
        gain, split, k, members, need, value = best
        g = fit.candidates[k]
        values = tuple((c.name, float(v)) for c, v in split.effects if c.name in {m.name for m in members})
        splits.append(Split(g.name, values, float(gain), need, steps.get(g.name, 0)))
        say(f"{', '.join(c.name for c in members)} in place of {g.name} (splitting gains {gain:.1f} of log evidence, it needs {need:.1f})")
        fit = split
    return fit, tuple(splits)


def screened_pool(order: Sequence[str], pool: Sequence[Candidate], n: int, per_level: int) -> list[Candidate]:
    """The candidates of ``pool`` a step fits: the ``n`` first of ``order`` (names, best first by
    the screen), and the ``per_level`` first of each level (the prior is shared among the
    levels: each level gets its share of the fits, so that a screen that ranks a level's
    candidates low — a sensor's mass whose coarse grid points rotate a close pair of modes off
    their pairing — does not leave the whole level unfitted)."""
    rank = {name: k for k, name in enumerate(order)}
    keep = set(order[:n])
    by_level: dict[str, list[Candidate]] = {}
    for c in sorted(pool, key=lambda c: rank.get(c.name, len(rank))):
        by_level.setdefault(c.level, []).append(c)
    for cs in by_level.values():
        keep |= {c.name for c in cs[:per_level]}
    return [c for c in pool if c.name in keep]


def _screened(engine: Any, obs: Any, current: Any, pool: Sequence[Candidate], modes: Any) -> list[str]:
    """The pool's names, best first by the larger of a coarse profile's gain (large changes) and
    the score test (small ones) at the current model: the screen before full fits."""
    # current's own residuals, the same for every candidate: made once
    profile0, score0 = profile_base(engine, obs, current, modes=modes), score_base(obs, current)
    scores = {c.name: max(profile_gain(engine, obs, current, c, modes=modes, base=profile0), score_test(engine, obs, current, c, modes=modes, base=score0))
              for c in pool}
    return sorted(scores, key=lambda n: -scores[n])

def select_effects(
    engine: Engine,
    obs: Observations,
    candidates: Sequence[Candidate],
    *,
    settings: SelectionSettings | None = None,
    modes: Sequence[int] | None = None,
    progress: Callable[[str], None] | None = None,
    client: Any = None,
) -> Selection:
    """Stepwise selection of effects by evidence, coarse to fine, with a backward check (see the
    module notes). With a Dask ``client`` (:func:`correlation.distributed.dask_client`) each
    step's candidate fits run on its workers, the engine sent once per step; the results are
    those of the serial run."""
    settings = settings or SelectionSettings()
    t0 = time.perf_counter()
    say = progress or (lambda msg: None)
    prior = prior_log_odds(candidates)
    needed = {name: settings.entry(lo) for name, lo in prior.items()}
    null = fit_effects(engine, obs, [], modes=modes)
    current = null
    chosen: list[Candidate] = []
    steps: list[Step] = []
    failures: list[tuple[str, str]] = []
    first_rank: list[str] = []
    for step in range(settings.max_effects):
        trials = []
        pool = [c for c in candidates if _compatible(c, chosen)]
        # hypotheses of several parameters are always fitted (see the module notes)
        always = {c.name for c in pool if c.companions}
        screenable = [c for c in pool if c.name not in always]
        if step == 0 and 0 < settings.first_screen < len(screenable):
            # the first step fits the candidates a coarse profile or the score test finds most
            # promising (a full fit costs ~10 times a coarse profile)
            kept = screened_pool(_screened(engine, obs, current, screenable, modes), screenable, settings.first_screen, settings.per_level)
            keep = {c.name for c in kept} | always
            pool = [c for c in pool if c.name in keep]
        if step > 0 and settings.screen > 0:
            n_keep = max(settings.screen // step, 2)
            keep = set(_screened(engine, obs, current, screenable, modes)[:n_keep]) | set(first_rank[:n_keep]) | always
            pool = [c for c in pool if c.name in keep]
        # a tqdm bar over the candidate fits when they run here (Dask has its own dashboard)
        fits = map_tasks(_fit_trial, pool, client=client, progress=client is None, shared={
            "engine": engine, "obs": obs, "chosen": tuple(chosen), "current": current, "modes": modes, "grid_points": settings.grid_points})
        for c, f in zip(pool, fits):
            if isinstance(f, str):  # a candidate whose fit fails numerically is left out, said
                if c.name not in [n for n, _ in failures]:
                    failures.append((c.name, f))
                say(f"candidate {c.name} left out: {f}")
                continue
            trials.append(f)
        if not trials:
            break
        gains = np.array([f.log_evidence - current.log_evidence for f in trials])
        # the best few are checked against the sparse eigen-solution and, where the Ritz model
        # is off, re-fitted in a space enriched with the exact modes (until it is not)
        odds = gains - np.array([needed[f.names[-1]] for f in trials])
        for k in list(np.argsort(-odds)[: settings.refine]):
            for _ in range(2):
                f = trials[k]
                err = engine.enrich(list(f.effects))
                if err <= RITZ_TOLERANCE:
                    break
                trials[k] = fit_effects(engine, obs, list(f.candidates), start=[v for _, v in f.effects], alpha=f.alpha, beta=f.beta, modes=modes,
                                        schedule=(4.0, 1.0))
            gains[k] = trials[k].log_evidence - current.log_evidence
        # what only the close-mode clusters changing buys is no evidence of an effect (below)
        clustered = np.array([clustering_gain(obs, current, f) for f in trials])
        gains -= clustered
        odds = gains - np.array([needed[f.names[-1]] for f in trials])
        if step == 0:
            first_rank = [trials[k].names[-1] for k in np.argsort(-odds)]
        admissible = [k for k, f in enumerate(trials) if not _new_at_bound(f)]
        order = sorted(admissible, key=lambda k: -odds[k])
        if not order:
            k = int(np.argmax(odds))
            steps.append(Step(current, tuple(trials), k, float(gains[k]), False, "every candidate's fit ends on its prior's bound", (), needed[trials[k].names[-1]]))
            break
        # the best that does not end at its null (a rigid joint, a zero damper is no effect)
        best = order[0]
        nulls, artifacts = [], []
        for k in order:
            if odds[k] < 0:
                best = k
                break
            if pairing_only(current, trials[k]):
                artifacts.append(trials[k].names[-1])
            elif trials[k].holds_null(len(trials[k].effects) - 1) or _at_null(engine, obs, trials[k], len(trials[k].effects) - 1, settings, modes):
                nulls.append(trials[k].names[-1])
            else:
                best = k
                break
        else:
            best = order[-1]
        need = needed[trials[best].names[-1]]
        accepted = bool(odds[best] >= 0) and trials[best].names[-1] not in nulls + artifacts
        reason = (f"log-evidence gain {gains[best]:.1f} {'≥' if odds[best] >= 0 else '<'} {need:.1f} needed"
                  + (f" (besides {clustered[best]:.1f} from close modes newly compared as one, not counted)" if clustered[best] > 0 else "")
                  + (f" (at their null: {', '.join(nulls)})" if nulls else "")
                  + (f" (gain only from a test mode newly paired, the others fitting no better: {', '.join(artifacts)})" if artifacts else ""))
        twins = []
        for k in order:
            if k == best:
                continue
            if gains[best] - gains[k] > settings.margin:
                continue
            d = prediction_distance(trials[best], trials[k])
            if d < settings.distinct:
                twins.append((k, float(gains[best] - gains[k]), d))
        twins.sort(key=lambda t: t[1])
        steps.append(Step(current, tuple(trials), best, float(gains[best]), accepted, reason, tuple(twins), need))
        say(f"step {step + 1}: best {trials[best].names[-1]} (gain {gains[best]:.1f}, needed {need:.1f}){' accepted' if accepted else ''}")
        if not accepted:
            break
        current = trials[best]
        chosen = list(current.candidates)
    removed: tuple[tuple[str, float, float], ...] = ()
    if settings.backward:
        current, removed = backward_check(engine, obs, current, needed, modes=modes, progress=say)
        chosen = list(current.candidates)
    merged: tuple[Merge, ...] = ()
    split: tuple[Split, ...] = ()
    if settings.merge:
        entered = {st.chosen.names[-1]: k + 1 for k, st in enumerate(steps) if st.accepted}
        current, merged = merge_members(engine, obs, current, candidates, needed, modes=modes, steps=entered, progress=say)
        current, split = split_groups(engine, obs, current, candidates, needed, modes=modes, steps=entered, exclude={m.group for m in merged},
                                      distinct=settings.distinct, progress=say)
        chosen = list(current.candidates)
    m_null, m_final = _misfit(null), _misfit(current)
    gof = goodness_of_fit(obs, current, settings)
    if gof["failed"]:
        verdict = "unexplained"
    elif chosen:
        verdict = "explained"
    else:
        verdict = "no significant gap"
    threshold = max(needed.values()) if needed else math.log(settings.odds)
    return Selection(null, tuple(steps), current, verdict, threshold, m_null, m_final, settings, time.perf_counter() - t0, gof, tuple(removed), tuple(failures),
                     needed, merged, split)


def goodness_of_fit(obs: Observations, fit: Fit, settings: SelectionSettings) -> dict[str, Any]:
    """The final model's fit against the calibrated thresholds (see :class:`SelectionSettings`)."""
    vec = fit.residuals.vector.reshape(-1, 4)
    n = max(vec.shape[0], 1)
    per_kind = [float(np.sum(vec[:, j] ** 2) / n) for j in range(4)]
    total = float(np.sum(vec**2) / n)
    gains = channel_gains(obs, fit)
    failed = []
    if total > settings.unexplained_misfit:
        failed.append(f"misfit per mode {total:.2f} > {settings.unexplained_misfit:g}")
    for name, value, limit in zip(("frequency", "damping", "shape", "participation"), per_kind, settings.unexplained_kind):
        if value > limit:
            failed.append(f"{name} misfit per mode {value:.2f} > {limit:g}")
    for g in gains:
        if g["log_gain"] is not None and abs(g["log_gain"]) > settings.unexplained_gain:
            failed.append(f"sensor {g['sensor']} sees the modes scaled by {g['gain']:.3f} (|log| > {settings.unexplained_gain:g}): a calibration error?")
    # a fitted model: its resolved modes only (their frequency residuals are the noise model's; below)
    keep = None if not fit.effects else np.asarray(obs.overlap)[list(fit.residuals.modes)] < settings.few_modes_overlap
    tail = frequency_tail(fit.residuals, obs.noise.nu, k_max=settings.few_modes_k, keep=keep)
    if tail["p"] < settings.few_modes_alpha:
        which = "paired modes" if keep is None else f"paired modes of modal overlap below {settings.few_modes_overlap:g}"
        failed.append(f"the frequencies of {tail['k']} of the {tail['n']} {which} are off by " + ", ".join(f"{z:.1f}" for z in tail["z"])
                      + f" standard deviations: together less probable than {settings.few_modes_alpha:g} under the noise model (P = {tail['p']:.2g}), "
                      "a gap carried by a few modes")
    return {"misfit_per_mode": total, "misfit_per_kind": dict(zip(("frequency", "damping", "shape", "participation"), per_kind)), "sensors": gains,
            "frequency_tail": tail, "failed": failed}


def frequency_tail(res: Residuals, nu: float, *, k_min: int = 2, k_max: int = 5, keep: np.ndarray | None = None) -> dict[str, Any]:
    """The few-mode gap test: how probable, under the noise model, the frequency residuals of
    the worst paired modes are together (the modes' multiplicity taken into account).

    The normalised frequency residuals ``z`` of a correct model are Student-t with ``nu``
    degrees of freedom (the robust likelihood's own model, :meth:`.NoiseModel.robust`, its
    floors calibrated on null campaigns). For the k-th largest ``|z|`` of the n paired modes,
    the probability that at least k of n such residuals are that large is the binomial tail
    ``P(B ≥ k)``, ``B ~ Bin(n, p)``, ``p = 2 T_ν(−|z|_(k))``; the test's P is the smallest of
    these over k = ``k_min`` … ``k_max``, times the number of k tried (Bonferroni).

    At least two modes (``k_min``): one mode far off is what the robust likelihood is there to
    discount — a badly identified pole (calibration seed 11's null case 22: a 29.96 Hz pole of
    MPC 0.47 beside the model's 29.40/29.43 Hz pair, 58 σ off in frequency, 315 σ in damping)
    —, while a change the library lacks moves every mode that moves at its place, and a
    resonator pushes the modes on both sides of its tuning: more than one. Three modes at 12,
    8 and 7 σ among 20 are improbable under ν = 4 (P 4.7e-5); one at 12 σ alone is not tested.
    Frequencies only: they are what the identification measures best and what a structural
    change moves first; damping, shape and participation residuals carry the identification's
    biases near the band's edges and in clusters.

    ``keep`` (a mask over the rows of ``res.raw``) restricts the test to those modes (a fitted
    model's resolved ones, :func:`goodness_of_fit`).

    Returns ``{"p", "k", "n", "z"}`` (``z`` the k largest ``|z|``; P 1 and k 0 with fewer than
    ``k_min`` paired modes)."""
    z = np.abs(np.asarray(res.raw, dtype=float)[:, 0])
    if keep is not None:
        z = z[np.asarray(keep, dtype=bool)]
    z = np.sort(z[np.isfinite(z)])[::-1]
    n = int(z.size)
    if n < k_min:
        return {"p": 1.0, "k": 0, "n": n, "z": []}
    ks = np.arange(int(k_min), min(int(k_max), n) + 1)
    p_each = 2.0 * stats.t.sf(z[ks - 1], nu)
    tails = stats.binom.sf(ks - 1, n, p_each)  # P(B ≥ k) = sf(k − 1)
    a = int(np.argmin(tails))
    k = int(ks[a])
    return {"p": float(min(1.0, ks.size * tails[a])), "k": k, "n": n, "z": [float(x) for x in z[:k]]}


def _sensitivity_step(c: Candidate) -> float | None:
    """A small step of a candidate from its null value (as the score test takes it); None for
    a sign or an axis (a jump, not a direction)."""
    if c.type in _SCALES:
        return c.null * 1.02
    if c.type in ("sensor_sign", "sensor_axis"):
        return None
    if c.type == "spires":
        return min(c.grid, key=lambda g: (abs(abs(g - c.null) - 0.5), g))
    if c.type == "joint":
        return c.upper
    if c.type == "damper":
        return c.lower * 5.0
    return c.lower * 2.0


def sensitivity_vectors(engine: Engine, obs: Observations, current: Fit, candidates: Sequence[Candidate]) -> dict[str, np.ndarray]:
    """Each candidate's sensitivity vector at ``current``: the change of the predicted test data
    for a small step of the candidate, in units of the measurement uncertainty — per paired mode
    the frequency (``Δf/σ_f``), the damping (``Δζ/σ_ζ``) and the shape at the test DOFs (the
    change of the unit shape orthogonal to it, real and imaginary parts, ``/σ_s``)."""
    pred0 = current.prediction
    pairs = current.residuals.pairs
    ti = np.array(sorted(pairs), dtype=int)
    if ti.size == 0:
        return {}
    mj = np.array([pairs[int(i)] for i in ti])
    paired_obs = obs.select(ti)
    V0 = pred0.shapes[:, mj]
    V0 = V0 / np.linalg.norm(V0, axis=0)
    # each clustered mode's span: the orthonormal basis residuals.span_fits made of its cluster
    fits = current.residuals.fits
    spans = {a: fits.bases[b][0] for a, b in enumerate(fits.of(int(j)) for j in mj) if b >= 0}
    out: dict[str, np.ndarray] = {}
    for c in candidates:
        step = _sensitivity_step(c)
        if step is None:
            continue
        try:
            pred = engine.predict(list(current.effects) + [(c, step)], current.alpha, current.beta)
        except NUMERICAL_FAILURES:  # a candidate whose model cannot be solved has no vector
            continue
        # re-paired among the modes paired now (a close pair may swap under a small step; a
        # test mode unpaired now must not take a partner from the others), the current clusters
        # held, as the pairing and the score test hold them (a test mode of a cluster measured by
        # its span: unheld, a mixed mode of a close pair may pair with neither under the step)
        p1 = pair_prediction(paired_obs, pred, clusters=current.residuals.clusters)
        if len(p1) < ti.size:
            continue
        m1 = np.array([p1[a] for a in range(ti.size)])
        V1 = pred.shapes[:, m1]
        V1 = V1 / np.linalg.norm(V1, axis=0)
        V1 = V1 * (np.sum(V0.conj() * V1, axis=0) / np.abs(np.sum(V0.conj() * V1, axis=0))).conj()[None, :]
        dV = V1 - V0
        dV = dV - V0 * np.sum(V0.conj() * dV, axis=0)[None, :]
        # a mode of a cluster is compared with the cluster's span (residuals.mode_clusters): its
        # shape's change is what leaves that span, not a rotation within it
        for a, Q in spans.items():
            dV[:, a] = V1[:, a] - Q @ (Q.conj().T @ V1[:, a])
        g = np.concatenate([
            (pred.frequency[m1] - pred0.frequency[mj]) / obs.frequency_sigma[ti],
            (pred.damping[m1] - pred0.damping[mj]) / obs.damping_sigma[ti],
            (dV.real / obs.shape_sigma[ti][None, :]).ravel(),
            (dV.imag / obs.shape_sigma[ti][None, :]).ravel(),
        ])
        if np.all(np.isfinite(g)) and np.linalg.norm(g) > 0:
            out[c.name] = g
    return out


def sensitivity_aliases(vectors: dict[str, np.ndarray], *, min_cos: float = 0.995) -> list[dict[str, Any]]:
    """Pairs of candidates whose sensitivity vectors (:func:`sensitivity_vectors`) are parallel
    within ``|cos θ| ≥ min_cos``: either explains a gap along the other's direction up to
    ``sin θ`` (10 % at the default) of its size, so the data cannot tell them apart."""
    names = list(vectors)
    if len(names) < 2:
        return []
    G = np.array([vectors[n] / np.linalg.norm(vectors[n]) for n in names])
    C = np.abs(G @ G.T)
    out = []
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            if C[a, b] >= min_cos:
                out.append({"a": names[a], "b": names[b], "cos": float(C[a, b])})
    return sorted(out, key=lambda d: -d["cos"])
