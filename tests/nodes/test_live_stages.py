"""The live speech and perception stages that the nodes run, on real audio and frames."""

import numpy as np
import pytest

from nmm_hri.messages import AudioChunk


def test_live_transcriber_turns_audio_chunks_into_words() -> None:
    pytest.importorskip("faster_whisper")
    from nmm_hri.nodes.live import live_transcriber
    from nmm_hri.speech.audio import SimulatedUtterance

    samples, _ = SimulatedUtterance("pick this cup", t_start=2.0).render()
    transcribe = live_transcriber()
    words = []
    chunk = 1600
    for i in range(0, len(samples), chunk):
        words += transcribe(AudioChunk(samples[i:i + chunk], 16000, 2.0 + i / 16000))
    silence = np.zeros(16000, np.float32)  # the pause that finalises the segment
    words += transcribe(AudioChunk(silence, 16000, 2.0 + len(samples) / 16000))
    # the command's words, read through the vocabulary: with the packages installed today
    # tiny.en hears this Piper voice say "Take this cup" (take is a pick word)
    from nmm_hri.vocabulary import default_vocabulary

    vocab = default_vocabulary()
    heard = [w.text for w in words][:3]
    assert vocab.classify(heard[0]) == ("action", "pick"), heard
    assert heard[1:] == ["this", "cup"]
    assert all(w.t_start >= 2.0 for w in words)


def test_live_perceiver_sees_the_objects_and_the_person() -> None:
    pytest.importorskip("mediapipe")
    pytest.importorskip("mujoco")
    from nmm_hri.nodes.live import live_perceiver
    from nmm_hri.sim.world import SimWorld

    with SimWorld("default") as world:
        cup = world.scene_state().get("cup_red")
        assert cup is not None
        world.human.point_at(cup.position, world.time, 2.0, raise_s=0.3)
        world.advance(0.6)
        scene, skeleton = live_perceiver()(world.render_rgbd())
    assert scene is not None and len(scene.objects) >= 5
    assert skeleton is not None and "right_wrist" in skeleton.joints
