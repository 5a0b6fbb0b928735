""""Stop", "halt", "freeze" heard at any time: keyword spotting on the microphone's stream.

The command recogniser (Whisper) hears a whole utterance after the talk button is let go;
a STOP must not wait for that. Every chunk of microphone audio the page streams (while the
talk button is held, and all the time when "Listen for stop" is on) also goes to
pocketsphinx's keyword spotter (its wheel ships the English model), in a worker thread of
its own, chunk by chunk (~100 ms), so a stop word halts the arm mid-utterance and during
motion. About 0.02-0.05 x real time on one core.

Thresholds (pocketsphinx's per-phrase kws thresholds), chosen on synthetic speech: Piper
and espeak-ng, each phrase after 0.4, 1 and 2 s of silence; 10 phrases with a stop word, 15
commands and near words without ("hand me the bottle", "hold it", "free the cup", "top it
up", "step back"), 150 clips. "stop" at 1e-10 was heard in 29 of 30 clips, "freeze" at 1e-5
in 12 of 12, "halt" at 1e+0 in 6 of 18 (looser, it fired on "hand me", "hold it", "pour");
1 clip of 90 without a stop word stopped ("free the cup" as "freeze"). A false stop halts
the arm, never moves it. No real recorded voice was tried.
"""

from __future__ import annotations

import importlib.util
import logging
import queue
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

log = logging.getLogger(__name__)

THRESHOLDS = {"stop": "1e-10", "freeze": "1e-5", "halt": "1e+0"}
COOLDOWN_S = 1.0  # one spoken stop is one STOP


def available() -> tuple[bool, str]:
    if importlib.util.find_spec("pocketsphinx") is None:
        return False, "pocketsphinx is not installed: pip install 'nmm-hri[speech]'"
    return True, ""


class StopSpotter:
    """feed(pcm16 bytes at 16 kHz) from any thread; on_stop(word) from the spotter's thread."""

    def __init__(self, on_stop: Callable[[str], None]) -> None:
        self.on_stop = on_stop
        ok, self.reason = available()
        self._queue: queue.Queue[bytes | None] = queue.Queue(maxsize=200)
        self._thread: threading.Thread | None = None
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self.heard: list[tuple[float, str]] = []  # (wall time, word)
        self.samples = 0
        if ok:
            self._thread = threading.Thread(target=self._run, name="nmm-hri-stop-words",
                                            daemon=True)
            self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def feed(self, data: bytes) -> None:
        if self._thread is None:
            return
        try:
            self._queue.put_nowait(data)
        except queue.Full:  # never block the server; the spotter is behind
            log.warning("the stop-word spotter is behind: a chunk was dropped")

    def close(self) -> None:
        if self._thread is not None:
            self._queue.put(None)

    def _run(self) -> None:
        try:
            from pocketsphinx import Decoder

            # the decoder reads its keyword file when an utterance starts: keep it
            self._tmp = tempfile.TemporaryDirectory()
            kws = Path(self._tmp.name) / "stop.kws"
            kws.write_text("".join(f"{w} /{t}/\n" for w, t in THRESHOLDS.items()))
            decoder = Decoder(kws=str(kws), loglevel="FATAL")
            decoder.start_utt()
        except Exception as exc:  # the page still has the STOP button and the Escape key
            log.exception("the stop-word spotter did not start")
            self.reason = f"the stop-word spotter did not start: {exc}"
            self._thread = None
            return
        last = 0.0
        while True:
            data = self._queue.get()
            if data is None:
                return
            self.samples += len(data) // 2
            decoder.process_raw(data[: len(data) - len(data) % 2], False, False)
            hyp = decoder.hyp()
            if hyp is None:
                continue
            word = hyp.hypstr.split()[0] if hyp.hypstr.split() else "stop"
            decoder.end_utt()
            decoder.start_utt()
            now = time.monotonic()
            if now - last < COOLDOWN_S:
                continue
            last = now
            self.heard.append((time.time(), word))
            try:
                self.on_stop(word)
            except Exception:
                log.exception("stopping on a spoken %r failed", word)
