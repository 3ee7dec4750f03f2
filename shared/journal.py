"""An append-only journal of the messages a service has handled, replayed on restart.

Every core is deterministic given its inputs (and its seed), so a service that writes
each input to its journal before handling it, and on restart hands the journal back to
its handlers before anything new, is in the state of a never-killed one: no exemplar,
reward history or random draw is lost on kill -9. A record is a 4-byte little-endian
length, then the message's type name and its codec bytes; each record is flushed to the
operating system before the message is handled (a killed process loses nothing written;
only a power cut could). A torn last record (killed mid-write) is dropped and cut off.
"""

from __future__ import annotations

import logging
import os
import struct
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from . import codec
from .keys import TOPICS

log = logging.getLogger("curiobot.journal")
_BY_NAME: dict[str, type] = {cls.__name__: cls for cls in TOPICS.values()}
_LEN = struct.Struct("<I")
GENERATION = b"#generation"
"""the name of a journal's first record when it is not the service's first journal."""


class Journal:
    def __init__(self, path: Path) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._good = self._scan()
        self._file: BinaryIO = open(path, "ab")  # noqa: SIM115 (open for the service's lifetime)
        if self._file.tell() != self._good:  # a torn record at the end: cut it off
            self._file.truncate(self._good)
            self._file.seek(self._good)
        self.written = 0
        """records appended by this process (to every generation)."""
        self.generation = 0
        """which journal of the service this is: a service that snapshots its whole state
        starts a new generation after each snapshot (``reset``), so the journal holds only
        what came since, and a restart replays only that."""
        self.count = 0
        """message records in this generation."""
        self.skip = 0
        """records at the start of this generation that ``messages`` leaves out (a snapshot
        holds them: it was taken before the new generation could be started)."""
        for rec in self._records():
            name, _, body = rec.partition(b"\0")
            if name == GENERATION and self.count == 0:
                self.generation = int.from_bytes(body, "little")
            else:
                self.count += 1
        self._lock = threading.Lock()

    def _scan(self) -> int:
        """The length of the journal's complete records."""
        return sum(len(rec) + _LEN.size for rec in self._records()) if self.path.exists() else 0

    def _records(self) -> Iterator[bytes]:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        at = 0
        while at + _LEN.size <= len(data):
            (n,) = _LEN.unpack_from(data, at)
            if at + _LEN.size + n > len(data):
                log.warning("%s: dropped a torn last record (%d bytes)", self.path, len(data) - at)
                return
            yield data[at + _LEN.size : at + _LEN.size + n]
            at += _LEN.size + n

    def messages(self) -> Iterator[object]:
        """The journal's messages, in order (a record journalled as it arrived and found
        malformed is skipped: it was dropped then too)."""
        seen = 0
        for rec in self._records():
            name, _, body = rec.partition(b"\0")
            if name == GENERATION:
                continue
            seen += 1
            if seen <= self.skip:
                continue
            try:
                yield codec.decode(_BY_NAME[name.decode()], body)
            except (codec.DecodeError, KeyError, UnicodeDecodeError):
                continue

    def append(self, msg: object) -> None:
        self.append_bytes(type(msg), codec.encode(msg))

    def append_bytes(self, cls: type, payload: bytes) -> None:
        """A message's codec bytes as they arrived (from any thread)."""
        rec = cls.__name__.encode() + b"\0" + payload
        with self._lock:
            try:
                self._file.write(_LEN.pack(len(rec)) + rec)
                self._file.flush()
            except OSError as exc:  # a full or read-only disk: keep the complete records only
                self._cut_back()
                exc.filename = exc.filename or str(self.path)
                raise
            self._good += _LEN.size + len(rec)
            self.written += 1
            self.count += 1

    def handled(self, appended_upto: int) -> int:
        """Records of this generation up to the one this process appended as its
        ``appended_upto``-th (its ``written`` then): the records a service that journals
        on arrival has handled, when that was the last it handled."""
        with self._lock:
            return self.count - (self.written - appended_upto)

    def reset(self, generation: int, keep_after: int | None = None) -> None:
        """Start generation ``generation``: call it right after a snapshot of the service's
        whole state that records the generation it covers and how many of its records.
        The new generation holds the records after the first ``keep_after`` (None: none;
        those a service journalling on arrival has not handled yet). The new file replaces
        the old by rename, so a kill leaves one or the other, whole."""
        rec = GENERATION + b"\0" + generation.to_bytes(8, "little")
        tmp = self.path.with_name(self.path.name + ".new")
        with self._lock:
            data = _LEN.pack(len(rec)) + rec
            tail = 0
            if keep_after is not None and keep_after < self.count:
                kept = [r for r in self._records() if not r.startswith(GENERATION + b"\0")][keep_after:]
                data += b"".join(_LEN.pack(len(r)) + r for r in kept)
                tail = len(kept)
            try:
                with open(tmp, "wb") as f:
                    f.write(data)
                    f.flush()
                    os.fsync(f.fileno())
                os.replace(tmp, self.path)
            except OSError as exc:
                tmp.unlink(missing_ok=True)
                exc.filename = str(self.path)
                raise
            self._file.close()
            self._file = open(self.path, "ab")  # noqa: SIM115 (open for the service's lifetime)
            self._good = len(data)
            self.generation, self.count, self.skip = generation, tail, 0

    def _cut_back(self) -> None:
        """After a failed write: the file back to its last complete record (a torn one would
        be cut on the next start anyway; better not to leave it)."""
        try:
            self._file = open(self.path, "r+b")  # noqa: SIM115 (the buffered writer holds unwritten bytes)
            self._file.truncate(self._good)
            self._file.seek(self._good)
        except OSError:
            pass

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
