"""Quality checks of single impacts: double hit, clipping/overload, too low force."""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import InputError
from ..records import Hit

__all__ = ["HitChecks", "hit_problems", "block_problems", "low_force_problems"]


@dataclass(frozen=True)
class HitChecks:
    """Settings of the hit-quality checks.

    Parameters
    ----------
    double_hit_ratio
        A second force peak above this fraction of the main peak, after the main pulse
        has fallen below ``pulse_end_ratio`` of its peak, is a double hit.
    pulse_end_ratio
        Fraction of the peak below which the main pulse counts as ended.
    clip_run
        A channel whose largest absolute value is held for this many consecutive samples
        is clipped (an overloaded input range holds the rail value).
    low_force_ratio
        A hit whose peak force is below this fraction of the median peak of the hits at
        the same DOF is too weak.
    min_force
        Absolute lower limit of the peak force, N (0 disables it).
    enabled
        False turns every check off.
    """

    double_hit_ratio: float = 0.1
    pulse_end_ratio: float = 0.02
    clip_run: int = 3
    low_force_ratio: float = 0.25
    min_force: float = 0.0
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("double_hit_ratio", "pulse_end_ratio", "low_force_ratio"):
            if not 0 <= getattr(self, name) < 1:
                raise InputError(f"{name} must lie in [0, 1); got {getattr(self, name)}", field=name)
        if self.clip_run < 2:
            raise InputError(f"clip_run must be >= 2 samples; got {self.clip_run}", field="clip_run")
        if self.min_force < 0:
            raise InputError(f"min_force must be >= 0 N; got {self.min_force}", field="min_force")


def _longest_runs(at: np.ndarray) -> np.ndarray:
    """Longest run of True along the last axis of a boolean array ``(..., n)``."""
    flat = at.reshape(-1, at.shape[-1])
    out = np.zeros(flat.shape[0], dtype=int)
    for i, row in enumerate(flat):
        edges = np.diff(np.concatenate(([0], row.astype(np.int8), [0])))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        out[i] = int((ends - starts).max()) if starts.size else 0
    return out.reshape(at.shape[:-1])


def block_problems(
    block: np.ndarray, hits: Sequence[Hit], checks: HitChecks = HitChecks(), *, force_peaks: np.ndarray | None = None
) -> list[list[str]]:
    """The reasons to reject each hit on its own (double hit, clipping), all at once.

    ``block`` holds the hits' raw channels, ``(n_hits, 1 + n_outputs, n_samples)``: the force in
    channel 0, then the responses (as :class:`~ema.records.Hit` has them); ``hits`` gives their
    sampling rate, pretrigger and output DOFs. Empty lists for good hits. ``force_peaks``, if
    given (an array of ``n_hits``), receives each hit's peak force ``max |f|`` (for
    :func:`low_force_problems`, without another pass over the force).

    Three passes over ``|block|`` whatever the number of hits: the peak of every channel
    (``argmax``), the largest value left when each peak sample is set aside (a channel can only
    be clipped if its peak value occurs twice: only such channels are scanned for the run), and
    the force's double-hit search, done for all hits at once on the force channel.
    """
    if not checks.enabled and force_peaks is None:
        return [[] for _ in hits]
    a = np.abs(block)
    k, c, n = a.shape
    index = a.argmax(axis=-1)  # (k, c): first sample of each channel's peak
    peak = np.take_along_axis(a, index[:, :, None], axis=-1)[:, :, 0]
    fpeak = peak[:, 0]
    if force_peaks is not None:
        force_peaks[...] = fpeak
    if not checks.enabled:
        return [[] for _ in hits]
    # clipping: the peak value held for clip_run samples; a second sample at the peak first
    threshold = peak * (1 - 1e-9)
    flat = a.reshape(k * c, n)
    rows = np.arange(k * c)
    cols = index.reshape(-1)
    flat[rows, cols] = -1.0  # a is our own copy; the peak samples are put back below
    second = flat.max(axis=-1).reshape(k, c)
    flat[rows, cols] = peak.reshape(-1)
    many = second >= threshold
    runs = np.where(many, 2, 1)
    if many.any():
        runs[many] = _longest_runs(a[many] >= threshold[many][:, None])
    clipped = (runs >= checks.clip_run) & (peak > 0)
    # double hit: after the force falls below pulse_end_ratio × peak, the largest value that follows
    force = a[:, 0]
    samples = np.arange(n)
    after = samples[None, :] >= index[:, :1]
    below = after & (force < (checks.pulse_end_ratio * fpeak)[:, None])
    first_below = below.argmax(axis=-1)
    ended = below[np.arange(k), first_below]
    rest = np.where(samples[None, :] >= first_below[:, None], force, -1.0)
    second_at = rest.argmax(axis=-1)
    second_peak = np.where(ended, rest[np.arange(k), second_at], 0.0)
    second_at = np.where(ended, second_at, -1)
    out = []
    for i, hit in enumerate(hits):
        problems = []
        if fpeak[i] < checks.min_force or fpeak[i] == 0:
            problems.append(f"force peak {fpeak[i]:.3g} N is below the minimum {checks.min_force:.3g} N")
        if second_at[i] >= 0 and second_peak[i] > checks.double_hit_ratio * fpeak[i]:
            t = second_at[i] / hit.sampling_rate - hit.pretrigger
            problems.append(f"double hit: a second impact of {100 * second_peak[i] / fpeak[i]:.0f} % of the peak at {t:.4f} s after the trigger")
        if clipped[i, 0]:
            problems.append("force channel clipped (overload): its peak value is held for several samples")
        if clipped[i, 1:].any():
            for j, dof in enumerate(hit.outputs):
                if clipped[i, 1 + j]:
                    problems.append(f"response {dof} clipped (overload): its peak value is held for several samples")
        out.append(problems)
    return out


def hit_problems(hit: Hit, checks: HitChecks = HitChecks()) -> list[str]:
    """Reasons to reject one hit on its own (double hit, clipping), empty if it is fine
    (:func:`block_problems` on one hit)."""
    block = np.concatenate((hit.force[None, :], hit.response))[None]
    return block_problems(block, [hit], checks)[0]


def low_force_problems(peaks: np.ndarray, checks: HitChecks = HitChecks()) -> list[str | None]:
    """For the peak forces of the hits at one DOF, the reason each is too weak (or None)."""
    peaks = np.asarray(peaks, dtype=float)
    if not checks.enabled or peaks.size < 2:
        return [None] * peaks.size
    median = float(statistics.median(peaks.tolist()))  # a handful of hits: no numpy call overhead
    return [
        f"force peak {p:.3g} N is below {100 * checks.low_force_ratio:.0f} % of the median {median:.3g} N at this DOF"
        if p < checks.low_force_ratio * median
        else None
        for p in peaks
    ]
