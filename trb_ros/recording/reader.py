"""
Reading an MCAP recording back, finished or cut.

The complete chunks of a cut file are recovered; a chunk whose CRC or records do not check
is named and left out.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import io
import json
from pathlib import Path


from .errors import RecordingError

__all__ = ['read_messages', 'RecordedMessage', 'RecordedFile']


@dataclass
class RecordedMessage:
    topic: str
    type_name: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    qos: str


@dataclass
class RecordedFile:
    """
    Every message of a file (log-time order), its metadata records and what was wrong.

    ``truncated``: the file was not finished (a killed writer); ``corrupt``: one line per
    chunk whose CRC or records did not check (its messages are left out, the others kept).
    """

    path: Path
    messages: list
    metadata: dict
    truncated: bool
    problem: str = ''
    corrupt: list = field(default_factory=list)

    def parameter_snapshot(self) -> dict:
        """
        Give the ``trb_parameters`` metadata record: the node's parameters at the file's start.

        ``{}`` when the file has none; RecordingError (one line) when it is not a JSON object
        (a crafted file), so that no reader of it fails with a traceback.
        """
        if 'trb_parameters' not in self.metadata:
            return {}
        try:
            snap = json.loads(self.metadata['trb_parameters'].get('json', ''))
        except (ValueError, RecursionError):
            snap = None
        if not isinstance(snap, dict):
            raise RecordingError(f'{self.path}: its trb_parameters record is not a JSON object '
                                 "of the node's parameters")
        return snap

    def topics(self):
        out = {}
        for m in self.messages:
            out.setdefault(m.topic, (m.type_name, m.qos))
        return out


def _message(channels, schemas, rec):
    ch = channels.get(rec.channel_id)
    if ch is None:
        return None
    sc = schemas.get(ch.schema_id)
    return RecordedMessage(ch.topic, sc.name if sc else '', rec.data, rec.log_time,
                           rec.publish_time, ch.metadata.get('offered_qos_profiles', ''))


def _data_section_crc_problem(path) -> str:
    """Check the summary and data-section CRCs of a finished file ('' when they match)."""
    import struct
    import zlib
    size = path.stat().st_size
    with open(path, 'rb') as fh:
        fh.seek(size - 8 - 29)                  # footer record (29 B), then the magic (8 B)
        footer = fh.read(29)
        summary_start = struct.unpack('<Q', footer[9:17])[0] if footer[0:1] == b'\x02' else 0
        if summary_start < 13:
            return ''
        summary_crc = struct.unpack('<I', footer[25:29])[0]
        if summary_crc:                         # summary section up to that field
            fh.seek(summary_start)
            if zlib.crc32(fh.read(size - 12 - summary_start)) != summary_crc:
                return 'summary section: CRC mismatch (damaged index or statistics)'
        fh.seek(summary_start - 4)
        stored = struct.unpack('<I', fh.read(4))[0]
        if stored == 0:
            return ''                           # written without data CRCs
        fh.seek(0)
        crc, left = 0, summary_start - 13       # the data section ends before DataEnd
        while left > 0:
            block = fh.read(min(left, 1 << 20))
            if not block:
                break
            crc = zlib.crc32(block, crc)
            left -= len(block)
    return '' if crc == stored else ('data section: CRC mismatch (a damaged byte outside the '
                                     'chunks, e.g. in a metadata record)')


def read_messages(path) -> RecordedFile:
    """
    Read a recording, checking every CRC; a cut file yields its complete chunks.

    A finished file is read chunk by chunk from its summary: a chunk whose CRC does not
    match (a bit flip) is reported in ``corrupt`` and left out, the others are read.  A file
    without a usable summary (cut) is read as a stream up to its first broken record
    (``truncated``).  Raises RecordingError for a missing file, one that is not MCAP, or one
    with no readable message.
    """
    from mcap.exceptions import EndOfFile
    from mcap.reader import SeekingReader
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
    p = Path(path)
    if not p.exists():
        raise RecordingError(f'{p}: no such file')
    if p.is_dir():
        raise RecordingError(f'{p}: is a directory, not an .mcap file')
    with open(p, 'rb') as fh:
        magic = fh.read(8)
    if magic != b'\x89MCAP0\r\n':
        raise RecordingError(f'{p}: not an MCAP file')
    summary = None
    try:
        with open(p, 'rb') as fh:
            summary = SeekingReader(fh, validate_crcs=True).get_summary()
    except Exception:                     # noqa: BLE001 - no footer: a cut or damaged file
        summary = None
    if summary is not None and summary.chunk_indexes:
        msgs, meta, corrupt = [], {}, []
        with open(p, 'rb') as fh:
            for ci in summary.chunk_indexes:
                got = []
                try:
                    fh.seek(ci.chunk_start_offset)
                    data = fh.read(ci.chunk_length)
                    for rec in StreamReader(io.BytesIO(data), skip_magic=True,
                                            validate_crcs=True).records:
                        if isinstance(rec, Message):
                            m = _message(summary.channels, summary.schemas, rec)
                            if m is not None:
                                got.append(m)
                except EndOfFile:
                    msgs.extend(got)              # the chunk ended: all of it was read
                except Exception as e:    # noqa: BLE001 - a damaged chunk: report, go on
                    corrupt.append(f'chunk at byte {ci.chunk_start_offset}: '
                                   f'{type(e).__name__}: {e}'.splitlines()[0][:200])
            try:
                fh.seek(0)
                for m in SeekingReader(fh).iter_metadata():
                    meta[m.name] = dict(m.metadata)
            except Exception as e:        # noqa: BLE001
                corrupt.append(f'metadata: {type(e).__name__}: {e}'.splitlines()[0][:200])
        bad_data = _data_section_crc_problem(p)
        if bad_data:
            corrupt.append(bad_data)
        if not msgs:
            raise RecordingError(f'{p}: no readable message' +
                                 (f' ({corrupt[0]})' if corrupt else ''))
        msgs.sort(key=lambda m: m.log_time_ns)
        return RecordedFile(p, msgs, meta, truncated=False, corrupt=corrupt)
    schemas, channels, msgs, meta, problem = {}, {}, [], {}, ''
    try:
        with open(p, 'rb') as fh:
            for rec in StreamReader(fh, validate_crcs=True).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    m = _message(channels, schemas, rec)
                    if m is not None:
                        msgs.append(m)
                elif isinstance(rec, Metadata):
                    meta[rec.name] = dict(rec.metadata)
    except Exception as e:                # noqa: BLE001 - a cut file ends in a broken record
        problem = f'{type(e).__name__}: {e}'.splitlines()[0][:200]
    msgs.sort(key=lambda m: m.log_time_ns)
    if not msgs:
        raise RecordingError(f'{p}: truncated before its first complete chunk; no message can '
                             f'be recovered ({problem or "no data"})')
    return RecordedFile(p, msgs, meta, truncated=True, problem=problem)
