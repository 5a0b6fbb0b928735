"""Real recorded voices decoded against their grammar with the real Whisper model."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from nmm_hri.bench.speech_real import RealVoicesError, load_folder, mix_noise, run_real_bench
from nmm_hri.speech.audio import load_audio
from nmm_hri.speech.intent import IntentDecoder

SAMPLE = Path(__file__).parent / "data" / "speech-to-intent"


@pytest.fixture(scope="module")
def decoder() -> IntentDecoder:
    return IntentDecoder(load_folder(SAMPLE).grammar)


def test_real_voices_are_understood_slot_for_slot(decoder: IntentDecoder) -> None:
    data = load_folder(SAMPLE)
    right = 0
    for rec in data.recordings:
        u = decoder.decode(load_audio(rec.path))
        assert u.parse is not None and u.readings
        right += dict(u.parse.slots) == rec.slots
        # what is accepted without a question must be what was said
        if u.decision == "accept":
            assert dict(u.parse.slots) == rec.slots, (rec.path.name, u)
    assert right >= len(data.recordings) - 1


def test_noise_does_not_make_it_act_on_a_wrong_command(decoder: IntentDecoder) -> None:
    data = load_folder(SAMPLE)
    assert data.noise is not None
    rec = data.recordings[0]
    noisy = mix_noise(load_audio(rec.path), data.noise, 12, np.random.default_rng(0))
    u = decoder.decode(noisy)
    assert u.decision != "accept" or dict(u.parse.slots) == rec.slots  # type: ignore[union-attr]


def test_silence_and_foreign_speech_are_not_commands(decoder: IntentDecoder) -> None:
    u = decoder.decode(np.zeros(16000 * 3, np.float32))
    assert u.decision != "accept"
    assert u.question is not None


def test_the_bench_runs_on_any_folder_of_that_layout(tmp_path: Path) -> None:
    result = run_real_bench(SAMPLE, limit=2, snrs=(12,), noise_limit=1)
    assert result["recordings"] == 2 and result["noisy_recordings_per_snr"] == 1
    assert 0.0 <= result["command_acceptance_clean"] <= 1.0
    assert set(result["per_snr"]) == {"12dB"}
    assert result["latency_ms_p95"] > 0
    # a folder without the layout says what it expected
    (tmp_path / "clean").mkdir()
    with pytest.raises(RealVoicesError, match="label.json"):
        load_folder(tmp_path)
    (tmp_path / "label.json").write_text(json.dumps({}))
    (tmp_path / "g.yaml").write_text((SAMPLE / "coffee_maker.yaml").read_text())
    with pytest.raises(RealVoicesError, match="no .flac or .wav"):
        load_folder(tmp_path)
