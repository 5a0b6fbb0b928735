"""python -m nmm_hri.ui [--port N ...]: the same as `nmm-hri serve`."""

from __future__ import annotations

import argparse
import sys

from nmm_hri.ui.server import add_serve_arguments, serve


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="nmm-hri serve", description=__doc__)
    add_serve_arguments(parser)
    return serve(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
