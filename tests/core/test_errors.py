"""Every project error is an NmmHriError, which the CLI turns into a message, not a
traceback."""

from nmm_hri.errors import NmmHriError
from nmm_hri.motion.skills import SkillPlanningError


def test_a_skill_that_cannot_be_planned_is_a_project_error() -> None:
    assert issubclass(SkillPlanningError, NmmHriError)
