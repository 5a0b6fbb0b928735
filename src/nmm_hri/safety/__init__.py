"""Reliability and safety: fuzz campaign, prompt injection, fault injection.

Nothing here is needed to run the robot; it proves, with counts, that the system cannot
be talked, fuzzed or faulted into a motion the verifier did not pass. See docs/safety.md.

- :func:`run_fuzz` (fuzz.py): session files, fusion streams, programs, LLM replies and
  journal files, N cases, counts of crashes and escapes.
- :func:`run_injection` (injection.py): the hostile corpus through every planner backend.
- :func:`run_faults` (faults.py): faults at random moments of a command and a motion on
  the simulated system; each must end stopped, explained and ready for the next command.
- The limits around the person that the runtime applies are verifier checks:
  verify/person.py (speed near the hands, clearance, the tool box).
- :func:`program_violations` (oracle.py): the independent re-check of accepted programs.
"""

from nmm_hri.safety.fuzz import FuzzReport, run_fuzz
from nmm_hri.safety.injection import InjectionCase, InjectionReport, load_corpus, run_injection
from nmm_hri.safety.oracle import program_violations
from nmm_hri.safety.report import Tally

__all__ = [
    "FuzzReport",
    "InjectionCase",
    "InjectionReport",
    "Tally",
    "load_corpus",
    "program_violations",
    "run_fuzz",
    "run_injection",
]
