"""The ``sysnav`` command line run in this process, for the quick checks of bad input (exit
status 2 and one line): the same ``main`` a real process runs, without paying each time for
a new interpreter and the language model. What a process does end to end (files written,
signals, workers) is tested with real processes elsewhere."""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import dataclass
from pathlib import Path


@dataclass
class Result:
    returncode: int
    stdout: str
    stderr: str


def run_cli(*args: str, cwd: str | Path | None = None,
            env_vars: dict[str, str] | None = None) -> Result:
    """``env_vars`` are set for the call (the VLM key is empty unless given there)."""
    from sysnav.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    env = dict(os.environ)
    os.environ["HF_HUB_OFFLINE"] = "1"
    os.environ["SYSNAV_VLM_API_KEY"] = ""
    os.environ.update(env_vars or {})
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                contextlib.chdir(cwd or os.getcwd()):
            try:
                code = main(list(args))
            except SystemExit as exc:
                code = int(exc.code or 0)
    finally:
        os.environ.clear()
        os.environ.update(env)
    return Result(code, out.getvalue(), err.getvalue())
