"""The MuJoCo GL backend is chosen before mujoco is imported: EGL, else OSMesa, headless."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from collections.abc import Callable

import pytest

from nmm_hri.sim.gl_backend import (
    EGL_LIBRARIES,
    OSMESA_LIBRARIES,
    choose_gl_backend,
    configure_gl_backend,
    library_loads,
)


def _loads(*present: tuple[str, ...]) -> Callable[[tuple[str, ...]], bool]:
    return lambda names: names in present


def test_a_user_set_backend_is_kept() -> None:
    env = {"MUJOCO_GL": "osmesa"}
    choice = configure_gl_backend(env, platform="linux", loads=_loads(EGL_LIBRARIES))
    assert env == {"MUJOCO_GL": "osmesa"}
    assert choice.source == "user" and "set by you" in choice.message


def test_headless_prefers_egl() -> None:
    env: dict[str, str] = {}
    choice = configure_gl_backend(env, platform="linux",
                                  loads=_loads(EGL_LIBRARIES, OSMESA_LIBRARIES))
    assert env == {"MUJOCO_GL": "egl"} and choice.backend == "egl"
    assert "egl" in choice.message


def test_headless_without_egl_takes_osmesa() -> None:
    env: dict[str, str] = {}
    choice = configure_gl_backend(env, platform="linux", loads=_loads(OSMESA_LIBRARIES))
    assert env == {"MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}
    assert choice.backend == "osmesa"


def test_headless_with_neither_says_what_to_install_and_sets_nothing() -> None:
    env: dict[str, str] = {}
    choice = configure_gl_backend(env, platform="linux", loads=_loads())
    assert env == {} and choice.source == "none"
    assert "apt-get install libegl1" in choice.message


def test_a_display_leaves_mujocos_default() -> None:
    env = {"DISPLAY": ":0"}
    choice = configure_gl_backend(env, platform="linux", loads=_loads(EGL_LIBRARIES))
    assert env == {"DISPLAY": ":0"} and choice.source == "display"
    env = {"WAYLAND_DISPLAY": "wayland-0"}
    assert choose_gl_backend(env, platform="linux", loads=_loads(EGL_LIBRARIES)).backend == ""


def test_a_set_pyopengl_platform_is_followed() -> None:
    env = {"PYOPENGL_PLATFORM": "osmesa"}
    configure_gl_backend(env, platform="linux", loads=_loads(EGL_LIBRARIES))
    assert env["MUJOCO_GL"] == "osmesa"


def test_other_systems_are_left_alone() -> None:
    env: dict[str, str] = {}
    assert configure_gl_backend(env, platform="darwin", loads=_loads(EGL_LIBRARIES)).backend == ""
    assert env == {}


def test_a_missing_library_does_not_load() -> None:
    assert not library_loads(("libnmm-hri-no-such-library.so.9",))


def _headless_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items()
            if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")}


def test_the_chosen_backend_renders_on_this_machine() -> None:
    if importlib.util.find_spec("mujoco") is None:
        pytest.skip("mujoco is not installed")
    code = ("from nmm_hri.sim.gl_backend import configure_gl_backend\n"
            "c = configure_gl_backend()\n"
            "import mujoco\n"
            "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\".1\"/>"
            "</worldbody></mujoco>')\n"
            "r = mujoco.Renderer(m, 32, 32)\n"
            "r.update_scene(mujoco.MjData(m))\n"
            "print(c.backend, r.render().shape)\n")
    proc = subprocess.run([sys.executable, "-c", code], env=_headless_env(),
                          capture_output=True, text=True, timeout=120)
    if "none found" in proc.stdout + proc.stderr:
        pytest.skip("neither libEGL nor libOSMesa on this machine")
    assert proc.returncode == 0, proc.stderr[-2000:]
    backend, shape = proc.stdout.split(" ", 1)
    assert backend in ("egl", "osmesa") and shape.strip() == "(32, 32, 3)"


def test_the_cli_says_which_backend_with_verbose() -> None:
    proc = subprocess.run([sys.executable, "-m", "nmm_hri.cli", "-v", "schema"],
                          env=_headless_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "MuJoCo GL backend:" in proc.stderr
    quiet = subprocess.run([sys.executable, "-m", "nmm_hri.cli", "schema"],
                           env=_headless_env(), capture_output=True, text=True, timeout=120)
    assert "MuJoCo GL backend" not in quiet.stderr
    user = subprocess.run([sys.executable, "-m", "nmm_hri.cli", "-v", "schema"],
                          env={**_headless_env(), "MUJOCO_GL": "osmesa"},
                          capture_output=True, text=True, timeout=120)
    assert "MuJoCo GL backend: osmesa (MUJOCO_GL set by you)" in user.stderr
