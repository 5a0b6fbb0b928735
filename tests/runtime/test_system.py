"""The composition root: a SystemConfig becomes a runtime; registries list their choices;
the robot is injected, never swapped after construction; the user's config file is read
strictly and every error names the file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

from nmm_hri.config import (  # noqa: E402
    ConfigError,
    DataFiles,
    PersonLimits,
    SystemConfig,
    read_config,
    user_config_path,
)
from nmm_hri.sim.robot import SimRobot  # noqa: E402
from nmm_hri.sim.world import SimWorld  # noqa: E402
from nmm_hri.system import build_system, load_user_config, make_planner, make_robot  # noqa: E402


def test_the_default_system_is_the_simulated_kitchen_with_the_rules_planner() -> None:
    system = build_system(SystemConfig())
    try:
        assert isinstance(system.robot, SimRobot) and system.robot.connected
        assert system.executor.robot is system.robot
        assert system.planner.name == "rules"
        assert system.limits == PersonLimits()
        names = {c.__name__ for c in system.verifier.extra_checks}
        assert {"check_hand_speed", "check_person_clearance", "check_tool_box"} <= names
        assert len(system.verifier.extra_checks) > 3  # the simulator's checks come first
    finally:
        system.world.close()


def test_a_given_robot_is_the_one_that_moves() -> None:
    world = SimWorld("default", seed=0)
    try:
        robot = SimRobot(world)
        system = build_system(SystemConfig(), world=world, robot=robot)
        assert system.robot is robot and system.executor.robot is robot
        assert robot.connected
    finally:
        world.close()


def test_person_limits_of_the_config_reach_the_runtime() -> None:
    limits = PersonLimits(clearance_m=0.3, stop_m=0.2)
    system = build_system(SystemConfig(person=limits))
    try:
        assert system.limits is limits
    finally:
        system.world.close()


@pytest.mark.parametrize(("config", "listed"), [
    (SystemConfig(robot="kuka"), "robots are: sim, ur:HOST"),
    (SystemConfig(planner="gpt"), "planners are: rules, local, openai"),
    (SystemConfig(verifier="none"), "recipes are: full"),
    (SystemConfig(speech="loud"), "speech choices are: auto, asr, text"),
])
def test_an_unknown_choice_lists_the_valid_ones(config: SystemConfig, listed: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(listed)):
        build_system(config)


def test_a_real_arm_is_refused_by_the_single_process() -> None:
    with pytest.raises(ConfigError, match="execution node"):
        build_system(SystemConfig(robot="ur:192.0.2.1"))
    with pytest.raises(ConfigError, match="ur:HOST"):
        make_robot("ur")


def test_the_planner_registry_makes_the_rules_planner() -> None:
    assert make_planner("rules").name == "rules"


# ---------------------------------------------------------------------- the config file
def test_a_config_file_is_read_into_the_typed_config(tmp_path: Path) -> None:
    (tmp_path / "my-actions.toml").write_text("")
    path = tmp_path / "config.toml"
    path.write_text('planner = "local"\nseed = 3\n[person]\nclearance_m = 0.2\n'
                    '[data]\nactions = "my-actions.toml"\n')
    config = read_config(path)
    assert config.planner == "local" and config.seed == 3
    assert config.person == PersonLimits(clearance_m=0.2)
    assert config.data == DataFiles(actions=tmp_path / "my-actions.toml")


@pytest.mark.parametrize(("text", "says"), [
    ('robots = "sim"\n', "unknown key(s) robots; keys are: robot, camera"),
    ("seed = \"3\"\n", "seed must be a whole number; got '3'"),
    ("[person]\nclearance_m = true\n", "person.clearance_m must be a number >= 0"),
    ("[person]\nclearance = 0.1\n", "unknown key(s) person.clearance"),
    ("person = 3\n", "[person] must be a table"),
    ("robot = \n", "not a valid TOML file"),
])
def test_a_bad_config_file_names_itself_and_what_was_expected(tmp_path: Path, text: str,
                                                              says: str) -> None:
    path = tmp_path / "config.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(says)) as caught:
        read_config(path)
    assert str(caught.value).startswith(str(path))


def test_a_choice_in_the_file_is_checked_against_the_registries(tmp_path: Path) -> None:
    path = tmp_path / "config.toml"
    path.write_text('robot = "kuka"\n')
    with pytest.raises(ConfigError, match=f"{path}: no robot 'kuka'; robots are"):
        load_user_config(path)


def test_where_the_user_config_is() -> None:
    assert user_config_path({"NMM_HRI_CONFIG": "/x/c.toml"}) == Path("/x/c.toml")
    assert user_config_path({"XDG_CONFIG_HOME": "/h"}) == Path("/h/nmm-hri/config.toml")


def test_no_user_config_is_the_defaults_but_a_named_one_must_exist(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NMM_HRI_CONFIG", raising=False)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert load_user_config() == SystemConfig()
    monkeypatch.setenv("NMM_HRI_CONFIG", str(tmp_path / "missing.toml"))
    with pytest.raises(ConfigError, match="missing.toml: no such config file"):
        load_user_config()
