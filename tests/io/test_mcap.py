"""MCAP layout: third-party decoding through the embedded protobuf schema, and the codec."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from io_helpers import make_record, quantised
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from workbench.io import read_test_file, write_test_file
from workbench.io.mcap_format import BLOCK_SAMPLES, METADATA_NAME, TOPIC
from workbench.io.mcap_schema import SCHEMA_NAME, decode_block, encode_block


def test_standard_protobuf_decoder_gives_the_same_values(tmp: Path) -> None:
    record = make_record(n_samples=2 * BLOCK_SAMPLES + 123)
    path = write_test_file(record, tmp / "T07.mcap")
    t_parts: list[np.ndarray] = []
    values: dict[str, list[np.ndarray]] = {c: [] for c in record.channels}
    units: dict[str, str] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        n_messages = 0
        for schema, channel, _message, decoded in reader.iter_decoded_messages():
            assert schema is not None and schema.name == SCHEMA_NAME
            assert schema.encoding == "protobuf" and channel.topic == TOPIC
            t_parts.append(np.array(decoded.t_s))
            for s in decoded.series:
                values[s.channel].append(np.array(s.values, dtype=np.float32))
                units[s.channel] = s.unit
            n_messages += 1
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    assert n_messages == 3  # blocks, not one message per sample
    assert np.array_equal(np.concatenate(t_parts), record.file_time)
    for k, name in enumerate(record.channels):
        got = np.concatenate(values[name]).astype(np.float64)
        assert np.array_equal(got, quantised(record)[k], equal_nan=True), name
    assert units["V2.P1"] == "Pa" and units["V2.T_out"] == "K" and units["GH2.Q"] == "kg/s"
    assert '"T07"' == metadata[METADATA_NAME]["test_id"]
    assert '"L3"' in metadata[METADATA_NAME]["faults"]


def test_lone_mcap_file_is_self_contained(record, tmp: Path) -> None:
    back = read_test_file(write_test_file(record, tmp / "lone.mcap"))
    assert back.meta == record.meta
    assert back.meta.faults[0].kind == "L3" and back.meta.operating_point.mr == 4.5


def test_codec_matches_protobuf_serialisation() -> None:
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    from workbench.io.mcap_schema import file_descriptor_set

    fds = descriptor_pb2.FileDescriptorSet.FromString(file_descriptor_set())
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(SCHEMA_NAME))
    t = np.linspace(0.0, 1.0, 7)
    v = np.arange(7, dtype=np.float32) * 0.5
    ours = encode_block(t, [("V2.P1", "Pa", v), ("x", "", v[::-1])])
    msg = cls.FromString(ours)  # protobuf parses our bytes ...
    assert list(msg.t_s) == list(t) and msg.series[1].channel == "x"
    theirs = msg.SerializeToString()
    assert theirs == ours  # ... and serialises them back identically
    block = decode_block(theirs)
    assert np.array_equal(block.t_s, t)
    assert [(c, u) for c, u, _ in block.series] == [("V2.P1", "Pa"), ("x", "")]
    assert np.array_equal(block.series[1][2], v[::-1])


def test_topics_at_two_rates_are_aligned(tmp: Path) -> None:
    """A third-party MCAP may put slow channels on their own topic: zero-order hold on load."""
    from mcap.writer import Writer

    from workbench.io.mcap_schema import file_descriptor_set

    path = tmp / "R1.mcap"
    t_fast = np.arange(1000) * 1e-3
    t_slow = np.arange(100) * 1e-2
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(SCHEMA_NAME, "protobuf", file_descriptor_set())
        fast = w.register_channel("/fast", "protobuf", sid)
        slow = w.register_channel("/slow", "protobuf", sid)
        for i0 in range(0, 1000, 250):
            block = encode_block(t_fast[i0 : i0 + 250], [("V2.P1", "Pa", t_fast[i0 : i0 + 250])])
            w.add_message(fast, log_time=int(t_fast[i0] * 1e9), data=block, publish_time=0)
        w.add_message(
            slow,
            log_time=0,
            publish_time=0,
            data=encode_block(t_slow, [("V2.T_out", "K", 300.0 + np.arange(100.0))]),
        )
        w.finish()
    rec = read_test_file(path)
    assert rec.channels == ("V2.P1", "V2.T_out") and rec.n_samples == 1000
    assert np.array_equal(rec["V2.P1"], t_fast.astype(np.float32).astype(np.float64))
    assert np.array_equal(rec["V2.T_out"][:10], np.full(10, 300.0))
    assert np.array_equal(rec["V2.T_out"][10:20], np.full(10, 301.0))


def test_numpy_scalars_in_extra_metadata_are_stored_as_numbers(tmp: Path) -> None:
    rec = make_record(n_samples=20).with_meta(extra={"seed": np.int64(7), "rate": np.float32(1e3)})
    back = read_test_file(write_test_file(rec, tmp / "x.mcap"))
    assert dict(back.meta.extra) == {"seed": 7, "rate": 1000.0}
