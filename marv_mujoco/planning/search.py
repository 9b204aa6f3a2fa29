"""The search: hybrid A* over the chain (being written)."""


def plan(problem, spec):
    """Plan (not yet)."""
    raise NotImplementedError
