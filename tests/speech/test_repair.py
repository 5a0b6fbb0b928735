from __future__ import annotations

from nmm_hri.messages import Word
from nmm_hri.speech.context import SpeechContext
from nmm_hri.speech.repair import VocabularyRepair, repair_words, sound_distance


def _words(text: str) -> list[Word]:
    return [Word(t, i * 0.5, i * 0.5 + 0.4, 0.9) for i, t in enumerate(text.split())]


def test_homophones_map_to_command_words() -> None:
    ctx = SpeechContext.make(["cup", "bowl", "bottle"], ["red"])
    rep = VocabularyRepair(ctx)
    assert rep.repair_token("poor")[0] == "pour"
    assert rep.repair_token("pore")[0] == "pour"
    assert rep.repair_token("mud")[0] == "mug"
    assert rep.repair_token("model")[0] == "bottle"
    assert rep.repair_token("poured")[0] == "pour"


def test_repair_is_constrained_to_the_scene() -> None:
    no_bottle = VocabularyRepair(SpeechContext.make(["cup", "bowl"], ["red"]))
    assert no_bottle.repair_token("model")[0] == "model"


def test_common_and_unrelated_words_are_left_alone() -> None:
    rep = VocabularyRepair(SpeechContext())
    for word in ("it", "the", "into", "hello", "peace", "fail", "big", "nobody"):
        assert rep.repair_token(word)[0] == word, word


def test_raw_is_kept_beside_the_repaired_text() -> None:
    out = repair_words(_words("Poor it into that Bowl,"))
    assert [w.text for w in out] == ["pour", "it", "into", "that", "bowl"]
    assert out[0].raw == "Poor"
    assert out[0].confidence < 0.9  # a repaired word is less certain


def test_number_words_become_numbers() -> None:
    out = repair_words(_words("pour ninety degrees"))
    assert [w.text for w in out] == ["pour", "90", "degrees"]
    out = repair_words(_words("forty five degrees"))
    assert [w.text for w in out] == ["45", "degrees"]
    assert out[0].raw == "forty five" and out[0].t_start == 0.0 and out[0].t_end == 0.9
    out = repair_words(_words("a hundred and twenty degrees"))
    assert [w.text for w in out][-2:] == ["120", "degrees"]
    out = repair_words([Word("forty-five°", 0.0, 1.0)])
    assert [w.text for w in out] == ["45", "°"]


def test_this_one_is_not_a_number() -> None:
    assert [w.text for w in repair_words(_words("pick this one"))] == ["pick", "this", "one"]


def test_sound_distance_orders_similar_words() -> None:
    assert sound_distance("mud", "mug") < sound_distance("mud", "plate")
    assert sound_distance("pour", "pore") == 0.0


def test_four_before_a_number_is_the_word_for() -> None:
    out = repair_words(_words("pour four two seconds"))
    assert [w.text for w in out] == ["pour", "for", "2", "seconds"]
    assert out[1].raw == "four"
    assert [w.text for w in repair_words(_words("four hundred"))] == ["400"]
    assert [w.text for w in repair_words(_words("forty five degrees"))] == ["45", "degrees"]


def test_homophones_that_only_their_neighbours_tell_apart() -> None:
    def heard(text: str) -> list[str]:
        words = [Word(t, i * 0.5, i * 0.5 + 0.4, 0.9, t) for i, t in enumerate(text.split())]
        return [w.text for w in repair_words(words)]

    # a lone "four" with no unit is the action; with a unit it stays a number
    assert heard("Four. Into that black dish.") == ["pour", "into", "that", "black", "dish"]
    assert heard("Four.") == ["pour"]
    assert heard("pour it for four seconds") == ["pour", "it", "for", "4", "seconds"]
    assert heard("four degrees") == ["4", "degrees"]
    # "next two" is "next to"; "at" between an action and an object is "that"
    assert heard("Push this cup next, two. That plate.")[3:5] == ["next", "to"]
    assert heard("Grab, at red bottle.") == ["grab", "that", "red", "bottle"]
    assert heard("look at it") == ["look", "at", "it"]


def test_words_the_reading_knows_are_left_as_heard() -> None:
    # "bit" is no command word, but the understanding stage reads "a bit" (it was "bin"),
    # and "one a" before it is no number (it was "1")
    out = repair_words(_words("slide the yellow one a bit to the left"))
    assert [w.text for w in out] == "slide the yellow one a bit to the left".split()
    assert [w.text for w in repair_words(_words("pour ninety and then"))] == [
        "pour", "90", "and", "then"]
