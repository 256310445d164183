"""``results.jsonl``: one line per finished episode, written the moment it ends.

Each line is flushed and fsynced, so a crash, SIGKILL or Ctrl-C loses at most the episodes
still running. A kill in the middle of a write can leave a partial last line; readers skip
it, and resuming cuts it off before appending so the file stays one JSON object per line.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from sysnav.errors import SysNavInputError


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """Every complete result line; a partial last line (a killed write) is skipped."""
    path = Path(path)
    if not path.exists():
        return []
    out = []
    lines = path.read_text(encoding="utf-8").split("\n")
    for k, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if k == len(lines) - 1:
                continue
            raise SysNavInputError(f"{path}:{k + 1}: not a JSON result line") from None
        if not isinstance(rec, dict) or "id" not in rec:
            raise SysNavInputError(f"{path}:{k + 1}: a result line needs an 'id'")
        out.append(rec)
    return out


class ResultsLog:
    """Append-only result lines with resume: ``done`` holds the ids already written."""

    def __init__(self, path: str | Path, resume: bool) -> None:
        self.path = Path(path)
        if self.path.exists() and not resume:
            raise SysNavInputError(f"{self.path} exists; pass --resume to continue that run "
                                   f"or choose another --out")
        self.done = {r["id"] for r in read_results(self.path)}
        self._repair_tail()
        self._f = open(self.path, "a", encoding="utf-8")

    def _repair_tail(self) -> None:
        """Cut a partial last line so that the next append starts on a fresh line."""
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            keep = data.rfind(b"\n") + 1
            with open(self.path, "r+b") as f:
                f.truncate(keep)

    def append(self, result: dict[str, Any]) -> None:
        if result["id"] in self.done:
            return
        self._f.write(json.dumps(result, sort_keys=False) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())
        self.done.add(result["id"])

    def close(self) -> None:
        self._f.close()
