"""Hub: hands what the world thread publishes to every connected page (asyncio side).

The world thread calls publish_event / publish_frame; each page's sender task awaits its
own queue. Frames coalesce: a slow page gets the newest frame, never a backlog.
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections import deque
from typing import Any

FRAME = object()  # marker in a client queue: send the client's newest frame


class Client:
    def __init__(self) -> None:
        self.queue: asyncio.Queue[Any] = asyncio.Queue()
        self.frame: bytes | None = None

    def offer_frame(self, data: bytes) -> None:
        if self.frame is None:
            self.queue.put_nowait(FRAME)
        self.frame = data

    def take_frame(self) -> bytes | None:
        data, self.frame = self.frame, None
        return data


class Hub:
    def __init__(self, history: int = 300) -> None:
        self._loop: asyncio.AbstractEventLoop | None = None
        self._clients: set[Client] = set()
        self._lock = threading.Lock()
        self.history: deque[dict[str, Any]] = deque(maxlen=history)
        self.state: dict[str, Any] = {}
        self.latest_frame: bytes | None = None
        self.frames_published = 0

    def bind(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop

    def add(self) -> Client:
        client = Client()
        with self._lock:
            self._clients.add(client)
        return client

    def remove(self, client: Client) -> None:
        with self._lock:
            self._clients.discard(client)

    def _each(self, fn_name: str, arg: Any) -> None:
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        with self._lock:
            clients = list(self._clients)
        for c in clients:
            try:
                if fn_name == "frame":
                    loop.call_soon_threadsafe(c.offer_frame, arg)
                else:
                    loop.call_soon_threadsafe(c.queue.put_nowait, arg)
            except RuntimeError:  # the loop closed while shutting down
                return

    def publish_event(self, message: dict[str, Any]) -> None:
        """A JSON message for every page (kept in the history for pages that join later)."""
        text = json.dumps(message, default=str)
        with self._lock:
            if message.get("type") == "state":
                self.state = message
            else:
                self.history.append(message)
        self._each("event", text)

    def publish_frame(self, header: dict[str, Any], jpeg: bytes) -> None:
        """A binary frame: 4-byte big-endian header length, JSON header, JPEG bytes."""
        h = json.dumps(header, separators=(",", ":")).encode()
        data = len(h).to_bytes(4, "big") + h + jpeg
        self.latest_frame = jpeg
        self.frames_published += 1
        self._each("frame", data)

    def snapshot(self) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        with self._lock:
            return dict(self.state), list(self.history)
