"""The web interface: live camera view with what the system sees and chooses, tap-to-point,
typed and spoken commands, confirm / cancel / STOP. Start it with `nmm-hri serve`.

Only the server needs the `ui` extra (fastapi, uvicorn, websockets); importing this package
does not.
"""

from __future__ import annotations

from nmm_hri.ui.world_thread import UiConfig

__all__ = ["UiConfig", "add_serve_arguments", "run_server", "serve"]


def __getattr__(name: str) -> object:
    if name in ("run_server", "serve", "add_serve_arguments", "create_app"):
        from nmm_hri.ui import server

        return getattr(server, name)
    raise AttributeError(name)
