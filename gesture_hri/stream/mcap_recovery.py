"""Reading an MCAP file whose writer never finished it (killed, crashed): no footer, no summary.

The file is read record by record from the start; every complete record counts,
the first incomplete or unreadable one ends the scan (what follows it is lost).
A chunk counts only whole: its messages are returned in log-time order, chunks
in file order. Used by :mod:`gesture_hri.stream.bag` when a bag's MCAP file has
no valid footer.
"""
import struct
from io import BytesIO
from pathlib import Path
from typing import BinaryIO, Iterator, NamedTuple

from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.storage_mcap import decompress

MAGIC = b"\x89MCAP0\r\n"
FOOTER_LENGTH = 37  # footer record: opcode, length 20, summary start, summary offset start, crc; then the magic
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_RECORD_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")


class RecoveredConnection(NamedTuple):
    """A channel of a recovered file, with the number of its messages recovered."""

    id: int
    topic: str
    msgtype: str
    msgcount: int


def has_footer(path) -> bool:
    """True when the MCAP file at ``path`` ends with a footer record and the closing magic."""
    path = Path(path)
    if path.stat().st_size < 2 * len(MAGIC) + FOOTER_LENGTH:
        return False
    with path.open("rb") as f:
        f.seek(-(FOOTER_LENGTH + len(MAGIC)), 2)
        tail = f.read()
    return tail[-len(MAGIC):] == MAGIC and tail[:9] == _RECORD_HEAD.pack(OP_FOOTER, 20)


class McapScan:
    """One pass over the complete records of an unfinished MCAP file.

    Iterating yields ``(channel_id, log_time_ns, data)`` per message; ``channels``
    ({id: (topic, msgtype)}) fills as channel records are met, and after the pass
    ``stop_reason`` says why it ended and ``complete_bytes`` how far it read.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.schemas: dict[int, str] = {}
        self.channels: dict[int, tuple[str, str]] = {}
        self.stop_reason = ""
        self.complete_bytes = 0

    def __iter__(self) -> Iterator[tuple[int, int, bytes]]:
        with self.path.open("rb") as f:
            magic = f.read(len(MAGIC))
            if magic != MAGIC:
                raise ReaderError(f"{self.path.name} is empty: its writer never flushed anything" if not magic
                                  else f"{self.path.name} is not an MCAP file (bad magic)")
            self.complete_bytes = len(MAGIC)
            while True:
                record = _read_record(f)
                if record is None:
                    size = self.path.stat().st_size
                    self.stop_reason = "end of the file" if size == self.complete_bytes else \
                        f"the file ends inside a record ({size - self.complete_bytes} bytes lost)"
                    return
                op, body = record
                if op == OP_FOOTER:
                    self.stop_reason = "footer"
                    return
                try:
                    messages = list(self._records(op, body))
                except (ReaderError, struct.error, UnicodeDecodeError, ValueError) as exc:
                    self.stop_reason = f"unreadable record at byte {self.complete_bytes} ({exc})"
                    return
                self.complete_bytes = f.tell()
                yield from messages

    def _records(self, op: int, body: bytes) -> Iterator[tuple[int, int, bytes]]:
        if op == OP_SCHEMA:
            rec = BytesIO(body)
            (schema_id,) = struct.unpack("<H", _exact(rec, 2))
            self.schemas[schema_id] = _string(rec)
        elif op == OP_CHANNEL:
            rec = BytesIO(body)
            channel_id, schema_id = struct.unpack("<HH", _exact(rec, 4))
            topic = _string(rec)
            msgtype = self.schemas.get(schema_id)
            if msgtype is None:
                raise ReaderError(f"channel {channel_id} ({topic}) names unknown schema {schema_id}")
            self.channels[channel_id] = (topic, msgtype)
        elif op == OP_MESSAGE:
            channel_id, _, log_time, _ = _MESSAGE_HEAD.unpack_from(body)
            if channel_id not in self.channels:
                raise ReaderError(f"message on unknown channel {channel_id}")
            yield channel_id, log_time, body[_MESSAGE_HEAD.size:]
        elif op == OP_CHUNK:
            rec = BytesIO(body)
            _, _, size, crc = _CHUNK_HEAD.unpack(_exact(rec, _CHUNK_HEAD.size))
            compression = _string(rec)
            (compressed_size,) = struct.unpack("<Q", _exact(rec, 8))
            inner = BytesIO(decompress(_exact(rec, compressed_size), compression, size, crc))
            messages = []
            while inner.tell() < size:
                record = _read_record(inner)
                if record is None:
                    raise ReaderError("truncated record inside a chunk")
                if record[0] == OP_CHUNK:
                    raise ReaderError("nested chunk")
                messages.extend(self._records(*record))
            yield from sorted(messages, key=lambda m: m[1])


def _read_record(f: BinaryIO) -> tuple[int, bytes] | None:
    """(opcode, body) of the next record, or None when the file ends inside (or right before) it."""
    head = f.read(_RECORD_HEAD.size)
    if len(head) < _RECORD_HEAD.size:
        return None
    op, length = _RECORD_HEAD.unpack(head)
    body = f.read(length)
    return (op, body) if len(body) == length else None


def _exact(rec: BytesIO, n: int) -> bytes:
    data = rec.read(n)
    if len(data) != n:
        raise ReaderError("record shorter than its fields")
    return data


def _string(rec: BytesIO) -> str:
    (n,) = struct.unpack("<I", _exact(rec, 4))
    return _exact(rec, n).decode()


class RecoveredBag:
    """The messages recoverable from a bag's unfinished MCAP files, with rosbags Reader-like attributes."""

    def __init__(self, files):
        self.files = [Path(f) for f in files]
        counts: dict[tuple[int, int], int] = {}
        channels: dict[tuple[int, int], tuple[str, str]] = {}
        self.start_time, self.end_time, self.message_count = None, None, 0
        self.stop_reasons = []
        for k, path in enumerate(self.files):
            scan = McapScan(path)
            for channel_id, stamp, _ in scan:
                counts[k, channel_id] = counts.get((k, channel_id), 0) + 1
                self.message_count += 1
                self.start_time = stamp if self.start_time is None else min(stamp, self.start_time)
                self.end_time = stamp if self.end_time is None else max(stamp, self.end_time)
            channels.update({(k, c): v for c, v in scan.channels.items()})
            self.stop_reasons.append(scan.stop_reason)
        self.connections = [RecoveredConnection(n, topic, msgtype, counts.get(key, 0))
                            for n, (key, (topic, msgtype)) in enumerate(sorted(channels.items()))]
        self._keys = {n: key for n, key in enumerate(sorted(channels))}

    def messages(self, connections=None) -> Iterator[tuple[RecoveredConnection, int, bytes]]:
        """(connection, log time ns, CDR bytes) of every recovered message (of ``connections``)."""
        wanted = {c.id for c in (connections if connections is not None else self.connections)}
        by_key = {self._keys[c.id]: c for c in self.connections if c.id in wanted}
        for k, path in enumerate(self.files):
            for channel_id, stamp, data in McapScan(path):
                connection = by_key.get((k, channel_id))
                if connection is not None:
                    yield connection, stamp, data
