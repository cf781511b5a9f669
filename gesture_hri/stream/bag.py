"""rosbag2 bags (MCAP storage + metadata.yaml) read and written with `rosbags`, no rclpy.

Bags written here are regular rosbag2 bags (metadata version 9, CDR
serialisation, MCAP storage), so ``ros2 bag info`` / ``ros2 bag play`` read
them. Messages are rosbags message objects built from :func:`make_typestore`
types, or raw CDR bytes as a live subscription (``raw=True``) delivers them.
"""
import copy
import shutil
import struct
import time
from pathlib import Path
from typing import Any, Iterable, Iterator, NamedTuple

from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.typesys.store import Typestore

from gesture_hri.atomic_io import OutputInTheWay, atomic_output_dir, check_replaceable
from gesture_hri.stream.mcap_recovery import RecoveredBag, has_footer
from gesture_hri.stream.typestore import make_typestore
from gesture_hri.yaml_file import read_yaml

METADATA_FILE = "metadata.yaml"
WRITER_KEY = "gesture_hri.writer"
"""custom_data key that marks a bag as written by gesture_hri (what ``overwrite`` may replace)."""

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

    def __init__(self, path, *, typestore: Typestore | None = None, overwrite: bool = False,
                 atomic: bool = True, flush_interval_s: float | None = None, tool: str = "gesture_hri"):
        """``overwrite`` replaces an existing bag only if gesture_hri wrote it (:func:`is_our_bag`).

        ``atomic``: the bag is written into a hidden temporary sibling and renamed
        to ``path`` by :meth:`close` (an error or a kill leaves the old bag, or
        nothing; an error discards the new one). Otherwise it is written in place,
        and with ``flush_interval_s`` its data and metadata.yaml reach the disk at
        least that often (a killed writer's bag is recovered up to the last flush).
        """
        self.path = Path(path)
        self.typestore = typestore or make_typestore()
        self.overwrite, self.atomic, self.tool = overwrite, atomic, tool
        self.flush_interval_s = flush_interval_s
        check_bag_replaceable(self.path, overwrite)
        self._writer = None
        self._stage = None
        self._connections = {}
        self._counts = {}
        self._open = False
        self._last_flush = 0.0

    def open(self) -> "BagWriter":
        """Create the bag directory and its MCAP file (no-op when already open)."""
        if self._open:
            return self
        if self.atomic:
            self._stage = atomic_output_dir(self.path, is_ours=is_our_bag, overwrite=self.overwrite,
                                            what="rosbag2 bag")
            try:
                target = self._stage.__enter__()
            except OutputInTheWay as exc:
                raise BagError(str(exc)) from None
        else:
            check_bag_replaceable(self.path, self.overwrite)
            if self.path.exists():
                shutil.rmtree(self.path)  # a bag of ours (checked), replaced as asked
            target = self.path
        try:
            self._writer = Writer(target, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except WriterError as exc:
            self._discard()
            raise BagError(f"{self.path}: {exc}") from None
        self._writer.set_custom_data(WRITER_KEY, self.tool)
        self._open = True
        if self.flush_interval_s is not None:
            self.flush()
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
        if self.flush_interval_s is not None:
            self.flush()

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
        self.flush_if_due()

    def flush_if_due(self) -> None:
        """:meth:`flush` if ``flush_interval_s`` has passed since the last one (no-op without an interval)."""
        if self.flush_interval_s is not None and time.monotonic() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def flush(self) -> None:
        """Put what was written so far on disk: close the MCAP chunk, flush the file, rewrite metadata.yaml.

        A writer killed after this loses nothing of it: the bag reads (recovered)
        up to here. metadata.yaml is replaced atomically with the current counts.
        """
        self._last_flush = time.monotonic()
        storage = self._writer.storage  # rosbags' McapWriter (rosbags pinned in requirements.txt)
        if storage.chunk.msgs:
            storage.close_chunk()
        storage.bio.flush()
        # metadata.yaml as rosbags' Writer.close() writes it (atomically), from a copy whose
        # storage only lends its path: the real writer and its MCAP file stay open.
        shadow = copy.copy(self._writer)
        shadow.storage = _MetadataOnly(storage.path)
        shadow.close()

    def set_custom_data(self, key: str, value: str) -> None:
        """Store a string in the bag's metadata.yaml ``custom_data`` (before close)."""
        self._writer.set_custom_data(key, str(value))

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return dict(self._counts)

    def close(self) -> None:
        """Finish the MCAP file and write metadata.yaml (atomic: rename the bag into place)."""
        if not self._open:
            return
        self._open = False
        try:
            self._writer.close()
        except BaseException:
            self._discard()
            raise
        if self._stage is not None:
            stage, self._stage = self._stage, None
            try:
                stage.__exit__(None, None, None)
            except OutputInTheWay as exc:
                raise BagError(str(exc)) from None

    def _discard(self) -> None:
        """Drop an atomic bag being written (the old one at ``path`` stays)."""
        if self._writer is not None and self._writer.storage is not None:
            self._writer.abort()
        if self._stage is not None:
            stage, self._stage = self._stage, None
            try:
                stage.__exit__(BagError, BagError("discarded"), None)
            except BagError:
                pass

    def __enter__(self) -> "BagWriter":
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None and self.atomic:
            self._open = False
            self._discard()  # an incomplete bag never replaces the old one
        else:
            self.close()  # in place: what was written so far stays readable


class _MetadataOnly:
    """Stands in for rosbags' MCAP storage when only metadata.yaml is to be written."""

    def __init__(self, path: Path):
        self.path = path

    def close(self, version: int, metadata: str) -> None:
        pass


def is_our_bag(path) -> bool:
    """True for a rosbag2 directory that gesture_hri wrote: metadata.yaml with a ``gesture_hri.*``
    custom_data entry, and no files besides it and the MCAP files it lists."""
    path = Path(path)
    try:
        info = read_yaml(path / METADATA_FILE, BagError)["rosbag2_bagfile_information"]
        custom = info.get("custom_data") or {}
        files = {str(f) for f in info.get("relative_file_paths") or []}
    except (BagError, KeyError, TypeError, AttributeError):
        return False
    if not any(str(key).startswith("gesture_hri.") for key in custom):
        return False
    allowed = files | {METADATA_FILE, METADATA_FILE + ".tmp"}
    return all(p.name in allowed and p.is_file() and not p.is_symlink() for p in path.iterdir())


def check_bag_replaceable(path, overwrite: bool) -> None:
    """Raise BagError unless a bag may be written at ``path`` (absent, or ``overwrite`` and a bag of ours)."""
    path = Path(path)
    try:
        check_replaceable(path, is_our_bag, overwrite, "rosbag2 bag")
    except OutputInTheWay as exc:
        raise BagError(str(exc)) from None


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

    (A recovered bag, see :func:`bag_info`, yields its chunks in file order,
    each in timestamp order: the recording order.)

    ``topics`` restricts to those topic names (unknown names raise). With
    ``deserialize=False`` only the raw CDR bytes are returned.
    """
    typestore = typestore or make_typestore()
    with _BagReader(path) as bag:
        reader = bag.reader
        connections = reader.connections
        if topics is not None:
            wanted = set(topics)
            missing = wanted - {c.topic for c in connections}
            if missing:
                raise BagError(f"{bag.path}: no topic {', '.join(sorted(missing))} in bag")
            connections = [c for c in connections if c.topic in wanted]
        try:
            for connection, timestamp, data in reader.messages(connections=connections):
                message = typestore.deserialize_cdr(data, connection.msgtype) if deserialize else None
                yield BagMessage(connection.topic, connection.msgtype, timestamp, bytes(data), message)
        except _CORRUPTION_ERRORS as exc:
            raise BagError(f"{bag.path}: corrupt or truncated bag ({type(exc).__name__}: {exc})") from None


def bag_info(path) -> dict:
    """Summary of a bag: storage, start/end (ns), duration (s), per-topic type and count, custom_data.

    ``recovered`` is None for a finished bag; for one whose MCAP file has no
    footer (its writer was killed) it says how many messages were recovered
    and where the scan stopped.
    """
    with _BagReader(path) as bag:
        reader, info = bag.reader, bag.metadata
        topics = {}
        for connection in reader.connections:
            entry = topics.setdefault(connection.topic, {"type": connection.msgtype, "count": 0})
            entry["count"] += connection.msgcount
        recovered = None
        if bag.recovered:
            for entry in info.get("topics_with_message_count") or []:  # declared, none recovered
                meta = entry["topic_metadata"]
                topics.setdefault(meta["name"], {"type": meta["type"], "count": 0})
            start_ns = reader.start_time or 0
            duration_ns = (reader.end_time - start_ns) if reader.message_count else 0
            recovered = {"messages": reader.message_count, "stopped": "; ".join(reader.stop_reasons)}
        else:
            start_ns = int(info["starting_time"]["nanoseconds_since_epoch"]) if reader.message_count else 0
            duration_ns = int(info["duration"]["nanoseconds"]) if reader.message_count else 0
        return {
            "path": str(bag.path),
            "storage": info["storage_identifier"],
            "start_ns": start_ns,
            "end_ns": start_ns + duration_ns,
            "duration_s": duration_ns / 1e9,
            "message_count": reader.message_count,
            "topics": topics,
            "custom_data": dict(info.get("custom_data") or {}),
            "recovered": recovered,
        }


class _BagReader:
    """A rosbags Reader whose open errors become :class:`BagError`; an unfinished MCAP bag (no footer)
    is read by :class:`RecoveredBag` instead (``recovered`` True)."""

    def __init__(self, path):
        path = Path(path)
        if path.is_file() and path.suffix == ".mcap":
            path = path.parent
        self.path = path
        if not path.exists():
            raise BagError(f"{path}: no such bag")
        if not (path / METADATA_FILE).is_file():
            raise BagError(f"{path}: not a rosbag2 bag (no {METADATA_FILE})")
        self.recovered, self.metadata = False, None
        info = read_yaml(path / METADATA_FILE, BagError, "bag metadata file")
        if not isinstance(info, dict) or not isinstance(info.get("rosbag2_bagfile_information"), dict):
            raise BagError(f"{path / METADATA_FILE}: no rosbag2_bagfile_information mapping (empty, or not a "
                           f"rosbag2 bag's metadata)")
        try:
            self.metadata = info["rosbag2_bagfile_information"]
            self.reader = Reader(path)
            self.reader.open()
        except _CORRUPTION_ERRORS + (TypeError,) as exc:
            unfinished = self._unfinished_mcap_files()
            if not unfinished:
                raise BagError(f"{path}: corrupt or truncated bag ({type(exc).__name__}: {exc})") from None
            try:
                self.reader = RecoveredBag(unfinished)
            except _CORRUPTION_ERRORS as exc2:
                raise BagError(f"{path}: corrupt or truncated bag ({type(exc2).__name__}: {exc2})") from None
            self.recovered = True

    def _unfinished_mcap_files(self) -> list[Path] | None:
        """The bag's MCAP files when metadata.yaml is readable and one of them has no footer."""
        try:
            if self.metadata.get("storage_identifier") != "mcap":
                return None
            files = [self.path / str(f) for f in self.metadata["relative_file_paths"]]
            if files and all(f.is_file() for f in files) and not all(has_footer(f) for f in files):
                return files
        except (AttributeError, KeyError, TypeError, OSError):
            pass
        return None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self.recovered:
            self.reader.close()
