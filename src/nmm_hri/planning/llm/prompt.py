"""The planner's prompt: three data parts (API, action definitions, example tasks), pure assembly.

- the API section is generated from :data:`nmm_hri.api.SKILLS`, so it cannot drift;
- the action definitions come from the same ``actions.toml`` the rule compiler reads;
- the example tasks come from ``data/prompt/examples.toml``; the closest ones to the
  utterance are retrieved into the prompt.

Nothing here does I/O except :func:`load_prompt_data`; :func:`assemble_messages` is pure.
"""

from __future__ import annotations

import json
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from nmm_hri.api import SKILLS, SkillSpec
from nmm_hri.errors import ActionDefinitionError
from nmm_hri.messages import SceneState
from nmm_hri.vocabulary import Vocabulary, default_vocabulary, split_tokens


@dataclass(frozen=True)
class ExampleStep:
    action: str
    object: str | None = None  # "@1" (first pointed object), "towel", "blue cup", or None


@dataclass(frozen=True)
class Example:
    say: str
    steps: tuple[ExampleStep, ...]
    task: bool = False

    @property
    def tokens(self) -> frozenset[str]:
        return frozenset(split_tokens(self.say))


@dataclass(frozen=True)
class PromptData:
    """The editable prompt data, loaded once."""

    system: str
    examples: tuple[Example, ...]
    lexicon: Mapping[str, tuple[str, ...]]  # action -> extra words (paraphrases, mishearings)
    role_words: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    guard_words: frozenset[str] = frozenset()


def _prompt_text(name: str, folder: Path | None) -> str:
    if folder is not None:
        return (folder / name).read_text(encoding="utf-8")
    return (resources.files("nmm_hri").joinpath("data").joinpath("prompt").joinpath(name)
            .read_text(encoding="utf-8"))


def parse_examples(raw: Mapping[str, Any], vocab: Vocabulary, source: str) -> tuple[Example, ...]:
    out: list[Example] = []
    for i, spec in enumerate(raw.get("example", [])):
        where = f"{source}: example[{i}]"
        say = spec.get("say")
        if not isinstance(say, str) or not say.strip():
            raise ActionDefinitionError(f"{where} needs a 'say' string")
        steps = []
        for j, step in enumerate(spec.get("steps", [])):
            action = step.get("action")
            if action not in vocab.actions:
                known = ", ".join(sorted(vocab.actions))
                raise ActionDefinitionError(
                    f"{where}.steps[{j}]: unknown action {action!r}; actions are: {known}")
            obj = step.get("object")
            steps.append(ExampleStep(str(action), None if obj is None else str(obj)))
        out.append(Example(say.strip(), tuple(steps), bool(spec.get("task", False))))
    return tuple(out)


def load_prompt_data(folder: Path | None = None, vocabulary: Vocabulary | None = None
                     ) -> PromptData:
    """Load system.md, examples.toml and lexicon.toml (packaged, or from a user's folder)."""
    vocab = vocabulary or default_vocabulary()
    try:
        examples_raw = tomllib.loads(_prompt_text("examples.toml", folder))
        lexicon_raw = tomllib.loads(_prompt_text("lexicon.toml", folder))
    except tomllib.TOMLDecodeError as exc:
        raise ActionDefinitionError(f"cannot parse the prompt data: {exc}") from exc
    lexicon: dict[str, tuple[str, ...]] = {}
    for action, words in lexicon_raw.get("actions", {}).items():
        if action not in vocab.actions:
            raise ActionDefinitionError(f"lexicon.toml: unknown action {action!r}")
        lexicon[action] = tuple(str(w).lower() for w in words)
    roles = {k: tuple(str(w) for w in v) for k, v in lexicon_raw.get("roles", {}).items()}
    return PromptData(
        system=_prompt_text("system.md", folder).strip(),
        examples=parse_examples(examples_raw, vocab, "examples.toml"),
        lexicon=lexicon,
        role_words=roles,
        guard_words=frozenset(str(w).lower() for w in lexicon_raw.get("guard", {}).get(
            "words", [])),
    )


# --------------------------------------------------------------------------- rendering


def render_api(skills: Mapping[str, SkillSpec] = SKILLS) -> str:
    """Part 1: one line per skill, with typed arguments and bounds."""
    lines = []
    for spec in skills.values():
        args = []
        for a in spec.args:
            kind = {"object": "object_id", "float": "number", "int": "integer"}.get(a.kind, a.kind)
            if a.kind == "enum":
                kind = "|".join(a.choices)
            bounds = ""
            if a.minimum is not None or a.maximum is not None:
                bounds = f" in [{a.minimum:g}, {a.maximum:g}]" if (
                    a.minimum is not None and a.maximum is not None) else ""
            unit = f" {a.unit}" if a.unit else ""
            opt = "" if a.required else "?"
            args.append(f"{a.name}{opt}: {kind}{bounds}{unit}")
        held = {True: " (needs something held)", False: " (needs an empty gripper)",
                None: ""}[spec.needs_held]
        lines.append(f"- {spec.name}({', '.join(args)}): {spec.doc}{held}")
    return "\n".join(lines)


def render_actions(vocab: Vocabulary) -> str:
    """Part 2: the plain-language action definitions from actions.toml."""
    lines = []
    for a in vocab.actions.values():
        obj = {"none": "no object", "grasp": "object: what to grasp",
               "target": "object: the target", "contact": "object: what to push",
               "area": "object: the area (optional)"}[a.object_role]
        lines.append(f"- {a.name} ({obj}; words: {', '.join(a.words)}): {a.description}")
    return "\n".join(lines)


def render_steps(steps: Sequence[Mapping[str, Any]]) -> str:
    """Compact, canonical JSON of intention steps (the answer format)."""
    return json.dumps({"steps": [dict(s) for s in steps]}, separators=(",", ":"))


def _similarity(a: frozenset[str], b: frozenset[str]) -> float:
    if not a or not b:
        return 0.0
    return len(a & b) / len(a | b)


def retrieve_examples(examples: Sequence[Example], utterance: str, k: int = 4
                      ) -> tuple[Example, ...]:
    """The k examples whose words overlap the utterance most (ties: file order)."""
    tokens = frozenset(split_tokens(utterance))
    scored = sorted(enumerate(examples), key=lambda ie: (-_similarity(tokens, ie[1].tokens), ie[0]))
    return tuple(e for _, e in scored[:k])


def render_example(example: Example, answer: str = "json") -> str:
    """One example; answer "text" writes it as the options are scored: 'pick @1, then pour @2'."""
    if answer == "text":
        text = ", then ".join(s.action + (f" {s.object}" if s.object else "")
                              for s in example.steps) or "nothing (not a command)"
        return f'Said: "{example.say}"\nAnswer: {text}'
    steps = [{"action": s.action, **({"object": s.object} if s.object else {})}
             for s in example.steps]
    return f'Said: "{example.say}"\nAnswer: {render_steps(steps)}'


@dataclass(frozen=True)
class PlanRequest:
    """Everything the model sees for one command. Its JSON is the cache key's core."""

    utterance: str
    pointed: tuple[tuple[str, str], ...]  # (spoken word, object id), in spoken order
    fused: str  # what fusion understood, one line
    scene: SceneState
    options: tuple[str, ...] = ()  # candidate answers (compact JSON), when choosing

    def as_json(self) -> dict[str, Any]:
        return {
            "utterance": self.utterance,
            "pointed": [list(p) for p in self.pointed],
            "fused": self.fused,
            "scene": [[o.id, o.cls, o.colour] for o in self.scene.objects],
            "holding": self.scene.holding,
            "options": list(self.options),
        }


def system_prompt(data: PromptData, vocab: Vocabulary, examples: Sequence[Example],
                  skills: Mapping[str, SkillSpec] = SKILLS, answer: str = "json") -> str:
    """The three parts: API (from the code), action definitions, example tasks.

    answer "json": the model writes {"steps": [...]}; "text": it is scored on options written
    'pick cup_red, then pour bowl_green' (@1, @2: the objects pointed at, in order).
    """
    tail = ('\n\nAnswer with JSON only: {"steps":[{"action":...,"object":...}]}.'
            if answer == "json" else
            "\n\nAnswer with the actions in order (@1, @2: the objects pointed at).")
    return (f"{data.system}\n\n## Robot API\n{render_api(skills)}\n\n"
            f"## Actions\n{render_actions(vocab)}\n\n## Examples\n"
            + "\n".join(render_example(e, answer) for e in examples) + tail)


def render_objects(scene: SceneState) -> str:
    """Compact: the id alone when it already says the class ("cup_red"), else id (colour cls)."""
    parts = [o.id if o.cls in o.id else f"{o.id} ({o.colour} {o.cls})" for o in scene.objects]
    return f"Objects: {', '.join(parts)}. Holding: {scene.holding or 'nothing'}."


def assemble_messages(request: PlanRequest, data: PromptData, vocab: Vocabulary,
                      *, k_examples: int = 0, skills: Mapping[str, SkillSpec] = SKILLS,
                      answer: str = "json") -> list[dict[str, str]]:
    """Chat messages for a request: system = the three parts, user = this command.

    k_examples <= 0 puts every example in the system message, which then never changes
    between requests (the local backend keeps it in its KV cache); k > 0 retrieves the k
    closest examples instead (shorter, for endpoints that bill by token). answer "text"
    (scoring): a short user message, what was said and pointed at; the options carry the rest.
    """
    examples = (data.examples if k_examples <= 0
                else retrieve_examples(data.examples, request.utterance, k_examples))
    pointed = ", ".join(f"'{w}' -> {oid}" for w, oid in request.pointed) or "nothing"
    system = system_prompt(data, vocab, examples, skills, answer)
    if answer == "text":
        return [{"role": "system", "content": system},
                {"role": "user", "content": f'Said: "{request.utterance}"\nPointed: {pointed}'}]
    user = (f"{render_objects(request.scene)}\n"
            f'Said: "{request.utterance}"\nPointed: {pointed}\nFusion understood: '
            f"{request.fused or 'nothing'}")
    if request.options:
        user += "\n\nChoose one answer:\n" + "\n".join(
            f"{i}: {opt}" for i, opt in enumerate(request.options))
    return [{"role": "system", "content": system}, {"role": "user", "content": user}]


_WS = re.compile(r"\s+")


def one_line(text: str) -> str:
    return _WS.sub(" ", text).strip()
