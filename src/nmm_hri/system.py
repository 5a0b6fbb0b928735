"""The composition root: the one place where a SystemConfig becomes a running system.

    system = build_system(SystemConfig())                  # the simulated kitchen, rules
    system = build_system(load_user_config(), journal=j)   # the user's config file

The demo, ``serve``, the benches that run commands and the fault campaign build their
InteractionSystem here; the execution node takes its robot and its verifier recipe from
the same registries. Each registry is a dict from a name to a factory, and an unknown name
is an error that lists the valid ones.

The command line installs the user's config once, before any command runs
(:func:`use_config`: the config file, then --actions / --vocabulary / --prompt over its
[data]); the demo and ``serve`` build from :func:`active_config`. Importing this module is
cheap (the command line does it for every command): what it builds is imported when built.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, TypeAlias

from nmm_hri.config import (
    CONFIG_ENV,
    ConfigError,
    DataFiles,
    SystemConfig,
    read_config,
    user_config_path,
)
from nmm_hri.errors import ActionDefinitionError

if TYPE_CHECKING:
    from nmm_hri.journal import Journal
    from nmm_hri.messages import SceneState, Skeleton
    from nmm_hri.motion.plans import PlanCache
    from nmm_hri.planning.base import Planner
    from nmm_hri.planning.llm.prompt import PromptData
    from nmm_hri.robot.base import Robot
    from nmm_hri.runtime import EventSink, InteractionSystem, Stages
    from nmm_hri.sim.world import SimWorld
    from nmm_hri.verify import Verifier


# ---------------------------------------------------------------------- robots
@dataclass(frozen=True)
class RobotChoice:
    """One kind of robot: how it is written, and how it is made."""

    usage: str  # as the user writes it: "sim", "ur:HOST"
    simulated: bool  # moves a SimWorld's arm (else a real arm, dry-run in the twin first)
    make: Callable[[str, SimWorld | None], Robot]  # (what follows "name:", the world)


def _sim_robot(_: str, world: SimWorld | None) -> Robot:
    from nmm_hri.sim.robot import SimRobot

    if world is None:
        raise ConfigError("the simulated robot needs a simulated world")
    return SimRobot(world)


def _ur_robot(host: str, _: SimWorld | None) -> Robot:
    if not host:
        raise ConfigError("robot 'ur' needs the arm's address: ur:HOST (e.g. ur:192.168.1.10)")
    from nmm_hri.robot.ur_rtde import URConfig, URRTDERobot

    return URRTDERobot(URConfig(host=host))


ROBOTS: dict[str, RobotChoice] = {
    "sim": RobotChoice("sim", True, _sim_robot),
    "ur": RobotChoice("ur:HOST", False, _ur_robot),
}


def robot_choice(kind: str) -> tuple[RobotChoice, str]:
    """The registry entry of "sim" or "ur:HOST", and what follows its colon."""
    name, _, argument = kind.partition(":")
    choice = ROBOTS.get(name)
    if choice is None:
        raise ConfigError(f"no robot {kind!r}; robots are: "
                          f"{', '.join(c.usage for c in ROBOTS.values())}")
    return choice, argument


def make_robot(kind: str, world: SimWorld | None = None) -> Robot:
    """A robot by its kind ("sim" drives world's arm; "ur:HOST" a UR3e over RTDE)."""
    choice, argument = robot_choice(kind)
    return choice.make(argument, world)


# ---------------------------------------------------------------------- planners
# (data files, reply cache dir) -> planner
PlannerFactory: TypeAlias = "Callable[[DataFiles, str | None], Planner]"


def _rules_planner(_: DataFiles, __: str | None) -> Planner:
    from nmm_hri.planning.rule_planner import RulePlanner

    return RulePlanner()  # the default vocabulary: the user's files once use_config ran


def _llm_planner(backend: str) -> PlannerFactory:
    def make(data: DataFiles, cache_dir: str | None) -> Planner:
        from nmm_hri.planning.llm.config import make_planner

        if data.prompt is None:
            options = {"cache_dir": cache_dir} if cache_dir else {}
            return make_planner({"backend": backend, **options})
        # the same backend with the user's prompt folder instead of the packaged one
        from nmm_hri.planning.llm.backends import (
            LlamaCppBackend,
            LocalConfig,
            OpenAIBackend,
            OpenAIConfig,
        )
        from nmm_hri.planning.llm.cache import ReplyCache
        from nmm_hri.planning.llm.planner import LLMPlanner

        model = LlamaCppBackend(LocalConfig()) if backend == "local" \
            else OpenAIBackend(OpenAIConfig())
        return LLMPlanner(model, cache=ReplyCache(cache_dir) if cache_dir else None,
                          prompt_data=read_prompt_folder(data.prompt))

    return make


PLANNERS: dict[str, PlannerFactory] = {
    "rules": _rules_planner,
    "local": _llm_planner("local"),
    "openai": _llm_planner("openai"),
}


def make_planner(name: str, data: DataFiles | None = None, cache_dir: str | None = None
                 ) -> Planner:
    """A planner by name, reading data's prompt folder (LLM planners) and keeping the
    model's replies in cache_dir when given."""
    factory = PLANNERS.get(name)
    if factory is None:
        raise ConfigError(f"no planner {name!r}; planners are: {', '.join(PLANNERS)}")
    return factory(data or DataFiles(), cache_dir)


# ---------------------------------------------------------------------- verifier recipes
VerifierRecipe: TypeAlias = \
    "Callable[[SimWorld, Callable[[], Skeleton | None], PlanCache, SystemConfig], Verifier]"

def _full_verifier(world: SimWorld, person: Callable[[], Skeleton | None], plans: PlanCache,
                   config: SystemConfig) -> Verifier:
    """The program's checks, reachability and clearance on the (twin) world, and the person
    checks within config.person."""
    from nmm_hri.runtime import full_verifier

    return full_verifier(world, person, plans, config.person)


VERIFIERS: dict[str, VerifierRecipe] = {"full": _full_verifier}


def make_verifier(config: SystemConfig, world: SimWorld,
                  person: Callable[[], Skeleton | None], plans: PlanCache) -> Verifier:
    recipe = VERIFIERS.get(config.verifier)
    if recipe is None:
        raise ConfigError(f"no verifier recipe {config.verifier!r}; recipes are: "
                          f"{', '.join(VERIFIERS)}")
    return recipe(world, person, plans, config)


CAMERAS = ("sim",)  # the single process sees the simulator's truth; a camera runs as a node
SPEECH = ("auto", "asr", "text")


def check_config(config: SystemConfig, source: str = "the config") -> SystemConfig:
    """config, once every name in it is a registry's choice (else a ConfigError)."""
    try:
        robot_choice(config.robot)
        for name, known, plural in (("planner", PLANNERS, "planners"),
                                    ("verifier", VERIFIERS, "verifier recipes"),
                                    ("camera", CAMERAS, "cameras"),
                                    ("speech", SPEECH, "speech choices")):
            value = getattr(config, name)
            if value not in known:
                raise ConfigError(f"no {name} {value!r}; {plural} are: {', '.join(known)}")
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from exc
    return config


def load_user_config(path: Path | None = None) -> SystemConfig:
    """The user's config file (path, $NMM_HRI_CONFIG, or ~/.config/nmm-hri/config.toml),
    checked against the registries; the defaults when no file is there and none was named."""
    named = path is not None or bool(os.environ.get(CONFIG_ENV))
    path = path or user_config_path()
    if not path.exists():
        if named:  # a file the user named must be there; the usual place may be empty
            raise ConfigError(f"{path}: no such config file")
        return SystemConfig()
    return check_config(read_config(path), str(path))


# ---------------------------------------------------------------------- user data files
_active: list[SystemConfig] = [SystemConfig()]  # what use_config installed (one process)


def active_config() -> SystemConfig:
    """The config the command line installed (SystemConfig() until it does)."""
    return _active[0]


def use_config(config: SystemConfig) -> SystemConfig:
    """Check config's data files and make them the process' own: the vocabulary every
    stage reads by default comes from its actions and vocabulary files from now on, and
    the planners made here read its prompt folder. A bad file is a ConfigError that names
    it and says what was expected; nothing is installed then."""
    from nmm_hri.vocabulary import use_data_files

    data = config.data
    for path, what in ((data.actions, "the action definitions (like data/actions.toml)"),
                       (data.vocabulary, "the vocabulary (like data/vocabulary.toml)")):
        if path is None:
            continue
        if not path.is_file():
            raise ConfigError(f"{path}: no such file; expected {what}")
        try:
            tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"{path}: not a valid TOML file ({what}): {exc}") from exc
    try:
        use_data_files(data.actions, data.vocabulary)
    except (ActionDefinitionError, AttributeError, TypeError, ValueError) as exc:
        if isinstance(exc, ActionDefinitionError) and str(exc).startswith(str(data.actions)):
            raise ConfigError(str(exc)) from exc
        raise ConfigError(f"{data.vocabulary or data.actions}: not a vocabulary this program "
                          f"can read: {exc}; expected [classes.NAME] tables, [colours] and "
                          "[words] as in data/vocabulary.toml") from exc
    if data.prompt is not None:
        try:
            read_prompt_folder(data.prompt)
        except ConfigError:
            use_data_files(None, None)  # all or nothing
            raise
    _active[0] = config
    return config


def with_data_files(config: SystemConfig, *, actions: Path | None = None,
                    vocabulary: Path | None = None, prompt: Path | None = None
                    ) -> SystemConfig:
    """config with the given files over its [data] ones (the command line's options)."""
    data = config.data
    return dataclasses.replace(config, data=DataFiles(
        actions=actions or data.actions, vocabulary=vocabulary or data.vocabulary,
        prompt=prompt or data.prompt))


def read_prompt_folder(folder: Path) -> PromptData:
    """The LLM prompt data of a user's folder (system.md, examples.toml, lexicon.toml),
    checked against the vocabulary in use; ConfigError naming the file when one is bad."""
    from nmm_hri.planning.llm.prompt import load_prompt_data

    if not folder.is_dir():
        raise ConfigError(f"{folder}: the prompt folder does not exist (it holds system.md, "
                          "examples.toml and lexicon.toml)")
    for name in ("system.md", "examples.toml", "lexicon.toml"):
        if not (folder / name).is_file():
            raise ConfigError(f"{folder / name}: missing; a prompt folder holds system.md, "
                              "examples.toml and lexicon.toml")
    for name in ("examples.toml", "lexicon.toml"):
        try:
            tomllib.loads((folder / name).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"{folder / name}: not a valid TOML file: {exc}") from exc
    try:
        return load_prompt_data(folder)
    except (ActionDefinitionError, OSError, UnicodeDecodeError, AttributeError,
            TypeError) as exc:
        raise ConfigError(f"{folder}: not a prompt folder this program can read: {exc}") \
            from exc


# ---------------------------------------------------------------------- the system
def build_system(config: SystemConfig | None = None, *, world: SimWorld | None = None,
                 robot: Robot | None = None, planner: Planner | None = None,
                 journal: Journal | None = None, events: EventSink | None = None,
                 scene_source: Callable[[], SceneState] | None = None,
                 skeleton_source: Callable[[], Skeleton | None] | None = None,
                 stages: Stages | None = None) -> InteractionSystem:
    """The interaction runtime as config describes it.

    world: the simulated table (default: config.layout and config.seed). robot, planner:
    made from the config's registries unless given (a test's fault-injecting robot, a
    planner shared by many runs). The other arguments go to InteractionSystem as they are.
    """
    from nmm_hri.runtime import InteractionSystem
    from nmm_hri.sim.world import SimWorld

    config = check_config(config or SystemConfig())
    choice, _ = robot_choice(config.robot)
    if not choice.simulated and robot is None:
        raise ConfigError(f"robot {config.robot!r}: the single process drives the simulated "
                          "arm; a real arm runs through the execution node (nmm-hri node "
                          f"execution --robot {config.robot}), which dry-runs every program "
                          "in the twin first")
    world = world if world is not None else SimWorld(config.layout, seed=config.seed)
    robot = robot if robot is not None else make_robot(config.robot, world)
    planner = planner if planner is not None else make_planner(config.planner, config.data)
    return InteractionSystem(
        world, robot=robot, limits=config.person, planner=planner, journal=journal,
        events=events, scene_source=scene_source, skeleton_source=skeleton_source,
        stages=stages,
        verifier=lambda w, person, plans: make_verifier(config, w, person, plans))
