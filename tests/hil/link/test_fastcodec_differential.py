"""The precompiled hot-message codec against pymavlink over random messages: same bytes packed, same messages parsed."""

from __future__ import annotations

import math
import struct

from hypothesis import given, settings, strategies as st

from hil import dialect
from hil.fastcodec import HOT_MESSAGES, HotCodec, LayoutError, derive
from hil.protocol import FrameDecoder, FrameEncoder

MOD = dialect.load()
CODEC = HotCodec(MOD)
CLASSES = {cls.msgname: cls for cls in MOD.mavlink_map.values()}
SETTINGS = settings(max_examples=100, deadline=None)

_INT_RANGE = {"uint8_t": (0, 2**8 - 1), "int8_t": (-2**7, 2**7 - 1), "uint16_t": (0, 2**16 - 1),
              "int16_t": (-2**15, 2**15 - 1), "uint32_t": (0, 2**32 - 1), "int32_t": (-2**31, 2**31 - 1)}


def _scalar(ctype: str):
    if ctype == "float":      # any float32 value, NaN and infinities included; zeros often (truncation)
        return st.one_of(st.just(0.0), st.floats(width=32, allow_nan=True, allow_infinity=True))
    lo, hi = _INT_RANGE[ctype]
    return st.one_of(st.just(0), st.integers(lo, hi))


def fields_of(cls):
    """Random constructor-order field values of a generated message class, from its own tables."""
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    parts = []
    for name, ctype in zip(cls.fieldnames, cls.fieldtypes):
        n = lengths[name]
        parts.append(st.lists(_scalar(ctype), min_size=n, max_size=n) if n else _scalar(ctype))
    return st.tuples(*parts)


def hot_message():
    return st.sampled_from(HOT_MESSAGES).flatmap(lambda name: st.tuples(st.just(name), fields_of(CLASSES[name])))


def same_value(a, b) -> bool:
    if isinstance(a, list) or isinstance(b, list):
        return type(a) is type(b) and len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return struct.pack("<d", a) == struct.pack("<d", b) or (math.isnan(a) and math.isnan(b))
    return type(a) is type(b) and a == b


def assert_same_message(fast, slow) -> None:
    assert type(fast) is type(slow)
    assert fast.__dict__.keys() == slow.__dict__.keys()
    for name in set(slow.__dict__) - set(slow._fieldnames) - {"_header", "_payload", "_msgbuf", "_crc"}:
        assert getattr(fast, name) == getattr(slow, name), name
    for name in slow._fieldnames:
        assert same_value(getattr(fast, name), getattr(slow, name)), name
    hf, hs = fast._header, slow._header
    assert (hf.msgId, hf.incompat_flags, hf.compat_flags, hf.mlen, hf.seq, hf.srcSystem, hf.srcComponent) == \
           (hs.msgId, hs.incompat_flags, hs.compat_flags, hs.mlen, hs.seq, hs.srcSystem, hs.srcComponent)
    assert bytes(fast.get_msgbuf()) == bytes(slow.get_msgbuf())
    assert bytes(fast._payload) == bytes(slow._payload) and fast._crc == slow._crc
    assert fast._signed == slow._signed


def pymavlink_pack(name, fields, seq, sysid, compid) -> bytes:
    mav = MOD.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    return CLASSES[name](*fields).pack(mav)


@SETTINGS
@given(hot_message(), st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))
def test_pack_is_byte_identical(msg, seq, sysid, compid):
    name, fields = msg
    fast_msg, fast = CODEC.pack(name, fields, seq, sysid, compid)
    slow_msg = CLASSES[name](*fields)
    mav = MOD.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    assert fast == slow_msg.pack(mav)
    assert_same_message(fast_msg, slow_msg)          # the object pack returns, as pymavlink's after its pack


@SETTINGS
@given(hot_message(), st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))
def test_parse_is_field_identical(msg, seq, sysid, compid):
    name, fields = msg
    frame = pymavlink_pack(name, fields, seq, sysid, compid)
    slow = MOD.MAVLink(None).parse_buffer(frame)
    assert len(slow) == 1
    fast = CODEC.parse(frame)
    assert fast is not None
    assert_same_message(fast, slow[0])


def test_truncation_and_zero_extension_are_exercised():
    """All-zero fields: the payload is cut to one byte on pack and read back as zeros (the rule, not luck)."""
    for name in HOT_MESSAGES:
        cls = CLASSES[name]
        zeros = tuple([0] * n if n else 0 for n in (dict(zip(cls.ordered_fieldnames, cls.array_lengths))[f]
                                                    for f in cls.fieldnames))
        _, frame = CODEC.pack(name, zeros, 7, 1, 1)
        assert frame[1] == 1 and len(frame) == 10 + 1 + 2, name
        assert frame == pymavlink_pack(name, zeros, 7, 1, 1)
        got = CODEC.parse(frame)
        assert_same_message(got, MOD.MAVLink(None).parse_buffer(frame)[0])


def test_layout_is_checked_against_the_generated_unpacker():
    """A class whose tables disagree with its own unpacker is refused, not packed wrongly."""
    cls = CLASSES["HIL_RANGES"]
    bad = type("Bad", (cls,), {"array_lengths": [0, 5]})
    try:
        derive(bad)
    except LayoutError:
        return
    raise AssertionError("derive accepted a layout that differs from the unpacker")


def _other_frames():
    """Frames the fast path must leave to pymavlink: other ids, a signed frame, MAVLink 1."""
    mav = MOD.MAVLink(None, srcSystem=1, srcComponent=1)
    out = [MOD.MAVLink_heartbeat_message(6, 8, 0, 3, 4, 3).pack(mav),
           MOD.MAVLink_hil_telemetry_message(5, [1.0, 2.0, 3.0], [0.0] * 3, [0.5] * 3, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10)
           .pack(mav)]
    signer = MOD.MAVLink(None, srcSystem=1, srcComponent=1)
    signer.signing.secret_key = bytes(range(32))
    signer.signing.sign_outgoing = True
    signer.signing.timestamp = 1
    out.append(MOD.MAVLink_hil_ranges_message(9, [1, 2, 3, 4, 5, 6]).pack(signer))
    out.append(MOD.MAVLink_heartbeat_message(6, 8, 0, 3, 4, 3).pack(mav, force_mavlink1=True))
    return out


OTHER = _other_frames()


@st.composite
def streams(draw):
    """A byte stream of random hot frames mixed with other frames, damaged bytes and garbage, in random chunks."""
    pieces = []
    for _ in range(draw(st.integers(1, 12))):
        kind = draw(st.sampled_from(["hot", "hot", "hot", "other", "garbage", "damaged"]))
        if kind == "other":
            pieces.append(draw(st.sampled_from(OTHER)))
        elif kind == "garbage":
            pieces.append(draw(st.binary(min_size=1, max_size=20)))
        else:
            name, fields = draw(hot_message())
            frame = bytearray(pymavlink_pack(name, fields, draw(st.integers(0, 255)), 1, 1))
            if kind == "damaged":
                i = draw(st.integers(0, len(frame) - 1))
                frame[i] ^= draw(st.integers(1, 255))
            pieces.append(bytes(frame))
    stream = b"".join(pieces)
    cuts = sorted(draw(st.lists(st.integers(0, len(stream)), max_size=6)))
    return [stream[a:b] for a, b in zip([0] + cuts, cuts + [len(stream)])]


@SETTINGS
@given(streams())
def test_decoder_on_mixed_streams_matches_pymavlink(chunks):
    fast, slow = FrameDecoder(fast=True), FrameDecoder(fast=False)
    got_fast, got_slow = [], []
    for c in chunks:
        got_fast += fast.feed(c)
        got_slow += slow.feed(c)
    assert len(got_fast) == len(got_slow)
    for a, b in zip(got_fast, got_slow):
        assert_same_message(a, b)
    assert fast.counters == slow.counters


@SETTINGS
@given(st.lists(st.tuples(st.integers(0, 2**32 - 1), st.lists(st.integers(0, 2**16 - 1), min_size=6, max_size=6),
                          st.lists(st.integers(-2**31, 2**31 - 1), min_size=4, max_size=4)), min_size=1, max_size=5))
def test_encoder_sends_the_same_bytes_as_before(rows):
    """FrameEncoder's sensor frames and ranges, fast and pymavlink, byte for byte and seq for seq."""
    fast, slow = FrameEncoder(fast=True), FrameEncoder(fast=False)
    for t, ranges, enc in rows:
        frame = {"time_us": t, "desired_pos": [0.1, -2.5, t * 1e-6], "desired_vel": [0.0, 1.0, 0.0],
                 "desired_acc": [0.0] * 3, "enc": enc, "acc": [0, 0, 4096], "gyro_z": -3, "heading": 17,
                 "battery_mv": ranges[0]}
        for call, args in ((FrameEncoder.sensor_frame, (frame,)), (FrameEncoder.ranges, (t, ranges))):
            mf, df = call(fast, *args)
            ms, ds = call(slow, *args)
            assert df == ds
            assert mf.get_seq() == ms.get_seq()
    assert fast.counters == slow.counters and fast.next_seq == slow.next_seq
