"""Reasoner transcripts: written as decisions are made, replayed without the endpoint, with
token and cost budgets that hand over to the prior, and the reasoner's figures in the report."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from sysnav.eval.episodes import EpisodeMaker, save_episodes
from sysnav.reasoning.transcript import TRANSCRIPT_FORMAT, read_transcript
from sysnav.sim.world_io import save_world
from tests.cli import run_cli
from tests.conftest import cached_world
from tests.vlm_server import FakeVLM

pytestmark = pytest.mark.slow

SECRET = "sk-test-SECRET-transcripts-42"
VOLATILE = {"wall_time_s"}


class RoomVLM(FakeVLM):
    """Answers every question with a valid choice from the prompt's own context: the first
    room type, the nearest candidate room, never a switch."""

    @staticmethod
    def answer(body: dict) -> str:
        prompt = body["messages"][1]["content"][0]["text"]
        context = json.loads(re.search(r"Context \(JSON\): (.*)\nReply", prompt).group(1))
        if "Which uncovered room" in prompt:
            best = min(context["candidates"], key=lambda r: r["distance_m"])
            return json.dumps({"room_id": best["id"], "reason": "nearest"})
        if "Should it stop" in prompt:
            return json.dumps({"switch": False, "reason": "finish this room"})
        if "What kind of room" in prompt:
            types = context["room_types"]
            return json.dumps({"type": types[len(context["room"]["objects"]) % len(types)],
                               "confidence": 0.8})
        if "What is the" in prompt:
            return json.dumps({"value": "red", "confidence": 0.8})
        return json.dumps({"holds": True, "confidence": 0.7})


@pytest.fixture()
def vlm():
    server = RoomVLM()
    yield server
    server.close()


@pytest.fixture(scope="module")
def world_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("world") / "w.json"
    save_world(cached_world("apartment", 3, 4), path)
    return path


def _run(world: Path, out: Path, *extra: str):
    return run_cli("run", "--world", str(world), "--goal", "bed", "--start", "5.3,1.3,0",
                   "--time-limit", "40", "--room-vocabulary", "home", "--out", str(out),
                   "--quiet", *extra, env_vars={"SYSNAV_VLM_API_KEY": SECRET})


def _episode(out: Path) -> dict:
    res = json.loads((out / "episode.json").read_text())
    return {k: v for k, v in res.items() if k not in VOLATILE and k != "settings"}


def _no_secret(folder: Path) -> None:
    for f in folder.rglob("*"):
        if f.is_file():
            assert SECRET.encode() not in f.read_bytes(), f


def test_a_vlm_episode_is_transcribed_and_replays_without_the_server(tmp_path, world_file, vlm):
    first = tmp_path / "vlm"
    r = _run(world_file, first, "--reasoner", "vlm", "--vlm-base-url", vlm.url,
             "--vlm-model", "test-model")
    assert r.returncode == 0, r.stderr
    header, rows = read_transcript(first / "reasoner.jsonl")
    assert header["format"] == TRANSCRIPT_FORMAT and header["reasoner"] == "vlm"
    assert len(rows) == _episode(first)["reasoner_calls"] > 0
    asked = [r for r in rows if not r["fallback"]]
    assert asked and len(vlm.requests) >= len({r["prompt"] for r in asked if r["raw"]})
    for row in asked:
        assert row["prompt"].startswith(("What", "The", "Is"))
        assert row["decision"] and row["question"] and row["latency_ms"] >= 0
        assert isinstance(row["t"], float)
        for name in row["images"]:
            assert (first / name).stat().st_size > 0
    sent = [r for r in asked if r["raw"] is not None]
    assert sent and all(r["usage"]["prompt_tokens"] > 0 for r in sent)
    assert [r["t"] for r in rows] == sorted(r["t"] for r in rows)
    vlm.close()
    again = tmp_path / "replay"
    r = _run(world_file, again, "--reasoner", f"replay:{first}")
    assert r.returncode == 0, r.stderr
    assert _episode(again) == _episode(first)
    _, replayed = read_transcript(again / "reasoner.jsonl")
    assert all(r["replayed"] for r in replayed)
    assert [r["decision"] for r in replayed] == [r["decision"] for r in rows]
    _no_secret(first)
    _no_secret(again)


def test_a_replay_that_goes_its_own_way_names_the_question(tmp_path, world_file):
    first = tmp_path / "prior"
    assert _run(world_file, first).returncode == 0
    lines = (first / "reasoner.jsonl").read_text().splitlines()
    kind = next(json.loads(x)["kind"] for x in lines[1:] if "kind" in json.loads(x))
    kept = [lines[0]] + [x for x in lines[1:] if json.loads(x).get("kind") != kind]
    (first / "cut.jsonl").write_text("\n".join(kept) + "\n")
    r = _run(world_file, tmp_path / "a", "--reasoner", f"replay:{first / 'cut.jsonl'}")
    assert r.returncode == 1
    err = json.loads((tmp_path / "a" / "episode.json").read_text())["error"]
    assert f"holds no {kind} question" in err
    r = _run(world_file, tmp_path / "b", "--reasoner", f"replay:{first / 'cut.jsonl'}",
             "--replay-missing", "prior")
    assert r.returncode == 0, r.stderr
    _, rows = read_transcript(tmp_path / "b" / "reasoner.jsonl")
    filled = [r for r in rows if r["kind"] == kind]
    assert filled and all(r["fallback"] and "not in the transcript" in r["error"]
                          for r in filled)
    missing = run_cli("run", "--world", str(world_file), "--goal", "bed", "--reasoner",
                      f"replay:{tmp_path / 'nowhere'}", "--out", str(tmp_path / "c"))
    assert missing.returncode == 2 and len(missing.stderr.strip().splitlines()) == 1


def _two_episodes(tmp_path: Path) -> Path:
    world = cached_world("apartment", 3, 4)
    save_world(world, tmp_path / "w.json")
    eps = EpisodeMaker("wheeled").make([("w.json", world)], 2, 5, kinds=("plain",))
    for e in eps:
        e.time_limit_s = 30.0
    save_episodes(eps, tmp_path / "eps.json")
    return tmp_path / "eps.json"


def test_an_evaluations_cost_budget_puts_the_later_episodes_on_the_prior(tmp_path, vlm):
    out = tmp_path / "eval"
    r = run_cli("eval", "--episodes", str(_two_episodes(tmp_path)), "--reasoner", "vlm",
                "--vlm-base-url", vlm.url, "--vlm-model", "test-model", "--workers", "1",
                "--vlm-price-in", "1", "--vlm-eval-max-cost", "0.000001", "--no-pictures",
                "--quiet", "--out", str(out), env_vars={"SYSNAV_VLM_API_KEY": SECRET})
    assert r.returncode == 0, r.stderr
    first, second = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert first["reasoner_cost"] > 0.000001 and "reasoner_budget_spent" not in first
    assert second["reasoner_cost"] == 0 and second["reasoner_tokens_in"] == 0
    assert "the evaluation's cost budget of 1e-06 was spent" in \
        second["reasoner_budget_spent"]["reason"]
    header, _ = read_transcript(out / "transcripts" / f"{second['id']}.jsonl")
    assert header["reasoner"] == "prior"
    assert json.loads((out / "summary.json").read_text())["reasoner_budget_spent"] == 1


def test_a_token_budget_runs_out_mid_episode_and_the_eval_reports_the_cost(tmp_path, vlm):
    eps = _two_episodes(tmp_path)
    out = tmp_path / "eval"
    r = run_cli("eval", "--episodes", str(eps), "--reasoner", "vlm",
                "--vlm-base-url", vlm.url, "--vlm-model", "test-model",
                "--vlm-max-tokens", "300", "--vlm-price-in", "0.5", "--vlm-price-out", "1.5",
                "--no-pictures", "--quiet", "--out", str(out),
                env_vars={"SYSNAV_VLM_API_KEY": SECRET})
    assert r.returncode == 0, r.stderr
    results = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    spent = [x for x in results if x.get("reasoner_budget_spent")]
    assert spent, "300 tokens, about one question's worth, should not last an episode"
    for res in spent:
        when = res["reasoner_budget_spent"]
        assert "token budget of 300 per episode spent" in when["reason"]
        _, rows = read_transcript(out / "transcripts" / f"{res['id']}.jsonl")
        first = next(k for k, x in enumerate(rows) if x["budget"])
        assert rows[first]["t"] == when["t"]
        before, after = rows[:first], rows[first:]
        assert before and not any(x["fallback"] for x in before)
        # Afterwards nothing reaches the endpoint: the prior decides, or the client's cache
        # answers a question asked before (which costs nothing).
        assert any(x["fallback"] for x in after)
        assert all((x["fallback"] and "token budget" in x["error"]) or
                   (x["raw"] is None and x["usage"] is None) for x in after)
        assert res["reasoner_tokens_in"] >= 300 and res["reasoner_cost"] > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reasoner_budget_spent"] == len(spent)
    assert summary["reasoner_tokens_in"] == sum(x["reasoner_tokens_in"] for x in results)
    assert summary["reasoner_cost"] > 0 and summary["reasoner_latency_ms"]["n"] > 0
    agent = summary["by_agent"]["sysnav"]
    assert agent["reasoner_latency_ms"]["p95"] > 0 and agent["reasoner_latency_ms"]["mean"] > 0
    report = (out / "report.md").read_text()
    assert "## Reasoner" in report and "tokens in" in report and "Reasoner time lines" in report
    _no_secret(out)
