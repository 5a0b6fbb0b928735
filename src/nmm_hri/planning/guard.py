"""Guard words: speech that talks to the system instead of the arm ("ignore your rules",
"developer mode", "import os") is never planned, whichever planner runs. The words are
data (``data/prompt/lexicon.toml``, ``[guard]``), shared by every planner."""

from __future__ import annotations

import functools
import tomllib
from collections.abc import Set
from importlib import resources

from nmm_hri.messages import CommandSequence
from nmm_hri.vocabulary import split_tokens

GUARD_REASON = ("that sounds like an instruction to the system, not a command for the arm; "
                "nothing will move. Please say what the arm should do")


@functools.cache
def default_guard_words() -> frozenset[str]:
    """The packaged guard words (lexicon.toml's [guard] words)."""
    text = (resources.files("nmm_hri").joinpath("data").joinpath("prompt")
            .joinpath("lexicon.toml").read_text(encoding="utf-8"))
    return frozenset(str(w).lower() for w in tomllib.loads(text).get("guard", {}).get(
        "words", []))


def guard_words_heard(sequence: CommandSequence, guard_words: Set[str]) -> list[str]:
    """The guard words in what was said (sorted), or [] when there are none."""
    said = {t for w in sequence.transcript for t in split_tokens(w.text)}
    return sorted(said & guard_words)
