"""Many voices end to end: the listening conditions and one real run through the stack."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("faster_whisper")

from nmm_hri.bench.voices import CONDITIONS, degrade, run_voices_bench, speak_item  # noqa: E402

ROOT = Path(__file__).parents[2] / "corpus" / "language"


def _rms(x: np.ndarray) -> float:  # type: ignore[type-arg]
    return float(np.sqrt(np.mean(x.astype(np.float64) ** 2)))


def test_each_condition_changes_the_sound_and_keeps_its_length() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(16000) / 16000
    tone = (0.3 * np.sin(2 * np.pi * 150 * t) + 0.1 * np.sin(2 * np.pi * 5000 * t))
    tone = tone.astype(np.float32)
    assert np.array_equal(degrade(tone, "clean", rng), tone)
    for condition in CONDITIONS:
        out = degrade(tone, condition, rng)
        assert out.shape == tone.shape and np.all(np.isfinite(out))
        assert np.max(np.abs(out)) <= 0.7 + 1e-6
        assert not np.allclose(out, tone, atol=1e-3), condition
    # the cheap microphone keeps the voice band only: 150 Hz and 5 kHz are cut
    band = degrade(tone, "band", rng)
    assert _rms(band) < 0.05
    with pytest.raises(ValueError, match="conditions"):
        degrade(tone, "underwater", rng)


def test_a_pointed_word_is_timed_where_it_is_spoken() -> None:
    item = {"id": "x", "scene": "kitchen", "holding": None,
            "say": "pick up that@cup_red ... and pour it into the green bowl",
            "expect": ["pick cup_red", "pour bowl_green"]}
    audio, truth = speak_item(item, "espeak:en-gb-scotland+m3", 160)
    words = [w for w, _, _, _ in truth]
    assert words == ["pick", "up", "that", "and", "pour", "it", "into", "the", "green",
                     "bowl"]
    that = next(x for x in truth if x[1] == "cup_red")
    assert that[0] == "that" and 0.2 < that[2] < that[3] < len(audio) / 16000
    # the hesitation is a real pause: nothing spoken between "that" and "and"
    gap = truth[3][2] - truth[2][3]
    assert gap > 0.3


def test_every_written_word_keeps_its_time_when_the_synthesiser_speaks_fewer() -> None:
    # espeak speaks "hand me that one" as fewer words than written: the last fragment and
    # the pointing on it must still be timed in that fragment, never dropped
    item = {"id": "x", "scene": "clutter", "holding": None,
            "say": "hand me that@cup_green one - oops, wrong one, that@cup_white one",
            "expect": ["pick cup_white", "pass"]}
    audio, truth = speak_item(item, "espeak:en-gb-x-gbclan+f2", 160)
    assert [w for w, _, _, _ in truth] == ["hand", "me", "that", "one", "oops", "wrong",
                                           "one", "that", "one"]
    white = next(x for x in truth if x[1] == "cup_white")
    oops = next(x for x in truth if x[0] == "oops")
    assert white[2] > oops[3] and white[3] <= len(audio) / 16000


def test_commands_spoken_by_unseen_voices_go_through_the_whole_stack() -> None:
    result = run_voices_bench(ROOT, part="heldout", per_voice=1,
                              voices=("espeak:en-us+m7", "piper"), conditions=("clean",))
    assert result["clean"]["n"] == 2
    shares = result["clean"]
    assert abs(sum(shares[k] for k in ("correct", "asked", "refused", "wrong")) - 1) < 1e-6
    assert 0.0 <= shares["keyword_accuracy"] <= 1.0
    assert set(result["per_voice_result"]) == {"espeak:en-us+m7", "piper"}
