"""The real speech and perception stages for live nodes (audio chunks and camera frames)."""

from __future__ import annotations

from collections.abc import Sequence

from nmm_hri.messages import AudioChunk, RGBDFrame, SceneState, Skeleton, Word
from nmm_hri.nodes.stages import Perceiver, Transcriber


def live_transcriber(backend: str = "default") -> Transcriber:
    """Streaming ASR: each audio chunk in, the words it finalised out."""
    from nmm_hri.speech.stream import StreamingRecogniser

    recogniser = StreamingRecogniser(backend)

    def transcribe(chunk: AudioChunk) -> Sequence[Word]:
        return [event.word for event in recogniser.feed(chunk) if event.final]

    return transcribe


def live_perceiver() -> Perceiver:
    """Perception on each RGB-D frame: the objects seen and the person's skeleton."""
    from nmm_hri.perception.pipeline import Perception

    perception = Perception()

    def perceive(frame: RGBDFrame) -> tuple[SceneState | None, Skeleton | None]:
        result = perception.process(frame)
        scene = SceneState(tuple(result.objects)) if result.objects else None
        return scene, result.skeleton

    return perceive
