"""Bad arguments are clear argparse errors (exit 2), never tracebacks; help is complete."""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from nmm_hri import __version__
from nmm_hri.cli import build_parser
from nmm_hri.cli_args import (
    UsageError,
    check_port_free,
    non_negative_int,
    port,
    positive_float,
    positive_int,
)

ROOT = Path(__file__).resolve().parents[2]


def _cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "nmm_hri.cli", *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=timeout)


def test_the_types_take_good_values_and_refuse_bad_ones() -> None:
    assert port("1") == 1 and port("65535") == 65535
    assert positive_float("0.5") == 0.5 and positive_int("3") == 3
    assert non_negative_int("0") == 0
    for fn, bad in [(port, "0"), (port, "70000"), (port, "http"), (positive_float, "0"),
                    (positive_float, "-5"), (positive_float, "nan"), (positive_float, "inf"),
                    (positive_int, "0"), (positive_int, "2.5"), (non_negative_int, "-1")]:
        with pytest.raises(argparse.ArgumentTypeError):
            fn(bad)


@pytest.mark.parametrize(("args", "says"), [
    (["serve", "--port", "70000"], "argument --port: a port is 1-65535, got 70000"),
    (["serve", "--port", "0"], "argument --port: a port is 1-65535"),
    (["serve", "--fps", "0"], "argument --fps: must be greater than 0"),
    (["serve", "--fps", "-5"], "argument --fps: must be greater than 0"),
    (["serve", "--time-scale", "0"], "argument --time-scale: must be greater than 0"),
    (["serve", "--width", "0"], "argument --width: must be greater than 0"),
    (["bench", "replay", "--trials", "-3"], "argument --trials: must be 0 or more, got -3"),
    (["bench", "fusion", "--trials", "-1"], "argument --trials: must be 0 or more, got -1"),
    (["doctor", "--timeout", "-5"], "argument --timeout: must be greater than 0"),
    (["calibrate", "--square-m", "0"], "argument --square-m: must be greater than 0"),
    (["node", "sensors", "--rate", "-1"], "argument --rate: must be 0 or more"),
])
def test_bad_values_exit_2_naming_the_option(args: list[str], says: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(args)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert says in err, err
    assert "Traceback" not in err


def test_a_port_in_use_is_refused_before_anything_starts() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        number = taken.getsockname()[1]
        with pytest.raises(UsageError, match=rf"^port {number} is in use; try --port \d+$"):
            check_port_free("127.0.0.1", number)
        proc = _cli("serve", "--port", str(number), timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert f"nmm-hri: error: port {number} is in use; try --port " in proc.stderr
    assert "http://" not in proc.stdout  # no URL printed as if it worked
    assert "Traceback" not in proc.stderr


def test_the_suggested_port_is_free() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        number = taken.getsockname()[1]
        with pytest.raises(UsageError) as exc:
            check_port_free("127.0.0.1", number)
        suggested = int(str(exc.value).rsplit(" ", 1)[1])
        assert suggested > number
        check_port_free("127.0.0.1", suggested)  # raises nothing


def test_version() -> None:
    proc = _cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"nmm-hri {__version__}"


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """Each sub-command's parser with all its options (a lazy one loads them for its help)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                sub.format_help()
            return dict(action.choices)
    return {}


def test_every_sub_command_has_a_description_and_every_option_help() -> None:
    parser = build_parser()
    subs = _subparsers(parser)
    assert {"demo", "replay", "bench", "serve", "doctor", "journal", "schema"} <= set(subs)
    for name, sub in subs.items():
        assert sub.description, f"`nmm-hri {name} --help` has no description line"
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, f"nmm-hri {name}: {action.option_strings or action.dest} " \
                                "has no help"


def test_help_shows_the_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["serve", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "(default: 8765)" in out and "(default: 15.0)" in out
    assert "(default: None)" not in out and "(default: False)" not in out
    with pytest.raises(SystemExit):
        build_parser().parse_args(["bench", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "(default: 0)" in out and "out/bench" in out


def test_verbose_goes_after_the_sub_command_too() -> None:
    args = build_parser().parse_args(["schema", "-v"])
    assert args.verbose == 1
    args = build_parser().parse_args(["-vv", "schema"])
    assert args.verbose == 2


def test_quiet_goes_before_or_after_the_sub_command() -> None:
    assert build_parser().parse_args(["schema"]).quiet is False
    assert build_parser().parse_args(["-q", "schema"]).quiet is True
    assert build_parser().parse_args(["bench", "cli", "--quiet"]).quiet is True
    assert build_parser().parse_args(["serve", "-q"]).quiet is True  # a lazy sub-command
