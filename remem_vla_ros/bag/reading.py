# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Opening rosbag2 recordings through rosbags, and finding them on disk.

rosbags reads bag directories (metadata.yaml versions 1-9, i.e. everything Humble to Jazzy
writes) of both storage plugins, and bare .mcap / .db3 files without metadata.yaml. Every
failure becomes one BagError naming the bag (and the topic when there is one).
"""
from __future__ import annotations

import hashlib
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

BAG_SUFFIXES = ('.mcap', '.db3')
_TYPESTORE = None


class BagError(RuntimeError):
    """A bag cannot be converted; the message names the bag and, where known, the topic."""


def typestore():
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def find_bags(paths: list[str | Path]) -> list[Path]:
    """Expand the command line: bag directories, .mcap/.db3 files, or folders holding them.

    A directory with metadata.yaml is one bag (its storage files are not separate bags); other
    directories are searched recursively. The result is sorted and duplicate-free.
    """
    found: list[Path] = []

    def visit(path: Path, explicit: bool) -> None:
        if path.is_file():
            if path.suffix in BAG_SUFFIXES and not (path.parent / 'metadata.yaml').exists():
                found.append(path)
            elif explicit and path.suffix in BAG_SUFFIXES:
                found.append(path.parent)
            elif explicit:
                raise BagError(f'{path}: not a bag (expected a directory with metadata.yaml, '
                               f'or a .mcap or .db3 file)')
        elif path.is_dir():
            if (path / 'metadata.yaml').exists():
                found.append(path)
            else:
                for child in sorted(path.iterdir()):
                    visit(child, explicit=False)
        else:
            raise BagError(f'{path}: no such file or directory')

    for p in paths:
        visit(Path(p), explicit=True)
    unique = sorted({p.resolve() for p in found})
    return unique


def bag_sha256(path: Path) -> str:
    """sha256 over a bag's files (name and content, sorted), so a dataset names its sources."""
    digest = hashlib.sha256()
    files = sorted(p for p in path.rglob('*') if p.is_file()) if path.is_dir() else [path]
    for file in files:
        digest.update(str(file.relative_to(path) if path.is_dir() else file.name).encode())
        with open(file, 'rb') as f:
            for block in iter(lambda: f.read(1 << 20), b''):
                digest.update(block)
    return digest.hexdigest()


def header_stamp_ns(raw: bytes | memoryview) -> int:
    """The std_msgs/Header stamp at the start of a CDR message, without deserialising it.

    Image, CompressedImage and JointState all begin with a Header, whose stamp (int32 sec,
    uint32 nanosec) follows the 4-byte CDR encapsulation header; byte 1 gives the endianness.
    Reading 8 bytes instead of deserialising a whole image keeps the indexing pass I/O-bound.
    """
    little = raw[1] & 1
    sec, nanosec = struct.unpack_from('<iI' if little else '>iI', raw, 4)
    return sec * 1_000_000_000 + nanosec


class Bag:
    """One open recording: its topics and a stream of raw messages."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        try:
            self._reader = Reader(self.path)
            self._reader.open()
        except Exception as error:  # rosbags raises several types for unreadable bags
            raise BagError(f'{self.path}: cannot open bag: {error}') from None
        self.topics: dict[str, str] = {c.topic: c.msgtype for c in self._reader.connections}

    def __enter__(self) -> Bag:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        try:
            self._reader.close()
        except Exception:  # closing a corrupt bag must not mask the error that got us here
            pass

    def require(self, topic: str, what: str) -> str:
        """The message type on ``topic``; a missing topic is an error naming what it was for."""
        if topic not in self.topics:
            raise BagError(f'{self.path}: topic {topic} ({what}) is not in the bag; it has '
                           f'{sorted(self.topics)}. Map it with the profile or the CLI.')
        return self.topics[topic]

    def messages(self, topics: list[str]) -> Iterator[tuple[str, int, bytes]]:
        """(topic, receive time ns, raw CDR) in the bag's time order."""
        connections = [c for c in self._reader.connections if c.topic in topics]
        current = None
        try:
            for connection, timestamp, raw in self._reader.messages(connections=connections):
                current = connection.topic
                yield connection.topic, timestamp, raw
        except BagError:
            raise
        except Exception as error:
            where = f' topic {current}' if current else ''
            raise BagError(f'{self.path}:{where} the bag is corrupt or truncated: '
                           f'{type(error).__name__}: {error}') from None

    def deserialize(self, raw: bytes, msgtype: str, topic: str) -> Any:
        try:
            return typestore().deserialize_cdr(raw, msgtype)
        except Exception as error:
            raise BagError(f'{self.path}: topic {topic}: cannot deserialise {msgtype}: '
                           f'{error}') from None
