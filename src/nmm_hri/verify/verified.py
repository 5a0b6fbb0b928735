"""VerifiedProgram: a program the verifier passed, with the motion plans it was checked on.

Only the Verifier makes one (a keyed seal binds the program, the scene's object ids and the
plans together); the executor takes nothing else and runs the plans it carries.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from dataclasses import dataclass, field

from nmm_hri.messages import ActionProgram, VerificationReport
from nmm_hri.motion.plans import ProgramPlan

_VERIFIER_KEY = secrets.token_bytes(16)


def _verifier_seal(program: ActionProgram, scene_ids: frozenset[str],
                   plan: ProgramPlan | None) -> bytes:
    """A seal binding a VerifiedProgram to the exact program, scene and plans it was checked
    on (dataclasses.replace(verified, program=... or plan=...) keeps the old seal, which
    then fails)."""
    text = repr((program, sorted(scene_ids), id(plan) if plan is not None else None))
    return hashlib.blake2b(text.encode("utf-8", "surrogatepass"), key=_VERIFIER_KEY).digest()


@dataclass(frozen=True)
class VerifiedProgram:
    """A program the verifier passed. Only ``nmm_hri.verify`` can construct one.

    plan: the skill plans the checks were run on (None when the verifier plans nothing, the
    symbolic checks alone); the executor runs these rather than planning again."""

    program: ActionProgram
    report: VerificationReport
    scene_ids: frozenset[str]
    plan: ProgramPlan | None = field(default=None, repr=False, compare=False)
    _token: object = field(repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        if not self.intact():
            raise TypeError("a VerifiedProgram can only be made by nmm_hri.verify.Verifier")

    def intact(self) -> bool:
        """The seal still matches the program (object.__setattr__ on a copy breaks it)."""
        return isinstance(self._token, bytes) and hmac.compare_digest(
            self._token, _verifier_seal(self.program, self.scene_ids, self.plan))


def seal(program: ActionProgram, report: VerificationReport, scene_ids: frozenset[str],
         plan: ProgramPlan | None) -> VerifiedProgram:
    """The VerifiedProgram of a program that passed (the Verifier's own constructor)."""
    return VerifiedProgram(program, report, scene_ids, plan,
                           _token=_verifier_seal(program, scene_ids, plan))
