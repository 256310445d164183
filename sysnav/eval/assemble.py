"""The one place an episode is put together: world scene, body, detector, reasoner, agent.

``sysnav run``, ``sysnav eval`` (each worker), ``sysnav bench`` and the scripts all build an
episode here from ``EvalSettings`` (what besides the episode decides a result, config tree
included), so a setting means the same wherever it is given.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sysnav.agents.config import SysNavConfig
from sysnav.agents.protocol import Agent
from sysnav.agents.registry import make_agent
from sysnav.embodiments import Embodiment, get_embodiment
from sysnav.errors import SysNavInputError
from sysnav.perception.detector import Detector
from sysnav.eval.episodes import Episode
from sysnav.reasoning.protocol import Reasoner
from sysnav.sim.sensors import CAMERAS
from sysnav.sim.simulator import SimConfig, WorldScene
from sysnav.types import Goal

REASONERS = ("prior", "vlm", "oracle", "replay:PATH")


def check_reasoner(text: str) -> str:
    """A reasoner name as ``--reasoner`` takes it: one of ``REASONERS``, the last with a
    transcript (or a folder of them) for PATH."""
    if text in REASONERS[:3] or (text.startswith("replay:") and len(text) > len("replay:")):
        return text
    raise SysNavInputError(f"unknown reasoner {text!r}; choose from {', '.join(REASONERS)}")


def transcript_for(path: str, episode_id: str) -> Path:
    """The transcript a replay reads for an episode: ``path`` itself when it is a file, else
    the episode's transcript in the folder (an eval's ``transcripts/``, or a run's
    ``reasoner.jsonl``)."""
    p = Path(path)
    if p.is_file():
        return p
    for candidate in (p / f"{episode_id}.jsonl", p / "transcripts" / f"{episode_id}.jsonl",
                      p / "reasoner.jsonl"):
        if candidate.is_file():
            return candidate
    raise SysNavInputError(f"replay: no transcript for episode {episode_id} in {path}")
DETECTOR_PRESETS = ("ideal", "realistic", "hard")


@dataclass(frozen=True)
class EvalSettings:
    """Everything besides the episode that decides a result; stored whole in ``run.json``."""

    agent: str = "sysnav"
    reasoner: str = "prior"
    detector: str = "realistic"
    camera: str = "theta-z1"
    embodiment: str = "wheeled"
    room_vocabulary: str = "any"
    seed: int = 0
    pictures: bool = True
    vlm_base_url: str | None = None
    vlm_model: str | None = None
    vlm_max_tokens: int | None = None
    vlm_max_cost: float | None = None
    vlm_eval_max_cost: float | None = None
    vlm_price_in: float = 0.0
    vlm_price_out: float = 0.0
    replay_missing: str = "error"
    config: SysNavConfig = field(default_factory=SysNavConfig)

    def agent_config(self) -> SysNavConfig:
        """The agent's config, what is left to the environment decided by the room
        vocabulary (``SysNavConfig.for_vocabulary``); ``config`` keeps it undecided, so a
        rerun under another vocabulary decides it afresh."""
        return self.config.for_vocabulary(self.room_vocabulary)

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
                 "vlm_model": (str, type(None)), "vlm_max_tokens": (int, type(None)),
                 "vlm_max_cost": (int, float, type(None)),
                 "vlm_eval_max_cost": (int, float, type(None)), "vlm_price_in": (int, float),
                 "vlm_price_out": (int, float)}
        # A run from before cameras were named saw the working image alone.
        kw: dict[str, Any] = {"camera": "sim-1k"}
        for key, value in data.items():
            if key == "config":
                continue
            want = kinds.get(key, str)
            if not isinstance(value, want) or (isinstance(value, bool) and want is not bool):
                raise SysNavInputError(f"settings: {key} is {value!r}, not a valid value")
            kw[key] = value
        return EvalSettings(**kw, config=SysNavConfig.from_dict(data.get("config") or {}))


def vlm_config(settings: EvalSettings):
    """The VLM client's configuration: endpoint, model and budgets (an input error when the
    endpoint or model is missing)."""
    from sysnav.reasoning.vlm import VLMConfig

    try:
        return VLMConfig.from_env(settings.vlm_base_url, settings.vlm_model,
                                  max_tokens_per_episode=settings.vlm_max_tokens,
                                  max_cost_per_episode=settings.vlm_max_cost,
                                  price_in_per_mtok=float(settings.vlm_price_in),
                                  price_out_per_mtok=float(settings.vlm_price_out))
    except ValueError as exc:
        raise SysNavInputError(str(exc)) from None


def check_settings(settings: EvalSettings) -> None:
    """What can be checked before any episode runs: the detector preset, the camera and the
    body named, a VLM's endpoint and model, a replay's transcripts being there."""
    if settings.detector not in DETECTOR_PRESETS:
        raise SysNavInputError(f"unknown detector preset {settings.detector!r}; choose from "
                               f"{', '.join(DETECTOR_PRESETS)}")
    if settings.camera not in CAMERAS:
        raise SysNavInputError(f"unknown camera {settings.camera!r}; choose from "
                               f"{', '.join(CAMERAS)}")
    try:
        get_embodiment(settings.embodiment)
    except (KeyError, ValueError) as exc:
        raise SysNavInputError(str(exc).strip("'\"")) from None
    name = check_reasoner(settings.reasoner)
    if name == "vlm":
        vlm_config(settings)
    if name.startswith("replay:") and not Path(name[len("replay:"):]).exists():
        raise SysNavInputError(f"replay: no transcript or folder {name[len('replay:'):]}")


def make_reasoner(settings: EvalSettings, world, target_ids: list[str],
                  episode_id: str = "") -> Reasoner:
    """The reasoner the settings name; ``oracle`` reads world truth and exists for
    ablations only; ``replay:PATH`` answers from the episode's transcript."""
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import PriorReasoner

    name = check_reasoner(settings.reasoner)
    if name == "oracle":
        from sysnav.eval.oracle import OracleReasoner
        return OracleReasoner(world, target_ids)
    prior = PriorReasoner(shared_encoder(), rooms=settings.room_vocabulary)
    if name == "vlm":
        from sysnav.reasoning.vlm import VLMReasoner
        return VLMReasoner(vlm_config(settings), prior)
    if name.startswith("replay:"):
        from sysnav.reasoning.transcript import ReplayReasoner
        path = transcript_for(name[len("replay:"):], episode_id)
        try:
            return ReplayReasoner(path, prior, settings.replay_missing)
        except ValueError as exc:
            raise SysNavInputError(str(exc)) from None
    return prior


@dataclass
class Assembled:
    scene: WorldScene
    body: Embodiment
    goal: Goal
    agent: Agent
    reasoner: Reasoner
    detector: Detector | None = None
    sim_config: SimConfig | None = None


def assemble(scene: WorldScene, episode: Episode, settings: EvalSettings, seed: int
             ) -> Assembled:
    """The episode's body, parsed goal, and agent with its detector and reasoner; ``seed``
    seeds the detector and the agent (an evaluation passes its seed plus the episode's
    index, so that a result does not depend on which worker ran it)."""
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.goal import GoalParser
    from sysnav.sim.sim_detector import SimDetector

    check_settings(settings)
    body = get_embodiment(settings.embodiment)
    sim_config = (SimConfig.habitat() if body.discrete
                  else SimConfig(panorama=CAMERAS[settings.camera]))
    goal = GoalParser(shared_encoder()).parse(episode.goal)
    reasoner = make_reasoner(settings, scene.world, episode.target_ids, episode.id)
    detector = SimDetector(scene.world, scene.mesh, settings.detector, seed=seed)
    agent = make_agent(settings.agent, body, detector, reasoner, settings.agent_config(),
                       seed)
    from sysnav.eval.oracle import OracleReasoner

    if isinstance(reasoner, OracleReasoner):
        def graph_rooms() -> list:
            graph = agent.artifacts().scene_graph
            return [] if graph is None else [r.polygon for r in graph.rooms.values()]
        reasoner.graph_rooms = graph_rooms
    return Assembled(scene, body, goal, agent, reasoner, detector, sim_config)
