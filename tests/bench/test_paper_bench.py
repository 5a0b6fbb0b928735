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


def test_voice_only_says_where_an_object_is_among_alike_ones() -> None:
    """With the cups and bowls all white, words must give the place; fusion reads it back
    to the same object."""
    from nmm_hri.bench.paper.trials import layout_scene
    from nmm_hri.fusion import fuse
    from nmm_hri.messages import Word

    for seed in range(6):
        scene = layout_scene(seed, alike=True)
        for oid in ("cup_red", "cup_blue", "bowl_green", "bowl_yellow"):
            said = describe(scene, oid)
            assert "white" not in said
            assert any(w in said for w in ("leftmost", "rightmost", "from the"))
            text = f"pick {said} finish".split()
            seq = fuse([Word(w, i * 0.4, i * 0.4 + 0.3) for i, w in enumerate(text)], [],
                       scene.objects)
            assert [s.object_id for s in seq.subcommands] == [oid], (said, seq.reason)


def test_interpretation_trials_compare_all_methods(tmp_path: Path) -> None:
    trials, summary, by_condition = interpretation(per_group=4, seed=0)
    assert set(by_condition) == {"distinct", "alike"} and by_condition["distinct"] == summary
    # alike objects take more words to tell apart, pointing does not
    alike = by_condition["alike"]
    assert alike["voice_only"]["effort_median"] > summary["voice_only"]["effort_median"]
    assert alike["voice_only"]["interaction_time_ratio_ours_to_this"] < \
        summary["voice_only"]["interaction_time_ratio_ours_to_this"]
    assert {"ours", "voice_only", "typed_text", "gesture_code", "ours_no_feedback"} <= set(
        summary)
    assert summary["ours"]["accuracy"] >= 0.9
    for method in ("voice_only", "typed_text", "gesture_code"):
        assert 0 < summary[method]["interaction_time_ratio_ours_to_this"] < 2
    results = {"interpretation": summary, "interpretation_by_condition": by_condition,
               "clutter_accuracy_vs_spacing": clutter(20, 0),
               "lux_curve": {"error": "skipped in this test"}, "quick": True,
               "measured_at": "now", "wall_s": 1.0, "per_group": 4, "stages": "test"}
    plots = _plots(tmp_path, results)
    report = _report(results, plots)
    assert "| distinct | ours |" in report and "| alike | voice_only |" in report
    assert "interaction time" in report
    for p in plots:
        assert (tmp_path / p).stat().st_size > 1000


def test_physical_latency_is_measured_as_the_runtime_closes_and_moves() -> None:
    """The end of utterance comes from polling the fuser (a short pause after a command
    nothing can attach to, none after 'finish'), and the time to the first motion command
    is a stage of its own."""
    import pytest

    pytest.importorskip("mujoco")
    from nmm_hri.bench.paper.participants import sample_participant
    from nmm_hri.bench.paper.physical import run_physical_trial
    from nmm_hri.fusion import FusionConfig
    from nmm_hri.fusion.fuser import POLL_TICK_S

    cfg = FusionConfig()
    tasks = {s.name: s for s in PAPER_SCENARIOS}
    home = run_physical_trial(tasks["home"], 0, sample_participant(0))
    assert home.success, home.checks
    eou = home.latency_ms["end_of_utterance"]
    assert cfg.short_pause_s * 1000 <= eou <= (cfg.short_pause_s + 2 * POLL_TICK_S) * 1000
    assert home.latency_ms["to_first_motion"] > 0  # wall time: `nmm-hri bench paper` reports it
    pick = run_physical_trial(tasks["pick_cup"], 0, sample_participant(0))
    assert pick.success, pick.checks
    assert pick.latency_ms["end_of_utterance"] <= 2 * POLL_TICK_S * 1000  # "finish" closed it
    assert "to_first_motion" in pick.latency_ms
