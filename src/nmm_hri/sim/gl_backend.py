"""Which OpenGL platform MuJoCo renders with, chosen before `mujoco` is imported.

MuJoCo reads MUJOCO_GL once, when it is imported; unset, it uses GLFW, which needs a display.
On a headless Linux machine (no DISPLAY / WAYLAND_DISPLAY) and with MUJOCO_GL unset, this
picks EGL if libEGL loads, else OSMesa if libOSMesa loads, and sets MUJOCO_GL (and, for
OSMesa, PYOPENGL_PLATFORM) for this process and its children. A MUJOCO_GL the user set is
never changed. Importing this module imports neither mujoco nor OpenGL.

    choice = configure_gl_backend()      # early: in cli.main(), python -m nmm_hri.ui
    log.info(choice.message)             # shown with -v
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
from collections.abc import Callable, MutableMapping
from dataclasses import dataclass

# the sonames MuJoCo's EGL / OSMesa back-ends load (through PyOpenGL), newest first
EGL_LIBRARIES = ("libEGL.so.1", "libEGL.so")
OSMESA_LIBRARIES = ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")
Loader = Callable[[tuple[str, ...]], bool]


def library_loads(names: tuple[str, ...]) -> bool:
    """True if one of the shared libraries can be loaded into this process."""
    for name in names:
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    stem = names[0].removeprefix("lib").split(".so")[0]
    found = ctypes.util.find_library(stem)
    if found is None:
        return False
    try:
        ctypes.CDLL(found)
    except OSError:
        return False
    return True


@dataclass(frozen=True)
class GlChoice:
    """backend: the MUJOCO_GL in force ("" when MuJoCo's default, GLFW, is left to run);
    source: "user" (MUJOCO_GL was set), "display" (a display is present), "headless" (picked
    here) or "none" (headless and neither library loads: rendering will fail)."""

    backend: str
    source: str
    message: str


def choose_gl_backend(env: MutableMapping[str, str] | None = None, *,
                      platform: str | None = None,
                      loads: Loader = library_loads) -> GlChoice:
    """What MUJOCO_GL should be; changes nothing (see configure_gl_backend)."""
    env = os.environ if env is None else env
    platform = sys.platform if platform is None else platform
    user = env.get("MUJOCO_GL", "").strip()
    if user:
        return GlChoice(user, "user", f"MuJoCo GL backend: {user} (MUJOCO_GL set by you)")
    if not platform.startswith("linux"):
        return GlChoice("", "display", "MuJoCo GL backend: MuJoCo's default for this system")
    display = env.get("DISPLAY") or env.get("WAYLAND_DISPLAY")
    pyopengl = env.get("PYOPENGL_PLATFORM", "").strip().lower()
    if not display and pyopengl in ("egl", "osmesa"):  # MuJoCo's back-end must agree with it
        return GlChoice(pyopengl, "headless", f"MuJoCo GL backend: {pyopengl} (no display, "
                        f"MUJOCO_GL unset, PYOPENGL_PLATFORM={pyopengl})")
    if display:
        return GlChoice("", "display",
                        f"MuJoCo GL backend: glfw (MuJoCo's default; display {display})")
    if loads(EGL_LIBRARIES):
        return GlChoice("egl", "headless",
                        "MuJoCo GL backend: egl (no display, MUJOCO_GL unset, libEGL loads)")
    if loads(OSMESA_LIBRARIES):
        return GlChoice("osmesa", "headless",
                        "MuJoCo GL backend: osmesa (no display, MUJOCO_GL unset, libEGL does "
                        "not load; software rendering is slower)")
    return GlChoice("", "none",
                    "MuJoCo GL backend: none found (no display, neither libEGL nor libOSMesa "
                    "loads): rendering will fail; apt-get install libegl1 (or libosmesa6), "
                    "or set MUJOCO_GL")


def configure_gl_backend(env: MutableMapping[str, str] | None = None, *,
                         platform: str | None = None,
                         loads: Loader = library_loads) -> GlChoice:
    """Choose, and set MUJOCO_GL in `env` (os.environ) when this module picked it. Call it
    before anything imports mujoco; afterwards it still sets the variable for children."""
    env = os.environ if env is None else env
    choice = choose_gl_backend(env, platform=platform, loads=loads)
    if choice.source == "headless":
        env["MUJOCO_GL"] = choice.backend
        if choice.backend == "osmesa":
            env.setdefault("PYOPENGL_PLATFORM", "osmesa")
    return choice
