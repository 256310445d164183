"""Named, versioned evaluation suites, generated from seeds (``sysnav eval --suite NAME``).

A suite is a recipe: which worlds (kind, count, seeds), which goals (categories, goal kinds,
difficulties) and how many episodes. Materialising it writes the worlds and one
``sysnav-episodes/1`` file into a cache folder named ``NAME-vVERSION``; the same version gives
the same files on every machine, and any change to a recipe bumps its version, so published
numbers always name exactly what they were measured on.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from sysnav.errors import SysNavInputError
from sysnav.eval.episodes import DIFFICULTIES, EpisodeMaker, load_episodes, save_episodes
from sysnav.sim.generator import generate_world
from sysnav.sim.generator.catalog import HM3D_CATEGORIES, MP3D_CATEGORIES
from sysnav.sim.world_io import save_world


@dataclass(frozen=True)
class Suite:
    name: str
    version: int
    description: str
    world_kind: str
    worlds: int
    world_seed: int
    episodes: int
    episode_seed: int
    categories: tuple[str, ...] | None = None
    kinds: tuple[str, ...] = ("plain",)
    difficulties: tuple[str, ...] = DIFFICULTIES
    room_vocabulary: str = "home"
    embodiment: str = "wheeled"
    time_limit_s: float | None = None
    world_style: str = "procedural"

    @property
    def key(self) -> str:
        return f"{self.name}-v{self.version}"


# Version 3 of open-vocab and constraints: the maker draws no goal that no pose can succeed
# at, with the local planner's tightest margin to spare (v1 held constraint episodes 0013
# and 0049, seen from no pose, and 0025, a start in a pocket behind a wardrobe; open-vocab's
# first 50 episodes are as before); the other suites' files are the same as before.
SUITES: dict[str, Suite] = {s.name: s for s in [
    Suite("apartment-6", 1, "HM3D's six ObjectNav categories in 50 generated apartments",
          "apartment", 50, 60000, 100, 61, HM3D_CATEGORIES),
    Suite("house-21", 1, "MP3D's 21 ObjectNav categories in 50 generated apartments",
          "apartment", 50, 62000, 100, 63, MP3D_CATEGORIES),
    Suite("open-vocab", 3, "every category the generator places (53) in 50 apartments",
          "apartment", 50, 64000, 100, 65),
    Suite("constraints", 3, "attribute, relation and room goals in 50 apartments",
          "apartment", 50, 66000, 100, 67, kinds=("attribute", "relation", "room")),
    Suite("building", 1, "plain goals in 10 corridor buildings of 20 to 60 rooms",
          "building", 10, 68000, 50, 69, room_vocabulary="building"),
    # Habitat's ObjectNav setting (DESIGN.md section 6): its six categories, its agent
    # (discrete actions, one pinhole RGB-D camera, no LiDAR) and its 500-step limit, which
    # at the profile's one step a second is 500 s.
    Suite("habitat-profile", 1, "HM3D's six categories with Habitat's agent: discrete "
          "actions, pinhole RGB-D, 500 steps", "apartment", 25, 70000, 50, 71,
          HM3D_CATEGORIES, embodiment="habitat", time_limit_s=500.0),
    # Homes drawn as real floor plans are: a hallway of doors, an open kitchen, furniture
    # covering a quarter to two fifths of each bedroom; every episode starts in another
    # room than its target's.
    Suite("realistic", 1, "HM3D's six categories across rooms in 25 realistic furnished "
          "apartments", "apartment", 25, 72000, 50, 73, HM3D_CATEGORIES,
          difficulties=("hard",), world_style="realistic"),
]}


def cache_root() -> Path:
    env = os.environ.get("SYSNAV_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "sysnav"


def get_suite(name: str) -> Suite:
    if name not in SUITES:
        raise SysNavInputError(f"unknown suite {name!r}; choose from {', '.join(SUITES)}")
    return SUITES[name]


def materialise(suite: Suite, root: Path | None = None) -> Path:
    """The suite's episodes file, generating worlds and episodes on first use.

    Files are written into a temporary folder and renamed into place, so an interrupted
    generation never leaves a half-made suite behind.
    """
    folder = (root or cache_root()) / "suites" / suite.key
    episodes = folder / "episodes.json"
    if episodes.exists():
        return episodes
    tmp = folder.with_name(folder.name + f".tmp{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "worlds").mkdir(parents=True)
    worlds = []
    for k in range(suite.worlds):
        seed = suite.world_seed + k
        world = generate_world(suite.world_kind, seed, style=suite.world_style)
        prefix = suite.world_kind if suite.world_style == "procedural" else \
            f"{suite.world_style}-{suite.world_kind}"
        ref = f"worlds/{prefix}-{seed}.json"
        save_world(world, tmp / ref)
        worlds.append((ref, world))
    eps = EpisodeMaker(suite.embodiment).make(worlds, suite.episodes, suite.episode_seed,
                                              suite.difficulties, suite.kinds, suite.name,
                                              suite.categories, balanced=True)
    if suite.time_limit_s is not None:
        eps = [replace(ep, time_limit_s=suite.time_limit_s) for ep in eps]
    save_episodes(eps, tmp / "episodes.json")
    (tmp / "suite.json").write_text(json.dumps(asdict(suite), indent=1) + "\n")
    folder.parent.mkdir(parents=True, exist_ok=True)
    try:
        tmp.rename(folder)
    except OSError:  # another process made it first
        shutil.rmtree(tmp, ignore_errors=True)
    load_episodes(episodes)
    return episodes
