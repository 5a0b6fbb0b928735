"""Map words onto labels: a spoken class onto what a detector calls it, and a detector's
label onto the vocabulary's classes ("mug" -> cup, "glass" -> cup, "wine glass" -> cup).

First the synonym table (the vocabulary's class words), then, for words it lacks, the
nearest label by MiniLM sentence embedding if its cosine similarity reaches
``min_similarity``; otherwise no match (None), which fusion turns into a question.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt

from nmm_hri.vocabulary import Vocabulary, default_vocabulary, normalise_token


class TextEncoder(Protocol):
    def encode(self, texts: list[str]) -> npt.NDArray[np.float32]: ...


class LabelMapper:
    """map(word) -> one of `labels`, or None."""

    def __init__(self, labels: Sequence[str], *, vocabulary: Vocabulary | None = None,
                 encoder: TextEncoder | None = None, use_embeddings: bool = True,
                 min_similarity: float = 0.45) -> None:
        self.labels = tuple(labels)
        self.vocab = vocabulary or default_vocabulary()
        self.min_similarity = min_similarity
        self._encoder = encoder
        self._use_embeddings = use_embeddings
        self._label_vecs: npt.NDArray[np.float32] | None = None
        self._cache: dict[str, str | None] = {}

    def _vocab_class(self, text: str) -> str | None:
        tokens = [normalise_token(t) for t in text.replace("_", " ").split()]
        for tok in reversed(tokens):  # the head noun is last: "wine glass" -> glass
            kind = self.vocab.classify(tok)
            if kind is not None and kind[0] == "class":
                return kind[1]
        return None

    def map(self, word: str) -> str | None:
        key = word.strip().lower()
        if key in self._cache:
            return self._cache[key]
        out = self._map(key)
        self._cache[key] = out
        return out

    def _map(self, key: str) -> str | None:
        if key in self.labels:
            return key
        cls = self._vocab_class(key)
        if cls is not None:
            if cls in self.labels:
                return cls
            for label in self.labels:  # a detector label that names the same class
                if self._vocab_class(label) == cls:
                    return label
        if not self._use_embeddings or not self.labels:
            return None
        if self._encoder is None:
            from nmm_hri.perception.embeddings import default_encoder

            self._encoder = default_encoder()
        if self._label_vecs is None:
            self._label_vecs = self._encoder.encode([lab.replace("_", " ")
                                                     for lab in self.labels])
        q = self._encoder.encode([key])[0]
        sims = self._label_vecs @ q
        i = int(np.argmax(sims))
        return self.labels[i] if float(sims[i]) >= self.min_similarity else None
