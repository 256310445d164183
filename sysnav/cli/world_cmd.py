"""``sysnav world generate``, ``render`` and ``check``."""

from __future__ import annotations

import argparse
from pathlib import Path

from sysnav.errors import SysNavInputError


def register(sub: argparse._SubParsersAction) -> None:
    world = sub.add_parser("world", help="generate and render worlds")
    wsub = world.add_subparsers(dest="world_command", required=True,
                                parser_class=type(world))
    gen = wsub.add_parser("generate", help="write a procedural world file")
    gen.add_argument("--kind", required=True, choices=["apartment", "building"])
    gen.add_argument("--rooms", type=int, default=None,
                     help="room count (apartment 3-10, building 20-60; drawn from the seed "
                          "when omitted)")
    gen.add_argument("--style", default="procedural", choices=["procedural", "realistic"],
                     help="realistic: a hallway of doors, an open kitchen, furniture as "
                          "lived in (apartments, 5-10 rooms; default: %(default)s)")
    gen.add_argument("--seed", type=int, required=True)
    gen.add_argument("--out", required=True, help="output .json file")
    gen.set_defaults(handler=_generate)
    ren = wsub.add_parser("render", help="draw a world from above as a PNG")
    ren.add_argument("file", help="a sysnav-world/1 file")
    ren.add_argument("--out", required=True, help="output .png file")
    ren.add_argument("--dpi", type=int, default=150)
    ren.set_defaults(handler=_render)
    chk = wsub.add_parser("check", help="list what is odd in a world file; exit 1 if anything")
    chk.add_argument("file", help="a sysnav-world/1 file")
    chk.add_argument("--embodiment", default="wheeled",
                     help="the robot whose reach is checked (default: %(default)s)")
    chk.set_defaults(handler=_check)


def _generate(args: argparse.Namespace) -> int:
    from sysnav.sim.generator import generate_world
    from sysnav.sim.world_io import save_world

    if args.style == "realistic" and args.kind != "apartment":
        raise SysNavInputError("--style realistic: the realistic style draws apartments only")
    try:
        world = generate_world(args.kind, args.seed, args.rooms, args.style)
    except ValueError as exc:
        raise SysNavInputError(f"--rooms: {exc}") from None
    save_world(world, args.out)
    print(f"{args.out}: {world.name}, {len(world.rooms)} rooms, {world.floor_area():.0f} m2, "
          f"{len(world.doors)} doors, {len(world.objects)} objects")
    return 0


def _render(args: argparse.Namespace) -> int:
    from sysnav.sim.world_io import load_world
    from sysnav.viz.topdown import render_world

    if not str(args.out).lower().endswith(".png"):
        raise SysNavInputError(f"--out {args.out}: expected a .png file name")
    world = load_world(Path(args.file))
    render_world(world, args.out, dpi=args.dpi)
    print(f"{args.out}: {world.name}")
    return 0


def _check(args: argparse.Namespace) -> int:
    """Every warning the loader would log, unknown categories included, and every room the
    robot cannot reach; exit status 1 when there is any, 0 when there is none."""
    from sysnav.embodiments import EMBODIMENTS, get_embodiment
    from sysnav.sim.truth import unreachable_rooms
    from sysnav.sim.world_io import load_world, world_warnings

    if args.embodiment not in EMBODIMENTS:
        raise SysNavInputError(f"--embodiment {args.embodiment!r}: choose one of "
                               f"{', '.join(EMBODIMENTS)}")
    world = load_world(Path(args.file), warn=False)
    problems = world_warnings(world)
    rooms = world.room_by_id()
    problems += [f"room {rid} ({rooms[rid].name}) is unreachable: {why}"
                 for rid, why in unreachable_rooms(world, get_embodiment(args.embodiment)).items()]
    print(f"{args.file}: {world.name}, {len(world.rooms)} rooms, {len(world.objects)} objects")
    for line in problems:
        print(f"  {line}")
    print(f"{len(problems)} problem(s)" if problems else "no problems")
    return 1 if problems else 0
