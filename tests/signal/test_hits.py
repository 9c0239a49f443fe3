"""The vectorised hit checks (ema.signal.hits.block_problems) against their definition, written
here sample by sample: the same reasons, word for word, on designed cases (double hits above and
below the ratio, clipping runs of 2 and 3 samples, repeated but separate peaks, a force below min_force) and
on random blocks with such faults injected."""

from __future__ import annotations

import numpy as np
import pytest

from ema import DOF, Hit, InputError
from ema.signal.hits import HitChecks, block_problems, hit_problems, low_force_problems

FS, N, PRE = 1024.0, 512, 0.05
OUTPUTS = (DOF(1, 3), DOF(2, 3))


def _pulse(t0: float, amplitude: float, width: float = 0.004) -> np.ndarray:
    t = np.arange(N) / FS
    on = (t >= t0) & (t <= t0 + width)
    f = np.zeros(N)
    f[on] = amplitude * np.sin(np.pi * (t[on] - t0) / width)
    return f


def _decay(seed: int) -> np.ndarray:
    t = np.arange(N) / FS
    rng = np.random.default_rng(seed)
    return np.exp(-3 * t) * np.sin(2 * np.pi * rng.uniform(10, 60) * t) + 1e-3 * rng.standard_normal(N)


def _reference(force: np.ndarray, responses: np.ndarray, checks: HitChecks) -> list[str]:
    """The checks as defined, one sample at a time (no numpy vector logic)."""

    def longest_run_at_peak(x: np.ndarray) -> tuple[float, int]:
        peak = max(abs(v) for v in x)
        best = run = 0
        for v in x:
            run = run + 1 if abs(v) >= peak * (1 - 1e-9) else 0
            best = max(best, run)
        return peak, best

    problems = []
    a = [abs(v) for v in force]
    fpeak = max(a)
    if fpeak < checks.min_force or fpeak == 0:
        problems.append(f"force peak {fpeak:.3g} N is below the minimum {checks.min_force:.3g} N")
    p = a.index(fpeak)
    end = next((j for j in range(p, N) if a[j] < checks.pulse_end_ratio * fpeak), None)
    if end is not None:
        second = max(range(end, N), key=lambda j: (a[j], -j))  # the first of equal maxima
        if a[second] > checks.double_hit_ratio * fpeak:
            problems.append(f"double hit: a second impact of {100 * a[second] / fpeak:.0f} % of the peak at {second / FS - PRE:.4f} s after the trigger")
    peak, run = longest_run_at_peak(force)
    if run >= checks.clip_run and peak > 0:
        problems.append("force channel clipped (overload): its peak value is held for several samples")
    for dof, x in zip(OUTPUTS, responses):
        peak, run = longest_run_at_peak(x)
        if run >= checks.clip_run and peak > 0:
            problems.append(f"response {dof} clipped (overload): its peak value is held for several samples")
    return problems


def _hit(force: np.ndarray, responses: np.ndarray) -> Hit:
    return Hit(FS, DOF(100, 1), force, OUTPUTS, responses, "m/s^2", PRE)


def _designed() -> dict[str, tuple[np.ndarray, np.ndarray, set[str]]]:
    """name -> (force, responses, the kinds of reason it must give)."""
    main = _pulse(PRE, 100.0)
    r = np.stack([_decay(1), _decay(2)])
    clipped_force = main.copy()
    top = int(np.argmax(main))
    held3, held2 = clipped_force.copy(), clipped_force.copy()
    held3[top - 1 : top + 2] = main[top]
    held2[top : top + 2] = main[top]
    r_clip = r.copy()
    rail = 0.5 * np.abs(r[1]).max()
    r_clip[1] = np.clip(r[1], -rail, rail)
    r_twin = r.copy()
    r_twin[0, 300] = r_twin[0, 200] = np.abs(r[0]).max() * 1.5  # the same peak twice, apart: not clipping
    return {
        "clean": (main, r, set()),
        "double 40 %": (main + _pulse(PRE + 0.03, 40.0), r, {"double"}),
        "double 5 % (below the ratio)": (main + _pulse(PRE + 0.03, 5.0), r, set()),
        "negative double": (main - _pulse(PRE + 0.1, 30.0), r, {"double"}),
        "force held 3 samples": (held3, r, {"force clipped"}),
        "force held 2 samples (below clip_run)": (held2, r, set()),
        "response 2 clipped": (main, r_clip, {"response clipped"}),
        "two separate equal peaks": (main, r_twin, set()),
        "double and clipped": (main + _pulse(PRE + 0.2, 60.0), r_clip, {"double", "response clipped"}),
        "force below min_force": (_pulse(PRE, 0.5), r, {"minimum"}),
    }


def _kinds(reasons: list[str]) -> set[str]:
    kinds = set()
    for text in reasons:
        kinds |= {k for k, key in (("double", "double hit"), ("force clipped", "force channel clipped"),
                                   ("response clipped", "response"), ("minimum", "below the minimum")) if key in text}
    return kinds


def test_designed_cases_give_their_reasons_and_match_the_definition():
    cases = _designed()
    checks = HitChecks(min_force=1.0)
    block = np.stack([np.concatenate((f[None], r)) for f, r, _ in cases.values()])
    hits = [_hit(f, r) for f, r, _ in cases.values()]
    peaks = np.empty(len(hits))
    got = block_problems(block.copy(), hits, checks, force_peaks=peaks)
    for (name, (force, responses, kinds)), reasons in zip(cases.items(), got):
        assert _kinds(reasons) == kinds, name
        assert reasons == _reference(force, responses, checks), name
        assert hit_problems(_hit(force, responses), checks) == reasons, name  # one hit alone: the same
    assert peaks.tolist() == [float(np.abs(f).max()) for f, _, _ in cases.values()]
    double = got[list(cases).index("double 40 %")][0]
    # sampled at 1024 Hz the main pulse's top is sample 53 (98.13 N), the second's sample 84 (39.99 N):
    # 40.75 % at 84/1024 − 0.05 = 0.0320 s
    assert double == "double hit: a second impact of 41 % of the peak at 0.0320 s after the trigger"


@pytest.mark.parametrize("seed", range(4))
def test_random_blocks_match_the_definition_word_for_word(seed):
    rng = np.random.default_rng(seed)
    k = 12
    checks = HitChecks(double_hit_ratio=rng.uniform(0.05, 0.3), clip_run=int(rng.integers(2, 5)))
    forces, responses = [], []
    for i in range(k):
        f = _pulse(PRE + rng.uniform(0, 0.01), rng.uniform(50, 150)) + 0.05 * rng.standard_normal(N)
        r = np.stack([_decay(seed * 100 + 2 * i), _decay(seed * 100 + 2 * i + 1)])
        fault = rng.integers(4)
        if fault == 1:  # a second impact of random size and sign
            f += rng.choice([-1, 1]) * _pulse(PRE + rng.uniform(0.02, 0.3), rng.uniform(0.02, 0.6) * f.max())
        elif fault == 2:  # a channel on its rail
            c = rng.integers(3)
            x = f if c == 0 else r[c - 1]
            rail = rng.uniform(0.3, 0.9) * np.abs(x).max()
            np.clip(x, -rail, rail, out=x)
        elif fault == 3:  # a run of a given length at the peak
            top = int(np.argmax(f))
            f[top : top + int(rng.integers(1, 5))] = f[top]
        forces.append(f)
        responses.append(r)
    block = np.stack([np.concatenate((f[None], r)) for f, r in zip(forces, responses)])
    hits = [_hit(f, r) for f, r in zip(forces, responses)]
    got = block_problems(block, hits, checks)
    want = [_reference(f, r, checks) for f, r in zip(forces, responses)]
    assert got == want
    assert any(got) and not all(got)  # the draw has both good and faulty hits


def test_block_is_not_changed_disabled_checks_still_report_peaks_and_work_is_only_scratch():
    f, r, _ = _designed()["double and clipped"]
    block = np.concatenate((f[None], r))[None]
    before = block.copy()
    block_problems(block, [_hit(f, r)])
    assert np.array_equal(block, before)
    peaks = np.empty(1)
    assert block_problems(block, [_hit(f, r)], HitChecks(enabled=False), force_peaks=peaks) == [[]]
    assert peaks[0] == np.abs(f).max()
    work = np.full_like(block, np.nan)  # a caller's scratch array: the same reasons, block untouched
    assert block_problems(block, [_hit(f, r)], work=work) == block_problems(block, [_hit(f, r)])
    assert np.array_equal(block, before) and np.array_equal(work, np.abs(block))
    with pytest.raises(InputError, match="separate array"):
        block_problems(block, [_hit(f, r)], work=block)  # |block| would overwrite the data


def test_low_force_against_the_median():
    reasons = low_force_problems(np.array([100.0, 90.0, 20.0, 110.0, 26.0]))
    assert [r is not None for r in reasons] == [False, False, True, False, False]  # median 90: 22.5 N
    assert reasons[2] == "force peak 20 N is below 25 % of the median 90 N at this DOF"
    assert [r is not None for r in low_force_problems(np.array([1.0, 100.0]))] == [True, False]  # median 50.5
    assert low_force_problems(np.array([1.0])) == [None]  # one hit: no median to compare with
