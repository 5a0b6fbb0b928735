"""Screenshots of the browser tests go to a temporary folder, not docs/screenshots."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .conftest import SCREENSHOTS_ENV, PageWatch

DOCS = Path(__file__).resolve().parents[2] / "docs" / "screenshots"
PNG = (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x00\x01\x00\x00\x00\x01\x08\x02\x00\x00"
       b"\x00\x90wS\xde\x00\x00\x00\x0cIDATx\x9cc\xf8\xcf\xc0\x00\x00\x03\x01\x01\x00\xc9\xfe"
       b"\x92\xef\x00\x00\x00\x00IEND\xaeB`\x82")


class _FakePage:
    def on(self, event: str, handler: Any) -> None:
        pass

    def screenshot(self) -> bytes:
        return PNG


def test_screenshots_are_written_outside_the_docs(screenshots: Path) -> None:
    if os.environ.get(SCREENSHOTS_ENV):
        assert screenshots == Path(os.environ[SCREENSHOTS_ENV])  # `make screenshots`
        return
    assert DOCS.resolve() not in (screenshots.resolve(), *screenshots.resolve().parents)
    before = (DOCS / "live_view.png").read_bytes() if (DOCS / "live_view.png").exists() else b""
    path = PageWatch(_FakePage(), "http://127.0.0.1:1", screenshots).screenshot("live_view")
    assert path.parent == screenshots and path.stat().st_size > 0
    after = (DOCS / "live_view.png").read_bytes() if (DOCS / "live_view.png").exists() else b""
    assert after == before
