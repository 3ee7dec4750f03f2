"""Salient events read off one raw reading, by the rule both fusion and the world apply.

Fusion reports them in ``percept``; the world decides the end of a run by the same rule on
its own state, so no published message (a forged ``percept`` with ``goal_reached``) can end it.
"""

from __future__ import annotations

from .messages import Raw


def goal_reached(raw: Raw, goal_event: str) -> bool:
    """The scenario's goal event in this step: ``beam`` (the object between the paddles)
    or ``grip`` (a grip happened)."""
    if goal_event == "beam":
        return any(raw.beams)
    return raw.gripped
