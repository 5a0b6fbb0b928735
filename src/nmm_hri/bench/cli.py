"""`nmm-hri bench cli`: how long the command line takes to start, as a user sees it.

The whole process is timed (interpreter start, imports, the work, exit), wall clock, as
the median of N runs of `nmm-hri --help` and of `nmm-hri replay SESSION --json` (one
example session). Start-up dominates both: the replay itself takes a few milliseconds
in-process. Goals on the 2-core development machine: <= 150 ms and <= 400 ms.

The runs use bytecode caches as a default Python does: PYTHONDONTWRITEBYTECODE is removed
from their environment (with it set, every project module is compiled from source on every
start, which no installed copy does).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from nmm_hri.progress import Bar

GOALS_MS = {"help": 150.0, "replay": 400.0}
EXAMPLE = "pick_cup"


def command_prefix() -> list[str]:
    """How a user starts the CLI: the installed `nmm-hri` script beside this Python, else
    `python -m nmm_hri.cli`."""
    script = Path(sys.executable).with_name("nmm-hri")
    return [str(script)] if script.exists() else [sys.executable, "-m", "nmm_hri.cli"]


def _user_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def wall_ms(argv: list[str], env: dict[str, str] | None = None) -> float:
    """One run's wall time; a run that fails is an error, not a fast number."""
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, check=False, env=env)
    ms = (time.perf_counter() - t0) * 1000.0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited {proc.returncode}: {proc.stderr[-500:]}")
    return ms


def _example_session(folder: Path) -> Path:
    """examples/pick_cup.json when run from a checkout, else one written to `folder`."""
    checkout = Path("examples") / f"{EXAMPLE}.json"
    if checkout.exists():
        return checkout
    from nmm_hri.session.examples import write_examples

    return next(p for p in write_examples(folder) if p.stem == EXAMPLE)


def run_cli_bench(trials: int = 5) -> dict[str, Any]:
    prefix = command_prefix()
    with tempfile.TemporaryDirectory() as tmp:
        session = _example_session(Path(tmp))
        commands = {"help": [*prefix, "--help"],
                    "replay": [*prefix, "replay", str(session), "--json"]}
        env = _user_env()
        wall_ms(commands["replay"], env)  # once unmeasured: byte-compiles, warms the caches
        runs: dict[str, list[float]] = {name: [] for name in commands}
        for _ in Bar(range(trials), desc="bench cli", unit="run"):
            for name, argv in commands.items():  # interleaved: load changes hit both alike
                runs[name].append(wall_ms(argv, env))
    out: dict[str, Any] = {"trials": trials, "command": " ".join(prefix),
                           "replayed": f"{EXAMPLE}.json", "cpu_count": os.cpu_count(),
                           "load_avg_1min": round(os.getloadavg()[0], 2)}
    for name, times in runs.items():
        median = statistics.median(times)
        out[f"{name}_ms_median"] = round(median, 1)
        out[f"{name}_ms_min"] = round(min(times), 1)
        out[f"{name}_goal_ms"] = GOALS_MS[name]
        out[f"{name}_meets_goal"] = median <= GOALS_MS[name]
    return out
