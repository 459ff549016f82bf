"""FastWriter writes byte for byte the file mcap's own Writer writes, across chunk boundaries and flushes."""

from __future__ import annotations

import io
import random

import pytest
from mcap.writer import CompressionType, Writer

from hil.record.mcap_fast import FastWriter


def _write(cls, chunk_size: int, compression) -> bytes:
    rnd = random.Random(7)
    out = io.BytesIO()
    w = cls(out, chunk_size=chunk_size, compression=compression, enable_data_crcs=True)
    w.start("", "test")
    sid = w.register_schema("s", "jsonschema", b"{}")
    channels = [w.register_channel(f"/c{i}", "json", sid, {}) for i in range(3)]
    for k in range(3000):
        log = max(0, k * 1000 + rnd.randint(-5000, 5000))     # log times out of order now and then
        w.add_message(rnd.choice(channels), log, bytes(rnd.randrange(256) for _ in range(rnd.randint(0, 90))),
                      10**9 + k, sequence=rnd.choice((0, k)))
        if k % 700 == 0:
            w.flush()
    w.finish()
    return out.getvalue()


@pytest.mark.parametrize("chunk_size", (1024, 64 * 1024, 1024 * 1024))
@pytest.mark.parametrize("compression", (CompressionType.ZSTD, CompressionType.NONE))
def test_fast_writer_bytes_equal_mcap_writer(chunk_size, compression):
    plain = _write(Writer, chunk_size, compression)
    fast = _write(FastWriter, chunk_size, compression)
    assert len(plain) > 10_000
    assert fast == plain
