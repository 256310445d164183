"""Agents chosen by name (``--agent``), as Nav2 picks its plugins: one table, one factory.

Every agent is the one ``SysNavAgent`` with a different mid level plugged in, built from the
same parts (embodiment, detector, reasoner, config), so an evaluation swaps the mid level and
nothing else.
"""

from __future__ import annotations

from typing import Callable

from sysnav.agents.config import SysNavConfig
from sysnav.agents.frontier import FrontierExploration, SemanticFrontierExploration
from sysnav.agents.mid_level import MidLevel
from sysnav.agents.rooms import RoomExploration
from sysnav.agents.sysnav_agent import SysNavAgent
from sysnav.embodiments import Embodiment
from sysnav.errors import SysNavInputError
from sysnav.perception.detector import Detector
from sysnav.reasoning.protocol import Reasoner

MID_LEVELS: dict[str, Callable[[], MidLevel]] = {
    "sysnav": RoomExploration,
    "frontier": FrontierExploration,
    "semantic-frontier": SemanticFrontierExploration,
}
AGENTS = tuple(MID_LEVELS)


def make_agent(name: str, body: Embodiment, detector: Detector, reasoner: Reasoner,
               config: SysNavConfig = SysNavConfig(), seed: int = 0) -> SysNavAgent:
    if name not in MID_LEVELS:
        raise SysNavInputError(f"unknown agent {name!r}; choose from {', '.join(AGENTS)}")
    return SysNavAgent(name, MID_LEVELS[name](), body, detector, reasoner, config, seed)
