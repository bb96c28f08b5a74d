"""The one message encoder: a row encoded for the live view and a block encoded for the file
are the same bytes, and decode with protobuf (an independent decoder) to the bus values."""

from functools import reduce

import numpy as np
import pytest
import struct

from cosim.recording import protobuf_schema
from cosim.recording.channels import ChannelSpec
from cosim.recording.encoder import MESSAGE_HEAD, Encoding, _runs

from recordings import bits

STEP_NS = 2_000_000
SPECS = (
    ChannelSpec("a", ("x", "g.y", "g.z", "w"), ("m", "", "", "s"), 0),
    # columns out of order and with gaps: runs of several strides
    ChannelSpec("b", ("p", "q", "r", "s", "t"), ("",) * 5, 0, period=3,
                columns=(9, 11, 13, 4, 5)),
    ChannelSpec("c", ("v",), ("rad",), 6, period=2),
)


def _decode(topic, data: bytes) -> list[float]:
    cls = protobuf_schema.message_class(
        protobuf_schema.message_descriptor(topic.schema.name, topic.schema.data))
    message = cls.FromString(data)
    return [reduce(getattr, port.split("."), message) for port in topic.spec.fields]


@pytest.fixture(scope="module")
def encoding():
    return Encoding(SPECS, STEP_NS / 1e9)


def test_topics_have_schemas_channels_and_metadata(encoding):
    assert [t.channel.topic for t in encoding.topics] == ["/a", "/b", "/c"]
    assert [t.channel.id for t in encoding.topics] == [1, 2, 3]
    assert encoding.lcm == 6 and encoding.width == 14
    b = encoding.topics[1].channel
    assert b.metadata["period"] == "3" and b.metadata["step_ns"] == str(STEP_NS)
    assert b.message_encoding == "protobuf" and b.schema_id == 2
    assert encoding.topics[0].schema.name == "flexcosim.a"


def test_row_message_decodes_to_the_bus_values(encoding):
    rows = np.random.default_rng(3).normal(size=(50, 14))
    rows[3, 0], rows[4, 9] = -0.0, np.nan
    for row in rows:
        for topic in encoding.topics:
            got = _decode(topic, topic.plan.message(row))
            np.testing.assert_array_equal(bits(got), bits(row[list(topic.spec.bus_columns())]))


@pytest.mark.parametrize("k0, n", [(0, 60), (6000, 60), (12, 37), (0, 1)])
def test_block_messages_are_the_row_messages(encoding, k0, n):
    """Every Message record of an encoded block has the live view's bytes for its row, its
    channel id, sequence k and log time k·step; the index entries point at them."""
    rows = np.random.default_rng(k0 + n).normal(size=(60, 14))
    block = encoding.block(60, 14)
    block.bus[:] = rows
    data, indexes = block.encode(k0, n)
    data = data.tobytes()
    by_id = {t.plan.id: t for t in encoding.topics}
    seen = []
    for channel_id, entries in indexes.items():
        topic = by_id[channel_id]
        period = topic.plan.period
        np.testing.assert_array_equal(entries[:, 0] // STEP_NS, k0 + np.arange(0, n, period))
        for log_time, offset in entries.tolist():
            opcode, length, cid, seq, t, pub = struct.unpack_from("<BQHIQQ", data, offset)
            k = log_time // STEP_NS
            assert (opcode, cid, seq, t, pub) == (0x05, channel_id, k, log_time, log_time)
            message = data[offset + MESSAGE_HEAD : offset + 9 + length]
            assert message == topic.plan.message(rows[k - k0])
            seen.append((offset, 9 + length))
    # the records tile the chunk data: nothing else is in it
    seen.sort()
    assert sum(size for _, size in seen) == len(data)
    assert all(a + s == b for (a, s), (b, _) in zip(seen, seen[1:]))


def test_runs_merge_constant_strides():
    d = "<f8"
    assert _runs([(31, 0, d), (40, 1, d), (49, 2, d)]) == ((31, 0, 3, 9, 1, d),)
    assert _runs([(31, 5, d), (40, 3, d)]) == ((31, 5, 1, 8, 1, d), (40, 3, 1, 8, 1, d))
    assert _runs([(31, 0, d), (40, 2, d), (49, 4, d), (60, 5, d)]) == (
        (31, 0, 3, 9, 2, d), (60, 5, 1, 8, 1, d))
    # a run holds one dtype: an int32 slot after doubles starts a new one
    assert _runs([(31, 0, d), (40, 1, d), (49, 2, "<i4")]) == (
        (31, 0, 2, 9, 1, d), (49, 2, 1, 8, 1, "<i4"))


@pytest.mark.parametrize("specs, needle", [
    ((SPECS[0], SPECS[0]), "not unique"),
    ((ChannelSpec("u", ("a",), (), 0),), "one physical unit per field"),
    ((ChannelSpec("u", ("a",), ("",), 0, period=0),), "period must be >= 1"),
])
def test_invalid_channels(specs, needle):
    with pytest.raises(ValueError, match=needle):
        Encoding(specs, 0.001)
    with pytest.raises(ValueError, match="positive number of nanoseconds"):
        Encoding(SPECS, 1e-10)
