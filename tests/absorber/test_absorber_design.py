"""The design chain on Rollo: damping calibration, head mode, design, constraints, truth."""

from __future__ import annotations

import numpy as np
import pytest

from correlation.absorber.design import (
    centre_of_gravity,
    check_constraints,
    default_band,
    walk,
    walking_study,
)
from correlation.absorber.reference import declared_reference
from correlation.absorber.statespace import WalkingDamping


def test_calibrated_contacts_give_the_head_mode_the_papers_damping(rollo_study):
    # Paper, Section 4.2: the on-floor head mode has ζ = 2.2 %.
    assert rollo_study.target.zeta == pytest.approx(0.022, abs=1e-6)
    assert rollo_study.damping.alpha == 0.0 and rollo_study.damping.wheel_c > 0
    # the head mode swings the head along z: the legs bend in the motion direction
    assert "motion direction" in rollo_study.target.description


def test_head_mode_has_the_smallest_effective_mass_at_the_head(rollo_study):
    modes = rollo_study.modes
    head = rollo_study.walking.target_dof
    assert head == rollo_study.walking.point_dof("head_point", 3)  # rollo.toml's [absorber] target: the head's z
    phi = modes.at([head])[0]
    osc = (modes.poles.imag > 0) & (modes.frequency > 0.2)
    meff = 1 / (2 * modes.poles.imag[osc] * np.abs(phi[osc]) ** 2)
    assert rollo_study.target.modal_mass == pytest.approx(meff.min(), rel=1e-12)


def test_design_lowers_the_summed_inertance_peak_and_splits_the_head_mode(rollo_study, rollo_design):
    d = rollo_design
    # the paper's 2–6 Hz around its 4.1 Hz head mode (rollo.toml's [absorber.reference]), scaled to ours
    assert d.band == pytest.approx(default_band(rollo_study.target.frequency, declared_reference()))
    assert d.band == pytest.approx((2.0 * rollo_study.target.frequency / 4.1, 6.0 * rollo_study.target.frequency / 4.1), rel=1e-12)
    # paper, Section 4.2: m_a = 0.01 m_tot = 0.3 kg with m_tot = 30 kg (the model file's reference_mass)
    assert rollo_study.reference_mass == 30.0 and d.absorber.mass == pytest.approx(0.3, rel=1e-12)
    assert d.mass_fraction == pytest.approx(0.01, rel=1e-12)
    # the refined optimum is at least as good as the best grid point and as Den Hartog's
    assert d.objective_after <= d.map.values.min() * (1 + 1e-9)
    # … in the objective it minimises (the sum of the resonance peaks; the highest peak alone
    # can be higher than Den Hartog's)
    from correlation.absorber.tmd import resonance_sum

    dh = np.abs(d.inertance(d.den_hartog.absorber))
    assert d.objective_after <= resonance_sum(dh, refine=True) * (1 + 1e-6)
    assert d.peak_reduction > 1
    lo, hi = d.split
    assert abs(lo.imag) < abs(hi.imag) and np.all(-d.split.real / np.abs(d.split) > rollo_study.target.zeta)


def test_absorber_leaves_the_locomotion_and_the_rigid_motion_alone(rollo_study, rollo_design):
    cmp = walk(rollo_study, rollo_design.absorber)
    c = check_constraints(rollo_design, cmp)
    # rollo.toml's [absorber] limits: the paper's 1 % of the mass, 3 cm of rise, 3 mm of stroke
    assert (c.mass_limit, c.cog_rise_limit, c.stroke_limit) == (0.01, 0.03, 0.003)
    assert c.mass_ok and c.cog_ok and c.stroke_ok is True
    # both walks reach the targets: the absorber is internal, so the final positions agree
    for w, diff in cmp.wheel_difference().items():
        assert abs(diff[-1]) < 1e-3
    assert cmp.rms_after < cmp.rms_before


def test_centre_of_gravity_of_the_robot_is_below_the_head():
    # a 2-mass check of the first-moment formula: add a known mass at a known height
    from correlation.absorber.statespace import walking_model
    from correlation.fe.assembly import LumpedMass
    from correlation.fe.model import load_model

    model = load_model(config="walking")
    m0, g0 = centre_of_gravity(walking_model(model))
    head = model.point("head_point")
    heavier = model.with_elements(masses=[LumpedMass(head.node, 2.0, region="probe")])
    m1, g1 = centre_of_gravity(walking_model(heavier))
    assert m1 == pytest.approx(m0 + 2.0, rel=1e-12)
    assert g1[1] == pytest.approx((m0 * g0[1] + 2.0 * head.coords[1]) / (m0 + 2.0), rel=1e-9)
    assert 0 < g0[1] < head.coords[1]


def test_nominal_design_never_reads_the_campaign(monkeypatch, rollo_walking):
    # The truth must not leak into a design: the nominal chain runs with the campaign loader broken.
    import correlation.virtual.campaign as campaign
    from correlation.absorber.design import design_absorber

    def refuse(*_a, **_k):
        raise AssertionError("the design read the campaign")

    monkeypatch.setattr(campaign, "load_campaign", refuse)
    study = walking_study(rollo_walking[0], WalkingDamping(0.0, 7.9e-4, 7.4))
    design_absorber(study, grid=(10, 10))


def test_truth_differs_from_the_nominal_by_the_campaigns_effects(rollo_study):
    from correlation.absorber.design import truth_study

    truth = truth_study(wheel_c=rollo_study.damping.wheel_c)
    # the campaign's stiffness effects move the head mode (its direction depends on the campaign:
    # rollo_lab stiffens the modules more than it softens the left leg); its dampers add damping
    assert abs(truth.target.frequency / rollo_study.target.frequency - 1) > 0.01
    assert truth.target.zeta > rollo_study.target.zeta
    assert truth.damping.alpha == 0.0 and truth.damping.wheel_c == rollo_study.damping.wheel_c


def test_the_objective_map_labels_its_log_axes_in_plain_numbers_that_do_not_overlap(rollo_design):
    # Figure 9a: k_a over 0.4–2.5 × Den Hartog's (under a decade) had a 6×10¹-style label on every
    # minor tick, overlapping at the report's sizes (issue 18)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from correlation.absorber.plot import plot_objective_map

    for size in ((6.4, 5.0), (4.0, 3.2)):
        fig = Figure(figsize=size, layout="constrained")
        ax = plot_objective_map(rollo_design.map, ax=fig.subplots())
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        for axis in (ax.xaxis, ax.yaxis):
            shown = [t for t in axis.get_ticklabels(which="both") if t.get_visible() and t.get_text()]
            lo, hi = sorted(axis.get_view_interval())
            inside = [t for t, v in zip(axis.get_ticklabels(), axis.get_ticklocs()) if lo <= v <= hi and t.get_text()]
            assert len(inside) >= 3, [t.get_text() for t in inside]
            assert all("10^" not in t.get_text() and "times" not in t.get_text() for t in shown)
            boxes = [t.get_window_extent(renderer) for t in inside]
            assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
