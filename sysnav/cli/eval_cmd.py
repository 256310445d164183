"""``sysnav eval``: many episodes, isolated in workers, every result kept the moment it ends.

Writes into ``--out``: ``run.json`` (what was evaluated, with which settings and which code),
one line per episode in ``results.jsonl``, and, at the end (also after Ctrl-C),
``summary.json`` and ``report.md`` with its plots and pictures of failed episodes.
``--resume`` skips the episodes already in ``results.jsonl``; the settings must match the run
being resumed, and other code than the run began with is let through with a warning and
listed in ``run.json`` under ``resumed_with``.
SIGTERM (what a job scheduler or ``kill`` sends) is taken like Ctrl-C: the running workers
are stopped rather than left to finish their episodes unowned, and the summary is written.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import sysnav
from sysnav.errors import SysNavInputError
from sysnav.eval.provenance import environment

RUN_FORMAT = "sysnav-eval-run/1"


def register(sub: argparse._SubParsersAction) -> None:
    from sysnav.agents.registry import AGENTS
    from sysnav.embodiments import EMBODIMENTS
    from sysnav.cli.reasoner_args import add_reasoner_options
    from sysnav.eval.assemble import DETECTOR_PRESETS
    from sysnav.eval.suites import SUITES
    from sysnav.sim.sensors import CAMERAS

    p = sub.add_parser("eval", help="evaluate an agent over an episodes file or a suite")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--episodes", metavar="FILE", help="a sysnav-episodes/1 file")
    src.add_argument("--suite", choices=sorted(SUITES), help="a named, generated suite")
    src.add_argument("--rerun", metavar="RUN_JSON",
                     help="the episodes, settings and config of an earlier run's run.json "
                          "(options given here, such as --limit, --workers, --out, apply)")
    p.add_argument("--agent", default=None, choices=list(AGENTS), help="default: sysnav")
    p.add_argument("--detector", default=None, choices=list(DETECTOR_PRESETS),
                   help="default: realistic")
    p.add_argument("--camera", default=None, choices=list(CAMERAS),
                   help="the 360 degree camera (default: theta-z1, the paper's, streaming "
                        "3840x1920; sim-1k is a 1024x512 camera)")
    p.add_argument("--embodiment", default=None, choices=list(EMBODIMENTS),
                   help="default: the suite's, else wheeled; habitat is the Habitat profile "
                        "(discrete actions, pinhole RGB-D alone)")
    p.add_argument("--room-vocabulary", choices=["home", "building", "any"], default=None,
                   help="the environment: the room types the offline reasoner names, and in homes "
                        "lines across open plans (default: the suite's, else any)")
    p.add_argument("--no-early-stop", action="store_true", help="disable early-stop mode")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--executor", default="local", choices=["local", "ray"])
    p.add_argument("--out", default=None, help="output folder (default: runs/eval-NAME-AGENT)")
    p.add_argument("--resume", action="store_true", help="skip episodes already finished")
    p.add_argument("--limit", type=int, default=None, help="only the first N episodes")
    p.add_argument("--seed", type=int, default=None, help="default: 0")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a config value, e.g. exploration.d_cover=4.5 (repeatable)")
    p.add_argument("--episode-timeout", type=float, default=1800.0,
                   help="wall-clock seconds before an episode's worker is killed")
    p.add_argument("--no-pictures", action="store_true",
                   help="do not draw failed episodes for the report")
    add_reasoner_options(p, None, evaluation=True)
    p.add_argument("--record", action="store_true",
                   help="a rerun recording of each episode in recordings/ (extra rerun)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(handler=_eval)


def _code_version() -> dict[str, Any]:
    """Which code made the run: the package version and, from a git checkout, the commit
    (and whether the tree had uncommitted changes). A table row is only reproducible from
    the commit that made it."""
    here = Path(sysnav.__file__).resolve().parent
    out: dict[str, Any] = {"sysnav": sysnav.__version__, "git_commit": None, "git_dirty": None}
    try:
        commit = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"],
                                capture_output=True, text=True, timeout=10)
        if commit.returncode == 0:
            out["git_commit"] = commit.stdout.strip()
            status = subprocess.run(["git", "-C", str(here), "status", "--porcelain",
                                     "--untracked-files=no"],
                                    capture_output=True, text=True, timeout=10)
            out["git_dirty"] = bool(status.stdout.strip()) if status.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def _check_run(path: Path, record: dict[str, Any], resume: bool) -> None:
    if not path.exists():
        path.write_text(json.dumps(record, indent=1) + "\n")
        return
    try:
        old = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise SysNavInputError(f"{path}: not JSON ({exc.msg}, line {exc.lineno})") from None
    if old.get("format") != RUN_FORMAT:
        raise SysNavInputError(f"{path}: expected format {RUN_FORMAT!r}, "
                               f"got {old.get('format')!r}")
    if not resume:
        raise SysNavInputError(f"{path.parent} holds an earlier run; pass --resume or "
                               f"choose another --out")
    for key in ("source", "settings"):
        if old.get(key) != record.get(key):
            raise SysNavInputError(f"--resume: {key} differ from the run in {path.parent} "
                                   f"({old.get(key)} vs {record.get(key)})")
    code = record["code"]
    if old.get("code") != code or code.get("git_dirty"):
        # Other code (or code that cannot be told apart: uncommitted changes) may finish a
        # run, say after a fix to a crash, but its results are then not all of one commit;
        # run.json keeps every code record that wrote to it, and the user is told.
        old.setdefault("resumed_with", []).append(code)
        path.write_text(json.dumps(old, indent=1) + "\n")
        began = (old.get("code") or {}).get("git_commit")
        dirty = " with uncommitted changes" if code.get("git_dirty") else ""
        print(f"warning: resuming a run begun at commit {began} with commit "
              f"{code.get('git_commit')}{dirty}; run.json lists both", file=sys.stderr)
    env = record["environment"]
    if old.get("environment") is not None and old["environment"] != env:
        old.setdefault("resumed_in", []).append(env)
        path.write_text(json.dumps(old, indent=1) + "\n")
        print("warning: resuming a run begun on another machine or with other library "
              "versions; run.json lists both", file=sys.stderr)


class _Progress:
    """One status line on stderr: done/total, running SR and SPL, errors, ETA."""

    def __init__(self, total: int, already: int, quiet: bool) -> None:
        self.total, self.done, self.quiet = total, already, quiet
        self.new = 0
        self.ok = 0
        self.spl = 0.0
        self.errors = 0
        self.t0 = time.monotonic()

    def __call__(self, r: dict[str, Any]) -> None:
        self.done += 1
        self.new += 1
        self.ok += bool(r.get("success"))
        self.spl += float(r.get("spl") or 0.0)
        self.errors += r.get("stop_reason") == "error"
        if self.quiet:
            return
        el = time.monotonic() - self.t0
        left = (self.total - self.done) * el / self.new
        width = 24
        fill = int(width * self.done / max(self.total, 1))
        sys.stderr.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} "
                         f"SR {self.ok / self.new:.2f} SPL {self.spl / self.new:.2f} "
                         f"errors {self.errors}  elapsed {_hms(el)} eta {_hms(left)} ")
        sys.stderr.flush()


def _hms(s: float) -> str:
    s = int(s)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def _read_run(path: Path) -> dict[str, Any]:
    """An earlier run's ``run.json``, checked enough to run it again."""
    try:
        run = json.loads(path.read_text())
    except OSError as exc:
        raise SysNavInputError(f"--rerun {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise SysNavInputError(f"--rerun {path}: not JSON ({exc.msg}, line {exc.lineno})") \
            from None
    if not isinstance(run, dict) or run.get("format") != RUN_FORMAT:
        raise SysNavInputError(f"--rerun {path}: not a {RUN_FORMAT} file")
    for key in ("source", "settings"):
        if key not in run:
            raise SysNavInputError(f"--rerun {path}: no {key!r}")
    return run


def _settings(args: argparse.Namespace, base, body: str, vocabulary: str):
    """The settings from the options given, on top of ``base`` (the defaults, or the run
    being re-run), the suite's body and room vocabulary filling what is not given."""
    from dataclasses import replace
    from sysnav.cli.reasoner_args import reasoner_settings

    def pick(given, default):
        return default if given is None else given

    config = base.config
    if args.no_early_stop:
        config = config.with_overrides(["room_policy.early_stop=false"])
    return replace(base, agent=pick(args.agent, base.agent),
                   detector=pick(args.detector, base.detector),
                   camera=pick(args.camera, base.camera),
                   embodiment=pick(args.embodiment, body),
                   room_vocabulary=pick(args.room_vocabulary, vocabulary),
                   seed=pick(args.seed, base.seed),
                   pictures=base.pictures and not args.no_pictures,
                   config=config.with_overrides(args.set), **reasoner_settings(args, base))


def eval_budget(job, spent: float):
    """The job as it should run once ``spent`` has gone on the evaluation's VLM: on the
    prior, saying why, when the evaluation's cost budget is used up."""
    from dataclasses import replace

    cap = job.settings.vlm_eval_max_cost
    if cap is None or job.settings.reasoner != "vlm" or spent < cap:
        return job
    why = (f"the evaluation's cost budget of {cap:g} was spent ({spent:.4f}) before this "
           f"episode began: the prior decided it")
    return replace(job, settings=replace(job.settings, reasoner="prior"),
                   extra={**job.extra, "eval_budget_spent": why})


def _add_latency(summary: dict[str, Any], results: list[dict[str, Any]], out: Path) -> None:
    """Decision latencies per agent from the episodes' transcripts (wall-clock figures stay
    out of the result lines)."""
    from sysnav.eval.metrics import latency_summary
    from sysnav.reasoning.transcript import read_transcript

    per_agent: dict[str, list[float]] = {}
    for r in results:
        path = out / "transcripts" / f"{r['id']}.jsonl"
        try:
            _, rows = read_transcript(path)
        except ValueError:
            continue
        per_agent.setdefault(str(r.get("agent")), []).extend(
            float(row.get("latency_ms") or 0.0) for row in rows)
    summary["reasoner_latency_ms"] = latency_summary(
        [x for xs in per_agent.values() for x in xs])
    for agent, group in summary.get("by_agent", {}).items():
        group["reasoner_latency_ms"] = latency_summary(per_agent.get(agent, []))


def _eval(args: argparse.Namespace) -> int:
    from sysnav.eval.episodes import load_episodes
    from sysnav.eval.executors import make_executor
    from sysnav.eval.assemble import EvalSettings, check_settings
    from sysnav.eval.job import EvalJob
    from sysnav.eval.metrics import summarise
    from sysnav.eval.report import write_report
    from sysnav.eval.results import ResultsLog, read_results
    from sysnav.eval.suites import SUITES, get_suite, materialise

    if args.limit is not None and args.limit <= 0:
        raise SysNavInputError(f"--limit must be positive, got {args.limit}")
    if args.workers < 1:
        raise SysNavInputError(f"--workers must be at least 1, got {args.workers}")
    base_settings, limit = EvalSettings(), args.limit
    if args.rerun:
        earlier = _read_run(Path(args.rerun))
        base_settings = EvalSettings.from_dict(earlier["settings"])
        limit = limit or earlier.get("limit")
        if earlier["source"] in SUITES:
            args.suite = earlier["source"]
        else:
            args.episodes = earlier.get("episodes_file") or earlier["source"]
    if args.suite:
        suite = get_suite(args.suite)
        source, vocabulary, body = suite.key, suite.room_vocabulary, suite.embodiment
    else:
        path = Path(args.episodes)
        source, vocabulary, body = str(path.resolve()), "any", "wheeled"
    if args.rerun:
        vocabulary, body = base_settings.room_vocabulary, base_settings.embodiment
    settings = _settings(args, base_settings, body, vocabulary)
    if args.suite:
        if not args.quiet:
            print(f"suite {suite.key}: {suite.description}", file=sys.stderr)
        path = materialise(suite)
    episodes = load_episodes(path)
    if limit:
        episodes = episodes[:limit]
    out = Path(args.out or f"runs/eval-{args.suite or path.stem}-{settings.agent}")
    check_settings(settings)
    if args.record:
        from sysnav.eval.recording import require_rerun
        require_rerun()
    out.mkdir(parents=True, exist_ok=True)
    _check_run(out / "run.json", {"format": RUN_FORMAT, "source": source,
                                  "episodes_file": str(Path(path).resolve()),
                                  "limit": limit, "settings": settings.to_dict(),
                                  "code": _code_version(), "environment": environment()},
               args.resume)
    log = ResultsLog(out / "results.jsonl", args.resume)
    base = Path(path).resolve().parent
    texts: dict[Path, str] = {}
    jobs = []
    for index, ep in enumerate(episodes):
        if ep.id in log.done:
            continue
        wp = ep.world_path(base)
        if wp not in texts:
            try:
                texts[wp] = wp.read_text(encoding="utf-8")
            except OSError as exc:
                raise SysNavInputError(f"episode {ep.id}: world {wp}: {exc.strerror}") \
                    from None
        jobs.append(EvalJob(index, ep, texts[wp], settings, str(out),
                            {"record": True} if args.record else {}))
    ids = {e.id for e in episodes}
    already = len(ids & log.done)
    if not args.quiet:
        print(f"{len(episodes)} episodes ({already} already done), agent {settings.agent}, "
              f"{args.workers} worker(s), executor {args.executor} -> {out}/", file=sys.stderr)
    progress = _Progress(len(episodes), already, args.quiet)

    earlier = read_results(out / "results.jsonl") if args.resume else []
    spent = [sum(float(r.get("reasoner_cost") or 0.0) for r in earlier if r.get("id") in ids)]

    def on_result(r: dict[str, Any]) -> None:
        spent[0] += float(r.get("reasoner_cost") or 0.0)
        log.append(r)
        progress(r)

    def admit(job: EvalJob) -> EvalJob:
        return eval_budget(job, spent[0])

    executor = make_executor(args.executor, args.workers, args.episode_timeout)
    interrupted: int | None = None
    terminated: list[int] = []

    def on_sigterm(signum, frame) -> None:
        terminated.append(signum)
        raise KeyboardInterrupt

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, on_sigterm) if main_thread else None
    try:
        executor.run(jobs, on_result, admit)
    except KeyboardInterrupt:
        interrupted = 128 + (signal.SIGTERM if terminated else signal.SIGINT)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
        log.close()
        if not args.quiet:
            sys.stderr.write("\n")
    # The file, not the log's memory, is the record: a signal can land between a line's
    # write and its bookkeeping, and the summary must count what is on disk.
    results = [r for r in read_results(log.path) if r["id"] in ids]
    summary = summarise(results)
    _add_latency(summary, results, out)
    summary["source"] = source
    summary["complete"] = len(results) == len(episodes)
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    report = write_report(out, summary, results, settings.to_dict(), source)
    print(f"{len(results)}/{len(episodes)} episodes: SR {summary['SR']} SPL {summary['SPL']} "
          f"SPT {summary['SPT']} AT {summary['AT']} reasoner calls/ep "
          f"{summary['reasoner_calls_per_episode']} -> {report}")
    if interrupted:
        print("interrupted; `--resume` with the same options continues", file=sys.stderr)
        return interrupted
    return 0
