"""Reading versioned JSON documents with errors that name the file, the JSON path and the problem.

Every ``sysnav-*/N`` reader goes through these checks so that a user who edits a file by hand
gets the same precise message whichever command reads it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from sysnav.errors import FormatError


def read_json(path: str | Path) -> Any:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FormatError(str(path), "", "no such file") from None
    except IsADirectoryError:
        raise FormatError(str(path), "", "is a directory, not a file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(str(path), "", f"cannot be read ({exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(str(path), "", f"not valid JSON (line {exc.lineno}, column {exc.colno}: "
                                         f"{exc.msg})") from None


def write_json(path: str | Path, doc: Any) -> None:
    """Write ``doc`` deterministically: same document, byte-identical file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    tmp.replace(path)


class Reader:
    """Typed field access on one JSON document, raising ``FormatError`` at the first problem."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, problem: str) -> FormatError:
        return FormatError(self.source, path, problem)

    def check_format(self, doc: Any, expected: str) -> None:
        if not isinstance(doc, dict):
            raise self.fail("$", f"expected a JSON object, got {type(doc).__name__}")
        fmt = doc.get("format")
        if fmt is None:
            raise self.fail("$.format", f"missing; expected \"{expected}\"")
        if fmt != expected:
            raise self.fail("$.format", f"unsupported format version {fmt!r}; this reader "
                                        f"understands \"{expected}\"")

    def obj(self, value: Any, path: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected an object, got {type(value).__name__}")
        return value

    def field(self, parent: dict, key: str, path: str) -> Any:
        if key not in parent:
            raise self.fail(f"{path}.{key}", "missing required field")
        return parent[key]

    def string(self, value: Any, path: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(path, "expected a non-empty string")
        return value

    def number(self, value: Any, path: str, positive: bool = False,
               non_negative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f"expected a number, got {json.dumps(value)[:40]}")
        v = float(value)
        if math.isnan(v):
            raise self.fail(path, "is NaN")
        if math.isinf(v):
            raise self.fail(path, "is infinite")
        if positive and v <= 0:
            raise self.fail(path, f"must be positive, got {v:g}")
        if non_negative and v < 0:
            raise self.fail(path, f"must not be negative, got {v:g}")
        return v

    def vector(self, value: Any, path: str, n: int, positive: bool = False) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != n:
            raise self.fail(path, f"expected a list of {n} numbers")
        return tuple(self.number(v, f"{path}[{i}]", positive=positive) for i, v in enumerate(value))

    def array(self, value: Any, path: str) -> list:
        if not isinstance(value, list):
            raise self.fail(path, f"expected a list, got {type(value).__name__}")
        return value
