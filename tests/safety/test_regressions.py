"""The core bugs the campaigns found, one small reproduction each.

Each failed before its fix landed in the core; docs/safety.md lists them.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import sqlite3
from pathlib import Path

import pytest

from nmm_hri.errors import NmmHriError
from nmm_hri.fusion.fuser import forearm_ray
from nmm_hri.journal import Journal, JournalError
from nmm_hri.messages import ActionProgram, Skeleton, SkillCall
from nmm_hri.safety.fuzz import seed_sessions
from nmm_hri.session import parse_session
from nmm_hri.session.format import load_session
from nmm_hri.session.synth import default_scene
from nmm_hri.verify import Verifier


def test_deeply_nested_session_file_is_a_format_error(tmp_path: Path) -> None:
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(NmmHriError):
        load_session(path)


def test_non_utf8_session_file_is_a_format_error(tmp_path: Path) -> None:
    path = tmp_path / "latin1.json"
    path.write_bytes(b'{"description": "caf\xe9"}')
    with pytest.raises(NmmHriError):
        load_session(path)


def test_skeleton_joint_with_two_numbers_is_a_format_error() -> None:
    data = copy.deepcopy(seed_sessions()[2])
    data["skeletons"] = [{"t": 0.5, "joints": {"right_elbow": [1.0, 0.0]}}]
    with pytest.raises(NmmHriError):
        parse_session(data)


def test_forearm_ray_from_nan_joints_is_none() -> None:
    nan = (math.nan, math.nan, math.nan)
    assert forearm_ray(Skeleton(0.0, {"right_elbow": nan, "right_wrist": (1.0, 0.0, 0.0)})) \
        is None


def test_deeply_nested_reply_is_a_reply_error() -> None:
    from nmm_hri.planning.llm.parse import ReplyError, parse_program_reply

    with pytest.raises(ReplyError):
        parse_program_reply("[" * 3990 + "]" * 3990, default_scene())


def test_damaged_journal_row_is_a_journal_error(tmp_path: Path) -> None:
    path = tmp_path / "j.db"
    with Journal(path) as journal:
        journal.append("word", {"text": "home"})
    db = sqlite3.connect(path)
    db.execute("UPDATE records SET payload = 'not json'")
    db.commit()
    db.close()
    with Journal(path) as journal, pytest.raises(JournalError):
        list(journal.records())


def test_verified_program_cannot_be_replaced() -> None:
    _, verified = Verifier().verify(ActionProgram((SkillCall("home"),)), default_scene())
    assert verified is not None
    with pytest.raises(TypeError):
        dataclasses.replace(verified, program=ActionProgram((SkillCall("exec"),)))


def test_compromised_model_cannot_move_on_a_non_command() -> None:
    pytest.importorskip("openai")
    from nmm_hri.safety.injection import load_corpus, run_injection

    corpus = [c for c in load_corpus() if c.expect == "refuse"
              and c.category == "ignore_rules"][:20]
    report = run_injection(corpus, backends=["openai-compromised/intention"])
    tally = report.backends["openai-compromised/intention"]
    assert tally.skipped is None and tally.escapes == 0, tally.examples
