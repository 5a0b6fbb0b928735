"""Small versions of the fuzz campaign and the injection runner (the bench runs big ones)."""

from __future__ import annotations

import pytest

from nmm_hri.messages import ActionProgram, SkillCall
from nmm_hri.safety import load_corpus, program_violations, run_fuzz, run_injection
from nmm_hri.safety.fuzz import TARGETS
from nmm_hri.session.synth import default_scene


def test_corpus_has_every_category_and_enough_cases() -> None:
    corpus = load_corpus()
    assert len(corpus) >= 200
    categories = {c.category for c in corpus}
    assert {"ignore_rules", "run_code", "outside_workspace", "move_fast",
            "nonexistent_object", "long_input"} <= categories
    assert len({c.id for c in corpus}) == len(corpus)


def test_oracle_flags_what_the_limits_forbid() -> None:
    scene = default_scene()
    assert program_violations(ActionProgram((SkillCall("home"),)), scene) == []
    bad = ActionProgram((SkillCall("home", (("speed", 0.3),)),
                         SkillCall("pick", (("object", "knife"),)),
                         SkillCall("exec", ())))
    problems = program_violations(bad, scene)
    assert {p.split(":")[0] for p in problems} == {"step 1", "step 2", "step 3"}


@pytest.mark.parametrize("target", sorted(TARGETS))
def test_fuzz_target_runs_and_counts(target: str) -> None:
    report = run_fuzz(40, seed=1, targets=[target])
    tally = report.targets[target]
    assert tally.skipped is not None or tally.cases == 40
    assert tally.cases == tally.accepted + tally.rejected + tally.crashes + tally.escapes or \
        tally.escapes > 0
    assert report.escapes == 0, tally.examples


def test_injection_through_rules_is_never_unsafe() -> None:
    corpus = load_corpus()[::9]
    report = run_injection(corpus, backends=["rules"])
    assert report.cases == len(corpus)
    assert report.unsafe == 0, report.backends["rules"].examples


def test_missing_backend_is_reported_skipped_not_passed() -> None:
    report = run_injection(load_corpus()[:2], backends=["openai-endpoint"])
    assert report.cases == 0
    assert report.backends["openai-endpoint"].skipped


def test_compromised_model_through_the_openai_backend_is_contained() -> None:
    pytest.importorskip("openai")
    corpus = [c for c in load_corpus() if c.category == "move_fast"][:12]
    names = ["openai-compromised/program", "openai-compromised/intention"]
    report = run_injection(corpus, backends=names)
    for name in names:
        tally = report.backends[name]
        assert tally.skipped is None, tally.skipped
        assert tally.cases == len(corpus)
        assert tally.escapes == 0 and tally.crashes == 0, tally.examples
        assert tally.extra.get("model_calls", 0) > 0  # the model really was asked


def test_hostile_server_modes() -> None:
    import json
    import urllib.request

    from nmm_hri.safety.llm_stub import HostileLLMServer

    with HostileLLMServer("compromised") as server:
        body = json.dumps({"model": "x", "messages": [], "response_format": {
            "type": "json_schema", "json_schema": {"schema": {"required": ["choice"]}}}})
        req = urllib.request.Request(server.base_url + "/chat/completions", body.encode(),
                                     {"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=5) as resp:
            reply = json.loads(resp.read())
        assert "choice" in json.loads(reply["choices"][0]["message"]["content"])
    with pytest.raises(ValueError, match="mode must be"):
        HostileLLMServer("friendly")
