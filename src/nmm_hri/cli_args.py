"""Argument types for the command line: bad values are argparse errors (exit 2, a message
that names the option), never a traceback or a server that starts and then dies.

    parser.add_argument("--port", type=port, default=8765)
    parser.add_argument("--fps", type=positive_float, default=15.0)
    check_port_free("127.0.0.1", 8765)   # UsageError "port 8765 is in use; try --port 8766"
"""

from __future__ import annotations

import argparse
import errno
import math
import socket

from nmm_hri.errors import NmmHriError

PORT_MIN, PORT_MAX = 1, 65535


class UsageError(NmmHriError):
    """A value the command cannot use, found after parsing (a port in use...)."""


def _number(text: str, kind: type[int] | type[float]) -> int | float:
    try:
        value = kind(text)
    except (TypeError, ValueError):
        what = "a whole number" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def port(text: str) -> int:
    """A TCP port, 1-65535."""
    value = int(_number(text, int))
    if not PORT_MIN <= value <= PORT_MAX:
        raise argparse.ArgumentTypeError(
            f"a port is {PORT_MIN}-{PORT_MAX}, got {value}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (rates, frames per second, time scales, sizes, timeouts)."""
    value = float(_number(text, float))
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be greater than 0, got {text}")
    return value


def non_negative_float(text: str) -> float:
    """A finite number >= 0 (a rate where 0 means 'as fast as possible')."""
    value = float(_number(text, float))
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {text}")
    return value


def positive_int(text: str) -> int:
    """A whole number > 0 (image widths, sample counts)."""
    value = int(_number(text, int))
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be greater than 0, got {value}")
    return value


def non_negative_int(text: str) -> int:
    """A whole number >= 0 (trial counts, where 0 means the default)."""
    value = int(_number(text, int))
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {value}")
    return value


def port_in_use(host: str, number: int) -> bool:
    """True if `number` cannot be bound on `host` because something else holds it."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        # as uvicorn binds: SO_REUSEADDR, so a port in TIME_WAIT is not 'in use'
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, number))
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                return True
            raise
    return False


def check_port_free(host: str, number: int, *, tries: int = 20) -> None:
    """Raise UsageError "port N is in use; try --port M" (M: the next free one) if N is
    taken; an address that cannot be bound at all is a UsageError too."""
    try:
        if not port_in_use(host, number):
            return
    except OSError as exc:
        raise UsageError(f"cannot listen on {host}:{number}: {exc.strerror or exc}") from None
    for candidate in range(number + 1, min(number + 1 + tries, PORT_MAX + 1)):
        try:
            if not port_in_use(host, candidate):
                raise UsageError(f"port {number} is in use; try --port {candidate}")
        except OSError:
            continue
    raise UsageError(f"port {number} is in use (and the {tries} after it); choose another "
                     "with --port")


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows '(default: X)' after an option's help, except where there is nothing to show
    (no default, a flag that is off) or the help already says it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default is None or action.default is False or "default" in text:
            return text
        return super()._get_help_string(action) or text
