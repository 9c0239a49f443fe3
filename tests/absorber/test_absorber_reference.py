"""The paper's absorber is data of Rollo's model file (``[absorber.reference]``): the study's table
prints it beside its own numbers exactly as before the move, and a malformed table is refused
naming the file, the record and the field."""

from __future__ import annotations

from pathlib import Path

import pytest

from correlation.absorber.reference import declared_reference, read_reference
from correlation.absorber.study import run_absorber_study
from ema import ModelError

#: The paper column and the verdicts of Rollo's design table as the code printed them before the
#: paper's numbers moved into rollo.toml (main at a8f7e94; measured, count 20, basis 60).
ROLLO_PAPER_AND_TARGET = [
    ("model head mode", "4.1 Hz, ζ 2.2 %", "≈ 4.1 Hz: NOT met; ζ 2.2 %: calibrated (the contacts' damping is solved for ζ 2.2 %)"),
    ("effective mass at the head (z)", "≈ 1.8–2.5 kg (implied)", ""),
    ("objective band", "2–6 Hz", ""),
    ("m_a", "0.3 kg (1 % of 30 kg)", "≤ 1 %: met"),
    ("μ = m_a / m_eff", "≈ 0.12–0.17", ""),
    ("Den Hartog k_a, c_a", "", ""),
    ("optimised k_a", "158.2 N/m", ""),
    ("optimised c_a", "3.2 N·s/m", ""),
    ("split poles", "3.3 Hz / 12.7 %, 4.6 Hz / 14.6 %", "ζ > 10 %: NOT met"),
    ("FRF peak reduction (Σ wheel→head inertance)", "≈ 10×", "≥ 10×: NOT met"),
    ("head RMS (walk)", "0.55 → 0.34 m/s² (−38 %)", "≥ 38 %: NOT met"),
    ("head RMS of the rigid-body motion alone", "", "what no absorber removes"),
    ("head RMS of the oscillatory part (head − rigid-body part)", "", "not the target's measure"),
    ("absorber stroke", "< 3 mm", "≤ 3 mm: met"),
    ("centre of gravity", "25 → 25.5 cm", "rise ≤ 3 cm: met"),
    ("locomotion change (max |Δ wheel z|)", "“almost the same”", "≤ 4 mm: met"),
    ("springs", "4 × (1.24 mm wire, 8 mm helix, 3 turns) stated 39.25 N/m", ""),
    ("paper's spring check", "", "wire for the stated rate: 0.279 mm"),
    ("literal α/β: head mode", "", ""),
    ("literal α/β: nominal design", "", ""),
    ("truth: head mode", "", ""),
    ("truth: nominal design", "", ""),
    ("truth: updated design", "", "needs --updated-model"),
    ("truth: oracle design (reference only)", "", ""),
]


def test_rollo_cites_the_papers_absorber_with_its_source():
    ref = declared_reference()
    assert "Appl. Sci. 2021, 11, 2945" in ref.source
    assert (ref.target_hz, ref.target_zeta, ref.m_a, ref.k_a, ref.c_a) == (4.1, 0.022, 0.3, 158.2, 3.2)
    assert ref.split_hz == (3.3, 4.6) and ref.split_zeta == (0.127, 0.146) and ref.rayleigh == (3.31, 5.0e-4)
    assert (ref.spring.d, ref.spring.D, ref.spring.n_active, ref.spring.rate, ref.spring.count) == (1.24e-3, 8e-3, 3.0, 39.25, 4)


def test_rollos_design_table_is_unchanged_by_the_move():
    study = run_absorber_study(count=20, basis=60)
    assert study.columns == ("quantity", "ours", "paper", "target")
    assert [(q, paper, target) for q, _ours, paper, target in study.table()] == ROLLO_PAPER_AND_TARGET
    summary = study.summary()
    assert summary["paper"]["k_a"] == 158.2 and summary["literal_rayleigh"]["alpha"] == 3.31
    assert summary["paper_spring"]["consistent"] is False


@pytest.mark.parametrize("table, field", [
    ({"target_hz": 4.1}, "source"),
    ({"source": "x", "target_hertz": 4.1}, "target_hertz"),
    ({"source": "x", "k_a": -1.0}, "k_a"),
    ({"source": "x", "split_hz": [3.3]}, "split_hz"),
    ({"source": "x", "spring": {"d": 1e-3}}, "spring"),
    ({"source": "x", "target_within_hz": 0.4}, "target_within_hz"),
])
def test_a_malformed_reference_is_refused_naming_file_record_and_field(table, field):
    with pytest.raises(ModelError) as err:
        read_reference(table, file="m.toml")
    assert (err.value.file, err.value.record, err.value.field) == ("m.toml", "absorber.reference" if field != "spring" else "absorber.reference.spring", field)


def test_the_loader_refuses_a_reference_that_is_not_a_table(tmp_path):
    from correlation.fe.model import read_absorber_declaration

    toy = Path(__file__).resolve().parents[1] / "data" / "toy_walker.toml"
    path = tmp_path / "toy.toml"
    path.write_text(toy.read_text(encoding="utf-8").replace('contact_region = "floor"', 'contact_region = "floor"\nreference = 4.1'), encoding="utf-8")
    with pytest.raises(ModelError) as err:
        read_absorber_declaration(path)
    assert (err.value.file, err.value.record, err.value.field) == (str(path), "absorber", "reference")


def test_the_updated_designs_row_is_judged_against_the_oracle_when_given():
    """With an updated model (here the nominal file itself, so design (b) = design (a)), the row
    states the updated design's share of the oracle's peak reduction instead of asking for one."""
    from ema.resources import data_path

    study = run_absorber_study(updated=data_path("models", "rollo.toml"), count=20, basis=60)
    row = {q: (ours, target) for q, ours, _paper, target in study.table()}["truth: updated design"]
    share = 100 * study.updated_truth.peak_reduction / study.oracle.peak_reduction
    assert row[1] == f"{share:.1f} % of the oracle's peak reduction"
    assert study.updated_truth.peak_reduction == pytest.approx(study.truth.peak_reduction, rel=1e-9)
    assert share < 100.0  # the nominal design on the truth is short of the oracle (×1.316 vs ×1.360)
