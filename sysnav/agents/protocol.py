"""The ``Agent`` protocol (DESIGN.md section 3)."""

from __future__ import annotations

from typing import Any, Protocol

from sysnav.types import Command, Goal, Observation


class Agent(Protocol):
    def reset(self, goal: Goal) -> None: ...

    def act(self, observation: Observation) -> Command: ...

    def summary(self) -> dict[str, Any]: ...
