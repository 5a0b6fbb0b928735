"""Answering a clarification: "which cup, the red or the blue?" -> "the red one" (or a tap).

The answer fills the first sub-command whose object is missing: a tapped object, a colour
or class word, or an ordinal narrows its candidates (or, when it had none, the objects of
its class). Anything else leaves the question standing.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from nmm_hri.messages import (
    Candidate,
    CommandSequence,
    FusionStatus,
    SceneObject,
    SubCommand,
    Word,
)
from nmm_hri.vocabulary import ORDINAL_INDEX, Vocabulary, default_vocabulary, split_tokens

# an answer to "which one?" by place, from the robot's view as the question shows them
_ORDINALS = {**ORDINAL_INDEX, "left": 0, "right": -1}


def _needs_object(sub: SubCommand, vocab: Vocabulary) -> bool:
    action = vocab.actions.get(sub.action)
    return sub.object_id is None and action is not None and action.needs_object


def answer_clarification(
    sequence: CommandSequence,
    objects: Sequence[SceneObject],
    answer: Sequence[Word] = (),
    tapped: str | None = None,
    vocabulary: Vocabulary | None = None,
) -> CommandSequence:
    """The sequence with the first missing object filled from the answer, re-judged."""
    vocab = vocabulary or default_vocabulary()
    if sequence.status is not FusionStatus.CLARIFY:
        return sequence
    index = next((i for i, s in enumerate(sequence.subcommands) if _needs_object(s, vocab)),
                 None)
    if index is None:
        return sequence
    sub = sequence.subcommands[index]
    by_id = {o.id: o for o in objects}
    pool = [by_id[c.object_id] for c in sub.candidates if c.object_id in by_id]
    if not pool:
        pool = [o for o in objects if sub.cls is None or o.cls == sub.cls]
    tokens = [t for w in answer for t in split_tokens(w.text)]
    chosen: SceneObject | None = None
    if tapped is not None:
        chosen = by_id.get(tapped)
        if chosen is not None and sub.cls is not None and chosen.cls != sub.cls:
            return dataclasses.replace(
                sequence, reason=f"you tapped the {chosen.cls}; I asked which {sub.cls}")
    else:
        for token in tokens:
            kind = vocab.classify(token)
            if kind and kind[0] == "colour":
                pool = [o for o in pool if o.colour == kind[1]]
            elif kind and kind[0] == "class":
                pool = [o for o in pool if o.cls == kind[1]]
        ordinal = next((_ORDINALS[t] for t in tokens if t in _ORDINALS), None)
        if len(pool) == 1:
            chosen = pool[0]
        elif ordinal is not None and pool:
            ordered = sorted(pool, key=lambda o: o.position[1])  # left to right, robot's view
            chosen = ordered[ordinal] if -len(ordered) <= ordinal < len(ordered) else None
    if chosen is None:
        names = ", ".join(o.id for o in pool) or "nothing that fits"
        return dataclasses.replace(sequence, reason=f"I still don't know which: {names}")
    subs = list(sequence.subcommands)
    subs[index] = dataclasses.replace(sub, object_id=chosen.id,
                                      candidates=(Candidate(chosen.id, 0.0),))
    missing = next((s for s in subs if _needs_object(s, vocab)), None)
    if missing is not None:
        return dataclasses.replace(sequence, subcommands=tuple(subs),
                                   reason=f"{missing.action} what? Point at it and say 'this'")
    return dataclasses.replace(sequence, subcommands=tuple(subs), status=FusionStatus.COMPLETE,
                               reason="", transcript=sequence.transcript + tuple(answer))
