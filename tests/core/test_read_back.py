"""A program that rests on a word the recogniser was unsure of is read back, not run."""

from nmm_hri.messages import Verdict, Word
from nmm_hri.pipeline import READ_BACK_BELOW, doubtful_words, interpret
from nmm_hri.planning.rule_planner import RulePlanner
from nmm_hri.session.synth import default_scene


def heard(text: str, unsure: str = "", confidence: float = 0.3,
          raw: dict[str, str] | None = None) -> list[Word]:
    raw = raw or {}
    return [Word(w, i * 0.4, i * 0.4 + 0.3, confidence if w == unsure else 0.95,
                 raw.get(w, w)) for i, w in enumerate(text.split())]


def test_a_sure_command_is_not_read_back() -> None:
    outcome = interpret(heard("pick the red cup finish"), [], default_scene(),
                        planner=RulePlanner())
    assert outcome.verdict is Verdict.OK and outcome.read_back is None


def test_an_unsure_action_or_colour_word_is_read_back() -> None:
    for unsure in ("pick", "red", "cup"):
        outcome = interpret(heard("pick the red cup finish", unsure), [], default_scene(),
                            planner=RulePlanner())
        assert outcome.verdict is Verdict.OK, outcome.reason
        assert outcome.read_back == f"Did you say '{unsure}'?"
        assert outcome.to_json()["read_back"] == outcome.read_back


def test_an_unsure_filler_word_changes_nothing() -> None:
    outcome = interpret(heard("pick the red cup finish", "the"), [], default_scene(),
                        planner=RulePlanner())
    assert outcome.read_back is None


def test_a_word_the_repair_changed_by_sound_is_read_back() -> None:
    words = heard("pick the red cup finish", raw={"pick": "Bick."})
    outcome = interpret(words, [], default_scene(), planner=RulePlanner())
    assert [w.text for w in doubtful_words(outcome.sequence)] == ["pick"]
    assert outcome.read_back == "Did you say 'pick'?"
    # punctuation and capitals are not a repair
    words = heard("pick the red cup finish", raw={"pick": "Pick,"})
    assert interpret(words, [], default_scene(), planner=RulePlanner()).read_back is None


def test_the_threshold_is_a_confidence() -> None:
    assert 0.0 < READ_BACK_BELOW < 1.0
    words = heard("pick the red cup finish", "red", confidence=READ_BACK_BELOW)
    assert interpret(words, [], default_scene(), planner=RulePlanner()).read_back is None

