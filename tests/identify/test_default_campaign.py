"""Issue 5 target on the default campaign (data/campaigns/rollo_lab.toml): the virtual
hammer test of Rollo, simulated, H1 with the lab's windows, then identified automatically.

Target: all modes in the band found automatically, frequencies within 0.5 % and damping
within 10 % (relative) of the truth model's modes. The truth file is read here only to
score the result. The analysis band is 0–50 Hz for the campaign's 0–40 Hz so that the modes
near 40 Hz are not at the upper edge, where the z-domain model wraps.

Not scored: the suspension modes on the soft bands (``rigid`` in the truth) and
overdamped "modes" (ζ = 1: real poles, no resonance). Modes up to 1 Hz, among the
suspension modes, are tested apart (a strict xfail: not met today). Shortfalls above 1 Hz
are listed in ``KNOWN`` with what was measured; a strict xfail checks each of them
(tests/shortfall.py): the mode must still have an identified mode within 5 % and miss by the
amount pinned, else the test fails; a fix shows up as an unexpected pass.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from correlation.virtual.campaign import load_campaign
from shortfall import known_shortfall, miss
from correlation.diagnose.testdata import read_test_folder
from correlation.virtual.simulate import simulate_campaign, structural_modes, truth_path_for
from ema.dof import DOF
from ema.identify import identify, refine_model
from ema.mac import correlation_matrix

pytestmark = pytest.mark.slow

#: Truth modes above 1 Hz that miss the target today: frequency Hz → (Δf/f, Δζ/ζ of the nearest
#: identified mode as measured 2026-12-16, what it is).
KNOWN = {34.205: (+0.032, -0.635, "frequency +3.2 %, damping −64 %: a ζ = 20 % mode 3 % below a ζ = 7 % mode (35.36 Hz) is merged into it")}
#: The lowest structural mode, among the suspension modes (0.479 Hz, ζ 3.6 %): as measured.
LOW = (+0.0147, -0.274)
#: A miss is pinned to ±0.5 % in frequency and ±5 % in damping (relative to the truth).
PIN_F, PIN_Z = 0.005, 0.05


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign") / "rollo_lab"
    simulate_campaign(load_campaign(), folder, progress=False)
    frf = read_test_folder(folder).frf  # H1 with the lab's windows (setup.json)
    modes = structural_modes(json.loads(truth_path_for(folder).read_text()))
    found = identify(frf, band=(0.0, 50.0), max_order=80)
    return modes, found, frf


def _meets(found, mode) -> tuple[bool, float, float]:
    model = found.model
    j = int(np.argmin(np.abs(model.frequency - mode["frequency_hz"])))
    ef = model.frequency[j] / mode["frequency_hz"] - 1
    ez = model.damping[j] / mode["damping_ratio"] - 1
    return bool(abs(ef) < 0.005 and abs(ez) < 0.10), ef, ez


def _known(mode) -> bool:
    return any(abs(mode["frequency_hz"] / f - 1) < 0.01 for f in KNOWN)


def test_structural_modes_above_1hz_meet_the_target(campaign):
    modes, found, _ = campaign
    scored = [m for m in modes if m["frequency_hz"] > 1.0 and not _known(m)]
    assert len(scored) >= 10
    for m in scored:
        ok, ef, ez = _meets(found, m)
        print(f"{m['frequency_hz']:7.3f} Hz: Δf {100 * ef:+.3f} %, Δζ {100 * ez:+.1f} %")
        assert ok, f"{m['description']} at {m['frequency_hz']:.3f} Hz: Δf {100 * ef:+.3f} %, Δζ {100 * ez:+.1f} %"


def _pinned_miss(found, mode, ef_pin: float, ez_pin: float) -> bool:
    """The mode has an identified mode within 5 % and misses by the amounts pinned; met or not."""
    ok, ef, ez = _meets(found, mode)
    assert abs(ef) < 0.05, f"{mode['frequency_hz']:.3f} Hz has no identified mode within 5 % (nearest {100 * ef:+.1f} %)"
    if not ok:
        assert ef == pytest.approx(ef_pin, abs=PIN_F) and ez == pytest.approx(ez_pin, abs=PIN_Z), f"the miss moved: Δf {100 * ef:+.2f} %, Δζ {100 * ez:+.1f} %"
    return ok


@known_shortfall("; ".join(f"{f} Hz: {why}" for f, (_, _, why) in KNOWN.items()))
def test_known_shortfalls_above_1hz(campaign):
    modes, found, _ = campaign
    for f, (ef, ez, why) in KNOWN.items():
        mode = [m for m in modes if abs(m["frequency_hz"] / f - 1) < 0.01]
        assert len(mode) == 1, f"the truth has no mode at {f} Hz"
        miss(_pinned_miss(found, mode[0], ef, ez), f"{f} Hz: {why}")


@known_shortfall("the 0.479 Hz mode (ζ 3.6 %) among the suspension modes: frequency +1.5 %, damping −27 %")
def test_modes_below_1hz_meet_the_target(campaign):
    modes, found, _ = campaign
    low = [m for m in modes if m["frequency_hz"] <= 1.0]
    lowest = [m for m in low if abs(m["frequency_hz"] - 0.479) < 0.001]
    assert len(low) == 2 and len(lowest) == 1
    for m in low:  # the other one (0.934 Hz) meets the target today
        if m is not lowest[0]:
            assert _meets(found, m)[0], f"{m['frequency_hz']:.3f} Hz: {_meets(found, m)}"
    miss(_pinned_miss(found, lowest[0], *LOW), "the 0.479 Hz mode")


def test_shapes_match_the_truth(campaign):
    # Complex MAC against the truth's shapes at the hammer DOFs. Overlapping modes (26–29 Hz,
    # ζ ≈ 7 %, 1 Hz apart) are hard to separate with 3 references, so the median is checked.
    modes, found, _ = campaign
    model = found.model
    macs = []
    for m in modes:
        if m["frequency_hz"] <= 1.0:
            continue
        dofs = [DOF.parse(d) for d in m["shape"]["dofs"]]
        truth = np.array(m["shape"]["real"]) + 1j * np.array(m["shape"]["imag"])
        j = int(np.argmin(np.abs(model.frequency - m["frequency_hz"])))
        macs.append(correlation_matrix(model.shapes[[model.dofs.index(d) for d in dofs], j : j + 1], truth[:, None])[0, 0])
        print(f"{m['frequency_hz']:7.3f} Hz MAC {macs[-1]:.4f}")
    assert np.median(macs) > 0.95


def test_mlmm_is_never_worse_than_polymax_on_any_mode(campaign):
    # Issue 5: MLMM never worse than PolyMAX on the same data. Per truth mode (all of them,
    # the suspension-band and merged ones included) MLMM's error may exceed PolyMAX's by at
    # most MLMM's own reported standard deviation, in frequency and in damping. Before the
    # per-mode adequacy guard, measured: 0.934 Hz Δζ +1.8 % → +34.8 % (σ 2.6 %), 1.152 Hz
    # Δf +0.02 % → −1.99 % (σ 0.09 %), 26.65 Hz Δf −0.19 % → −0.76 % (σ 0.03 %), the 33.08 Hz
    # pole moved onto 33.5 Hz between the 32.9 and 34.2 Hz modes.
    modes, found, frf = campaign
    start = found.shapes.model
    ref = refine_model(frf, start)
    assert ref.final_cost <= ref.initial_cost
    ml = ref.model
    assert ml.frequency_std is not None and ml.damping_std is not None
    for m in modes:
        f_t, z_t = m["frequency_hz"], m["damping_ratio"]
        i = int(np.argmin(np.abs(start.frequency - f_t)))
        j = int(np.argmin(np.abs(ml.frequency - f_t)))
        df_pm, df_ml = abs(start.frequency[i] - f_t), abs(ml.frequency[j] - f_t)
        dz_pm, dz_ml = abs(start.damping[i] - z_t), abs(ml.damping[j] - z_t)
        print(f"{f_t:7.3f} Hz: |Δf| {df_pm:.2e} → {df_ml:.2e} Hz (σ {ml.frequency_std[j]:.1e}), |Δζ| {dz_pm:.2e} → {dz_ml:.2e} (σ {ml.damping_std[j]:.1e})")
        assert df_ml <= df_pm + ml.frequency_std[j], f"{f_t:.3f} Hz: MLMM frequency error {df_ml:.3g} Hz > PolyMAX's {df_pm:.3g} + σ {ml.frequency_std[j]:.3g}"
        assert dz_ml <= dz_pm + ml.damping_std[j], f"{f_t:.3f} Hz: MLMM damping error {dz_ml:.3g} > PolyMAX's {dz_pm:.3g} + σ {ml.damping_std[j]:.3g}"


#: (FE mode, test mode), 1-based, of the default campaign's identification against the nominal
#: model over 0–50 Hz, measured before the pairing had a frequency window (issue 15: the window
#: must leave them as they are). FE modes 4/5 and 7/8 swap places, as in Table 1.
PAIRS_BEFORE_THE_WINDOW = [(1, 1), (2, 2), (3, 3), (4, 5), (5, 4), (6, 6), (7, 8), (8, 7), (9, 9), (10, 10), (11, 11), (12, 12), (13, 13), (14, 14)]


def test_the_frequency_window_leaves_the_pairs_of_the_default_campaign(campaign):
    from correlation.compare.geometry import map_dofs
    from correlation.fe.model import load_model
    from correlation.update.workflow import correlate

    _, found, _ = campaign
    model = load_model()
    mapping = map_dofs(found.model.dofs, model)
    for window in (50.0, None):
        pairing = correlate(found.model, model, mapping=mapping, band_hz=(0.0, 50.0), frequency_window=window).pairing
        assert [(p.fe + 1, p.test + 1) for p in pairing.pairs] == PAIRS_BEFORE_THE_WINDOW, f"window {window}"
        assert len(pairing.swaps) == 2 and pairing.aliased == ()
