"""The system's settings: one typed, frozen value that the composition root
(:mod:`nmm_hri.system`) turns into a running system; read from the user's config file or
made in code.

The user's file is ``~/.config/nmm-hri/config.toml``, or the one ``$NMM_HRI_CONFIG`` names
(every key optional; docs/configuration.md)::

    robot = "sim"          # sim | ur:HOST (a real arm runs through the execution node)
    planner = "rules"      # rules | local | openai
    speech = "auto"        # the demo's speech: auto | asr | text
    layout = "default"     # the simulated table
    seed = 0
    [person]               # PersonLimits: metres, metres per second, seconds
    clearance_m = 0.12
    [data]                 # user copies of the packaged data files (src/nmm_hri/data/)
    actions = "~/nmm-hri/actions.toml"
    vocabulary = "~/nmm-hri/vocabulary.toml"
    prompt = "~/nmm-hri/prompt"   # a folder with system.md, examples.toml, lexicon.toml

Reading checks the shape and the types (strict: no string for a number, no number for a
string) and names the file and the key in every error; the choices themselves (which
robots exist) are the composition root's registries, checked when the system is built.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nmm_hri.errors import NmmHriError

CONFIG_ENV = "NMM_HRI_CONFIG"


class ConfigError(NmmHriError):
    """A config or user data file is malformed, or names a choice that does not exist; the
    message names the file, the key and what was expected."""


@dataclass(frozen=True)
class PersonLimits:
    """How near the person the arm may come, and how fast (metres, m/s, seconds).

    The verifier's person checks (verify/person.py) take the first three, the runtime's
    watch during a motion the last two."""

    hand_radius_m: float = 0.25  # "near a hand": within this of a planned tool position
    hand_cap_m_s: float = 0.08  # the tool speed allowed near a hand
    clearance_m: float = 0.12  # every planned tool position keeps this from the body
    stop_m: float = 0.10  # a tracked body point this near the gripper in motion stops it
    watch_s: float = 0.05  # how often (simulated time) the person is checked in a motion


@dataclass(frozen=True)
class DataFiles:
    """User copies of the packaged data files; None: the packaged one."""

    actions: Path | None = None  # actions.toml: the actions, their words and their steps
    vocabulary: Path | None = None  # vocabulary.toml: classes, colours, control words
    prompt: Path | None = None  # a folder: system.md, examples.toml, lexicon.toml


@dataclass(frozen=True)
class SystemConfig:
    """What to build: each str names a choice of a registry in nmm_hri.system."""

    robot: str = "sim"  # the arm that moves: sim | ur:HOST
    camera: str = "sim"  # where the scene comes from: the simulator's truth
    speech: str = "auto"  # auto | asr | text (the demo's simulated person)
    planner: str = "rules"  # rules | local | openai
    verifier: str = "full"  # the verifier recipe (one for every path that moves an arm)
    layout: str = "default"  # the simulated table (sim/layouts.py)
    seed: int = 0
    person: PersonLimits = field(default_factory=PersonLimits)
    data: DataFiles = field(default_factory=DataFiles)


def user_config_path(env: Mapping[str, str] | None = None) -> Path:
    """$NMM_HRI_CONFIG, else ~/.config/nmm-hri/config.toml (it need not exist)."""
    env = os.environ if env is None else env
    named = env.get(CONFIG_ENV)
    if named:
        return Path(named).expanduser()
    return Path(env.get("XDG_CONFIG_HOME") or Path.home() / ".config") / "nmm-hri" / \
        "config.toml"


def read_config(path: Path) -> SystemConfig:
    """The SystemConfig a TOML file describes (keys left out keep their defaults)."""
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the config file: {exc.strerror or exc}") \
            from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not a valid TOML file: {exc}") from exc
    return config_from_mapping(raw, str(path), base=path.parent)


def config_from_mapping(raw: Mapping[str, Any], source: str, base: Path | None = None
                        ) -> SystemConfig:
    """A SystemConfig from a parsed TOML table; source names it in errors, base is the
    folder relative data paths are read from."""
    top = _fields(SystemConfig, raw, source, "")
    if "person" in top:
        top["person"] = PersonLimits(**_fields(PersonLimits, _table(top["person"], source,
                                                                    "person"),
                                               source, "person."))
    if "data" in top:
        paths = _fields(DataFiles, _table(top["data"], source, "data"), source, "data.")
        top["data"] = DataFiles(**{k: _path(v, base) for k, v in paths.items()})
    return SystemConfig(**top)


def _table(value: Any, source: str, key: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{source}: [{key}] must be a table; got {value!r}")
    return value


def _fields(cls: type, raw: Mapping[str, Any], source: str, prefix: str) -> dict[str, Any]:
    """raw checked against the dataclass' fields: known keys, values of the field's type."""
    kinds = {f.name: f.type for f in dataclasses.fields(cls)}
    unknown = sorted(set(raw) - set(kinds))
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {', '.join(prefix + k for k in unknown)}; "
                          f"keys are: {', '.join(prefix + k for k in kinds)}")
    out: dict[str, Any] = {}
    for key, value in raw.items():
        kind = str(kinds[key])
        where = f"{source}: {prefix}{key}"
        if kind == "float":
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value) or value < 0:
                raise ConfigError(f"{where} must be a number >= 0; got {value!r}")
            value = float(value)
        elif kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{where} must be a whole number; got {value!r}")
        elif kind in ("str", "Path | None"):
            if not isinstance(value, str) or not value.strip():
                raise ConfigError(f"{where} must be a non-empty string; got {value!r}")
        out[key] = value
    return out


def _path(value: str, base: Path | None) -> Path:
    path = Path(value).expanduser()
    return path if path.is_absolute() or base is None else base / path
