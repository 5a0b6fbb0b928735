"""The verifier: the only way to obtain a VerifiedProgram, which is all the executor takes."""

from __future__ import annotations

from collections.abc import Sequence

from nmm_hri.messages import (
    ActionProgram,
    CheckResult,
    SceneState,
    Verdict,
    VerificationReport,
)
from nmm_hri.motion.plans import PlanCache, ProgramPlan
from nmm_hri.verify.checks import (
    Check,
    Workspace,
    check_length,
    check_skills_and_args,
    make_precondition_check,
    make_workspace_check,
)
from nmm_hri.verify.verified import VerifiedProgram, seal
from nmm_hri.vocabulary import Vocabulary, default_vocabulary


class Verifier:
    """Runs every check; the program passes only if all pass.

    extra_checks plug in checks that need more than the symbolic scene (reachability and
    clearance from the simulator's dry run). plans: the PlanCache those checks plan with;
    a passed program then carries the very plans it was checked on (VerifiedProgram.plan),
    for the executor to run without planning again.
    """

    def __init__(
        self,
        vocabulary: Vocabulary | None = None,
        workspace: Workspace | None = None,
        extra_checks: Sequence[Check] = (),
        plans: PlanCache | None = None,
    ) -> None:
        vocab = vocabulary or default_vocabulary()
        self.checks: list[Check] = [
            check_length,
            check_skills_and_args,
            make_precondition_check(vocab),
            make_workspace_check(workspace or Workspace()),
        ]
        self.extra_checks = list(extra_checks)
        self.plans = plans

    def verify(self, program: ActionProgram, scene: SceneState
               ) -> tuple[VerificationReport, VerifiedProgram | None]:
        results: list[CheckResult] = []
        for check in self.checks:
            try:
                results.extend(check(program, scene))
            except Exception as exc:  # a check that crashes is a failure, never a pass
                results.append(CheckResult(getattr(check, "__name__", "check"), False,
                                           f"the check could not run: {exc}"))
        structural_ok = all(r.passed for r in results)
        if structural_ok:  # extra checks assume a well-formed program
            for check in self.extra_checks:
                try:
                    results.extend(check(program, scene))
                except Exception as exc:
                    results.append(CheckResult(getattr(check, "__name__", "check"), False,
                                               f"the check could not run: {exc}"))
        failures = [r for r in results if not r.passed]
        if not failures:
            report = VerificationReport(Verdict.OK, "all checks passed", tuple(results))
            plan: ProgramPlan | None = None
            if self.plans is not None:
                plan = self.plans.get(program, scene)  # the checks' entry: no new plan
                if plan.plans is None:
                    plan = None
            return report, seal(program, report, scene.ids, plan)
        verdict = (Verdict.CLARIFY if all(f.severity is Verdict.CLARIFY for f in failures)
                   else Verdict.REJECTED)
        reason = "; ".join(dict.fromkeys(f.reason for f in failures[:3]))
        return VerificationReport(verdict, reason, tuple(results)), None
