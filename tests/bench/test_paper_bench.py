"""The paper evaluation's machinery on a few trials (the bench itself runs hundreds)."""

from pathlib import Path

from nmm_hri.bench.paper.methods import describe, gesture_code, verbal_script
from nmm_hri.bench.paper.run import _plots, _report, clutter, interpretation
from nmm_hri.session.examples import PAPER_SCENARIOS
from nmm_hri.session.synth import default_scene


def test_voice_only_names_every_pointed_object_in_words() -> None:
    scene = default_scene()
    task = next(s for s in PAPER_SCENARIOS if s.name == "pick_cup_pour_bowl_90")
    said = " ".join(t for t, _ in verbal_script(task.script, scene))
    assert "the red cup" in said and "the green bowl" in said and "this" not in said
    assert describe(scene, "plate") == "the plate"
    assert gesture_code(task.script).symbols == 9


def test_interpretation_trials_compare_all_methods(tmp_path: Path) -> None:
    trials, summary = interpretation(per_group=4, seed=0)
    assert {"ours", "voice_only", "typed_text", "gesture_code", "ours_no_feedback"} <= set(
        summary)
    assert summary["ours"]["accuracy"] >= 0.9
    for method in ("voice_only", "typed_text", "gesture_code"):
        assert 0 < summary[method]["interaction_time_ratio_ours_to_this"] < 2
    results = {"interpretation": summary, "clutter_accuracy_vs_spacing": clutter(20, 0),
               "lux_curve": {"error": "skipped in this test"}, "quick": True,
               "measured_at": "now", "wall_s": 1.0, "per_group": 4, "stages": "test"}
    plots = _plots(tmp_path, results)
    report = _report(results, plots)
    assert "| ours |" in report and "interaction time" in report
    for p in plots:
        assert (tmp_path / p).stat().st_size > 1000
