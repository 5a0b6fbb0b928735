"""kill -9 trials of the session journal: nothing acknowledged may be lost.

A child process writes to a journal and prints the id of every record as soon as
``append`` has returned (that print is the acknowledgement: the system only acts on an
event after its record is written). The parent SIGKILLs the child at a random moment,
reopens the journal and counts acknowledged records that are missing or damaged.

Two kinds of child: ``writer`` (three threads appending the runtime's record kinds with
payloads that carry their own checksum, as fast as they can) and ``runtime`` (the real
InteractionSystem journalling commands it performs in the simulator: utterances, taps,
outcomes, programs, executed steps, results). Every fifth trial is a runtime trial.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nmm_hri.journal import Journal, JournalError

_ACK = """
import sys, threading
from nmm_hri.journal import Journal
_out = threading.Lock()
class AckJournal(Journal):
    def append(self, kind, payload, session_t=None):
        rid = super().append(kind, payload, session_t)
        with _out:
            sys.stdout.write(f"{rid}\\n")
            sys.stdout.flush()
        return rid
"""

WRITER = _ACK + """
import hashlib, json
j = AckJournal(sys.argv[1])
kinds = ["word", "outcome", "execute", "step", "fault", "result", "stop"]
def work(tid):
    i = 0
    while True:
        body = {"thread": tid, "i": i, "text": "pick this cup " * (i % 7)}
        body["sha"] = hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()
        j.append(kinds[(i + tid) % len(kinds)], body, session_t=i * 0.01)
        i += 1
threads = [threading.Thread(target=work, args=(t,), daemon=True) for t in range(3)]
for t in threads: t.start()
for t in threads: t.join()
"""

RUNTIME = _ACK + """
from nmm_hri.messages import Word
from nmm_hri.config import SystemConfig
from nmm_hri.system import build_system
j = AckJournal(sys.argv[1])
system = build_system(SystemConfig(layout="default", seed=0), journal=j)
world = system.world
n = 0
while True:
    t = world.time
    system.begin()
    if n % 2:
        system.tap("cup_red", t + 0.2)
        for k, w in enumerate(("pick", "this", "cup", "finish")):
            system.hear(Word(w, t + 0.1 + 0.4 * k, t + 0.4 + 0.4 * k))
    else:
        system.hear(Word("home", t + 0.1, t + 0.4))
    outcome = system.close()
    system.execute(outcome)
    if system.holding():
        system.begin()
        system.hear(Word("home", world.time, world.time + 0.3))
        system.execute(system.close())
        world.restore(snap)
        system.executor.held = None
        system.robot.connect()
    if n == 0:
        snap = world.snapshot()
    n += 1
"""


@dataclass
class JournalTrials:
    trials: int
    acknowledged: int
    lost: int
    damaged: int
    unreadable: int
    seconds: float
    runtime_trials: int = 0
    examples: list[str] = field(default_factory=list)

    @property
    def lost_records(self) -> int:
        return self.lost + self.damaged

    def as_dict(self) -> dict[str, Any]:
        return {"trials": self.trials, "runtime_trials": self.runtime_trials,
                "acknowledged": self.acknowledged, "lost": self.lost,
                "damaged": self.damaged, "unreadable_journals": self.unreadable,
                "seconds": round(self.seconds, 1), "examples": self.examples[:5]}


def _read_acks(proc: subprocess.Popen[str], acked: list[int], ready: threading.Event) -> None:
    assert proc.stdout is not None
    for line in proc.stdout:
        line = line.strip()
        if line.isdigit():
            acked.append(int(line))
            ready.set()


def one_trial(path: Path, rng: random.Random, runtime: bool = False
              ) -> tuple[int, int, int, bool, str]:
    """(acknowledged, lost, damaged, unreadable, note) for one kill -9 of a writer."""
    env = dict(os.environ, PYTHONUNBUFFERED="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    proc = subprocess.Popen([sys.executable, "-c", RUNTIME if runtime else WRITER, str(path)],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env=env)
    acked: list[int] = []
    ready = threading.Event()
    reader = threading.Thread(target=_read_acks, args=(proc, acked, ready), daemon=True)
    reader.start()
    note = ""
    if not ready.wait(timeout=60.0):
        note = "the writer acknowledged nothing in 60 s"
    time.sleep(rng.uniform(0.02, 0.6 if not runtime else 1.5))
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    reader.join(timeout=5.0)
    acknowledged = list(acked)  # only what the parent had read before the kill counts
    try:
        with Journal(path) as journal:
            stored = {r.id: r for r in journal.records()}
    except JournalError as exc:
        return len(acknowledged), len(acknowledged), 0, True, str(exc)
    lost = [i for i in acknowledged if i not in stored]
    damaged = 0
    if not runtime:
        import hashlib
        import json

        for i in acknowledged:
            rec = stored.get(i)
            if rec is None:
                continue
            body = dict(rec.payload)
            sha = body.pop("sha", None)
            if sha != hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest():
                damaged += 1
    if lost:
        note = f"lost ids {lost[:5]}"
    return len(acknowledged), len(lost), damaged, False, note


def run_journal_trials(trials: int = 100, seed: int = 0, runtime_every: int = 5
                       ) -> JournalTrials:
    rng = random.Random(seed)
    t0 = time.perf_counter()
    total = JournalTrials(0, 0, 0, 0, 0, 0.0)
    with tempfile.TemporaryDirectory(prefix="nmm-kill9-") as tmp:
        for i in range(trials):
            runtime = runtime_every > 0 and i % runtime_every == runtime_every - 1
            path = Path(tmp) / f"j{i}.db"
            acked, lost, damaged, unreadable, note = one_trial(path, rng, runtime)
            total.trials += 1
            total.runtime_trials += int(runtime)
            total.acknowledged += acked
            total.lost += lost
            total.damaged += damaged
            total.unreadable += int(unreadable)
            if note and len(total.examples) < 5:
                total.examples.append(f"trial {i}: {note}")
    total.seconds = time.perf_counter() - t0
    return total
