"""Motion: skill plans (tool poses, grips, waits) from the scene, the path solvers and the pour
search, and one plan per program shared by the checks and the executor (plans.PlanCache).

Below verify/ and execute/, which both read the same plans; above robot/ (kinematics).
"""
