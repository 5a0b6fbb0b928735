"""Planning: command sequence -> intention -> candidate action program."""

from nmm_hri.planning.intention import intention_from_sequence
from nmm_hri.planning.rules import CompileError, compile_intention

__all__ = ["CompileError", "compile_intention", "intention_from_sequence"]
