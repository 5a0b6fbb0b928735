"""python -m nmm_hri.ui [--port N ...]: the same as `nmm-hri serve`."""

from __future__ import annotations

import argparse
import sys

from nmm_hri.sim.gl_backend import configure_gl_backend

configure_gl_backend()  # before the server's modules can import mujoco

from nmm_hri.ui.server import add_serve_arguments, serve  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="nmm-hri serve", description=__doc__)
    add_serve_arguments(parser)
    return serve(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
