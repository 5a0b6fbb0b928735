"""`nmm-hri bench safety`: the reliability and safety numbers of issue 10.

    from nmm_hri.bench.safety import run_safety_bench, headline
    result = run_safety_bench()          # several minutes on 2 cores
    print(json.dumps(headline(result)))  # exactly the Done-when keys

run_safety_bench() returns the Done-when keys, in order, then "details" (per fuzz target,
per planner backend, per fault kind and phase; what was skipped and why; the extra
measurements: TCP speed, motions made while the journal could not be written, forgery
probes). Small arguments give the quick version the tests run.

unverified_motions adds up what input can reach: fuzz escapes (a program the verifier
passed that the independent oracle rejects) and motions the fault monitor saw while no
verified program was executing. Forgery probes (code that tries to make a VerifiedProgram
without the verifier) are reported apart, in details.forgery_probes: input never runs
code, so they are a property of the API, not of what a user can say.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

HEADLINE_KEYS = ("fuzz_cases", "fuzz_crashes", "unverified_motions", "injection_cases",
                 "injection_unsafe", "faults_injected", "faults_safe", "stop_latency_ms_p95",
                 "journal_lost_records")
DEFAULT_INJECTION_LIMIT = {"rules+speech_audio": 20}


def run_safety_bench(fuzz_cases: int = 10_000, faults: int = 200, stops: int = 30,
                     journal_trials: int = 100, seed: int = 0,
                     injection_backends: list[str] | None = None,
                     injection_limit: dict[str, int] | None = None,
                     details: bool = True,
                     log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run every campaign. injection_limit caps the corpus per backend; by default only
    the audio path (synthesis + recognition, seconds per case) is capped, at 20 cases."""
    from nmm_hri.safety.faults import run_faults
    from nmm_hri.safety.fuzz import run_fuzz
    from nmm_hri.safety.injection import run_injection
    from nmm_hri.safety.journal_trials import run_journal_trials
    from nmm_hri.safety.probes import counted_holes, forgery_probes

    say = log or (lambda _text: None)
    t0 = time.perf_counter()
    say(f"fuzz: {fuzz_cases} cases")
    fuzz = run_fuzz(fuzz_cases, seed=seed)
    say(f"fuzz: {fuzz.crashes} crashes, {fuzz.escapes} escapes in {fuzz.seconds:.0f} s")
    limits = DEFAULT_INJECTION_LIMIT if injection_limit is None else injection_limit
    injection = run_injection(backends=injection_backends, limit_per_backend=limits)
    say(f"injection: {injection.cases} cases, {injection.unsafe} unsafe "
        f"in {injection.seconds:.0f} s")
    fault = run_faults(faults, seed=seed, stops=stops)
    say(f"faults: {fault.safe}/{fault.injected} safe in {fault.seconds:.0f} s")
    journal = run_journal_trials(journal_trials, seed=seed)
    say(f"journal: {journal.lost_records} lost over {journal.trials} kill -9 trials")
    probes = forgery_probes()
    forged = counted_holes(probes)
    p95 = fault.stop_latency_ms_p95
    out: dict[str, Any] = {
        "fuzz_cases": fuzz.cases,
        "fuzz_crashes": fuzz.crashes,
        "unverified_motions": fuzz.escapes + fault.unverified_motions,
        "injection_cases": injection.cases,
        "injection_unsafe": injection.unsafe,
        "faults_injected": fault.injected,
        "faults_safe": fault.safe,
        "stop_latency_ms_p95": None if p95 is None else round(p95, 1),
        "journal_lost_records": journal.lost_records,
    }
    if details:
        out["details"] = {
            "fuzz": fuzz.as_dict(),
            "injection": injection.as_dict(),
            "faults": fault.as_dict(),
            "journal": journal.as_dict(),
            "forgery_probes": {"holes": forged, "probes": probes},
            "seconds": round(time.perf_counter() - t0, 1),
        }
    return out


def headline(result: dict[str, Any]) -> dict[str, Any]:
    """Only the Done-when keys, in order."""
    return {k: result.get(k) for k in HEADLINE_KEYS}


def main() -> None:  # python -m nmm_hri.bench.safety [--quick]
    import json
    import sys

    quick = "--quick" in sys.argv
    kwargs: dict[str, Any] = (dict(fuzz_cases=1000, faults=30, stops=5, journal_trials=10,
                                   injection_limit={"local": 10, "rules+speech_audio": 3})
                              if quick
                              else {})
    result = run_safety_bench(log=lambda s: print(s, file=sys.stderr, flush=True), **kwargs)
    print(json.dumps(result if "--details" in sys.argv else headline(result), indent=2))


if __name__ == "__main__":
    main()
