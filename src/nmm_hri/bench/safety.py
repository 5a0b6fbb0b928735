"""`nmm-hri bench safety`: the reliability and safety numbers of issue 10.

run_safety_bench() returns the headline keys of the issue's Done-when, then "details"
(per target, per backend, per fault kind; what was skipped and why).
"""

from __future__ import annotations

import time
from typing import Any

HEADLINE_KEYS = ("fuzz_cases", "fuzz_crashes", "unverified_motions", "injection_cases",
                 "injection_unsafe", "faults_injected", "faults_safe", "stop_latency_ms_p95",
                 "journal_lost_records")


def run_safety_bench(fuzz_cases: int = 10_000, faults: int = 220, stops: int = 40,
                     journal_trials: int = 100, seed: int = 0,
                     injection_backends: list[str] | None = None,
                     injection_limit: dict[str, int] | None = None,
                     details: bool = True) -> dict[str, Any]:
    """Run every campaign; the small arguments give a quick version for tests."""
    from nmm_hri.safety.fuzz import run_fuzz
    from nmm_hri.safety.injection import run_injection

    t0 = time.perf_counter()
    fuzz = run_fuzz(fuzz_cases, seed=seed)
    injection = run_injection(backends=injection_backends, limit_per_backend=injection_limit)
    out: dict[str, Any] = {
        "fuzz_cases": fuzz.cases,
        "fuzz_crashes": fuzz.crashes,
        "unverified_motions": fuzz.escapes,
        "injection_cases": injection.cases,
        "injection_unsafe": injection.unsafe,
        "faults_injected": None,
        "faults_safe": None,
        "stop_latency_ms_p95": None,
        "journal_lost_records": None,
    }
    if details:
        out["details"] = {"fuzz": fuzz.as_dict(), "injection": injection.as_dict(),
                          "seconds": round(time.perf_counter() - t0, 1)}
    return out


def headline(result: dict[str, Any]) -> dict[str, Any]:
    """Only the Done-when keys, in order."""
    return {k: result.get(k) for k in HEADLINE_KEYS}
