"""The check campaigns of issue 14, written as a new user would, outside the blind generator
(data/campaigns/checks/*.toml: the default lab test of Rollo with one known truth each), and what
the diagnosis must say about each.

Today's lab-grade runs (46 DOFs × 5 hits at 4096 Hz, ``benchmarks/check_campaigns.py``) are in
docs/diagnosis.md. Here the same truths are tested on the blind suite's lighter acquisition
(512 Hz, 2 hits, a 4 ms pulse: the same modes in the 40 Hz band, a fifth of the simulation):
the physics they test is the truth, not the sampling."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from correlation.diagnose import diagnose_folder
from correlation.virtual.campaign import load_campaign
from correlation.virtual.simulate import simulate_campaign

from diag_helpers import show_result

CHECKS = Path(__file__).resolve().parents[2] / "data" / "campaigns" / "checks"


def _light(campaign):
    acq = replace(campaign.acquisition, sampling_rate=512.0)
    return replace(campaign, acquisition=acq, excitation=replace(campaign.excitation, hits=2, pulse_width=0.004), faults=())


@pytest.fixture(scope="module")
def checks(tmp_path_factory):
    root = tmp_path_factory.mktemp("checks")
    done: dict = {}

    def run(name: str):
        if name not in done:
            folder = root / name
            simulate_campaign(_light(load_campaign(CHECKS / f"{name}.toml")), folder, progress=False)
            done[name] = diagnose_folder(folder)
            show_result(name, done[name].to_dict())
        return done[name]

    return run


def _only(d):
    assert d.verdict == "explained", (d.verdict, d.unexplained.get("why"))
    assert len(d.selected) == 1, [(c.name, v) for c, v in d.selected]
    return d.selected[0]


def test_every_springs_wire_softer_is_all_springs_at_once(checks):
    d = checks("springs_softer")
    c, v = _only(d)
    # all springs × 0.92 — or both legs × 0.92, its look-alike (a leg is its springs and their
    # stiff attachments: the two predict the modes within a fraction of a standard deviation),
    # and then the diagnosis must say that it cannot tell them apart
    assert c.name in ("stiffness:springs", "stiffness:legs") and c.level == "group" and abs(v - 0.92) < 0.005, (c.name, v)
    if c.name == "stiffness:legs":
        told = {t["alternative"] for t in d.indistinguishable} | {a["a"] for a in d.aliases} | {a["b"] for a in d.aliases}
        assert "stiffness:springs" in told, (d.indistinguishable, d.aliases[:5])
    # the lone test mode at 28.31 Hz in the 25–29 Hz cluster is no subsystem: 5.0 σ of its shape
    # off the close model modes' span, but 1.7 σ with the model's own shape error there (its
    # paired neighbours are 1 − MAC 0.12 beyond their σ off their partners)
    assert d.to_dict()["subsystems"] == [], d.to_dict()["subsystems"]


def test_both_legs_heavier_is_the_legs_group(checks):
    d = checks("legs_heavier")
    c, v = _only(d)
    assert c.name == "mass:legs" and c.level == "group" and abs(v - 1.12) < 0.006
    # no subsystem: the lone 28.06 Hz mode is 5.4 σ of its shape off the close modes' span, 1.4 σ
    # with the model's own error in that cluster (1 − MAC 0.21 beyond σ)
    assert d.to_dict()["subsystems"] == [], d.to_dict()["subsystems"]


def test_one_lossy_lower_module_is_that_module(checks):
    c, v = _only(checks("lower_module_lossy"))
    assert c.name == "region_damping:lower_module_right" and abs(v - 1.5e-3) < 1.5e-4


def test_the_hammer_calibration_is_the_test_not_the_model(checks):
    d = checks("hammer_calibration")
    c, v = _only(d)
    # the force recorded × 1.25: every FRF × 0.8, one cause, named as the test's
    assert c.name == "hammer_calibration:hammer" and abs(v - 0.8) < 0.008
    assert [f["name"] for f in d.to_dict()["test_faults"]] == ["hammer_calibration:hammer"]
    assert not any("sensor" in w for w in d.unexplained.get("why", []))


def test_a_clean_added_mass_is_found_and_nothing_else(checks):
    d = checks("added_mass")
    c, v = _only(d)
    assert c.name == "added_mass:knee_right" and abs(v - 0.2) < 0.01
    # nothing of the test chain, no unmodelled subsystem: the JSON's lists are there, empty
    out = d.to_dict()
    assert out["test_faults"] == [] and out["subsystems"] == [], (out["test_faults"], out["subsystems"])
