"""The world commands as a user runs them: real processes, real files, exit statuses."""

from __future__ import annotations

import subprocess
import sys

import pytest


def sysnav(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sysnav.cli.main", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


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
    res = sysnav("world", "render", str(f), "--out", str(tmp_path / "w.png"))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert str(f) in lines[0] and needle in lines[0]
    assert "Traceback" not in res.stderr


def test_bad_options_exit_2(tmp_path):
    res = sysnav("world", "generate", "--kind", "castle", "--seed", "1", "--out", "x.json",
                 cwd=tmp_path)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    res = sysnav("world", "generate", "--kind", "apartment", "--rooms", "40", "--seed", "1",
                 "--out", "x.json", cwd=tmp_path)
    assert res.returncode == 2 and "--rooms" in res.stderr
    res = sysnav("world", "render", str(tmp_path / "missing.json"), "--out", "x.png",
                 cwd=tmp_path)
    assert res.returncode == 2 and "no such file" in res.stderr
