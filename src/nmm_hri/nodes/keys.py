"""Zenoh key expressions: one place that names every topic (documented in README.md).

Every key starts with ``nmm/<rig>/`` so several rigs can share one Zenoh network.
"""

from __future__ import annotations

from dataclasses import dataclass

STAGES = ("sensors", "speech", "perception", "fusion", "execution", "ui")


@dataclass(frozen=True)
class Keys:
    """The key expressions of one rig (``Keys("lab1").words == "nmm/lab1/speech/words"``)."""

    rig: str = "default"

    def _k(self, suffix: str) -> str:
        return f"nmm/{self.rig}/{suffix}"

    # sensors: live devices and recorded-session replay
    def rgbd(self, camera: str = "cam0") -> str:
        return self._k(f"sensors/camera/{camera}/rgbd")

    def audio(self, mic: str = "mic0") -> str:
        return self._k(f"sensors/mic/{mic}/audio")

    @property
    def replay_scene(self) -> str:
        return self._k("sensors/replay/scene")

    @property
    def replay_words(self) -> str:
        return self._k("sensors/replay/words")

    @property
    def replay_rays(self) -> str:
        return self._k("sensors/replay/rays")

    @property
    def replay_skeletons(self) -> str:
        return self._k("sensors/replay/skeletons")

    @property
    def eos(self) -> str:
        """End of a recorded stream (each stage forwards it under its own prefix)."""
        return self._k("sensors/replay/eos")

    @property
    def replay_taps(self) -> str:
        return self._k("sensors/replay/taps")

    @property
    def replay_all(self) -> str:
        return self._k("sensors/replay/**")

    @property
    def replay_request(self) -> str:
        return self._k("control/replay")

    # speech / perception
    @property
    def words(self) -> str:
        return self._k("speech/words")

    @property
    def speech_begin(self) -> str:
        """A replay's words start here (carries the run id, in order with the words)."""
        return self._k("speech/begin")

    @property
    def speech_clock(self) -> str:
        """Speech's clock: audio up to this time is transcribed (silence counts)."""
        return self._k("speech/clock")

    @property
    def speech_eos(self) -> str:
        return self._k("speech/eos")

    @property
    def scene(self) -> str:
        return self._k("perception/scene")

    @property
    def rays(self) -> str:
        return self._k("perception/rays")

    @property
    def skeletons(self) -> str:
        return self._k("perception/skeletons")

    @property
    def perception_taps(self) -> str:
        """Deictic selections that came with the sensor stream (recorded taps)."""
        return self._k("perception/taps")

    @property
    def perception_all(self) -> str:
        return self._k("perception/**")

    @property
    def speech_all(self) -> str:
        return self._k("speech/**")

    @property
    def clock(self) -> str:
        """Perception's watermark: every ray and skeleton up to this time is published."""
        return self._k("perception/clock")

    @property
    def perception_eos(self) -> str:
        return self._k("perception/eos")

    # fusion + planning
    @property
    def outcome(self) -> str:
        return self._k("planning/outcome")

    # execution
    @property
    def robot_state(self) -> str:
        return self._k("execution/state")

    @property
    def result(self) -> str:
        return self._k("execution/result")

    # ui
    @property
    def taps(self) -> str:
        return self._k("ui/taps")

    @property
    def stop(self) -> str:
        return self._k("ui/stop")

    # health
    def alive(self, stage: str = "*") -> str:
        """Liveliness token of a stage process (gone when the process is)."""
        return self._k(f"alive/{stage}")

    @property
    def events(self) -> str:
        """Human-readable reports from any stage: lost nodes, refusals, faults."""
        return self._k("events/**")

    def event(self, stage: str) -> str:
        return self._k(f"events/{stage}")

    def stage_of(self, alive_key: str) -> str:
        return alive_key.rsplit("/", 1)[-1]
