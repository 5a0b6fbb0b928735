"""The two calls the demo and the CLI use: speak-and-recognise, and recognise a file."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from nmm_hri.messages import Word
from nmm_hri.speech.audio import SimulatedUtterance, load_audio
from nmm_hri.speech.context import SpeechContext
from nmm_hri.speech.stream import StreamConfig, recognise_samples
from nmm_hri.vocabulary import Vocabulary


def transcribe_utterance(
    text: str,
    t_start: float,
    scene_classes: Iterable[str] | None = None,
    scene_colours: Iterable[str] | None = None,
    backend: str = "default",
    voice: str = "piper",
    rate: float = 1.0,
    gap_s: float = 0.35,
    vocabulary: Vocabulary | None = None,
) -> list[Word]:
    """Speak ``text`` with a real synthesiser at session time ``t_start`` and recognise it.

    Fragment separators in the text ("pick... this cup... pour... that") become pauses of
    gap_s. The audio starts at t_start (0.3 s of silence precede the first word). Returns
    the final, repaired words on the session clock; synthesised audio is cached on disk.
    """
    utterance = SimulatedUtterance(text, t_start=t_start, voice=voice, rate=rate, gap_s=gap_s)
    samples, _ = utterance.render()
    context = SpeechContext.make(scene_classes, scene_colours, vocabulary)
    words, _ = recognise_samples(samples, t_start, backend, context)
    return words


def recognise_file(
    path: str | Path,
    t_start: float = 0.0,
    scene_classes: Iterable[str] | None = None,
    scene_colours: Iterable[str] | None = None,
    backend: str = "default",
    vocabulary: Vocabulary | None = None,
    config: StreamConfig | None = None,
) -> list[Word]:
    """Final, repaired words of a WAV/FLAC file whose first sample is at session time t_start."""
    samples = load_audio(path)
    context = SpeechContext.make(scene_classes, scene_colours, vocabulary)
    words, _ = recognise_samples(samples, t_start, backend, context, config)
    return words
