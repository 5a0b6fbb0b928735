"""Every object pointed at while a pronoun was spoken, including pronouns fusion dropped.

Fusion attaches a pointed object to a sub-command only when an action word opened one
("poor it THERE" has none), so the planner would lose what the person showed. This applies
fusion's own deictic resolution (Eq. 1, same windows and thresholds) to every pronoun.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from nmm_hri.fusion.deictic import resolve_deictic
from nmm_hri.fusion.fuser import FusionConfig
from nmm_hri.messages import PointingRay, SceneObject, Word
from nmm_hri.planning.llm.candidates import Pointed
from nmm_hri.vocabulary import Vocabulary, default_vocabulary, split_tokens


def pointed_objects(words: Iterable[Word], rays: Iterable[PointingRay],
                    objects: Sequence[SceneObject], vocabulary: Vocabulary | None = None,
                    config: FusionConfig | None = None) -> tuple[Pointed, ...]:
    vocab = vocabulary or default_vocabulary()
    cfg = config or FusionConfig()
    pronouns = set(vocab.control.get("pronouns", ()))
    ray_list = sorted((r for r in rays if r.arm == cfg.arm), key=lambda r: r.t)
    out: list[Pointed] = []
    for word in sorted(words, key=lambda w: w.t_start):
        for token in split_tokens(word.text):
            if token not in pronouns:
                continue
            window = [r for r in ray_list if word.t_start - cfg.ray_window_before_s <= r.t
                      <= word.t_end + cfg.ray_window_after_s]
            result = resolve_deictic(window, objects, max_distance_m=cfg.max_distance_m,
                                     min_separation=cfg.min_separation)
            if result.object_id is not None:
                out.append(Pointed(token, word.t_start, result.object_id))
    return tuple(out)
