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
    block: np.ndarray,
    hits: Sequence[Hit],
    checks: HitChecks = HitChecks(),
    *,
    force_peaks: np.ndarray | None = None,
    work: np.ndarray | None = None,
) -> list[list[str]]:
    """The reasons to reject each hit on its own (double hit, clipping), all at once.

    ``block`` holds the hits' raw channels, ``(n_hits, 1 + n_outputs, n_samples)``: the force in
    channel 0, then the responses (as :class:`~ema.records.Hit` has them); ``hits`` gives their
    sampling rate, pretrigger and output DOFs. Empty lists for good hits. ``force_peaks``, if
    given (an array of ``n_hits``), receives each hit's peak force ``max |f|`` (for
    :func:`low_force_problems`, without another pass over the force). ``work``, if given (a
    float array of ``block``'s shape, not ``block`` itself), is overwritten with ``|block|``
    instead of a new array (a caller that checks block after block reuses its pages).

    Two passes over ``|block|`` whatever the number of hits: the peak of every channel
    (``argmax``) and the largest value left when each peak sample is set aside (a channel can
    only be clipped if its peak value occurs twice: only such channels are scanned for the
    run); then the double-hit search on each hit's force after its peak.
    """
    if not checks.enabled and force_peaks is None:
        return [[] for _ in hits]
    if work is not None and (work.shape != block.shape or np.may_share_memory(work, block)):
        raise InputError(f"work must be a separate array of the block's shape {block.shape}", field="work")
    a = np.abs(block, out=work)
    k, c, n = a.shape
    flat = a.reshape(k * c, n)  # a view: a is our own copy
    cols = flat.argmax(axis=-1)  # first sample of each channel's peak
    rows = np.arange(k * c)
    peak = flat[rows, cols]
    fpeak = peak.reshape(k, c)[:, 0]
    if force_peaks is not None:
        force_peaks[...] = fpeak
    if not checks.enabled:
        return [[] for _ in hits]
    # clipping: the peak value held for clip_run samples; a second sample at the peak first
    threshold = peak * (1 - 1e-9)
    flat[rows, cols] = -1.0  # the peak samples set aside, put back below
    many = flat.max(axis=-1) >= threshold
    flat[rows, cols] = peak
    clipped = np.zeros(k * c, dtype=bool)
    if many.any():
        clipped[many] = (_longest_runs(flat[many] >= threshold[many][:, None]) >= checks.clip_run) & (peak[many] > 0)
    clipped = clipped.reshape(k, c)
    # double hit: after the force falls below pulse_end_ratio × peak, the largest value that follows.
    # One hit at a time on its force alone: a boolean argmax stops at the first True, so the
    # search for the pulse's end reads only the pulse (measured: 4× faster than the same on
    # the (hits, samples) array with masks).
    start = cols.reshape(k, c)[:, 0].tolist()
    fpeaks = fpeak.tolist()
    out = []
    for i, hit in enumerate(hits):
        problems = []
        f_max = fpeaks[i]
        if f_max < checks.min_force or f_max == 0:
            problems.append(f"force peak {f_max:.3g} N is below the minimum {checks.min_force:.3g} N")
        tail = a[i, 0, start[i] :]
        below = tail < checks.pulse_end_ratio * f_max
        j = int(below.argmax())
        if below[j]:
            rest = tail[j:]
            m = int(rest.argmax())
            second = float(rest[m])
            if second > checks.double_hit_ratio * f_max:
                t = (start[i] + j + m) / hit.sampling_rate - hit.pretrigger
                problems.append(f"double hit: a second impact of {100 * second / f_max:.0f} % of the peak at {t:.4f} s after the trigger")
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
