"""Sub-command parsers whose options are defined in a heavy module, imported only when
that sub-command is used.

`serve`, `doctor`, `calibrate` and `node` take their options from modules that import
numpy, the pipeline or importlib.metadata. Registering them lazily keeps `nmm-hri --help`
and `nmm-hri replay ...` from paying for those imports.

    p = sub.add_parser("serve", help="...", populate=add_serve_arguments)
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any

Populate = Callable[[argparse.ArgumentParser], None]


class LazyParser(argparse.ArgumentParser):
    """An ArgumentParser that calls `populate(self)` (and then each `after` hook) the
    first time it parses or prints help. Without `populate` it is a plain parser."""

    def __init__(self, *args: Any, populate: Populate | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._populate = populate
        self._after: list[Populate] = []

    def when_populated(self, hook: Populate) -> None:
        """Run `hook(self)` once the options exist (now, if they already do)."""
        if self._populate is None:
            hook(self)
        else:
            self._after.append(hook)

    def populate(self) -> None:
        if self._populate is not None:
            populate, self._populate = self._populate, None
            populate(self)
            for hook in self._after:
                hook(self)
            self._after.clear()

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None
                         ) -> tuple[argparse.Namespace, list[str]]:
        self.populate()
        return super().parse_known_args(args, namespace)

    def format_help(self) -> str:
        self.populate()
        return super().format_help()

    def format_usage(self) -> str:
        self.populate()
        return super().format_usage()
