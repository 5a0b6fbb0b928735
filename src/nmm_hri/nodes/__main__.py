import sys

from nmm_hri.nodes.cli import cli

sys.exit(cli())
