"""mcap's Writer with a lean ``add_message``: one struct pack per message instead of a record object.

A session records about eleven messages per control period; mcap's own add_message builds a Message
dataclass and writes it field by field through a RecordBuilder (most of the recorder's time). This
subclass writes the same bytes (opcode, length, channel id, sequence, log and publish time, data),
keeps the same chunk index (each channel's message index packed in one go too), statistics and
chunk-size rule, so the file is byte for byte what the
plain Writer makes (tests/hil/record/test_mcap_fast.py). It uses the Writer's private state, so it
checks that state is there and otherwise is the plain Writer.
"""

from __future__ import annotations

import struct
from itertools import chain

from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import Writer

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")     # opcode, record length, channel, sequence, log, publish time
_MESSAGE_FIXED = 2 + 4 + 8 + 8               # the record's length without its data


def _widen(span, first: bool, log_time: int) -> None:
    """The file's or the chunk's message start and end time, taking in one more message (as mcap does)."""
    if first or log_time < span.message_start_time:
        span.message_start_time = log_time
    if log_time > span.message_end_time:
        span.message_end_time = log_time


class _PackedIndex(MessageIndex):
    """A chunk's message index for one channel, written in one pack (mcap writes 16 bytes at a time)."""

    def write(self, stream) -> None:
        n = len(self.records)
        stream.write(struct.pack(f"<BQHI{2 * n}Q", Opcode.MESSAGE_INDEX, 2 + 4 + 16 * n, self.channel_id, 16 * n,
                                 *chain.from_iterable(self.records)))


class FastWriter(Writer):
    """``mcap.writer.Writer`` whose ``add_message`` packs each record in one go (same file bytes)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        builder = getattr(self, "_Writer__chunk_builder", None)
        self._lean = (builder is not None and hasattr(self, "_Writer__statistics")
                      and hasattr(self, "_Writer__chunk_size") and hasattr(self, "_Writer__finalize_chunk")
                      and hasattr(getattr(builder, "record_writer", None), "_buffer"))

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0):
        if not self._lean:
            return super().add_message(channel_id, log_time, data, publish_time, sequence)
        stats = self._Writer__statistics
        _widen(stats, stats.message_count == 0, log_time)
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        chunk = self._Writer__chunk_builder
        _widen(chunk, chunk.num_messages == 0, log_time)
        buf = chunk.record_writer._buffer
        offset = buf.tell()
        index = chunk.message_indices.get(channel_id)
        if index is None:
            index = chunk.message_indices[channel_id] = _PackedIndex(channel_id=channel_id, records=[])
        index.records.append((log_time, offset))
        chunk.num_messages += 1
        buf.write(_MESSAGE_HEAD.pack(Opcode.MESSAGE, _MESSAGE_FIXED + len(data), channel_id, sequence,
                                     log_time, publish_time))
        buf.write(data)
        if offset + 9 + _MESSAGE_FIXED + len(data) > self._Writer__chunk_size:
            self._Writer__finalize_chunk()


__all__ = ["FastWriter"]
