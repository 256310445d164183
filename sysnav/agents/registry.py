"""Agents chosen by name (``--agent``), as Nav2 picks its plugins: one table, one factory.

Every agent is built from the same parts (embodiment, detector, reasoner, config), so an
evaluation swaps the mid level and nothing else.
"""

from __future__ import annotations

from typing import Callable

from sysnav.agents.frontier import FrontierAgent, SemanticFrontierAgent
from sysnav.agents.sysnav_agent import AgentConfig, SysNavAgent
from sysnav.embodiments import Embodiment
from sysnav.errors import SysNavInputError
from sysnav.perception.detector import Detector
from sysnav.reasoning.protocol import Reasoner

AgentFactory = Callable[[Embodiment, Detector, Reasoner, AgentConfig], SysNavAgent]

AGENTS: dict[str, AgentFactory] = {
    "sysnav": SysNavAgent,
    "frontier": FrontierAgent,
    "semantic-frontier": SemanticFrontierAgent,
}


def make_agent(name: str, body: Embodiment, detector: Detector, reasoner: Reasoner,
               config: AgentConfig = AgentConfig()) -> SysNavAgent:
    if name not in AGENTS:
        raise SysNavInputError(f"unknown agent {name!r}; choose from {', '.join(AGENTS)}")
    return AGENTS[name](body, detector, reasoner, config)
