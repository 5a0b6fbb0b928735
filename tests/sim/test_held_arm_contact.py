"""The verifier's own clearance check sees a carried object swung into the arm's links.

plan_pour keeps the vessel off the arm (skills.HELD_CLEARANCE_M); with that rule switched
off, layout 18's pour tips the bottle's bottom into the upper arm (the bottle then pivots
in the grasp and pours nothing), and the simulator check must refuse it on its own."""

from __future__ import annotations

import pytest

from nmm_hri.motion import skills
from nmm_hri.sim.checks import sim_checks
from nmm_hri.sim.world import SimWorld
from nmm_hri.verify import Verifier

from .test_skills import program

POUR = program(("pick", {"object": "bottle"}),
               ("pour", {"target": "cup_blue", "angle_deg": 90.0}))


def test_the_verifier_refuses_a_pour_that_tips_the_bottle_into_the_arm(
        monkeypatch: pytest.MonkeyPatch) -> None:
    w = SimWorld("random", 18)
    try:
        scene = w.scene_state()
        report, verified = Verifier(extra_checks=sim_checks(w)).verify(POUR, scene)
        assert verified is not None, report.reason  # the planner's rule finds a clear pour
        monkeypatch.setattr(skills, "HELD_CLEARANCE_M", -1.0)
        report, verified = Verifier(extra_checks=sim_checks(w)).verify(POUR, scene)
        assert verified is None
        assert "bottle would hit the arm" in report.reason, report.reason
    finally:
        w.close()
