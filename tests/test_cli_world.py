"""The world commands as a user runs them: real processes, real files, exit statuses."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.cli import run_cli


def sysnav(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sysnav.cli.main", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_generate_and_render(tmp_path):
    a = tmp_path / "a.json"
    res = sysnav("world", "generate", "--kind", "apartment", "--seed", "1", "--out", str(a))
    assert res.returncode == 0, res.stderr
    res = sysnav("world", "render", str(a), "--out", str(tmp_path / "a.png"))
    assert res.returncode == 0, res.stderr
    png = (tmp_path / "a.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    b = tmp_path / "b.json"
    sysnav("world", "generate", "--kind", "apartment", "--seed", "1", "--out", str(b))
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("content, needle", [
    ("{\"format\": \"sysnav-world/1\", ", "not valid JSON"),
    ("{\"format\": \"sysnav-world/9\", \"name\": \"x\"}", "unsupported format version"),
    ("{\"format\": \"sysnav-world/1\", \"name\": \"x\", \"rooms\": []}", "at least one room"),
    ("[1, 2]", "expected a JSON object"),
])
def test_bad_world_files_exit_2_with_one_line(tmp_path, content, needle):
    f = tmp_path / "w.json"
    f.write_text(content)
    res = run_cli("world", "render", str(f), "--out", str(tmp_path / "w.png"))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert str(f) in lines[0] and needle in lines[0]
    assert "Traceback" not in res.stderr


def test_bad_options_exit_2(tmp_path):
    res = run_cli("world", "generate", "--kind", "castle", "--seed", "1", "--out", "x.json",
                  cwd=tmp_path)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    res = run_cli("world", "generate", "--kind", "apartment", "--rooms", "40", "--seed", "1",
                  "--out", "x.json", cwd=tmp_path)
    assert res.returncode == 2 and "--rooms" in res.stderr
    res = run_cli("world", "generate", "--kind", "building", "--style", "realistic", "--seed",
                  "1", "--out", "x.json", cwd=tmp_path)
    assert res.returncode == 2 and "--style" in res.stderr and "apartments only" in res.stderr
    res = run_cli("world", "generate", "--kind", "apartment", "--style", "realistic",
                  "--rooms", "3", "--seed", "1", "--out", "x.json", cwd=tmp_path)
    assert res.returncode == 2 and "--rooms" in res.stderr and "5 to 10" in res.stderr
    res = run_cli("world", "generate", "--kind", "apartment", "--style", "realistic",
                  "--seed", "1", "--out", "r.json", cwd=tmp_path)
    assert res.returncode == 0 and "realistic-apartment" in res.stdout
    res = run_cli("world", "render", str(tmp_path / "missing.json"), "--out", "x.png",
                  cwd=tmp_path)
    assert res.returncode == 2 and "no such file" in res.stderr


def test_check_names_a_door_off_its_wall_and_the_room_it_leaves_unreachable(tmp_path):
    """The bedroom's only door sits 0.4 m off the dividing wall: the wall is closed, so the
    bedroom cannot be reached from the living room and the hall, and ``world check`` says
    both, as a user would want before an evaluation spends an hour there."""
    from sysnav.sim.world import Door, Room, Wall
    from sysnav.sim.world_io import save_world
    from tests.worlds import two_rooms_world

    world = two_rooms_world()
    tv = world.objects[10]
    tv.center = (9.4, tv.center[1], tv.center[2])
    world.rooms.append(Room("room_2", "hallway", [(0, 5), (5, 5), (5, 8), (0, 8)]))
    world.walls += [Wall((0, 5), (0, 8)), Wall((0, 8), (5, 8)), Wall((5, 8), (5, 5))]
    world.doors.append(Door((2.5, 5.0), 0.9, 2.05, 0.0, ["room_0", "room_2"]))
    good = tmp_path / "good.json"
    save_world(world, good)
    res = sysnav("world", "check", str(good))
    assert res.returncode == 0 and "no problems" in res.stdout, res.stdout + res.stderr
    world.doors[0].center = (5.4, 2.5)
    bad = tmp_path / "bad.json"
    save_world(world, bad)
    res = sysnav("world", "check", str(bad))
    assert res.returncode == 1, res.stdout + res.stderr
    lines = res.stdout.splitlines()
    assert any("doors[0] at (5.40, 2.50) is on no wall" in line for line in lines), lines
    assert any("room room_1 (bedroom) is unreachable" in line for line in lines), lines
    assert sum("unreachable" in line for line in lines) == 1, lines
    assert lines[-1] == "2 problem(s)"
    res = run_cli("world", "check", str(bad), "--embodiment", "tank")
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
