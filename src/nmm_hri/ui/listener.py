"""Commands spoken with the microphone always on: no button to hold.

While "Listen all the time" is on the page streams every microphone chunk. What arrives
while the talk button is held is that utterance (ui/speech_service.py); the rest comes here:
a worker thread cuts it into utterances (speech/utterances.py, Silero VAD), says when one
begins (the words' clock starts there) and hands each finished one to the command
recogniser, whose words go to the world thread exactly as a held utterance's do. Stop words
are not waited for here: the keyword spotter (ui/stop_words.py) hears the same chunks.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from nmm_hri.ui.speech_service import Recogniser, WordTuple

log = logging.getLogger(__name__)


class CommandListener:
    """feed(pcm16 bytes at 16 kHz) from any thread. on_start() when speech begins,
    on_words(words) with each utterance's words (times from its start), on_error(reason)."""

    def __init__(self, recogniser: Recogniser, on_start: Callable[[], None],
                 on_words: Callable[[list[WordTuple]], None],
                 on_error: Callable[[str], None]) -> None:
        self.recogniser = recogniser
        self.on_start, self.on_words, self.on_error = on_start, on_words, on_error
        self._queue: queue.Queue[bytes | str | None] = queue.Queue(maxsize=400)
        self.utterances = 0  # how many were recognised (the page's status reads it)
        self.reason = ""
        self._thread = threading.Thread(target=self._run, name="nmm-hri-listener",
                                        daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def feed(self, data: bytes) -> None:
        try:
            self._queue.put_nowait(data)
        except queue.Full:  # never block the server; a dropped chunk may garble one utterance
            log.warning("the command listener is behind: a chunk was dropped")

    def reset(self) -> None:
        """The talk button took over (or the stream broke): forget the open utterance."""
        try:
            self._queue.put_nowait("reset")
        except queue.Full:
            log.warning("the command listener is behind: the reset waits")

    def close(self) -> None:
        self._queue.put(None)
        self._thread.join(timeout=5)

    def _run(self) -> None:
        try:
            from nmm_hri.speech.utterances import Utterance, UtteranceSegmenter, UtteranceStarted

            segmenter = UtteranceSegmenter()
        except Exception as exc:  # no VAD model: the page keeps hold-to-talk
            log.exception("the command listener did not start")
            self.reason = f"commands without the button need the speech extra: {exc}"
            return
        while True:
            item = self._queue.get()
            if item is None:
                return
            if item == "reset":
                segmenter.reset()
                continue
            assert isinstance(item, bytes)
            pcm = np.frombuffer(item[: len(item) - len(item) % 2], dtype="<i2")
            for event in segmenter.feed(pcm.astype(np.float32) / 32768.0):
                if isinstance(event, UtteranceStarted):
                    self._call(self.on_start)
                elif isinstance(event, Utterance):
                    self._recognise(event.samples)

    def _recognise(self, samples: npt.NDArray[np.float32]) -> None:
        try:
            words = self.recogniser.recognise(samples)
        except Exception as exc:  # report on the page; the next utterance may work
            log.exception("speech recognition failed")
            reason = f"speech recognition failed: {exc}"
            self._call(lambda: self.on_error(reason))
            return
        self.utterances += 1
        self._call(lambda: self.on_words(words))

    @staticmethod
    def _call(callback: Callable[[], None]) -> None:
        try:
            callback()
        except Exception:  # a callback's fault must not end the listener
            log.exception("a command listener callback failed")
