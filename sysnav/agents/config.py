"""One config tree for an agent: every module's parameters, each defined once.

``SysNavConfig`` composes the modules' own frozen dataclasses (as habitat-lab composes one
typed config), so a run can say which parameters made it (``run.json`` holds the whole tree)
and a parameter is changed in one place: ``exploration.d_cover`` reaches the in-room
explorer, the scene graph's viewpoints and the agent's coverage mask alike. Overrides are
dotted keys (``--set exploration.d_cover=4.5``), parsed to the field's own type.
"""

from __future__ import annotations

import dataclasses
import json
import math
import types as pytypes
import typing
from dataclasses import dataclass, field, fields, is_dataclass, replace
from typing import Any

from sysnav.control.base_autonomy import AutonomyConfig
from sysnav.control.global_planner import PlannerConfig
from sysnav.control.local_planner import LocalPlannerConfig
from sysnav.errors import SysNavInputError
from sysnav.perception.instances import FusionConfig
from sysnav.perception.mapping import MapConfig
from sysnav.planning.exploration import ExplorerConfig
from sysnav.planning.room_policy import RoomPolicyConfig
from sysnav.scene.builder import SceneConfig


@dataclass(frozen=True)
class AgentConfig:
    """The agent's own clocks and patience (the modules' parameters are beside it).
    ``pace``: at most one heavy job a step (a panorama's fusion, the scene graph's update, a
    periodic plan or replan); the others that fall due wait a step or two, which cuts the
    slowest steps of a robot's scan loop by a third; none waits more than ``pace_wait``
    seconds, and the scene graph does not wait while a target is approached or confirmed
    (the stop is decided on it). Off by default: paced, the constrained goals lost three
    successes in 50 before that exemption (stops decided on a graph a step old), and still
    one with it (``constraints`` 0005, a wrong mirror)."""

    pace: bool = False
    pace_wait: float = 0.3
    graph_period: float = 1.0
    rooms_period: float = 1.0
    plan_period: float = 2.0
    warmup: float = 3.0
    approach_patience: float = 30.0
    confirm_views: int = 3


@dataclass(frozen=True)
class SysNavConfig:
    agent: AgentConfig = field(default_factory=AgentConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)
    exploration: ExplorerConfig = field(default_factory=ExplorerConfig)
    room_policy: RoomPolicyConfig = field(default_factory=RoomPolicyConfig)
    map: MapConfig = field(default_factory=MapConfig)
    fusion: FusionConfig = field(default_factory=FusionConfig)
    autonomy: AutonomyConfig = field(default_factory=AutonomyConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    local_planner: LocalPlannerConfig = field(default_factory=LocalPlannerConfig)

    def to_dict(self) -> dict[str, Any]:
        return _plain(dataclasses.asdict(self))

    @staticmethod
    def from_dict(data: dict[str, Any]) -> "SysNavConfig":
        """The tree from ``to_dict``'s form; keys left out keep their defaults, an unknown
        key is an input error."""
        return _build(SysNavConfig, data, "")

    def changes(self) -> list[str]:
        """The keys that differ from the defaults, as ``KEY=VALUE`` items (``--set`` form)."""
        defaults = _flat(SysNavConfig().to_dict())
        return [f"{k}={json.dumps(v)}" for k, v in _flat(self.to_dict()).items()
                if defaults.get(k) != v]

    def for_vocabulary(self, vocabulary: str) -> "SysNavConfig":
        """The tree with what is left to the environment (``None``) decided by the room
        vocabulary: a home's open plans and hallways are segmented as rooms (``home``),
        a building's corridors are not parted (``building``, ``any``)."""
        rooms = self.scene.rooms
        home = vocabulary == "home"
        resolved = replace(rooms, **{k: home for k in ("open_plan_lines", "hallway_seeds")
                                     if getattr(rooms, k) is None})
        return replace(self, scene=replace(self.scene, rooms=resolved))

    def with_overrides(self, items: list[str]) -> "SysNavConfig":
        """``KEY=VALUE`` items applied in turn (``exploration.d_cover=4.5``)."""
        cfg = self
        for item in items:
            key, sep, text = item.partition("=")
            if not sep or not key.strip():
                raise SysNavInputError(f"--set {item!r}: expected KEY=VALUE, e.g. "
                                       f"exploration.d_cover=4.5")
            cfg = _set(cfg, key.strip().split("."), text.strip(), key.strip())
        return cfg


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def _flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _keys(cls: type) -> str:
    return ", ".join(f.name for f in fields(cls))


def _build(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise SysNavInputError(f"config {where or 'tree'}: expected a table of keys, "
                               f"got {data!r}")
    hints, kw = _hints(cls), {}
    names = {f.name for f in fields(cls)}
    for key, value in data.items():
        path = f"{where}.{key}" if where else key
        if key not in names:
            raise SysNavInputError(f"config: unknown key {path!r}; {where or 'the tree'} "
                                   f"has {_keys(cls)}")
        t = hints[key]
        kw[key] = _build(t, value, path) if is_dataclass(t) else _coerce(t, value, path)
    return cls(**kw)


def _set(node: Any, parts: list[str], text: str, key: str) -> Any:
    cls = type(node)
    name = parts[0]
    if name not in {f.name for f in fields(cls)}:
        raise SysNavInputError(f"--set {key}: unknown key {name!r}; "
                               f"{'the tree' if node.__class__ is SysNavConfig else cls.__name__}"
                               f" has {_keys(cls)}")
    t = _hints(cls)[name]
    if is_dataclass(t):
        if len(parts) == 1:
            raise SysNavInputError(f"--set {key}: {name} is a section; name one of its keys "
                                   f"({_keys(t)})")
        return replace(node, **{name: _set(getattr(node, name), parts[1:], text, key)})
    if len(parts) > 1:
        raise SysNavInputError(f"--set {key}: {name} is a value, not a section")
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        value = text
    return replace(node, **{name: _coerce(t, value, key)})


def _coerce(t: Any, value: Any, where: str) -> Any:
    """``value`` as type ``t`` (bool, int, float, str, an optional, a tuple of floats)."""
    origin, args = typing.get_origin(t), typing.get_args(t)
    if origin in (typing.Union, pytypes.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(inner[0], value, where)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise SysNavInputError(f"config {where}: expected a list, e.g. [0.1, 0.2], "
                                   f"got {value!r}")
        item = args[0] if args else float
        return tuple(_coerce(item, v, where) for v in value)
    if t is bool:
        if isinstance(value, bool):
            return value
        raise SysNavInputError(f"config {where}: expected true or false, got {value!r}")
    if t is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise SysNavInputError(f"config {where}: expected a whole number, got {value!r}")
    if t is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool) and \
                math.isfinite(value):
            return float(value)
        raise SysNavInputError(f"config {where}: expected a number, got {value!r}")
    if t is str:
        if isinstance(value, str):
            return value
        raise SysNavInputError(f"config {where}: expected text, got {value!r}")
    raise SysNavInputError(f"config {where}: cannot set a value of type {t}")
