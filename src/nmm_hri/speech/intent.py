"""Speech to intent: a whole command decoded against the grammar of what it can be.

Whisper's beam search gives several readings of the clip with their scores; each is aligned
with the grammar (:mod:`nmm_hri.speech.grammar`), and the grammatical sentences they lead
to are scored again by Whisper itself, teacher-forced (how likely this exact sentence is as
the transcript of this audio). The sentence with the best combined score is the command:

    score = acoustic log-probability of the sentence
            + max over readings (the reading's total log-probability
                                 - grammar_weight * its edit cost to the sentence)

Confidence comes from the same scores: the candidates' scores as a probability
distribution; a slot's confidence is the probability mass of the candidates that agree on
its value. A command is *accepted* when every slot is sure, *read back* ("a light roast
coffee?") when one is not, and *refused* ("please say that again") when even the best
sentence is far from anything Whisper heard. Nothing here turns a doubtful slot into a
command silently.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from nmm_hri.speech.backends import WhisperBackend, get_backend
from nmm_hri.speech.grammar import CommandGrammar, Parse, normalise, sentence_cost

Decision = Literal["accept", "confirm", "reject"]


@dataclass(frozen=True)
class IntentConfig:
    n_best: int = 5                  # Whisper readings from one beam search
    beam: int = 5
    per_reading: int = 3             # grammatical sentences kept per reading
    window_s: float | None = 10.0    # encoder window (None: Whisper's 30 s)
    prompt: bool = True              # the grammar's words (never example sentences)
    rescore: bool = True             # teacher-forced score of each candidate sentence
    rescore_top: int = 8             # ... of this many, the nearest to a reading first
    grammar_weight: float = 2.0      # log-prob per unit of edit cost to Whisper's reading
    accept_at: float = 0.8           # every slot at least this sure: accept
    reject_cost: float = 3.0         # the best sentence further than this from all readings
    # a slot value further than this from the words heard for it was guessed, not heard
    # ("some on" -> "some milk"): read back, however sure the scores are
    slot_guess_cost: float = 0.6
    # the command chosen differs from Whisper's first reading by more than this: read it
    # back whole (a slot the first reading has may be missing from it, or one added)
    top_reading_cost: float = 2.0


@dataclass(frozen=True)
class Understood:
    """What a spoken command was understood as, and how sure of it the decoder is."""

    parse: Parse | None
    decision: Decision
    confidence: float                       # of the whole command
    slot_confidence: Mapping[str, float]
    uncertain: tuple[str, ...]              # slots to read back
    readings: tuple[tuple[str, float], ...]  # Whisper's n-best (text, mean log-prob)
    latency_s: float = 0.0
    candidates: tuple[tuple[str, float], ...] = field(default=())
    first_reading_cost: float = 0.0  # edits between the command and Whisper's first reading

    @property
    def question(self) -> str | None:
        """What to ask before acting; None when accepted."""
        if self.decision == "reject" or self.parse is None:
            return "Sorry, I did not understand. Please say that again."
        if self.decision == "confirm":
            said = ", ".join(self.parse.slots[s] for s in self.uncertain)
            return f"Did you say {said}?"
        return None


class IntentDecoder:
    """Decode whole spoken commands against one grammar."""

    def __init__(self, grammar: CommandGrammar, backend: WhisperBackend | None = None,
                 config: IntentConfig | None = None) -> None:
        self.grammar = grammar
        self.config = config or IntentConfig()
        if backend is None:
            found = get_backend("whisper-tiny-fast")
            if not isinstance(found, WhisperBackend):
                raise TypeError("the intent decoder needs a Whisper backend")
            backend = found
        self.backend = backend
        # the words a command can contain, as Whisper's prompt: spelling, not sentences
        self.prompt_text = " ".join(sorted(grammar.words)) if self.config.prompt else ""

    def decode(self, samples: npt.NDArray[np.float32]) -> Understood:
        cfg = self.config
        start = time.perf_counter()
        encoded, frames = self.backend.encode(samples, cfg.window_s)
        readings = self.backend.n_best(encoded, self.prompt_text, cfg.n_best, cfg.beam)
        heard = [(normalise(t), s * (len(t.split()) + 1)) for t, s in readings]
        # every grammatical sentence some reading leads to, with its cost to the nearest one
        found: dict[tuple[str, ...], Parse] = {}
        for words, _ in heard:
            for parse in self.grammar.nearest(words, cfg.per_reading):
                if parse.words not in found or parse.cost < found[parse.words].cost:
                    found[parse.words] = parse
        if not found:
            return Understood(None, "reject", 0.0, {}, (), tuple(readings),
                              time.perf_counter() - start)
        parses = sorted(found.values(), key=lambda p: p.cost)[:cfg.rescore_top]
        # the acoustic score of each sentence as Whisper would write it (or, without the
        # rescoring pass, only what the readings say)
        acoustic = (self.backend.score_texts(encoded, frames, [_written(p) for p in parses])
                    if cfg.rescore else [0.0] * len(parses))
        # what the readings say for each sentence: the best of (a reading's own total
        # log-probability - the weighted cost of turning it into the sentence); a sentence
        # only the 5th, unsure reading leads to ("... with sugar", the milk cut off) is
        # supported less than one the first reading spells out
        support = [max(total - cfg.grammar_weight * sentence_cost(words, p.words)
                       for words, total in heard) for p in parses]
        scores = np.array([a + s for a, s in zip(acoustic, support, strict=True)])
        order = np.argsort(-scores)
        probs = np.exp(scores - scores.max())
        probs /= probs.sum()
        best = parses[int(order[0])]
        slot_conf = {slot: float(sum(pr for p, pr in zip(parses, probs, strict=True)
                                     if p.slots.get(slot) == value))
                     for slot, value in best.slots.items()}
        same_meaning = float(sum(pr for p, pr in zip(parses, probs, strict=True)
                                 if p.key() == best.key()))
        guessed = {s for s, c in best.slot_costs.items() if c > cfg.slot_guess_cost}
        uncertain = tuple(s for s, c in slot_conf.items()
                          if c < cfg.accept_at or s in guessed)
        first_cost = sentence_cost(heard[0][0], best.words)
        far_from_first = first_cost > cfg.top_reading_cost
        if best.cost > cfg.reject_cost:
            decision: Decision = "reject"
        elif uncertain or same_meaning < cfg.accept_at or far_from_first:
            decision = "confirm"
            if not uncertain:  # a slot too many or too few: read back the whole command
                uncertain = tuple(best.slots)
        else:
            decision = "accept"
        return Understood(best, decision, same_meaning, slot_conf, uncertain, tuple(readings),
                          time.perf_counter() - start,
                          tuple((parses[i].text, round(float(scores[i]), 3))
                                for i in order[:5]), round(first_cost, 3))


def _written(parse: Parse) -> str:
    """A grammar sentence as Whisper would write it: a capital first letter, "I", a full
    stop (scored in lower case without punctuation, every sentence is unlikely alike)."""
    words = ["I" if w == "i" else "I'd" if w == "i'd" else w for w in parse.words]
    text = " ".join(words)
    return (text[:1].upper() + text[1:] + ".") if text else text
