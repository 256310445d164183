"""The one place an episode is put together: world scene, body, detector, reasoner, agent.

``sysnav run``, ``sysnav eval`` (each worker), ``sysnav bench`` and the scripts all build an
episode here from ``EvalSettings`` (what besides the episode decides a result, config tree
included), so a setting means the same wherever it is given.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from sysnav.agents.config import SysNavConfig
from sysnav.agents.protocol import Agent
from sysnav.agents.registry import make_agent
from sysnav.embodiments import Embodiment, get_embodiment
from sysnav.errors import SysNavInputError
from sysnav.perception.detector import Detector
from sysnav.eval.episodes import Episode
from sysnav.reasoning.protocol import Reasoner
from sysnav.sim.simulator import WorldScene
from sysnav.types import Goal

REASONERS = ("prior", "vlm", "oracle")
DETECTOR_PRESETS = ("ideal", "realistic", "hard")


@dataclass(frozen=True)
class EvalSettings:
    """Everything besides the episode that decides a result; stored whole in ``run.json``."""

    agent: str = "sysnav"
    reasoner: str = "prior"
    detector: str = "realistic"
    embodiment: str = "wheeled"
    room_vocabulary: str = "any"
    seed: int = 0
    pictures: bool = True
    vlm_base_url: str | None = None
    vlm_model: str | None = None
    config: SysNavConfig = field(default_factory=SysNavConfig)

    def to_dict(self) -> dict[str, Any]:
        out = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "config"}
        out["config"] = self.config.to_dict()
        return out

    @staticmethod
    def from_dict(data: dict[str, Any]) -> "EvalSettings":
        """The settings a ``run.json`` holds (an unknown key is an input error)."""
        if not isinstance(data, dict):
            raise SysNavInputError(f"settings: expected a table of keys, got {data!r}")
        known = set(EvalSettings.__dataclass_fields__)
        extra = sorted(set(data) - known)
        if extra:
            raise SysNavInputError(f"settings: unknown key {extra[0]!r}; expected "
                                   f"{', '.join(sorted(known))}")
        kinds = {"seed": int, "pictures": bool, "vlm_base_url": (str, type(None)),
                 "vlm_model": (str, type(None))}
        kw = {}
        for key, value in data.items():
            if key == "config":
                continue
            want = kinds.get(key, str)
            if not isinstance(value, want) or (want is int and isinstance(value, bool)):
                raise SysNavInputError(f"settings: {key} is {value!r}, not a valid value")
            kw[key] = value
        return EvalSettings(**kw, config=SysNavConfig.from_dict(data.get("config") or {}))


def make_reasoner(name: str, vocabulary: str, world, target_ids: list[str],
                  vlm_base_url: str | None = None, vlm_model: str | None = None) -> Reasoner:
    """The reasoner by name; ``oracle`` reads world truth and exists for ablations only."""
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import PriorReasoner

    if name == "oracle":
        from sysnav.eval.oracle import OracleReasoner
        return OracleReasoner(world, target_ids)
    prior = PriorReasoner(shared_encoder(), rooms=vocabulary)
    if name == "vlm":
        from sysnav.reasoning.vlm import VLMConfig, VLMReasoner
        try:
            cfg = VLMConfig.from_env(vlm_base_url, vlm_model)
        except ValueError as exc:
            raise SysNavInputError(str(exc)) from None
        return VLMReasoner(cfg, prior)
    if name != "prior":
        raise SysNavInputError(f"unknown reasoner {name!r}; choose from {', '.join(REASONERS)}")
    return prior


@dataclass
class Assembled:
    scene: WorldScene
    body: Embodiment
    goal: Goal
    agent: Agent
    reasoner: Reasoner
    detector: Detector | None = None


def assemble(scene: WorldScene, episode: Episode, settings: EvalSettings, seed: int
             ) -> Assembled:
    """The episode's body, parsed goal, and agent with its detector and reasoner; ``seed``
    seeds the detector and the agent (an evaluation passes its seed plus the episode's
    index, so that a result does not depend on which worker ran it)."""
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.goal import GoalParser
    from sysnav.sim.sim_detector import SimDetector

    if settings.detector not in DETECTOR_PRESETS:
        raise SysNavInputError(f"unknown detector preset {settings.detector!r}; choose from "
                               f"{', '.join(DETECTOR_PRESETS)}")
    body = get_embodiment(settings.embodiment)
    goal = GoalParser(shared_encoder()).parse(episode.goal)
    reasoner = make_reasoner(settings.reasoner, settings.room_vocabulary, scene.world,
                             episode.target_ids, settings.vlm_base_url, settings.vlm_model)
    detector = SimDetector(scene.world, scene.mesh, settings.detector, seed=seed)
    agent = make_agent(settings.agent, body, detector, reasoner, settings.config, seed)
    return Assembled(scene, body, goal, agent, reasoner, detector)
