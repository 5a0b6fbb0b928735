"""Speech: audio sources, VAD, offline streaming ASR with word times, vocabulary repair.

Public entry points::

    transcribe_utterance(text, t_start, scene_classes, scene_colours, backend="default")
    recognise_file(path, t_start=0.0, scene_classes=None, scene_colours=None, backend=...)
    StreamingRecogniser(backend, SpeechContext.make(classes, colours)).feed(chunk)

Backends: whisper-tiny-fast (the default), whisper-tiny, whisper-base, sphinx, vosk
("default" is DEFAULT_BACKEND).
"""

from nmm_hri.speech.api import recognise_file, transcribe_utterance
from nmm_hri.speech.audio import (
    ArraySource,
    AudioError,
    AudioSource,
    FileSource,
    MicrophoneSource,
    SimulatedUtterance,
    load_audio,
)
from nmm_hri.speech.backends import (
    BACKENDS,
    DEFAULT_BACKEND,
    BackendError,
    backend_names,
    get_backend,
)
from nmm_hri.speech.context import SpeechContext
from nmm_hri.speech.repair import VocabularyRepair, repair_words
from nmm_hri.speech.stream import (
    SegmentReport,
    StreamConfig,
    StreamingRecogniser,
    WordEvent,
    recognise_samples,
)

__all__ = [
    "BACKENDS",
    "DEFAULT_BACKEND",
    "ArraySource",
    "AudioError",
    "AudioSource",
    "BackendError",
    "FileSource",
    "MicrophoneSource",
    "SegmentReport",
    "SimulatedUtterance",
    "SpeechContext",
    "StreamConfig",
    "StreamingRecogniser",
    "VocabularyRepair",
    "WordEvent",
    "backend_names",
    "get_backend",
    "load_audio",
    "recognise_file",
    "recognise_samples",
    "repair_words",
    "transcribe_utterance",
]
