"""Speaker check: keep only words spoken while the pointing user is visible.

The paper chose VOSK partly for speaker identification. No speaker model ships offline here,
so this check is *presence*, not identity: a word counts only if, at its time, perception
saw a person (a skeleton with both forearm joints of the pointing arm). What it verifies:
someone was in front of the camera with a trackable arm while the word was spoken. What it
does not verify: that this person spoke (a voice from a radio or a second person off camera
while the user stands there still passes), nor who the person is.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable, Sequence

from nmm_hri.messages import Skeleton, Word


def presence_intervals(skeletons: Iterable[Skeleton], arm: str = "right",
                       max_gap_s: float = 0.5) -> list[tuple[float, float]]:
    """Time intervals in which the user's pointing arm was tracked (gaps <= max_gap_s merged)."""
    times = sorted(s.t for s in skeletons
                   if f"{arm}_elbow" in s.joints and f"{arm}_wrist" in s.joints)
    intervals: list[tuple[float, float]] = []
    for t in times:
        if intervals and t - intervals[-1][1] <= max_gap_s:
            intervals[-1] = (intervals[-1][0], t)
        else:
            intervals.append((t, t))
    return intervals


def gate_words(words: Sequence[Word], intervals: Sequence[tuple[float, float]],
               margin_s: float = 0.5) -> tuple[list[Word], list[Word]]:
    """(kept, dropped): a word is kept if it overlaps a presence interval (+/- margin_s)."""
    starts = [a for a, _ in intervals]
    kept: list[Word] = []
    dropped: list[Word] = []
    for w in words:
        i = bisect.bisect_right(starts, w.t_end + margin_s) - 1
        ok = i >= 0 and intervals[i][1] + margin_s >= w.t_start
        (kept if ok else dropped).append(w)
    return kept, dropped
