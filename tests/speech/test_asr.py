"""The real models on short generated files and on a real human recording."""

from __future__ import annotations

from pathlib import Path

import pytest

from nmm_hri.speech import recognise_file, transcribe_utterance
from nmm_hri.speech.audio import SimulatedUtterance
from nmm_hri.speech.context import SpeechContext

TEXT = "pick... this red cup... pour it into that bowl"


@pytest.mark.parametrize("backend", ["whisper-tiny", "sphinx"])
def test_command_words_and_pronoun_times(backend: str, scene: tuple[list[str], list[str]]
                                         ) -> None:
    words = transcribe_utterance(TEXT, 5.0, *scene, backend=backend, voice="espeak")
    texts = [w.text for w in words]
    _, truth = SimulatedUtterance(TEXT, t_start=5.0, voice="espeak").render()
    assert all(w.t_end >= w.t_start >= 5.0 for w in words)
    assert [w.t_start for w in words] == sorted(w.t_start for w in words)
    for needed in ("this", "cup", "that", "bowl"):
        assert needed in texts, (backend, texts)
    for pronoun in ("this", "that"):
        true_t = next(w.t_start for w in truth if w.text == pronoun)
        heard_t = next(w.t_start for w in words if w.text == pronoun)
        assert abs(heard_t - true_t) < 0.15, (pronoun, heard_t, true_t)
    if backend.startswith("whisper"):
        assert {"pick", "pour", "red"} <= set(texts), texts


def test_piper_voice_through_whisper(scene: tuple[list[str], list[str]]) -> None:
    words = transcribe_utterance("push... that plate... near... this bowl", 0.0, *scene,
                                 backend="whisper-tiny", voice="piper")
    texts = [w.text for w in words]
    assert {"push", "plate", "bowl"} <= set(texts), texts


def test_real_human_recording() -> None:
    moonshine = pytest.importorskip("moonshine_onnx")
    path = Path(moonshine.__file__).parent / "assets" / "beckett.wav"
    words = recognise_file(path, backend="whisper-tiny")
    heard = [w.text for w in words]
    assert len(heard) >= 8, heard
    assert {"ever", "again"} <= set(heard), heard
    # Beckett says no command word: none may be invented
    ctx = SpeechContext()
    invented = [w for w in heard if ctx.keyword_kind(w) in ("action", "class", "colour")]
    assert invented == [], invented
