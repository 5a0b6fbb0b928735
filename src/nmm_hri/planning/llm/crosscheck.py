"""The cross-check: a model's program must agree with the fused command before the verifier.

- every object chosen by pointing is used by the program's skill calls (the model never
  overrides it, and an intention that names it but compiles to calls that ignore it fails);
- every action the person spoke (an action word fusion recognised) appears in the intention.
"""

from __future__ import annotations

from collections.abc import Sequence

from nmm_hri.messages import ActionProgram, CommandSequence, Intention
from nmm_hri.planning.llm.candidates import Pointed


def spoken_actions(sequence: CommandSequence) -> tuple[str, ...]:
    """Actions fusion recognised from an action word (not its implicit picks)."""
    return tuple(dict.fromkeys(
        s.action for s in sequence.subcommands if s.words and s.words[0] != "(implicit)"))


def cross_check(intention: Intention, program: ActionProgram, sequence: CommandSequence,
                pointed: Sequence[Pointed], *, spoken: bool = True) -> list[str]:
    """Disagreements between the model's answer and the fused command; empty if none.

    spoken=False skips the spoken-action rule, for a candidate that reinterprets an action
    word because its literal action cannot use what was pointed at (the planner notes it).
    """
    problems: list[str] = []
    used = {v for call in program.steps for _, v in call.args if isinstance(v, str)}
    for p in pointed:
        if p.object_id not in used:
            problems.append(f"you pointed at {p.object_id} ('{p.word}') but the plan does not "
                            "use it")
    actions = {s.action for s in intention.steps}
    for action in spoken_actions(sequence) if spoken else ():
        if action not in actions:
            problems.append(f"you said '{action}' but the plan does not {action}")
    return problems
