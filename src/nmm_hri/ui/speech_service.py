"""The browser microphone's way to the speech stage (nmm_hri.speech), when installed.

Audio arrives from the page as 16 kHz mono 16-bit PCM while the talk button is held; on
release the whole utterance goes to the ASR backend in a worker thread (never the world
thread: recognition takes 0.5-1 s on two cores). Words come back with times from the
start of the utterance.
"""

from __future__ import annotations

import importlib.util
import logging
import threading
from collections.abc import Callable, Iterable
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

log = logging.getLogger(__name__)

SAMPLE_RATE_HZ = 16000
MAX_UTTERANCE_S = 20.0
WordTuple = tuple[str, float, float, float]  # text, t_start, t_end (s from start), confidence


class Recogniser(Protocol):
    name: str

    def recognise(self, samples: npt.NDArray[np.float32]) -> list[WordTuple]: ...


class _StageRecogniser:
    """nmm_hri.speech's default backend, with the scene's vocabulary as context."""

    def __init__(self, scene_classes: Iterable[str] | None,
                 scene_colours: Iterable[str] | None = None) -> None:
        from nmm_hri.speech.backends import DEFAULT_BACKEND

        self.name = f"{DEFAULT_BACKEND} (nmm_hri.speech)"
        # None = every class/colour of the vocabulary; an empty set would mean "none here"
        self._classes = None if scene_classes is None else tuple(scene_classes)
        self._colours = None if scene_colours is None else tuple(scene_colours)
        self._backend: Any = None
        self._context: Any = None
        self._lock = threading.Lock()

    def load(self) -> None:
        """Load the model (seconds); recognise() does it on first use otherwise."""
        with self._lock:
            if self._backend is None:
                from nmm_hri.speech.backends import get_backend
                from nmm_hri.speech.context import SpeechContext

                self._backend = get_backend("default")
                self._context = SpeechContext.make(self._classes, self._colours)

    def recognise(self, samples: npt.NDArray[np.float32]) -> list[WordTuple]:
        self.load()
        words = self._backend.recognise(samples, self._context)
        return [(w.text, float(w.t_start), float(w.t_end), float(w.confidence)) for w in words]


def detect(scene_classes: Iterable[str] | None = None,
           scene_colours: Iterable[str] | None = None) -> tuple[Recogniser | None, str]:
    """(recogniser, why not): the speech stage if it and an ASR engine are installed.

    scene_classes / scene_colours: what is in the scene, to bias the recogniser to it."""
    try:
        import nmm_hri.speech.backends
        import nmm_hri.speech.context  # noqa: F401
    except Exception as exc:  # the stage is being built; any import failure means "absent"
        return None, f"the speech stage does not import ({type(exc).__name__}: {exc})"
    engines = [m for m in ("faster_whisper", "pocketsphinx") if importlib.util.find_spec(m)]
    if not engines:
        return None, "no ASR engine is installed: pip install 'nmm-hri[speech]'"
    try:
        return _StageRecogniser(scene_classes, scene_colours), ""
    except Exception as exc:
        return None, f"the speech stage could not start ({type(exc).__name__}: {exc})"


class SpeechService:
    """Collects one utterance's audio and recognises it in a worker thread."""

    def __init__(self, recogniser: Recogniser | None, reason: str = "") -> None:
        self.recogniser = recogniser
        self.reason = reason
        self._chunks: list[npt.NDArray[np.int16]] = []
        self._lock = threading.Lock()
        self.samples_received = 0
        self.held = False  # the talk button is down: the audio is that utterance

    @property
    def available(self) -> bool:
        return self.recogniser is not None

    def status(self) -> dict[str, Any]:
        if self.recogniser is None:
            return {"available": False, "reason": self.reason or "speech is not installed",
                    "samples_received": self.samples_received}
        return {"available": True, "name": self.recogniser.name,
                "samples_received": self.samples_received}

    def warm_up(self) -> None:
        """Load the recogniser's model in the background, so the first utterance is not slow."""
        load = getattr(self.recogniser, "load", None)
        if load is None:
            return

        def work() -> None:
            try:
                load()
            except Exception:  # recognise() will fail again and say why on the page
                log.exception("the speech model could not be loaded")

        threading.Thread(target=work, name="nmm-hri-asr-load", daemon=True).start()

    def start(self) -> None:
        with self._lock:
            self._chunks = []
            self.held = True

    def add_pcm16(self, data: bytes) -> None:
        pcm = np.frombuffer(data[: len(data) - len(data) % 2], dtype="<i2")
        with self._lock:
            if sum(len(c) for c in self._chunks) < MAX_UTTERANCE_S * SAMPLE_RATE_HZ:
                self._chunks.append(pcm.copy())
            self.samples_received += len(pcm)

    def finish(self, on_words: Callable[[list[WordTuple]], None],
               on_error: Callable[[str], None]) -> None:
        """Recognise what was collected since start(), in a worker thread."""
        with self._lock:
            chunks, self._chunks = self._chunks, []
            self.held = False
        samples = (np.concatenate(chunks).astype(np.float32) / 32768.0) if chunks \
            else np.zeros(0, np.float32)
        if self.recogniser is None:
            on_error(self.status()["reason"])
            return
        recogniser = self.recogniser

        def work() -> None:
            try:
                on_words(recogniser.recognise(samples) if len(samples) else [])
            except Exception as exc:  # report on the page; typing still works
                log.exception("speech recognition failed")
                on_error(f"speech recognition failed: {exc}")

        threading.Thread(target=work, name="nmm-hri-asr", daemon=True).start()
