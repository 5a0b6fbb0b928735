"""Progress bars for long work (benches, demo scenarios, several replayed files).

A bar is drawn on standard error, and only when standard error is a terminal and --quiet
was not given: piped or redirected stderr (CI logs, `2> file`) gets none. Standard output
is never written to by a bar, so `--json` output stays pure JSON. tqdm is imported only
when a bar is actually drawn (it costs ~70 ms of start-up).

    bar = Bar(scenarios, desc="demo", unit="scenario")
    for scenario in bar:
        bar.write(f"-- {scenario.name}")   # a stdout line, printed above the bar
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator, Sized
from typing import IO, Any, Generic, TypeVar

T = TypeVar("T")

_quiet = False


def set_quiet(quiet: bool) -> None:
    """--quiet: no bars at all, even on a terminal."""
    global _quiet
    _quiet = quiet


def bars_enabled(stream: IO[str] | None = None) -> bool:
    """True when a bar would be drawn on `stream` (default: standard error)."""
    if _quiet:
        return False
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):  # a closed or fake stream
        return False


class Bar(Generic[T]):
    """Iterates `items`, advancing a bar on stderr after each one (a no-op wrapper when
    bars are off)."""

    def __init__(self, items: Iterable[T], *, desc: str, total: int | None = None,
                 unit: str = "it", show: bool = True) -> None:
        self._items = items
        self._bar: Any = None
        if show and bars_enabled():
            from tqdm import tqdm

            if total is None and isinstance(items, Sized):
                total = len(items)
            # leave=False: the finished bar is erased, so the terminal keeps only results
            self._bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr,
                             leave=False, dynamic_ncols=True)

    def __iter__(self) -> Iterator[T]:
        try:
            for item in self._items:
                yield item
                if self._bar is not None:
                    self._bar.update(1)
        finally:
            self.close()

    def write(self, text: str, stream: IO[str] | None = None) -> None:
        """Print a line of output (to stdout unless `stream`) without breaking the bar."""
        stream = sys.stdout if stream is None else stream
        if self._bar is not None:
            self._bar.write(text, file=stream)
        else:
            print(text, file=stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
