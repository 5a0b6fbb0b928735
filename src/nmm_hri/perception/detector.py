"""Object class backends: who names the clusters the tabletop segmenter finds.

- ``geometry`` (default, no weights): class from size, shape and openness (classify.py).
- ``yolo_world``: an open-vocabulary 2D detector (YOLO-World through `ultralytics`) with
  weights from a local file the user provides (no download: a missing file is an error
  that says so). Each cluster takes the label of the detection box that covers most of
  its pixels, mapped onto the vocabulary's classes by ``LabelMapper``; clusters no box
  covers keep their geometric class.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from nmm_hri.errors import MissingExtraError
from nmm_hri.messages import RGBDFrame
from nmm_hri.perception.classify import classify
from nmm_hri.perception.errors import PerceptionError
from nmm_hri.perception.labels import LabelMapper
from nmm_hri.perception.objects import ObjectMeasurement


@dataclass(frozen=True)
class Detection2D:
    label: str
    score: float
    box: tuple[float, float, float, float]  # (u0, v0, u1, v1) pixels


class ObjectClassifier(Protocol):
    """Names each measured cluster of one frame: (class, confidence) per measurement."""

    def classify(self, frame: RGBDFrame, measurements: Sequence[ObjectMeasurement]
                 ) -> list[tuple[str, float]]: ...


class GeometryClassifier:
    def classify(self, frame: RGBDFrame, measurements: Sequence[ObjectMeasurement]
                 ) -> list[tuple[str, float]]:
        return [classify(m) for m in measurements]


class YoloWorldClassifier:
    """YOLO-World (ultralytics) on the colour image, prompts = the vocabulary's words.

    weights: a local .pt file (e.g. yolov8s-worldv2.pt) the user downloaded themselves.
    """

    def __init__(self, weights: str | Path, *, prompts: Sequence[str] | None = None,
                 min_score: float = 0.1, min_cover: float = 0.3,
                 mapper: LabelMapper | None = None) -> None:
        path = Path(weights)
        if not path.is_file():
            raise PerceptionError(
                f"YOLO-World weights not found at {path}: download a YOLO-World .pt file "
                "yourself and pass its path (nothing is downloaded at run time)")
        try:
            from ultralytics import YOLOWorld
        except ImportError as exc:
            raise MissingExtraError("ultralytics", "vision") from exc
        from nmm_hri.perception.classify import PROTOTYPES

        classes = sorted({p.cls for p in PROTOTYPES})
        self.prompts = list(prompts) if prompts is not None else classes
        self.model: Any = YOLOWorld(str(path))
        self.model.set_classes(self.prompts)
        self.min_score = min_score
        self.min_cover = min_cover
        self.mapper = mapper or LabelMapper(classes)
        self._fallback = GeometryClassifier()

    def detect(self, frame: RGBDFrame) -> list[Detection2D]:
        res = self.model.predict(np.asarray(frame.colour)[..., ::-1], verbose=False)[0]
        out: list[Detection2D] = []
        for box, score, k in zip(res.boxes.xyxy.tolist(), res.boxes.conf.tolist(),
                                 res.boxes.cls.tolist(), strict=True):
            if score >= self.min_score:
                out.append(Detection2D(self.prompts[int(k)], float(score),
                                       (box[0], box[1], box[2], box[3])))
        return out

    def classify(self, frame: RGBDFrame, measurements: Sequence[ObjectMeasurement]
                 ) -> list[tuple[str, float]]:
        return assign_detections(self.detect(frame), measurements, self.mapper,
                                 self._fallback.classify(frame, measurements), self.min_cover)


def assign_detections(detections: Sequence[Detection2D],
                      measurements: Sequence[ObjectMeasurement], mapper: LabelMapper,
                      fallback: Sequence[tuple[str, float]], min_cover: float = 0.3
                      ) -> list[tuple[str, float]]:
    """Each cluster takes the mapped label of the box covering most of its pixels."""
    out = list(fallback)
    for i, m in enumerate(measurements):
        if len(m.pixels) == 0:
            continue
        v, u = m.pixels[:, 0], m.pixels[:, 1]
        best: tuple[float, Detection2D] | None = None
        for det in detections:
            u0, v0, u1, v1 = det.box
            cover = float(np.mean((u >= u0) & (u <= u1) & (v >= v0) & (v <= v1)))
            if cover >= min_cover and (best is None or cover * det.score > best[0]):
                best = (cover * det.score, det)
        if best is not None:
            cls = mapper.map(best[1].label)
            if cls is not None:
                out[i] = (cls, best[1].score)
    return out


CLASSIFIERS: dict[str, Callable[..., ObjectClassifier]] = {
    "geometry": GeometryClassifier,
    "yolo_world": YoloWorldClassifier,
}


def make_classifier(name: str = "geometry", **kwargs: Any) -> ObjectClassifier:
    try:
        factory = CLASSIFIERS[name]
    except KeyError:
        raise PerceptionError(f"no object classifier {name!r}; classifiers are: "
                              f"{', '.join(sorted(CLASSIFIERS))}") from None
    return factory(**kwargs)
