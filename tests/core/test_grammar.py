"""The command grammar: loading the Rhino layout, exact parses and the nearest sentence."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nmm_hri.speech.grammar import CommandGrammar, GrammarError, normalise

SAMPLE = Path(__file__).parents[1] / "speech" / "data" / "speech-to-intent"

GRAMMAR = {
    "context": {
        "expressions": {
            "orderDrink": [
                "[can I get, give me] (a, an) $size:size $coffeeDrink:coffeeDrink",
                "[can I get, give me] (a, an) $coffeeDrink:coffeeDrink with $milk:milk",
            ],
            "cancel": ["never mind", "[cancel, stop] that"],
        },
        "slots": {
            "size": ["small", "large", "twelve ounce"],
            "coffeeDrink": ["latte", "iced coffee", "americano"],
            "milk": ["milk", "some soy milk"],
        },
    }
}


@pytest.fixture(scope="module")
def grammar() -> CommandGrammar:
    return CommandGrammar.from_mapping(GRAMMAR)


def test_normalise_writes_numbers_as_words_and_drops_punctuation() -> None:
    assert normalise("Can I get a 12-oz. Latte?") == ("can", "i", "get", "a", "twelve",
                                                      "ounce", "latte")
    assert normalise("I'd like 20 oz") == ("i'd", "like", "twenty", "ounce")


def test_an_exact_sentence_parses_with_its_slots(grammar: CommandGrammar) -> None:
    p = grammar.parse("Can I get a large latte?")
    assert p is not None and p.intent == "orderDrink"
    assert dict(p.slots) == {"size": "large", "coffeeDrink": "latte"}
    # the optional article may be left out
    p = grammar.parse("give me twelve ounce iced coffee")
    assert p is not None and dict(p.slots) == {"size": "twelve ounce",
                                                "coffeeDrink": "iced coffee"}
    assert grammar.parse("stop that") is not None
    assert grammar.parse("can I get a large tea") is None


def test_the_nearest_sentence_repairs_what_sounds_alike(grammar: CommandGrammar) -> None:
    best = grammar.nearest("can I get a large ice coffee please", 2)
    assert dict(best[0].slots) == {"size": "large", "coffeeDrink": "iced coffee"}
    assert 0 < best[0].cost < 1.0  # "ice" for "iced" and a dropped "please" cost little
    assert best[1].cost > best[0].cost
    p = grammar.nearest("give me an americana with some soy milk")[0]
    assert dict(p.slots) == {"coffeeDrink": "americano", "milk": "some soy milk"}


def test_speech_the_grammar_cannot_say_is_far_from_every_sentence(
        grammar: CommandGrammar) -> None:
    near = grammar.nearest("can I get a large latte")[0].cost
    far = grammar.nearest("Ich möchte bitte einen Tee mit Zitrone")[0].cost
    assert near == 0 and far > 3


def test_distinct_meanings_only(grammar: CommandGrammar) -> None:
    readings = grammar.nearest("can I get a small latte", 5)
    keys = [p.key() for p in readings]
    assert len(keys) == len(set(keys))
    assert [p.cost for p in readings] == sorted(p.cost for p in readings)


@pytest.mark.parametrize("bad, message", [
    ({"context": {"slots": {}}}, "expressions"),
    ({"context": {"expressions": {"x": ["$size:size"]}, "slots": {}}}, "no values"),
    ({"context": {"expressions": {"x": "not a list"}, "slots": {}}}, "list of expressions"),
    ({"context": {"expressions": {}, "slots": {}}}, "at least one"),
])
def test_a_malformed_grammar_says_what_was_expected(bad: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(GrammarError, match=message):
        CommandGrammar.from_mapping(bad)


def test_the_benchmark_grammar_loads_and_parses_its_own_labels() -> None:
    import json

    g = CommandGrammar.from_yaml(SAMPLE / "coffee_maker.yaml")
    assert {"coffeeDrink", "size", "milkAmount"} <= set(g.slot_values)
    labels = json.loads((SAMPLE / "label.json").read_text())
    for label in labels.values():
        slots = {k: " ".join(v.split()) for k, v in label["slots"].items()}
        # a sentence built from the label's own values parses back to them
        words = ["give", "me", "a"]
        for key in ("size", "roast", "numberOfShots", "coffeeDrink"):
            if key in slots:
                words.append(slots[key])
        extras = [slots[k] for k in ("milkAmount", "sugarAmount") if k in slots]
        if extras:
            words += ["with", " and ".join(extras)]
        p = g.parse(" ".join(words))
        assert p is not None and dict(p.slots) == slots, (words, p)


def test_mixing_noise_follows_the_benchmark_rule() -> None:
    from nmm_hri.bench.speech_real import FRAME, _max_frame_energy, mix_noise

    rng = np.random.default_rng(0)
    t = np.arange(16000 * 2) / 16000
    speech = (0.3 * np.sin(2 * np.pi * 220 * t)).astype(np.float32)
    noise = rng.normal(0, 0.1, 16000 * 5).astype(np.float32)
    for snr in (6, 24):
        mixed = mix_noise(speech, noise, snr, np.random.default_rng(1)).astype(np.float64)
        assert abs(np.max(np.abs(mixed)) - 0.5) < 1e-6
        # the mix is g * (speech + k * noise): split it by projecting onto the speech
        speech_part = mixed.dot(speech) / speech.dot(speech) * speech
        residual = mixed - speech_part
        ratio = 10 * np.log10(_max_frame_energy(speech_part) / _max_frame_energy(residual))
        assert abs(ratio - snr) < 0.5, (snr, ratio)
    assert len(speech) > FRAME
