"""The task: what to build and how, in the diagram (planner, re-solve, outcome, build)."""
