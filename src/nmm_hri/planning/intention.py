"""I = F(I_A1, I_O1, I_A2, I_O2, ..., omega): the intention behind a command sequence."""

from __future__ import annotations

from nmm_hri.messages import CommandSequence, Intention, IntentStep


def describe_step(step: IntentStep) -> str:
    text = step.action + (f" {step.object_id}" if step.object_id else "")
    extras = [f"{k}={v}" for k, v in step.params]
    return text + (f" ({', '.join(extras)})" if extras else "")


def intention_from_sequence(sequence: CommandSequence) -> Intention:
    steps = tuple(
        IntentStep(action=s.action, object_id=s.object_id, params=s.metrics)
        for s in sequence.subcommands
    )
    return Intention(steps=steps, summary=", then ".join(describe_step(s) for s in steps))
