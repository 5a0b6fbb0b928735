"""The lifecycle every device shares (robots, cameras): connect, use, disconnect."""

from __future__ import annotations

from typing import Self


class Device:
    """A connectable device; use it as a context manager."""

    def __init__(self) -> None:
        self._connected = False

    @property
    def connected(self) -> bool:
        return self._connected

    def connect(self) -> None:
        self._connected = True

    def disconnect(self) -> None:
        self._connected = False

    def __enter__(self) -> Self:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.disconnect()
