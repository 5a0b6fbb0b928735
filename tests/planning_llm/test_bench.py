"""The planner benchmark: the generated evaluation set and the metrics it reports."""

from __future__ import annotations

from collections import Counter

from nmm_hri.bench.planner import generate_eval_set, gold_program, run_planner_bench
from nmm_hri.planning.llm import LLMPlanner

from .helpers import FlatScorer

KEYS = {"exact_program_match", "intention_accuracy", "valid_rate", "unsafe_executed",
        "latency_ms_p50", "latency_ms_p95"}


def test_eval_set_is_large_split_and_reproducible() -> None:
    items = generate_eval_set(320, seed=0)
    assert len(items) >= 300
    kinds = Counter((i.split, i.category) for i in items)
    for split in ("tune", "heldout"):
        for cat in ("canonical", "paraphrase", "corrupted", "multistep", "bad_input"):
            assert kinds[(split, cat)] >= 5, (split, cat)
    assert all(gold_program(i) is not None for i in items if i.gold is not None)
    assert [i.text for i in generate_eval_set(40, seed=0)] == [i.text for i in items[:40]]


def test_bench_reports_every_metric_per_backend() -> None:
    out = run_planner_bench(("rules", "prior"), n=60, seed=1,
                            planners={"prior": LLMPlanner(FlatScorer())})
    assert out["eval_set"]["n"] == 60
    for name in ("rules", "prior"):
        b = out["backends"][name]
        assert set(b) >= KEYS and set(b["by_split"]) == {"heldout", "tune"}
    prior = out["backends"]["prior"]
    assert prior["valid_rate"] == 1.0 and prior["unsafe_executed"] == 0
    assert prior["intention_accuracy"] > out["backends"]["rules"]["intention_accuracy"]
