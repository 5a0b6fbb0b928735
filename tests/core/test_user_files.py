"""A carer's own action definitions, vocabulary and prompt, without editing the installed
package: the config file's [data] or --actions / --vocabulary / --prompt. A bad file is a
clear error that names it (exit 2), never a traceback."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from importlib import resources
from pathlib import Path

import pytest

from nmm_hri.config import ConfigError, DataFiles, SystemConfig
from nmm_hri.system import active_config, use_config, with_data_files
from nmm_hri.vocabulary import default_vocabulary

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(str(resources.files("nmm_hri").joinpath("data")))
PICK_WORDS = 'words = ["pick", "grab", "take", "grasp", "lift", "get"]'


@pytest.fixture(autouse=True)
def _packaged_files_after() -> Iterator[None]:
    yield
    use_config(SystemConfig())  # the process' vocabulary back to the packaged files


def _actions_without_pick(tmp_path: Path) -> Path:
    text = (DATA / "actions.toml").read_text(encoding="utf-8")
    assert PICK_WORDS in text
    path = tmp_path / "actions.toml"
    path.write_text(text.replace(PICK_WORDS, 'words = ["snatch", "grab"]'))
    return path


def _nmm_hri(*args: str, tmp_path: Path, env: dict[str, str] | None = None
             ) -> subprocess.CompletedProcess[str]:
    clean = {k: v for k, v in os.environ.items() if k != "NMM_HRI_CONFIG"}
    return subprocess.run([sys.executable, "-m", "nmm_hri.cli", *args], capture_output=True,
                          text=True, timeout=300, cwd=ROOT,
                          env={**clean, "XDG_CONFIG_HOME": str(tmp_path), **(env or {})})


def test_user_actions_become_the_vocabulary_of_every_stage(tmp_path: Path) -> None:
    use_config(with_data_files(SystemConfig(), actions=_actions_without_pick(tmp_path)))
    assert default_vocabulary().actions["pick"].words == ("snatch", "grab")
    use_config(SystemConfig())
    assert "pick" in default_vocabulary().actions["pick"].words


def test_a_bad_file_is_refused_and_nothing_is_installed(tmp_path: Path) -> None:
    bad = tmp_path / "actions.toml"
    bad.write_text('[actions.pick]\nobject = "grasp"\n')
    with pytest.raises(ConfigError, match=f"{bad}: actions.pick.steps must be a non-empty"):
        use_config(with_data_files(SystemConfig(), actions=bad))
    assert active_config() == SystemConfig()
    assert "pick" in default_vocabulary().actions["pick"].words


def test_a_prompt_folder_needs_its_three_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="the prompt folder does not exist"):
        use_config(with_data_files(SystemConfig(), prompt=tmp_path / "nope"))
    (tmp_path / "system.md").write_text("You move a robot arm.")
    with pytest.raises(ConfigError, match="examples.toml: missing"):
        use_config(with_data_files(SystemConfig(), prompt=tmp_path))


def test_a_user_prompt_folder_is_read(tmp_path: Path) -> None:
    pytest.importorskip("numpy")
    folder = tmp_path / "prompt"
    shutil.copytree(DATA / "prompt", folder)
    config = use_config(with_data_files(SystemConfig(), prompt=folder))
    assert config.data == DataFiles(prompt=folder)
    (folder / "examples.toml").write_text("[[example]]\nsay = 'x'\n[[example.steps]]\n"
                                          "action = 'juggle'\n")
    with pytest.raises(ConfigError, match="unknown action 'juggle'; actions are"):
        use_config(with_data_files(SystemConfig(), prompt=folder))


def test_replay_reads_the_actions_option(tmp_path: Path) -> None:
    session = str(ROOT / "examples" / "pick_cup.json")
    packaged = _nmm_hri("replay", session, "--json", tmp_path=tmp_path)
    assert json.loads(packaged.stdout)["verdict"] == "ok", packaged.stderr
    mine = _nmm_hri("replay", session, "--json", "--actions",
                    str(_actions_without_pick(tmp_path)), tmp_path=tmp_path)
    assert mine.returncode == 0, mine.stderr
    assert json.loads(mine.stdout)["verdict"] == "clarify"  # 'pick' is no word of mine


def test_the_config_file_data_section_is_read(tmp_path: Path) -> None:
    actions = _actions_without_pick(tmp_path)
    config = tmp_path / "nmm-hri" / "config.toml"
    config.parent.mkdir()
    config.write_text(f'[data]\nactions = "{actions}"\n')
    proc = _nmm_hri("replay", str(ROOT / "examples" / "pick_cup.json"), "--json",
                    tmp_path=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["verdict"] == "clarify"


@pytest.mark.parametrize(("args", "env", "says"), [
    (["--actions", "{tmp}/missing.toml"], {},
     "{tmp}/missing.toml: no such file; expected the action definitions"),
    (["--vocabulary", "{tmp}/broken.toml"], {}, "{tmp}/broken.toml: not a valid TOML file"),
    (["--prompt", "{tmp}"], {}, "{tmp}/system.md: missing"),
    ([], {"NMM_HRI_CONFIG": "{tmp}/broken.toml"}, "{tmp}/broken.toml: not a valid TOML file"),
    ([], {"NMM_HRI_CONFIG": "{tmp}/typo.toml"}, "{tmp}/typo.toml: unknown key(s) planer"),
])
def test_a_bad_user_file_is_exit_2_naming_the_file(tmp_path: Path, args: list[str],
                                                   env: dict[str, str], says: str) -> None:
    (tmp_path / "broken.toml").write_text("words = [\n")
    (tmp_path / "typo.toml").write_text('planer = "rules"\n')
    tmp = str(tmp_path)
    proc = _nmm_hri(*[a.format(tmp=tmp) for a in args], "schema", tmp_path=tmp_path,
                    env={k: v.format(tmp=tmp) for k, v in env.items()})
    assert proc.returncode == 2, proc.stdout[-300:] + proc.stderr
    assert says.format(tmp=tmp) in proc.stderr and "Traceback" not in proc.stderr


def test_the_yes_and_no_words_are_the_vocabulary_s(tmp_path: Path) -> None:
    from nmm_hri.ui.dialogue import is_no, is_yes

    assert is_yes("okay go ahead") and is_no("no, don't") and not is_yes("yes no")
    text = (DATA / "vocabulary.toml").read_text(encoding="utf-8")
    assert "[answers]" in text
    mine = tmp_path / "vocabulary.toml"
    mine.write_text(text.replace('yes = ["yes",', 'yes = ["ja", "yes",'))
    use_config(with_data_files(SystemConfig(), vocabulary=mine))
    assert is_yes("ja bitte")
    older = tmp_path / "older.toml"  # a copy made before [answers]: the packaged words stay
    older.write_text(text[:text.index("[answers]")])
    use_config(with_data_files(SystemConfig(), vocabulary=older))
    assert is_yes("yes please") and is_no("nope") and not is_yes("ja")
