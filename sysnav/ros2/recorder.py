"""Every topic of a run as a rosbag2 MCAP file, which ``ros2 bag play`` and Foxglove read.

Messages are stored as rosbag2 stores them: CDR bytes from rclpy's own serialiser, under a
``ros2msg`` schema holding the type's definition with every type it uses, read from the
``.msg`` files the message packages install (``<prefix>/share/<package>/msg``).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from mcap.writer import CompressionType, Writer
from rclpy.serialization import serialize_message

_BUILTIN = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
            "int32", "uint32", "int64", "uint64", "string", "wstring"}
_RULE = "=" * 80


def _msg_file(full: str) -> Path:
    pkg, _, name = full.split("/")
    for root in dict.fromkeys([sys.prefix, sys.base_prefix]):
        path = Path(root) / "share" / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path
    raise FileNotFoundError(f"no definition of {full} under {sys.prefix}/share")


def _used_types(text: str, pkg: str) -> list[str]:
    """The message types a definition's fields use, as ``pkg/msg/Type``."""
    out = []
    for line in text.splitlines():
        tokens = line.split("#", 1)[0].split()
        if len(tokens) < 2:
            continue
        base = re.sub(r"(\[[^\]]*\])$", "", tokens[0])
        base = re.sub(r"<=\d+$", "", base)
        if base in _BUILTIN:
            continue
        owner, _, name = base.rpartition("/")
        out.append(f"{owner.split('/')[0] if owner else pkg}/msg/{name}")
    return out


def definition(full: str) -> str:
    """The ros2msg schema of ``pkg/msg/Type``: its own text, then each type it uses once."""
    text = _msg_file(full).read_text()
    parts, seen, todo = [text.strip()], {full}, _used_types(text, full.split("/")[0])
    while todo:
        dep = todo.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_text = _msg_file(dep).read_text()
        parts.append(f"{_RULE}\nMSG: {dep}\n{dep_text.strip()}")
        todo += _used_types(dep_text, dep.split("/")[0])
    return "\n".join(parts) + "\n"


def type_name(msg) -> str:
    cls = type(msg)
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


class BagRecorder:
    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(path, "wb")
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="sysnav")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}

    def write(self, topic: str, msg, t: float) -> None:
        if topic not in self._channels:
            kind = type_name(msg)
            if kind not in self._schemas:
                self._schemas[kind] = self._writer.register_schema(
                    kind, "ros2msg", definition(kind).encode())
            self._channels[topic] = self._writer.register_channel(
                topic, "cdr", self._schemas[kind])
        ns = int(round(t * 1e9))
        self._writer.add_message(self._channels[topic], log_time=ns, publish_time=ns,
                                 data=serialize_message(msg),
                                 sequence=self.counts.get(topic, 0))
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def close(self) -> None:
        if self._file.closed:
            return
        self._writer.finish()
        self._file.close()
