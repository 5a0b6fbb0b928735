"""`nmm-hri bench paper`: the paper's evaluation, end to end, with baselines and a report."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from nmm_hri.bench.paper.methods import METHODS
from nmm_hri.bench.paper.participants import sample_participant
from nmm_hri.bench.paper.trials import (
    CONDITIONS,
    TrialResult,
    clutter_accuracy,
    run_interpretation_trial,
    summarise,
)
from nmm_hri.progress import Bar
from nmm_hri.session.examples import PAPER_SCENARIOS, Scenario

if TYPE_CHECKING:
    from nmm_hri.demo import Pointer, Speaker

GROUPS = ("simple", "causal", "sequential")
REAL_STAGES_PER_GROUP = 8  # trials per group through the real ASR and pose model
PAPER_CLAIMS = {
    "interaction_time_ratio": "about 0.5 of gesture-, language- and VLM-based baselines",
    "accuracy": "high accuracy across simple, causal and sequential commands",
    "clutter": "robust with six cups 25 cm apart",
    "lux": "robust from 1 to 600 lux",
}


def _tasks_by_group() -> dict[str, list[Scenario]]:
    return {g: [s for s in PAPER_SCENARIOS if s.kind == g] for g in GROUPS}


def _trials_per_task(per_group: int, group: list[Scenario]) -> int:
    return max(1, math.ceil(per_group / len(group)))


def interpretation(per_group: int, seed: int
                   ) -> tuple[list[TrialResult], dict[str, Any], dict[str, Any]]:
    """Every method on the same trials, in both conditions (distinct and alike objects).

    Returns the trials, the summary of the distinct condition (the paper's tables) and a
    summary per condition."""
    jobs: list[tuple[Scenario, str, int, bool, str]] = []
    for condition in CONDITIONS:
        for group in _tasks_by_group().values():
            k = _trials_per_task(per_group, group)
            for task in group:
                for i in range(k):
                    for method in METHODS:
                        jobs.append((task, method, seed + i, True, condition))
                    # ours without visual feedback
                    jobs.append((task, "ours", seed + i, False, condition))
    results = []
    trials = Bar(jobs, desc="bench paper: interpretation", unit="trial")
    for task, method, s, feedback, condition in trials:
        r = run_interpretation_trial(task, method, s, sample_participant(s, feedback),
                                     condition=condition)
        if not feedback:
            r.method = "ours_no_feedback"
        results.append(r)
    by_condition = {c: summarise([r for r in results if r.condition == c])
                    for c in CONDITIONS}
    return results, by_condition["distinct"], by_condition


def physical(per_group: int, seed: int, real_stages: bool = False) -> dict[str, Any]:
    """Physical trials of ours; real_stages: through the real ASR on the synthesised voice
    and the real pose model on rendered frames (as the demo), else scripted word times and
    the simulated forearm."""
    from nmm_hri.bench.paper.physical import run_physical_trial

    speaker: Speaker | None = None
    pointer: Pointer | None = None
    if real_stages:
        from nmm_hri.demo import AsrSpeaker, PerceivedPointer

        speaker, pointer = AsrSpeaker(), PerceivedPointer()
    jobs = [(task, seed + i) for group in _tasks_by_group().values()
            for task in group for i in range(_trials_per_task(per_group, group))]
    results = [run_physical_trial(t, s, sample_participant(s), speaker, pointer)
               for t, s in Bar(jobs, desc="bench paper: physical, real ASR and pose"
                               if real_stages else "bench paper: physical", unit="trial")]
    out: dict[str, Any] = {"trials": len(results), "groups": {}}
    for g in GROUPS:
        rs = [r for r in results if r.group == g]
        if rs:
            out["groups"][g] = {"success_rate": sum(r.success for r in rs) / len(rs),
                                "trials": len(rs)}
    out["success_rate"] = sum(r.success for r in results) / max(1, len(results))
    stages = sorted({k for r in results for k in r.latency_ms})
    ok = [r for r in results if r.verdict == "ok"]
    total = [sum(r.latency_ms.values()) for r in ok]
    compute = [sum(v for k, v in r.latency_ms.items() if k != "end_of_utterance") for r in ok]
    out["latency_ms"] = {
        "end_of_speech_to_first_motion_p50": float(np.percentile(total, 50)) if total else None,
        "end_of_speech_to_first_motion_p95": float(np.percentile(total, 95)) if total else None,
        "processing_p50": float(np.percentile(compute, 50)) if compute else None,
        "processing_p95": float(np.percentile(compute, 95)) if compute else None,
        "per_stage_p50": {s: float(np.median([r.latency_ms.get(s, 0.0) for r in ok]))
                          for s in stages} if ok else {},
        "per_stage_p95": {s: float(np.percentile([r.latency_ms.get(s, 0.0) for r in ok], 95))
                          for s in stages} if ok else {},
    }
    out["failures"] = [f"{r.task} seed {r.seed}: {r.verdict}: {r.reason or r.executed} "
                       f"{'; '.join(c for c in r.checks if c.startswith('FAIL'))}"
                       for r in results if not r.success]
    return out


def clutter(trials: int, seed: int) -> dict[str, float]:
    return {f"{s:.2f}": clutter_accuracy(s, trials, seed) for s in (0.10, 0.15, 0.20, 0.25, 0.30)}


def lux_curve(trials: int, seed: int) -> dict[str, Any]:
    try:
        from nmm_hri.bench.perception import (
            LOW_LIGHT_FRAME_RATE_HZ,
            LOW_LIGHT_FRAMES_PER_TRIAL,
            bench_pointing,
        )
    except ImportError as exc:
        return {"error": f"perception not installed: {exc}"}
    out = {}
    for lux in (1, 5, 10, 50, 100, 300, 600):  # the perception bench's protocol
        out[str(lux)] = bench_pointing(trials, seed, LOW_LIGHT_FRAMES_PER_TRIAL,
                                       lux=float(lux), frame_rate_hz=LOW_LIGHT_FRAME_RATE_HZ
                                       )["selection_accuracy"]
    return out


def _plots(out: Path, results: dict[str, Any]) -> list[str]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    files = []
    summary = results["interpretation"]
    methods = [m for m in (*METHODS, "ours_no_feedback") if m in summary]

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        files.append(name)

    fig, ax = plt.subplots(figsize=(7, 3.5))
    width = 0.8 / len(methods)
    for i, m in enumerate(methods):
        acc = [summary[m]["groups"].get(g, {}).get("accuracy", 0.0) for g in GROUPS]
        ax.bar(np.arange(len(GROUPS)) + i * width, acc, width, label=m)
    ax.set_xticks(np.arange(len(GROUPS)) + 0.4 - width / 2, GROUPS)
    ax.set_ylabel("accuracy")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7)
    ax.set_title("Accuracy per command type and method")
    save(fig, "accuracy_per_type.png")

    fig, ax = plt.subplots(figsize=(6, 3.5))
    by_condition = results.get("interpretation_by_condition", {"distinct": summary})
    width = 0.8 / len(by_condition)
    for i, (c, cs) in enumerate(by_condition.items()):
        ax.bar(np.arange(len(methods)) + i * width,
               [cs[m]["interaction_s_mean"] if m in cs else 0.0 for m in methods], width,
               label=f"{c} objects")
    ax.set_xticks(np.arange(len(methods)) + 0.4 - width / 2, methods)
    ax.legend(fontsize=7)
    ax.set_ylabel("seconds (mean)")
    ax.set_title("Interaction time: command start to first robot motion")
    ax.tick_params(axis="x", labelsize=7)
    save(fig, "interaction_time.png")

    cl = results["clutter_accuracy_vs_spacing"]
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot([float(k) * 100 for k in cl], list(cl.values()), "o-")
    ax.set_xlabel("cup spacing (cm)")
    ax.set_ylabel("selection accuracy")
    ax.set_ylim(0, 1.05)
    ax.set_title("Six cups, person 2 m away, 3 deg ray noise")
    save(fig, "clutter_accuracy.png")

    lux = results.get("lux_curve", {})
    if lux and "error" not in lux:
        fig, ax = plt.subplots(figsize=(5, 3.2))
        ax.semilogx([float(k) for k in lux], list(lux.values()), "o-")
        ax.set_xlabel("illuminance (lux)")
        ax.set_ylabel("selection accuracy")
        ax.set_ylim(0, 1.05)
        ax.set_title("Pointing selection vs light (perception)")
        save(fig, "lux_curve.png")

    lat = results.get("physical", {}).get("latency_ms", {}).get("per_stage_p50", {})
    if lat:
        fig, ax = plt.subplots(figsize=(5, 3.2))
        ax.barh(list(lat), list(lat.values()))
        ax.set_xlabel("ms (median)")
        ax.set_title("Latency from the end of speech, per stage")
        save(fig, "latency_breakdown.png")
    return files


CONDITION_TEXT = {"distinct": "objects of a class in different colours",
                  "alike": "alike objects (the cups and the bowls all white)"}


def _ratios(summary: dict[str, Any]) -> dict[str, float | None]:
    """Ours' mean interaction time over each baseline's, on the same trials."""
    return {m: v.get("interaction_time_ratio_ours_to_this") for m, v in summary.items()
            if m not in ("ours", "ours_no_feedback")}


def _report(results: dict[str, Any], plots: list[str]) -> str:
    s = results["interpretation"]
    ours = s.get("ours", {})
    lines = [
        "# NMM-HRI: the paper's evaluation, reproduced in simulation",
        "",
        f"Generated by `nmm-hri bench paper{' --quick' if results['quick'] else ''}` on "
        f"{results['measured_at']} in {results['wall_s']:.0f} s. Trials per task group and "
        f"method: {results['per_group']}. Stages: {results['stages']}.",
        "",
        "| claim (paper) | ours, measured here |",
        "|---|---|",
    ]
    by_condition = results.get("interpretation_by_condition", {"distinct": s})
    ratio_text = "; ".join(
        f"{CONDITION_TEXT[c]}: " + ", ".join(f"{m} {r:.2f}" for m, r in _ratios(v).items()
                                           if r is not None)
        for c, v in by_condition.items())
    lines.append(f"| interaction time {PAPER_CLAIMS['interaction_time_ratio']} | ours / "
                 f"baseline, {ratio_text} |")
    acc_text = ", ".join(f"{g} {ours.get('groups', {}).get(g, {}).get('accuracy', 0):.3f}"
                         for g in GROUPS)
    lines.append(f"| {PAPER_CLAIMS['accuracy']} | interpretation accuracy: {acc_text} |")
    phys = results.get("physical", {})
    if phys:
        ph = ", ".join(f"{g} {v['success_rate']:.2f} ({v['trials']})"
                       for g, v in phys["groups"].items())
        lines.append(f"| (end to end) | physical success per type: {ph} |")
    real = results.get("physical_real_stages", {})
    if real.get("groups"):
        ph = ", ".join(f"{g} {v['success_rate']:.2f} ({v['trials']})"
                       for g, v in real["groups"].items())
        lines.append(f"| (end to end, real ASR and pose) | physical success per type: {ph} |")
    elif real.get("error"):
        lines.append(f"| (end to end, real ASR and pose) | {real['error']} |")
    cl = results["clutter_accuracy_vs_spacing"]
    lines.append(f"| {PAPER_CLAIMS['clutter']} | selection accuracy at 25 cm: "
                 f"{cl.get('0.25', float('nan')):.3f} |")
    lux = results.get("lux_curve", {})
    lux_text = ", ".join(f"{k} lx: {v:.2f}" for k, v in lux.items()) if "error" not in lux \
        else lux["error"]
    lines.append(f"| {PAPER_CLAIMS['lux']} | {lux_text} |")
    lat = phys.get("latency_ms", {})
    if lat.get("end_of_speech_to_first_motion_p95") is not None:
        lines.append(f"| latency (goal p95 <= 500 ms, rules) | end of speech to first motion "
                     f"p50 {lat['end_of_speech_to_first_motion_p50']:.0f} ms, p95 "
                     f"{lat['end_of_speech_to_first_motion_p95']:.0f} ms (of which fusion, "
                     f"planning, verification and the executor up to the first motion "
                     f"command p50 {lat['processing_p50']:.0f} ms, p95 "
                     f"{lat['processing_p95']:.0f} ms; the rest is the silence that ends a "
                     f"command not closed by 'finish': 0.4 s after a step nothing can "
                     f"follow, 1.5 s where more may) |")
    if lat.get("per_stage_p50"):
        lines += ["", "## Latency per stage (physical trials, end of speech to first motion)",
                  "", "| stage | p50 (ms) | p95 (ms) |", "|---|---|---|"]
        lines += [f"| {st} | {v:.0f} | {lat['per_stage_p95'].get(st, 0.0):.0f} |"
                  for st, v in lat["per_stage_p50"].items()]
    lines += ["", "## Methods", "",
              "| objects | method | accuracy | interaction time mean (s) | effort (median) |",
              "|---|---|---|---|---|"]
    for c, summary in by_condition.items():
        for m, v in summary.items():
            lines.append(f"| {c} | {m} | {v['accuracy']:.3f} | {v['interaction_s_mean']:.1f} "
                         f"| {v['effort_median']:.0f} |")
    lines += ["", "Effort is words spoken (ours, voice only), characters typed (typed text) "
              "or gestures made (gesture code). The baselines' time models are stated in "
              "`src/nmm_hri/bench/paper/methods.py`; the participants' in `participants.py`.",
              ""]
    for title, part in (("Physical failures", phys),
                        ("Physical failures through the real ASR and pose", real)):
        if part.get("failures"):
            lines += [f"## {title}", ""] + [f"- {f}" for f in part["failures"]] + [""]
    lines += [f"![{p}]({p})" for p in plots]
    return "\n".join(lines) + "\n"


def run_paper_bench(out: Path, quick: bool = False, seed: int = 0,
                    progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    per_group = 12 if quick else 100
    results: dict[str, Any] = {
        "quick": quick, "per_group": per_group,
        "measured_at": time.strftime("%Y-%m-%d %H:%M"),
        "stages": "speech: scripted word times; pointing: simulated forearm rays "
                  "(interpretation trials), simulated human in MuJoCo (physical trials), "
                  "and a slice of physical trials through the real ASR (Whisper on the "
                  "Piper voice) and the real pose model (MediaPipe on rendered RGB-D "
                  "frames); scene: simulator truth; planner: rules",
    }
    trials, summary, by_condition = interpretation(per_group, seed)
    results["interpretation"] = summary
    results["interpretation_by_condition"] = by_condition
    results["physical"] = physical(3 if quick else per_group, seed)
    if not quick:  # about 25 s a trial on 2 cores
        try:
            results["physical_real_stages"] = physical(REAL_STAGES_PER_GROUP, seed,
                                                       real_stages=True)
        except ImportError as exc:
            results["physical_real_stages"] = {"error": f"speech or vision not installed: "
                                                        f"{exc}"}
    results["clutter_accuracy_vs_spacing"] = clutter(100 if quick else 1000, seed)
    results["lux_curve"] = lux_curve(6 if quick else 30, seed)
    results["wall_s"] = time.perf_counter() - t0
    plots = _plots(out, results)
    (out / "report.md").write_text(_report(results, plots))
    (out / "trials.json").write_text(json.dumps([asdict(t) for t in trials], default=str))
    headline = {
        "accuracy_ours": summary["ours"]["accuracy"],
        "accuracy_ours_per_type": {g: summary["ours"]["groups"][g]["accuracy"] for g in GROUPS},
        "end_to_end_success": results["physical"]["success_rate"],
        "end_to_end_success_per_type": {g: v["success_rate"] for g, v in
                                        results["physical"]["groups"].items()},
        "end_to_end_success_real_asr_and_pose": results.get(
            "physical_real_stages", {}).get("success_rate"),
        "clutter_accuracy_25cm": results["clutter_accuracy_vs_spacing"]["0.25"],
        "interaction_time_ratio": _ratios(summary),
        "interaction_time_ratio_alike_objects": _ratios(by_condition["alike"]),
        "latency_ms_p95": results["physical"]["latency_ms"][
            "end_of_speech_to_first_motion_p95"],
        "lux_curve": results["lux_curve"],
    }
    results["headline"] = headline
    (out / "results.json").write_text(json.dumps(results, indent=2, default=str))
    return results
