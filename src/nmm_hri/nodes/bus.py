"""A thin Bus over one Zenoh session: publish/subscribe pipeline messages, liveliness.

Every put carries an attachment with the sender's stage and ``time.perf_counter()`` (one
monotonic clock per machine), so a receiver on the same machine can measure latency.
"""

from __future__ import annotations

import json
import queue
import re
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from nmm_hri.errors import MissingExtraError, NmmHriError
from nmm_hri.nodes.codec import decode, encode
from nmm_hri.nodes.keys import Keys

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"

Handler = Callable[[Any, "Meta"], None]


class BusError(NmmHriError):
    """Zenoh could not open a session, or a message could not be sent."""


def load_zenoh() -> Any:
    try:
        import zenoh
    except ImportError:
        raise MissingExtraError("eclipse-zenoh", "distributed") from None
    return zenoh


class Meta:
    """Where a message came from: key, sending stage, send time and origin time (when the
    sensors first published what this message carries; perf_counter seconds)."""

    __slots__ = ("key", "origin", "sent", "stage")

    def __init__(self, key: str, stage: str, sent: float, origin: float) -> None:
        self.key, self.stage, self.sent, self.origin = key, stage, sent, origin


def _pattern(key_expr: str) -> re.Pattern[str]:
    """A Zenoh key expression (with * and **) as a regular expression."""
    parts = []
    for chunk in key_expr.split("/"):
        parts.append(".*" if chunk == "**" else "[^/]+" if chunk == "*" else re.escape(chunk))
    return re.compile("/".join(parts).replace("/.*", "(/.*)?") if key_expr.endswith("**")
                      else "/".join(parts))


def zenoh_config(mode: str = "client", connect: Sequence[str] = (), listen: Sequence[str] = ()
                 ) -> Any:
    zenoh = load_zenoh()
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    return conf


class Bus:
    """Bus(stage, connect=[...]) -> publish(key, msg), subscribe(key, handler), close()."""

    def __init__(self, stage: str, *, connect: Sequence[str] = (DEFAULT_ENDPOINT,),
                 listen: Sequence[str] = (), mode: str | None = None, rig: str = "default"
                 ) -> None:
        self.zenoh = load_zenoh()
        self.stage = stage
        self.keys = Keys(rig)
        mode = mode or ("client" if connect and not listen else "peer")
        try:
            self.session = self.zenoh.open(zenoh_config(mode, connect, listen))
        except Exception as exc:  # zenoh raises its own ZError
            raise BusError(f"could not open a Zenoh session ({mode}, connect={list(connect)}, "
                           f"listen={list(listen)}): {exc}") from None
        self._publishers: dict[str, Any] = {}
        self._keep: list[Any] = []
        self._lock = threading.Lock()
        self._token: Any = None
        # Zenoh's callbacks only enqueue; one thread runs the handlers, so handlers may
        # publish (declaring inside a Zenoh callback can deadlock) and never run at once.
        self._inbox: queue.SimpleQueue[tuple[Callable[..., None], tuple[Any, ...]] | None] = \
            queue.SimpleQueue()
        self._dispatcher = threading.Thread(target=self._dispatch, name=f"bus-{stage}",
                                            daemon=True)
        self._dispatcher.start()

    def _dispatch(self) -> None:
        while True:
            item = self._inbox.get()
            if item is None:
                return
            fn, args = item
            try:
                fn(*args)
            except Exception as exc:  # a bad message must not kill the node
                print(f"[{self.stage}] handler failed: {type(exc).__name__}: {exc}",
                      file=sys.stderr, flush=True)

    def publish(self, key: str, msg: Any, origin: float | None = None) -> None:
        """Send msg; origin: when its content first entered the system (forwarders pass
        the origin of what they forward; default now)."""
        payload, encoding = encode(msg)
        with self._lock:
            pub = self._publishers.get(key)
            if pub is None:
                pub = self.session.declare_publisher(key, encoding=encoding)
                self._publishers[key] = pub
        now = time.perf_counter()
        attachment = f"{self.stage} {now:.9f} {origin or now:.9f}".encode()
        pub.put(payload, attachment=attachment)

    def subscribe(self, key: str, handler: Handler) -> None:
        def on_sample(sample: Any) -> None:
            att = sample.attachment
            stage, sent, origin = "?", 0.0, 0.0
            if att is not None:
                parts = att.to_bytes().decode().split()
                if len(parts) == 3:
                    stage, sent, origin = parts[0], float(parts[1]), float(parts[2])
            meta = Meta(str(sample.key_expr), stage, sent, origin)
            self._inbox.put((lambda: handler(decode(sample.payload.to_bytes()), meta), ()))

        self._keep.append(self.session.declare_subscriber(key, on_sample))

    def route(self, key: str, routes: Sequence[tuple[str, Handler]]) -> None:
        """One subscriber on `key` (a wildcard) dispatching to the first matching route.

        Zenoh calls one subscriber's callback in arrival order, but separate subscribers
        concurrently: messages that must stay ordered (a scene before its rays, words
        before their end of stream) share one routed subscriber."""
        compiled = [(_pattern(k), h) for k, h in routes]

        def handler(msg: Any, meta: Meta) -> None:
            for pattern, h in compiled:
                if pattern.fullmatch(meta.key):
                    h(msg, meta)
                    return

        self.subscribe(key, handler)

    def announce(self) -> None:
        """Declare this stage's liveliness token (it vanishes when the process dies)."""
        self._token = self.session.liveliness().declare_token(self.keys.alive(self.stage))

    def watch_stages(self, on_change: Callable[[str, bool], None]) -> None:
        """on_change(stage, alive) for every stage token, including those already there."""
        put = self.zenoh.SampleKind.PUT

        def on_sample(sample: Any) -> None:
            self._inbox.put((on_change, (self.keys.stage_of(str(sample.key_expr)),
                                         sample.kind == put)))

        self._keep.append(self.session.liveliness().declare_subscriber(
            self.keys.alive("*"), on_sample, history=True))

    def report(self, text: str, **fields: Any) -> None:
        """A human-readable event every stage and the UI can show."""
        self.publish(self.keys.event(self.stage),
                     {"type": "event", "stage": self.stage, "text": text, **fields})

    def close(self) -> None:
        self._inbox.put(None)
        try:
            if self._token is not None:
                self._token.undeclare()
            self.session.close()
        except Exception:  # closing twice or after the router went away
            pass


def run_router(listen: Sequence[str] = ("tcp/127.0.0.1:7447",), stop: threading.Event | None
               = None) -> None:
    """A Zenoh router in this process (any zenohd works too); runs until stop is set."""
    zenoh = load_zenoh()
    session = zenoh.open(zenoh_config("router", listen=listen))
    try:
        (stop or threading.Event()).wait()
    finally:
        session.close()
