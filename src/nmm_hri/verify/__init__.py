"""Verification: the only path from a candidate program to one the robot may run."""

from nmm_hri.verify.checks import Check, Workspace
from nmm_hri.verify.verified import VerifiedProgram
from nmm_hri.verify.verifier import Verifier

__all__ = ["Check", "VerifiedProgram", "Verifier", "Workspace"]
