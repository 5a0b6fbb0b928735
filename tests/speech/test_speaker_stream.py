from __future__ import annotations

from nmm_hri.messages import Skeleton, Word
from nmm_hri.speech import StreamConfig, StreamingRecogniser
from nmm_hri.speech.audio import SimulatedUtterance
from nmm_hri.speech.speaker import gate_words, presence_intervals


def test_words_without_a_visible_user_are_dropped() -> None:
    arm = {"right_elbow": (0.0, 0.0, 1.0), "right_wrist": (0.2, 0.0, 1.0)}
    skeletons = [Skeleton(t=1.0 + 0.1 * k, joints=arm) for k in range(20)]  # 1.0 .. 2.9 s
    intervals = presence_intervals(skeletons)
    assert intervals == [(1.0, 2.9)] or abs(intervals[0][1] - 2.9) < 1e-9
    words = [Word("pick", 1.2, 1.5), Word("this", 2.0, 2.2), Word("pour", 6.0, 6.3)]
    kept, dropped = gate_words(words, intervals)
    assert [w.text for w in kept] == ["pick", "this"] and [w.text for w in dropped] == ["pour"]


def test_streaming_gives_partials_then_finals_on_the_session_clock() -> None:
    utterance = SimulatedUtterance("pick... this cup... pour it into that bowl", t_start=100.0,
                                   voice="piper")
    rec = StreamingRecogniser("sphinx", config=StreamConfig(partial_every_s=0.2))
    events = list(rec.run(utterance.chunks()))
    partial = [e for e in events if not e.final]
    final = [e for e in events if e.final]
    assert partial and final
    assert all(e.word.t_start >= 100.0 for e in events)
    assert len(rec.reports) == 3  # three fragments
    assert "bowl" in [e.word.text for e in final], [e.word.text for e in final]
    # how soon a fragment is finished after the pause is measured by `nmm-hri bench speech`
    # (finalize_latency_ms per backend, sphinx included), not asserted here
    assert all(r.decode_s >= 0 for r in rec.reports)
