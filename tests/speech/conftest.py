"""Shared fixtures: real voices and models, loaded once per test session."""

from __future__ import annotations

import pytest

pytest.importorskip("faster_whisper")
pytest.importorskip("pocketsphinx")


@pytest.fixture(scope="session")
def scene() -> tuple[list[str], list[str]]:
    return ["cup", "bowl", "bottle", "plate"], ["red", "blue", "green"]
