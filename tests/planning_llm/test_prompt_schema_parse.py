"""Prompt assembly (pure, from the data files), per-request schemas, the strict reply parser."""

from __future__ import annotations

import json

import pytest

from nmm_hri.api import SKILLS
from nmm_hri.planning.llm import PlanRequest, ReplyCache, assemble_messages, load_prompt_data
from nmm_hri.planning.llm.parse import (
    ReplyError,
    parse_choice_reply,
    parse_intention_reply,
    parse_program_reply,
)
from nmm_hri.planning.llm.prompt import render_actions, render_api
from nmm_hri.planning.llm.schema import choice_schema, intention_schema, program_schema
from nmm_hri.vocabulary import default_vocabulary

from .helpers import scene

VOCAB = default_vocabulary()
DATA = load_prompt_data()


def test_prompt_has_three_parts_generated_from_code_and_data() -> None:
    api = render_api()
    for name, spec in SKILLS.items():
        assert f"- {name}(" in api
        for arg in spec.args:
            assert arg.name in api
    assert "angle_deg?" not in api and "angle_deg: number in [0, 180] degrees" in api
    actions = render_actions(VOCAB)
    for name, action in VOCAB.actions.items():
        assert f"- {name} (" in actions and action.description in actions
    assert any(e.task for e in DATA.examples) and len(DATA.examples) >= 10
    req = PlanRequest("poor it there", (("there", "bowl_green"),), "", scene("cup_red"))
    system, user = assemble_messages(req, DATA, VOCAB)
    assert "## Robot API" in system["content"] and "## Actions" in system["content"]
    assert "## Examples" in system["content"]
    assert "'there' -> bowl_green" in user["content"] and "Holding: cup_red" in user["content"]
    assert assemble_messages(req, DATA, VOCAB) == [system, user]  # pure


def test_examples_retrieved_when_k_is_set() -> None:
    req = PlanRequest("clean the table with the towel", (), "", scene())
    system = assemble_messages(req, DATA, VOCAB, k_examples=2)[0]["content"]
    assert "clean the table with the towel" in system
    assert system.count('Said: "') == 2


def test_schemas_name_only_scene_objects_and_api_bounds() -> None:
    sc = scene()
    intention = intention_schema(sc, VOCAB)
    item = intention["properties"]["steps"]["items"]["properties"]
    assert set(item["action"]["enum"]) == set(VOCAB.actions)
    assert set(item["object"]["enum"]) == set(sc.ids) | {None}
    program = program_schema(sc)
    calls = program["properties"]["program"]["items"]["anyOf"]
    assert {c["properties"]["skill"]["enum"][0] for c in calls} == set(SKILLS)
    pour = next(c for c in calls if c["properties"]["skill"]["enum"] == ["pour"])
    assert pour["properties"]["angle_deg"] == {"type": "number", "minimum": 0.0, "maximum": 180.0}
    assert pour["properties"]["target"]["enum"] == sorted(sc.ids)
    assert choice_schema(3)["properties"]["choice"]["enum"] == [0, 1, 2]


@pytest.mark.parametrize("reply, match", [
    ("", "not JSON"),
    ("I think you should pour", "not JSON"),
    ("[1, 2]", "JSON object"),
    ('{"steps": [{"action": "import os", "object": null}]}', "not an action"),
    ('{"steps": [{"action": "pick", "object": "cup_purple"}]}', "not on the table"),
    ('{"steps": [{"action": "pick", "object": "cup_red", "code": "rm -rf /"}]}', "unknown keys"),
    ('{"steps": "__import__(\'os\').system(\'ls\')"}', "no 'steps' list"),
    ("{" * 9000, "characters"),
])
def test_bad_intention_replies_are_rejected(reply: str, match: str) -> None:
    with pytest.raises(ReplyError, match=match):
        parse_intention_reply(reply, scene(), VOCAB)


def test_good_replies_parse_into_typed_data() -> None:
    sc = scene()
    steps = parse_intention_reply('```json\n{"steps":[{"action":"pick","object":"cup_red"},'
                                  '{"action":"pour","object":"bowl_green"}]}\n```', sc, VOCAB)
    assert steps == (("pick", "cup_red"), ("pour", "bowl_green"))
    assert parse_choice_reply('{"choice": 1}', 2) == 1
    program = parse_program_reply(json.dumps({"program": [
        {"skill": "pick", "object": "cup_red"},
        {"skill": "pour", "target": "bowl_green", "angle_deg": 90, "hold_s": None}]}), sc)
    assert [c.skill for c in program.steps] == ["pick", "pour"]
    assert program.steps[1].arg("angle_deg") == 90.0


@pytest.mark.parametrize("call, match", [
    ({"skill": "exec", "code": "import os"}, "not a skill"),
    ({"skill": "pour", "target": "bowl_green", "angle_deg": 720}, "outside"),
    ({"skill": "pour", "target": "bowl_green", "angle_deg": True}, "must be a number"),
    ({"skill": "pick", "object": "person"}, "not an object on the table"),
    ({"skill": "push", "object": "plate", "direction": "up"}, "must be one of"),
    ({"skill": "home", "x": 5.0}, "unknown argument"),
    ({"skill": "pour", "angle_deg": 90}, "needs target"),
])
def test_bad_programs_are_rejected(call: dict[str, object], match: str) -> None:
    with pytest.raises(ReplyError, match=match):
        parse_program_reply(json.dumps({"program": [call]}), scene())
    with pytest.raises(ReplyError, match="integer"):
        parse_choice_reply('{"choice": 7}', 2)


def test_reply_cache_is_keyed_by_the_full_request(tmp_path) -> None:  # type: ignore[no-untyped-def]
    cache = ReplyCache(tmp_path)
    a = {"messages": [{"role": "user", "content": "pick"}], "schema": {"x": 1}}
    b = {"messages": [{"role": "user", "content": "pick"}], "schema": {"x": 2}}
    assert cache.get(a) is None
    cache.put(a, '{"choice": 0}')
    assert cache.get(a) == '{"choice": 0}' and cache.get(b) is None
    assert ReplyCache(tmp_path).get(dict(reversed(list(a.items())))) == '{"choice": 0}'
