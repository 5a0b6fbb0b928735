"""Language understanding: the words of an utterance read as structure (repairs, cancels,
relations, quantities), between speech and fusion. Every word is explained or reported."""

from nmm_hri.understanding.lexicon import Lexicon, default_lexicon, load_lexicon
from nmm_hri.understanding.reading import Reading, Token, understand

__all__ = ["Lexicon", "Reading", "Token", "default_lexicon", "load_lexicon", "understand"]
