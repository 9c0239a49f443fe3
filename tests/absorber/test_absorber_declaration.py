"""The absorber study runs on what a model file declares (``[absorber]``), not on Rollo's names.

Rollo's declaration is read from ``data/models/rollo.toml``; a toy two-legged frame with none of
Rollo's names (``tests/data/toy_walker.toml``) runs the whole study; a malformed declaration is
refused naming the file, the record and the field.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from correlation.absorber.design import walking_study
from correlation.absorber.statespace import walking_model
from correlation.absorber.study import load_declared, run_absorber_study
from correlation.absorber.walking import Mission, Step, declared_mission, foot_position, simulate
from correlation.fe.model import load_model, read_absorber_declaration
from ema import InputError, ModelError

DATA = Path(__file__).resolve().parents[1] / "data"
TOY = DATA / "toy_walker.toml"


def test_rollo_declares_the_papers_absorber_set_up():
    d = read_absorber_declaration()
    # paper, Section 4.1–4.2: the head's z acceleration, ζ 2.2 %, forces along z at the four
    # driving-wheel centres, m_a as 1 % of the 30 kg robot
    assert (d.configuration, d.target, d.target_direction, d.target_zeta) == ("walking", "head_point", 3, 0.022)
    assert dict(d.excitation) == {"left": ("wheel_in_left", "wheel_out_left"), "right": ("wheel_in_right", "wheel_out_right")}
    assert (d.excitation_direction, d.contact_region, d.reference_mass) == (3, "wheel_contacts", 30.0)
    assert declared_mission(d) == Mission((Step("right", 0.10), Step("left", 0.20), Step("right", 0.20), Step("left", 0.20), Step("right", 0.10)))


@pytest.fixture(scope="module")
def toy_study():
    return run_absorber_study(TOY, count=12, basis=40)


def test_the_whole_study_runs_on_a_structure_without_rollos_names(toy_study):
    study = toy_study.design.study
    # the contacts are calibrated on the declared ζ of the target mode; no reference mass is
    # declared, so m_a is 1 % of the model's own mass
    assert study.target.zeta == pytest.approx(0.08, abs=1e-6) and study.damping.calibrated_zeta == 0.08
    assert study.reference_mass == study.total_mass and toy_study.design.absorber.mass == pytest.approx(0.01 * study.total_mass, rel=1e-12)
    assert study.system.inputs == ("ankle_starboard_point", "ankle_port_point", "target")
    # the target mode splits around its frequency and the summed inertance peak drops (measured 1.32×)
    lo, hi = np.abs(toy_study.design.split) / (2 * np.pi)
    assert lo < study.target.frequency < hi and toy_study.design.peak_reduction > 1.2
    # no campaign tests this model: there is no truth to prove the design on, and the table says so
    assert toy_study.truth is None and toy_study.summary()["truth"]["target_mode"] is None
    assert toy_study.table()[-1][0] == "truth" and "no campaign of this model" in toy_study.table()[-1][-1]


def test_the_declared_mission_is_walked(toy_study):
    study = toy_study.design.study
    mission = study.mission
    assert [s.foot for s in mission.steps] == ["feet", "feet"] and mission.slot == 1.0
    r = simulate(study.system, toy_study.comparison.forces, duration=mission.duration, dt=0.001)
    feet = study.feet["feet"]
    for k, target in enumerate(mission.targets()["feet"]):
        i = int(round((k + 1) * mission.slot / 0.001))
        assert foot_position(r, feet)[i] == pytest.approx(target, abs=1e-9)
        assert foot_position(r, feet, "velocity")[i] == pytest.approx(0.0, abs=1e-9)


def test_a_model_without_a_declaration_is_refused_by_the_study():
    beam = Path(__file__).resolve().parents[2] / "data" / "models" / "modelab_beam.toml"
    assert read_absorber_declaration(beam) is None
    with pytest.raises(InputError, match=r"declares no \[absorber\] table") as err:
        load_declared(beam)
    assert err.value.file == str(beam) and err.value.field == "absorber"
    with pytest.raises(InputError, match=r"declares no \[absorber\] table"):
        walking_model(load_model(beam))


def test_the_study_runs_in_the_declared_configuration_only():
    with pytest.raises(InputError, match="configuration 'standing' the file declares; got 'free'") as err:
        walking_study(load_model(TOY, config="free"))
    assert err.value.field == "config"


@pytest.mark.parametrize(
    "old, new, record, field, message",
    [
        ('point = "payload_point"', 'point = "nowhere"', "absorber.target", "point", "no point 'nowhere'"),
        ('"ankle_port_point"] }', '"ankle_aft_point"] }', "absorber.excitation.points", "feet", "no point 'ankle_aft_point'"),
        ('contact_region = "floor"', 'contact_region = "ground"', "absorber", "contact_region", "no damper region 'ground'; its damper regions: floor"),
        ('configuration = "standing"', 'configuration = "sitting"', "absorber", "configuration", "unknown configuration 'sitting'"),
        ('direction = 3, zeta', 'direction = 5, zeta', "absorber.target", "direction", "direction must be 1, 2 or 3"),
        ('zeta = 0.08', 'zeta = 1.5', "absorber.target", "zeta", "zeta must lie in (0, 1)"),
        ('{ foot = "feet", length = 0.2 }', '{ foot = "paws", length = 0.2 }', "absorber.mission.steps[1]", "foot", "foot 'paws' is not an excitation group"),
        ('contact_region = "floor"', 'contact_region = "floor"\nmass_fraction = 0.01', "absorber", "mass_fraction", "unknown key(s) mass_fraction"),
    ],
)
def test_a_malformed_declaration_names_file_record_and_field(tmp_path, old, new, record, field, message):
    text = TOY.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "toy.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    with pytest.raises(ModelError) as err:
        load_declared(path)
    assert (err.value.file, err.value.record, err.value.field) == (str(path), record, field)
    assert message in err.value.message


def test_without_a_declared_mission_the_walk_asks_for_one(tmp_path):
    from correlation.absorber.design import walk

    text = TOY.read_text(encoding="utf-8")
    path = tmp_path / "toy.toml"
    path.write_text("\n".join(line for line in text.splitlines() if not line.startswith("mission = ")), encoding="utf-8")
    study = walking_study(load_declared(path), basis=40, count=12)
    with pytest.raises(InputError, match="declares no \\[absorber\\] mission") as err:
        walk(study)
    assert err.value.field == "mission"


def test_a_model_that_cites_no_reference_shows_no_rollo_number(toy_study, tmp_path):
    # the toy file has no [absorber.reference]: no paper column, no verdict against the paper's
    # 4.1 Hz / 158.2 N/m / −38 %, no paper's spring check, no literal α/β study
    from correlation.absorber.outputs import design_frame, write_absorber_outputs

    assert toy_study.reference is None and toy_study.columns == ("quantity", "ours", "target")
    assert toy_study.paper_spring is None and toy_study.literal is None
    summary = toy_study.summary()
    assert summary["paper"] is None and summary["literal_rayleigh"] is None and summary["paper_spring"] is None
    rows = toy_study.table()
    assert all(len(r) == 3 for r in rows)
    text = "\n".join(" | ".join(r) for r in rows)
    for rollo in ("4.1", "158.2", "3.2 N", "30 kg", "0.55", "38 %", "≥ 10×", "39.25", "paper", "literal"):
        assert rollo not in text, rollo
    # the study's own constraints are judged for every model; the head-mode row says what its ζ is
    verdicts = {r[0]: r[2] for r in rows}
    # the toy declares no limits: mass, stroke and centre of gravity are not judged (no Rollo 1 %, 3 mm, 3 cm)
    assert verdicts["m_a"] == verdicts["absorber stroke"] == verdicts["centre of gravity"] == "no limit declared"
    assert verdicts["locomotion change (max |Δ wheel z|)"].startswith("≤ 3 mm: ")  # 1 % of the toy's 30 cm walk
    assert summary["constraints"]["mass_ok"] is None and summary["constraints"]["stroke_limit_mm"] is None
    assert verdicts["model head mode"] == "ζ 8 %: calibrated (the contacts' damping is solved for ζ 8.0 %)"
    # the band is DEFAULT_BAND_RATIO × the toy's target mode
    f = toy_study.design.study.target.frequency
    assert toy_study.design.band == pytest.approx((0.5 * f, 1.5 * f), rel=1e-12)
    assert list(design_frame(toy_study).columns) == ["quantity", "ours", "target"]
    write_absorber_outputs(toy_study, tmp_path, figures=False)
    assert (tmp_path / "design.csv").read_text(encoding="utf-8").splitlines()[0] == "quantity,ours,target"
    assert (tmp_path / "design.md").read_text(encoding="utf-8").splitlines()[:2] == ["| quantity | ours | target |", "| --- | --- | --- |"]


def test_a_model_citing_its_own_reference_is_judged_on_it(toy_study):
    # the same study with a reference of its own: its numbers in the paper column and its targets
    from dataclasses import replace

    from correlation.absorber.reference import Reference

    f = toy_study.design.study.target.frequency
    peak = toy_study.design.peak_reduction
    near = replace(toy_study, reference=Reference("a toy reference", target_hz=round(1.02 * f, 3), target_within_hz=0.05 * f, k_a=12.5, peak_reduction=round(0.9 * peak, 2)))
    rows = {r[0]: r for r in near.table()}
    assert near.columns == ("quantity", "ours", "paper", "target") and all(len(r) == 4 for r in rows.values())
    assert rows["optimised k_a"][2] == "12.5 N/m" and rows["objective band"][2] == ""
    assert rows["model head mode"][3].startswith(f"≈ {round(1.02 * f, 3):g} Hz: met; ζ 8 %: calibrated")
    assert rows["FRF peak reduction (Σ wheel→head inertance)"][3] == f"≥ {round(0.9 * peak, 2):g}×: met"
    far = replace(toy_study, reference=Reference("a toy reference", target_hz=round(1.2 * f, 3), target_within_hz=0.05 * f, peak_reduction=round(1.1 * peak, 2)))
    rows = {r[0]: r for r in far.table()}
    assert "Hz: NOT met" in rows["model head mode"][3] and rows["FRF peak reduction (Σ wheel→head inertance)"][3].endswith("NOT met")
