"""Every scenario of the paper and every bad-input case replays to the expected result."""

import json
from pathlib import Path

import pytest

from nmm_hri.pipeline import interpret
from nmm_hri.session import load_session, parse_session
from nmm_hri.session.examples import BAD_INPUT, PAPER_SCENARIOS, Scenario, scenario_session
from nmm_hri.session.synth import Person

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
ALL = PAPER_SCENARIOS + BAD_INPUT


def _check(scenario: Scenario, result: dict) -> None:
    assert result["verdict"] == scenario.expect_verdict, result["reason"]
    if scenario.expect_verdict == "ok":
        assert [s["skill"] for s in result["program"]] == list(scenario.expect_skills)
        assert [s["object"] for s in result["sequence"]] == list(scenario.expect_objects)
    else:
        assert scenario.expect_reason in result["reason"]
    if scenario.expect_verdict != "ok":
        assert result["verdict"] != "ok"


@pytest.mark.parametrize("scenario", ALL, ids=lambda s: s.name)
def test_shipped_example_replays_to_expected(scenario: Scenario) -> None:
    folder = EXAMPLES / "bad" if scenario.kind == "bad-input" else EXAMPLES
    session = load_session(folder / f"{scenario.name}.json")
    outcome = interpret(session.words, session.rays, session.scene)
    _check(scenario, outcome.to_json())
    assert session.expect is not None and session.expect.verdict == scenario.expect_verdict


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("scenario", ALL, ids=lambda s: s.name)
def test_scenarios_survive_jitter(scenario: Scenario, seed: int) -> None:
    """Ray noise of a few degrees and words +-150 ms off still give the same result."""
    data = scenario_session(scenario, seed=seed, person=Person(noise_deg=4.0),
                            word_jitter_s=0.15)
    session = parse_session(json.loads(json.dumps(data)))
    _check(scenario, interpret(session.words, session.rays, session.scene).to_json())


def test_examples_on_disk_match_the_generator(tmp_path: Path) -> None:
    from nmm_hri.session.examples import write_examples

    for path in write_examples(tmp_path):
        shipped = EXAMPLES / path.relative_to(tmp_path)
        assert shipped.exists(), f"run `nmm-hri examples` to add {shipped.name}"
        assert json.loads(shipped.read_text()) == json.loads(path.read_text()), shipped.name
