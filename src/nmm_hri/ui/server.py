"""`nmm-hri serve`: the web page and its live feed (FastAPI + websockets, localhost).

    run_server(port=8765)                 # blocks; Ctrl-C stops the world and the server
    serve(args)                           # the CLI entry: args from add_serve_arguments()

Everything the page loads is served from nmm_hri/ui/static (no CDN, no external request:
the Content-Security-Policy forbids any). One websocket per page carries JSON messages
(state, events), binary camera frames (server -> page) and microphone PCM (page -> server).
"""


import argparse
import asyncio
import contextlib
import json
import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from nmm_hri.cli_args import UsageError, check_port_free, port, positive_float, positive_int
from nmm_hri.errors import NmmHriError
from nmm_hri.ui.hub import FRAME, Hub
from nmm_hri.ui.listener import CommandListener
from nmm_hri.ui.speech_service import SpeechService, detect
from nmm_hri.ui.stop_words import StopSpotter
from nmm_hri.ui.voice import SpokenFeedback
from nmm_hri.ui.world_thread import UiConfig, WorldThread

log = logging.getLogger(__name__)
STATIC_DIR = Path(__file__).with_name("static")
CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
       "connect-src 'self'; media-src 'self' blob:; object-src 'none'; base-uri 'none'; "
       "form-action 'self'; frame-ancestors 'self'")
INSTALL_HINT = "pip install 'nmm-hri[ui]'  (fastapi, uvicorn, websockets)"


class UiError(NmmHriError):
    """The web interface cannot start (a missing package, a port in use...)."""


def _require() -> None:
    missing = []
    for mod in ("fastapi", "uvicorn", "websockets"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        raise UiError(f"the web interface needs {', '.join(missing)}: {INSTALL_HINT}")


def create_app(world: WorldThread, hub: Hub, speech: SpeechService,
               voice: SpokenFeedback | None = None,
               stop_words: StopSpotter | None = None,
               listener: CommandListener | None = None) -> Any:
    """The FastAPI application for a running world thread."""
    from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
    from fastapi.responses import FileResponse, JSONResponse, Response
    from fastapi.staticfiles import StaticFiles

    @contextlib.asynccontextmanager
    async def lifespan(app: Any) -> Any:
        hub.bind(asyncio.get_running_loop())
        yield

    app = FastAPI(title="NMM-HRI", docs_url=None, redoc_url=None, openapi_url=None,
                  lifespan=lifespan)

    @app.middleware("http")
    async def security_headers(request: Request, call_next: Any) -> Any:
        response = await call_next(request)
        response.headers["Content-Security-Policy"] = CSP
        response.headers["Cache-Control"] = "no-store"
        return response

    @app.get("/")
    async def index() -> Any:
        return FileResponse(STATIC_DIR / "index.html", media_type="text/html")

    @app.get("/favicon.ico")
    async def favicon() -> Any:
        return FileResponse(STATIC_DIR / "favicon.svg", media_type="image/svg+xml")

    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    def voice_status() -> dict[str, Any]:
        return voice.status() if voice is not None else {
            "available": False, "voice": None, "reason": "not configured"}

    def stop_words_status() -> dict[str, Any]:
        if stop_words is None:
            return {"available": False, "reason": "not configured", "heard": []}
        return {"available": stop_words.running, "reason": stop_words.reason,
                "heard": [w for _, w in stop_words.heard], "samples": stop_words.samples}

    def listener_status() -> dict[str, Any]:
        if listener is None:
            return {"available": False, "reason": speech.reason or "speech is not installed",
                    "utterances": 0}
        return {"available": listener.running, "reason": listener.reason,
                "utterances": listener.utterances}

    @app.get("/api/info")
    async def info() -> Any:
        return JSONResponse({"ready": world.ready.is_set(), "error": world.error,
                             "info": world.info, "speech": speech.status(),
                             "voice": voice_status(), "stop_words": stop_words_status(),
                             "listener": listener_status(),
                             "examples": _examples()})

    @app.get("/api/stats")
    async def stats() -> Any:
        lat = world.stop_latencies_s
        frames = getattr(world, "frames", None)
        return JSONResponse({"frames": world.frame_count, "state": world.state,
                             "stop_latencies_ms": [round(x * 1000, 1) for x in lat],
                             "sim_time": round(world._sim_t, 3),
                             "stream": frames.stats.to_json() if frames is not None else None,
                             "voice": voice_status()})

    @app.get("/api/speech/{speech_id}.wav")
    async def speech_wav(speech_id: str) -> Any:
        data = voice.wav(speech_id) if voice is not None else None
        if data is None:
            return Response(status_code=404)
        return Response(data, media_type="audio/wav")

    @app.get("/api/frame.jpg")
    async def frame() -> Any:
        if hub.latest_frame is None:
            return Response(status_code=503)
        return Response(hub.latest_frame, media_type="image/jpeg")

    @app.post("/api/stop")
    async def stop() -> Any:
        world.stop_now("http")
        return JSONResponse({"stopped": True})

    @app.websocket("/ws")
    async def ws(socket: WebSocket) -> None:
        await socket.accept()
        client = hub.add()
        state, history = hub.snapshot()
        await socket.send_text(json.dumps({"type": "hello", "info": world.info,
                                           "speech": speech.status(),
                                           "voice": voice_status(),
                                           "stop_words": stop_words_status(),
                                           "listener": listener_status(),
                                           "examples": _examples(), "error": world.error}))
        for old in history[-100:]:  # for the technical view's event log only
            await socket.send_text(json.dumps({**old, "replay": True}, default=str))
        if state:  # the present: the page renders from this alone
            if isinstance(state.get("view"), dict):
                state = {**state, "view": {**state["view"], "now": round(time.time(), 3)}}
            await socket.send_text(json.dumps(state, default=str))

        async def sender() -> None:
            while True:
                item = await client.queue.get()
                if item is FRAME:
                    data = client.take_frame()
                    if data is not None:
                        await socket.send_bytes(data)
                else:
                    await socket.send_text(item)

        task = asyncio.create_task(sender())
        listening = False  # this page has the robot's voice on
        robot_speaking = False  # this page plays the robot's voice: not a command
        try:
            while True:
                msg = dict(await socket.receive())
                if msg.get("type") == "websocket.disconnect":
                    break
                if msg.get("bytes") is not None:
                    speech.add_pcm16(msg["bytes"])
                    if stop_words is not None:  # "stop" at any time, not only at the end
                        stop_words.feed(msg["bytes"])
                    if listener is not None and not speech.held and not robot_speaking:
                        listener.feed(msg["bytes"])  # "Listen all the time": no button
                elif msg.get("text") is not None:
                    request = _parse(msg["text"])
                    if request.get("type") == "voice":
                        on = bool(request.get("on"))
                        if voice is not None and on != listening:
                            voice.listen(on)
                            listening = on
                    elif request.get("type") == "listen" and listener is not None:
                        listener.reset()  # always-on switched: no half utterance carries over
                    elif request.get("type") == "robot_speaking":
                        robot_speaking = bool(request.get("on"))
                        if robot_speaking and listener is not None:
                            listener.reset()
                    elif request:
                        try:
                            _handle(request, world, speech, listener)
                        except (TypeError, ValueError) as exc:  # a malformed request
                            log.warning("bad request %.80r: %s", request, exc)
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            task.cancel()
            hub.remove(client)
            if listener is not None:
                listener.reset()
            if listening and voice is not None:
                voice.listen(False)

    return app


def _examples() -> list[dict[str, str]]:
    from nmm_hri.session.examples import PAPER_SCENARIOS

    return [{"name": s.name, "said": " ".join(t for t, _ in s.script), "kind": s.kind}
            for s in PAPER_SCENARIOS if s.holding is None and not s.no_rays]


def _parse(text: str) -> dict[str, Any]:
    """A page's JSON request; anything else is ignored (logged), never a crash."""
    try:
        msg = json.loads(text)
    except ValueError:
        log.warning("a page sent text that is not JSON: %.80r", text)
        return {}
    return msg if isinstance(msg, dict) else {}


def _heard(world: WorldThread) -> tuple[Callable[[list[tuple[str, float, float, float]]], None],
                                        Callable[[str], None]]:
    """What to do with an utterance's words (held or not) and with a failed recognition."""
    def on_words(words: list[tuple[str, float, float, float]]) -> None:
        if any(w[0].strip(".,!?").lower() in ("stop", "halt", "freeze") for w in words):
            world.stop_now("word")
        else:
            world.stop_if_called_off(" ".join(w[0] for w in words))
        world.submit("heard", words=words)

    def on_error(reason: str) -> None:
        world.hub.publish_event({"type": "event", "kind": "notice",
                                 "payload": {"text": reason}})
        world.submit("heard", words=[], reason=reason)

    return on_words, on_error


def _handle(msg: dict[str, Any], world: WorldThread, speech: SpeechService,
            listener: CommandListener | None = None) -> None:
    kind = str(msg.get("type", ""))
    if kind == "stop":
        world.stop_now(str(msg.get("source", "button")))
    elif kind == "text":
        text = str(msg.get("text", ""))[:500]
        world.stop_if_called_off(text)
        world.submit("text", text=text)
    elif kind == "tap":
        if msg.get("object"):
            world.submit("tap", object_id=str(msg["object"]))
        else:
            world.submit("tap", u=float(msg.get("u", -1)), v=float(msg.get("v", -1)))
    elif kind in ("confirm", "cancel"):
        world.submit(kind)
    elif kind == "confirm_mode":
        world.submit("confirm_mode", mode=str(msg.get("mode", "")))
    elif kind == "pointing_arm":
        world.submit("pointing_arm", arm=str(msg.get("arm", "")))
    elif kind == "act":
        world.submit("act", name=str(msg.get("name", "")))
    elif kind == "mic_start":
        speech.start()
        if listener is not None:  # the button takes over what the listener had begun
            listener.reset()
        world.submit("mic_start")
    elif kind == "mic_stop":
        speech.finish(*_heard(world))


def run_server(port: int = 8765, host: str = "127.0.0.1", config: UiConfig | None = None,
               log_level: str = "warning", voice: str = "auto") -> int:
    """Start the simulated system and the web server; block until interrupted."""
    _require()
    import uvicorn

    config = config or UiConfig()
    hub = Hub()
    classes, colours = _scene_words(config)
    recogniser, reason = detect(classes, colours)
    speech = SpeechService(recogniser, reason)
    feedback = SpokenFeedback(hub.publish_event, voice)
    world = WorldThread(config, hub, speech.status, say=feedback.say)
    world.start()
    world.ready.wait(120)
    if world.error:
        raise UiError(f"the simulated world did not start: {world.error}")
    speech.warm_up()

    def spoken_stop(word: str) -> None:
        world.stop_now("word")
        hub.publish_event({"type": "event", "kind": "notice",
                           "payload": {"text": f"heard '{word}': STOP"}})

    stop_words = StopSpotter(spoken_stop)
    listener = None
    if speech.recogniser is not None:
        on_words, on_error = _heard(world)
        listener = CommandListener(speech.recogniser, lambda: world.submit("speech_start"),
                                   on_words, on_error)
    app = create_app(world, hub, speech, feedback, stop_words, listener)
    print(f"NMM-HRI web interface: http://{host}:{port}/  (Ctrl-C to quit)", flush=True)
    try:
        uvicorn.run(app, host=host, port=port, log_level=log_level, ws="websockets-sansio")
    finally:
        stop_words.close()
        if listener is not None:
            listener.close()
        feedback.close()
        world.shutdown()
        world.join(5)
    return 0


def _scene_words(config: UiConfig) -> tuple[list[str] | None, list[str] | None]:
    """The classes and colours of the scene's objects, for the recogniser's context."""
    try:
        from nmm_hri.sim.layouts import make_layout

        objects = make_layout(config.layout, config.seed).objects
    except Exception:  # the world thread reports a bad layout; recognise every word then
        return None, None
    colours = sorted({o.colour for o in objects if o.colour not in ("", "none", "unknown")})
    return sorted({o.cls for o in objects}), colours


def add_serve_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", type=port, default=8765, help="TCP port of the web page")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to bind (127.0.0.1: this computer only)")
    parser.add_argument("--layout", default="default", help="simulated scene layout")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated layout")
    parser.add_argument("--fps", type=positive_float, default=15.0,
                        help="camera frames per second")
    parser.add_argument("--width", type=positive_int, default=480,
                        help="camera image width (px)")
    parser.add_argument("--time-scale", type=positive_float, default=1.0,
                        help="simulated seconds per wall second (1: real time)")
    parser.add_argument("--no-confirm", action="store_true",
                        help="run verified programs without asking for confirmation (one "
                             "that rests on a word the recogniser was unsure of is still "
                             "read back first)")
    parser.add_argument("--journal", type=Path, default=None, help="session journal file")
    parser.add_argument("--voice", default="auto", choices=["auto", "piper", "espeak", "off"],
                        help="offline voice for spoken feedback, switched on per page "
                             "(auto: Piper if installed, else espeak-ng)")


def serve(args: argparse.Namespace) -> int:
    """`nmm-hri serve [--port N] ...`"""
    config = UiConfig(layout=args.layout, seed=args.seed, fps=args.fps,
                      image_width=args.width, time_scale=args.time_scale,
                      confirm=not args.no_confirm, journal=args.journal)
    try:
        check_port_free(args.host, args.port)  # before the world, the models, the URL
        return run_server(args.port, args.host, config, voice=getattr(args, "voice", "auto"))
    except (UiError, UsageError) as exc:
        print(f"nmm-hri: error: {exc}", file=sys.stderr, flush=True)
        return 2
