"""rosbag2 bags (MCAP storage + metadata.yaml) read and written with `rosbags`, no rclpy.

Bags written here are regular rosbag2 bags (metadata version 9, CDR
serialisation, MCAP storage), so ``ros2 bag info`` / ``ros2 bag play`` read
them. Messages are rosbags message objects built from :func:`make_typestore`
types, or raw CDR bytes as a live subscription (``raw=True``) delivers them.
"""
import shutil
import struct
from pathlib import Path
from typing import Any, Iterable, Iterator, NamedTuple

import yaml

from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.typesys.store import Typestore

from gesture_hri.stream.typestore import make_typestore

METADATA_FILE = "metadata.yaml"

# What rosbags raises on damaged MCAP files or CDR payloads.
_CORRUPTION_ERRORS = (ReaderError, EOFError, ValueError, IndexError, KeyError, OverflowError, struct.error)


class BagError(RuntimeError):
    """A bag could not be written or read (path named in the message)."""


class BagMessage(NamedTuple):
    """One message read from a bag."""

    topic: str
    msgtype: str
    timestamp: int
    """Bag (receive) timestamp in nanoseconds."""
    data: bytes
    """The message's CDR bytes, as stored."""
    message: Any
    """The deserialised rosbags message object (None when not deserialised)."""


class BagWriter:
    """Context manager that writes a rosbag2 MCAP bag.

    >>> with BagWriter("out_bag") as bag:
    ...     bag.add_topic("/glove/raw", "gesture_hri_msgs/msg/GloveFrame")
    ...     bag.write("/glove/raw", stamp_ns, msg_or_cdr_bytes)
    """

    def __init__(self, path, *, typestore: Typestore | None = None, overwrite: bool = False):
        self.path = Path(path)
        self.typestore = typestore or make_typestore()
        if self.path.exists():
            if not overwrite:
                raise BagError(f"{self.path}: exists already (choose overwrite to replace it)")
            _remove_bag_dir(self.path)
        self._writer = Writer(self.path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
        self._connections = {}
        self._counts = {}
        self._open = False

    def open(self) -> "BagWriter":
        """Create the bag directory and its MCAP file (no-op when already open)."""
        if self._open:
            return self
        try:
            self._writer.open()
        except WriterError as exc:
            raise BagError(f"{self.path}: {exc}") from None
        self._open = True
        return self

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Declare ``topic`` with message type ``msgtype`` (e.g. ``geometry_msgs/msg/PoseStamped``)."""
        if not self._open:
            raise BagError(f"{self.path}: add_topic before open()")
        if topic in self._connections:
            known = self._connections[topic].msgtype
            if known != msgtype:
                raise BagError(f"{self.path}: topic {topic} already added with type {known}, not {msgtype}")
            return
        if msgtype not in self.typestore.types:
            raise BagError(f"{self.path}: unknown message type {msgtype!r} for topic {topic}")
        self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=self.typestore)
        self._counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, message) -> None:
        """Write one message at bag time ``timestamp_ns``.

        ``message`` is a rosbags message object of the topic's type, or its
        CDR bytes (``bytes``/``bytearray``/``memoryview``), written as is.
        """
        connection = self._connections.get(topic)
        if connection is None:
            raise BagError(f"{self.path}: topic {topic} was not added (call add_topic first)")
        if isinstance(message, (bytes, bytearray, memoryview)):
            data = bytes(message)
        else:
            msgtype = getattr(message, "__msgtype__", None)
            if msgtype != connection.msgtype:
                raise BagError(
                    f"{self.path}: topic {topic} has type {connection.msgtype}, "
                    f"got a {msgtype or type(message).__name__}"
                )
            data = self.typestore.serialize_cdr(message, connection.msgtype)
        self._writer.write(connection, int(timestamp_ns), data)
        self._counts[topic] += 1

    def set_custom_data(self, key: str, value: str) -> None:
        """Store a string in the bag's metadata.yaml ``custom_data`` (before close)."""
        self._writer.set_custom_data(key, str(value))

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return dict(self._counts)

    def close(self) -> None:
        """Finish the MCAP file and write metadata.yaml."""
        if self._open:
            self._open = False
            self._writer.close()

    def __enter__(self) -> "BagWriter":
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> None:
        # Close even on error: what was written so far stays readable.
        self.close()


def open_writer(path, topics: dict[str, str] | None = None, **kwargs) -> BagWriter:
    """Open a :class:`BagWriter` on ``path`` with ``topics`` ({name: msgtype}) already added."""
    writer = BagWriter(path, **kwargs).open()
    for topic, msgtype in (topics or {}).items():
        writer.add_topic(topic, msgtype)
    return writer


def read_messages(
    path,
    topics: Iterable[str] | None = None,
    *,
    deserialize: bool = True,
    typestore: Typestore | None = None,
) -> Iterator[BagMessage]:
    """Iterate over the messages of the bag at ``path`` in timestamp order.

    ``topics`` restricts to those topic names (unknown names raise). With
    ``deserialize=False`` only the raw CDR bytes are returned.
    """
    typestore = typestore or make_typestore()
    with _BagReader(path) as reader:
        connections = reader.connections
        if topics is not None:
            wanted = set(topics)
            missing = wanted - {c.topic for c in connections}
            if missing:
                raise BagError(f"{reader.path}: no topic {', '.join(sorted(missing))} in bag")
            connections = [c for c in connections if c.topic in wanted]
        try:
            for connection, timestamp, data in reader.messages(connections=connections):
                message = typestore.deserialize_cdr(data, connection.msgtype) if deserialize else None
                yield BagMessage(connection.topic, connection.msgtype, timestamp, bytes(data), message)
        except _CORRUPTION_ERRORS as exc:
            raise BagError(f"{reader.path}: corrupt or truncated bag ({type(exc).__name__}: {exc})") from None


def bag_info(path) -> dict:
    """Summary of a bag: storage, start/end (ns), duration (s), per-topic type and count, custom_data."""
    with _BagReader(path) as reader:
        topics = {}
        for connection in reader.connections:
            entry = topics.setdefault(connection.topic, {"type": connection.msgtype, "count": 0})
            entry["count"] += connection.msgcount
        info = yaml.safe_load((Path(reader.path) / METADATA_FILE).read_text())["rosbag2_bagfile_information"]
        start_ns = int(info["starting_time"]["nanoseconds_since_epoch"]) if reader.message_count else 0
        duration_ns = int(info["duration"]["nanoseconds"]) if reader.message_count else 0
        return {
            "path": str(reader.path),
            "storage": info["storage_identifier"],
            "start_ns": start_ns,
            "end_ns": start_ns + duration_ns,
            "duration_s": duration_ns / 1e9,
            "message_count": reader.message_count,
            "topics": topics,
            "custom_data": dict(info.get("custom_data") or {}),
        }


class _BagReader:
    """A rosbags Reader whose open errors become :class:`BagError`."""

    def __init__(self, path):
        path = Path(path)
        if path.is_file() and path.suffix == ".mcap":
            path = path.parent
        self.path = path
        if not path.exists():
            raise BagError(f"{path}: no such bag")
        if not (path / METADATA_FILE).is_file():
            raise BagError(f"{path}: not a rosbag2 bag (no {METADATA_FILE})")
        try:
            self.reader = Reader(path)
            self.reader.open()
        except _CORRUPTION_ERRORS as exc:
            raise BagError(f"{path}: corrupt or truncated bag ({type(exc).__name__}: {exc})") from None

    def __enter__(self):
        return self.reader

    def __exit__(self, exc_type, exc, tb) -> None:
        self.reader.close()



def _remove_bag_dir(path: Path) -> None:
    """Delete an existing bag directory, refusing anything that does not look like one."""
    if not path.is_dir() or not (path / METADATA_FILE).is_file() and not any(path.glob("*.mcap")):
        raise BagError(f"{path}: exists and is not a rosbag2 bag; not overwriting")
    shutil.rmtree(path)
