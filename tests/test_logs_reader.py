"""Tolerant reader: conformance corpus, real rosbag2 files, damaged files, cut and flipped logs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gaitsym.errors import InputError
from gaitsym.logs import LogReader, read_log, topics as T
from gaitsym.logs.recorder import Recorder
from gaitsym.synthetic import SESSION_INFO, synthetic_blocks
from tests.shared import SHARED

MCAP_DIR = SHARED / "data" / "real" / "mcap"
CONFORMANCE = sorted((MCAP_DIR / "foxglove-conformance").glob("*.mcap"))
ROSBAG2 = sorted((MCAP_DIR / "rosbag2").glob("*.mcap"))
DAMAGED = MCAP_DIR / "damaged"


def need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"shared data absent: {path}")
    return path


# ------------------------------------------------------------------ conformance corpus
def _expected(json_path: Path) -> dict:
    records = json.loads(json_path.read_text())["records"]
    out = {
        "messages": [],
        "channels": {},
        "schemas": {},
        "metadata": {},
        "attachments": 0,
        "summary": False,
    }
    for rec in records:
        fields = dict(rec["fields"])
        kind = rec["type"]
        if kind == "Message":
            out["messages"].append(
                (
                    int(fields["channel_id"]),
                    int(fields["sequence"]),
                    int(fields["log_time"]),
                    int(fields["publish_time"]),
                    bytes(int(b) for b in fields["data"]),
                )
            )
        elif kind == "Channel":
            out["channels"][int(fields["id"])] = (
                fields["topic"],
                fields["message_encoding"],
                int(fields["schema_id"]),
                fields["metadata"],
            )
        elif kind == "Schema":
            out["schemas"][int(fields["id"])] = (fields["name"], fields["encoding"])
        elif kind == "Metadata":
            out["metadata"][fields["name"]] = fields["metadata"]
        elif kind == "Attachment":
            out["attachments"] += 1
        elif kind == "Footer":
            out["summary"] = int(fields["summary_start"]) != 0
    return out


@pytest.mark.parametrize("path", CONFORMANCE, ids=lambda p: p.stem)
def test_conformance_files_match_their_expected_records(path):
    expected = _expected(path.with_suffix(".json"))
    got = []
    with LogReader(path) as reader:
        for block in reader.iter_blocks(decode=False):
            for i in range(len(block)):
                got.append(
                    (
                        block.channel_id,
                        int(block.sequence[i]),
                        int(block.log_time_ns[i]),
                        int(block.publish_time_ns[i]),
                        bytes(block.raw[i]),
                    )
                )
        assert reader.damage is None
        channels = reader.channels
        scan = reader.scan()
    assert got == expected["messages"]  # one channel per file: file order is kept
    for cid, (topic, encoding, schema_id, metadata) in expected["channels"].items():
        channel = channels[cid]
        assert (channel.topic, channel.message_encoding, channel.schema_id, channel.metadata) == (
            topic,
            encoding,
            schema_id,
            metadata,
        )
        if schema_id:
            assert (channel.schema_name, channel.schema_encoding) == expected["schemas"][schema_id]
    assert scan.metadata == expected["metadata"]
    assert scan.attachment_count == expected["attachments"]
    assert scan.has_summary == expected["summary"]
    assert scan.damage is None


def test_conformance_corpus_present():
    if not CONFORMANCE:
        pytest.skip("shared data absent")
    assert len(CONFORMANCE) == 12


# ------------------------------------------------------------------ real rosbag2 files
@pytest.mark.parametrize("path", ROSBAG2, ids=lambda p: p.stem)
def test_rosbag2_files_agree_with_mcap_and_mcap_ros2(path):
    """Counts == the mcap library's; every decodable value == mcap-ros2-support's."""
    from mcap.reader import make_reader
    from mcap_ros2._dynamic import generate_dynamic

    from gaitsym.logs import message_to_dict

    log = read_log(path)
    assert log.damage is None
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        by_topic: dict[str, list] = {}
        for channel in summary.channels.values():
            topic_data = log.topics.get(channel.topic)
            if topic_data is None:
                assert (
                    channel.topic in log.undecodable
                    or summary.statistics.channel_message_counts.get(channel.id, 0) == 0
                )
                continue
            sch = summary.schemas[channel.schema_id]
            decode = generate_dynamic(sch.name, sch.data.decode())[sch.name]
            by_topic[channel.topic] = [
                decode(m.data) for _, _, m in reader.iter_messages(topics=[channel.topic])
            ]
    for topic, reference in by_topic.items():
        data = log.topics[topic]
        assert len(data) == len(reference)
        if data.data is not None:
            for name in data.data.dtype.names:
                assert data.data[name].tolist() == [getattr(r, name) for r in reference], (
                    topic,
                    name,
                )
        else:
            assert [message_to_dict(m) for m in data.messages] == [
                message_to_dict(r) for r in reference
            ]


# ------------------------------------------------------------------ shared damaged files
def test_truncated_fixture_recovers_26_messages():
    with LogReader(need(DAMAGED / "truncated.mcap")) as reader:
        scan = reader.scan()
    assert sum(scan.message_counts.values()) == 26
    assert scan.damage.reason.startswith("file ends without footer")
    assert scan.damage.recovered_messages == 26
    assert scan.damage.bytes_read < scan.damage.file_bytes == 2392
    assert scan.damage.expected_is_estimate


def test_crc_corrupt_fixture_skips_exactly_the_corrupt_chunk():
    with LogReader(need(DAMAGED / "crc_corrupt.mcap")) as reader:
        payloads = [json.loads(raw) for b in reader.iter_blocks(decode=False) for raw in b.raw]
        damage = reader.damage
    assert [p["i"] for p in payloads] == [i for i in range(20) if i not in (11, 12)]
    assert damage.recovered_messages == 18 and damage.expected_messages == 20
    assert not damage.expected_is_estimate
    (chunk,) = damage.skipped_chunks
    assert chunk.messages == 2 and chunk.reason == "failed its CRC check"
    assert (chunk.start_time_ns, chunk.end_time_ns) == (1700000000011000000, 1700000000012000000)
    assert "recovered 18 of 20 messages" in damage.describe()


def test_summaryless_and_lcm_fixtures_are_not_damage():
    with LogReader(need(DAMAGED / "summaryless.mcap")) as reader:
        scan = reader.scan()
    assert scan.damage is None and not scan.has_summary
    assert sum(scan.message_counts.values()) == 5
    with LogReader(need(DAMAGED / "incomplete.mcap")) as reader:
        scan = reader.scan()
        (channel,) = scan.channels
        assert "lcm" in reader.decoder_error(channel.id)
    assert scan.damage is None


def test_not_mcap_and_empty_files_are_input_errors(tmp_path):
    (tmp_path / "a.csv").write_text("time_s,hip_left_deg\n0,1\n")
    (tmp_path / "empty.mcap").write_bytes(b"")
    for name in ("a.csv", "empty.mcap", "missing.mcap"):
        with pytest.raises(InputError):
            LogReader(tmp_path / name)


# ------------------------------------------------------------------ cut and flipped logs
@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    blocks = synthetic_blocks(8.0, seed=11, episodes=2)
    path = tmp_path_factory.mktemp("dmg") / "full.mcap"
    with Recorder(path, SESSION_INFO, chunk_duration_ns=500_000_000) as rec:
        rec.write_batch(blocks)
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return blocks, path, path.read_bytes(), summary


def _check_values(log, blocks):
    """Every recovered high-rate message equals the original with the same stamp."""
    recovered = 0
    for topic in (
        T.TOPIC_HIP_ANGLES,
        T.TOPIC_SEA_STATE,
        T.TOPIC_CONTROLLER_TICK,
        T.TOPIC_BO_EPISODE,
    ):
        data = log.topics.get(topic)
        if data is None:
            continue
        ref = blocks[topic]
        index = np.searchsorted(ref["stamp_ns"], data.log_time_ns)
        assert np.array_equal(ref["stamp_ns"][index], data.log_time_ns)
        for name, values in ref.items():
            assert np.array_equal(np.asarray(values)[index], data.data[name]), (topic, name)
        recovered += len(data)
    return recovered


def _cut_points(data: bytes, summary) -> list[int]:
    points = {9, 20, 100, len(data) - 1, len(data) - 8, len(data) - 30, len(data) - 40}
    for chunk in summary.chunk_indexes[:3] + summary.chunk_indexes[-2:]:
        start = chunk.chunk_start_offset
        points |= {
            start,
            start + 1,
            start + 40,
            start + chunk.chunk_length // 2,
            start + chunk.chunk_length - 1,
            start + chunk.chunk_length + 3,
        }
    summary_start = (
        summary.chunk_indexes[-1].chunk_start_offset + summary.chunk_indexes[-1].chunk_length
    )
    points |= set(np.linspace(summary_start, len(data) - 1, 8).astype(int).tolist())
    points |= set(np.linspace(8, len(data) - 1, 25).astype(int).tolist())
    return sorted(p for p in points if 8 <= p < len(data))


@pytest.mark.slow
def test_cut_logs_recover_a_correct_prefix(recorded, tmp_path):
    blocks, _, data, summary = recorded
    total = summary.statistics.message_count
    path = tmp_path / "cut.mcap"
    for cut in _cut_points(data, summary):
        path.write_bytes(data[:cut])
        log = read_log(path)
        assert log.damage is not None, cut
        assert log.damage.reason.startswith("file ends without footer"), (cut, log.damage.reason)
        recovered = _check_values(log, blocks)
        assert log.damage.recovered_messages >= recovered
        assert log.damage.recovered_messages <= total
        assert log.damage.file_bytes == cut and log.damage.bytes_read <= cut
        if log.damage.expected_messages is not None:
            assert log.damage.expected_messages >= log.damage.recovered_messages


def test_cut_inside_the_summary_loses_no_message(recorded, tmp_path):
    blocks, _, data, summary = recorded
    total = summary.statistics.message_count
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[: len(data) - 60])
    log = read_log(path)
    assert log.damage.recovered_messages == total
    assert _check_values(log, blocks) == sum(len(b["stamp_ns"]) for b in blocks.values())


def test_cut_before_the_first_chunk_ends_recovers_nothing_but_reports(recorded, tmp_path):
    _, _, data, summary = recorded
    first = summary.chunk_indexes[0]
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[: first.chunk_start_offset + first.chunk_length - 1])
    with LogReader(path) as reader:
        scan = reader.scan()
    assert sum(scan.message_counts.values()) == 0
    assert "cut inside a chunk record" in scan.damage.reason
    assert {c.topic for c in scan.channels} >= {T.TOPIC_HIP_ANGLES}  # channels precede chunks


@pytest.mark.parametrize("which", [0, 3, 7, -1])
def test_flipped_byte_in_a_chunk_skips_that_chunk_only(recorded, tmp_path, which):
    blocks, _, data, summary = recorded
    chunk = summary.chunk_indexes[which]
    corrupt = bytearray(data)
    corrupt[chunk.chunk_start_offset + chunk.chunk_length - 20] ^= 0x5A
    path = tmp_path / "flip.mcap"
    path.write_bytes(bytes(corrupt))
    log = read_log(path)
    (skipped,) = log.damage.skipped_chunks
    assert skipped.offset == chunk.chunk_start_offset
    assert (skipped.start_time_ns, skipped.end_time_ns) == (
        chunk.message_start_time,
        chunk.message_end_time,
    )
    total = summary.statistics.message_count
    assert skipped.messages is not None
    assert log.damage.recovered_messages == total - skipped.messages
    assert log.damage.expected_messages == total and not log.damage.expected_is_estimate
    _check_values(log, blocks)


def test_flipped_value_byte_in_an_uncompressed_chunk_is_caught_by_the_crc(recorded, tmp_path):
    blocks, *_ = recorded
    path = tmp_path / "raw.mcap"
    with Recorder(path, SESSION_INFO, compression="none", chunk_duration_ns=500_000_000) as rec:
        rec.write_batch(blocks)
    data = bytearray(path.read_bytes())
    needle = np.float64(blocks[T.TOPIC_HIP_ANGLES]["left_rad"][1000]).tobytes()
    at = bytes(data).index(needle)
    data[at + 3] ^= 0x01  # a silently wrong angle unless the CRC is checked
    path.write_bytes(bytes(data))
    log = read_log(path)
    assert len(log.damage.skipped_chunks) == 1
    assert log.damage.skipped_chunks[0].reason == "failed its CRC check"
    _check_values(log, blocks)


def test_flipped_message_index_and_summary_never_give_wrong_values(recorded, tmp_path):
    blocks, _, data, summary = recorded
    chunk = summary.chunk_indexes[2]
    corrupt = bytearray(data)
    index_at = chunk.chunk_start_offset + chunk.chunk_length  # first message index record
    corrupt[index_at + 9 + 2 + 4 + 8 + 3] ^= 0xFF  # an offset inside the index: outside any CRC
    path = tmp_path / "index.mcap"
    path.write_bytes(bytes(corrupt))
    log = read_log(path)
    # the index is only a hint (outside the chunk CRCs): every value comes from the chunk's
    # records and is intact, and the data-section CRC says that a byte of the file changed
    assert "data section CRC mismatch" in log.damage.reason
    assert log.damage.recovered_messages == log.damage.expected_messages
    assert _check_values(log, blocks) == sum(len(b["stamp_ns"]) for b in blocks.values())
    corrupt = bytearray(data)
    corrupt[len(data) - 100] ^= 0xFF  # inside the summary section
    path.write_bytes(bytes(corrupt))
    log = read_log(path)
    assert "summary" in log.damage.reason
    assert _check_values(log, blocks) == sum(len(b["stamp_ns"]) for b in blocks.values())


def test_random_damage_never_raises_and_never_lies(recorded, tmp_path):
    blocks, _, data, _ = recorded
    rng = np.random.default_rng(2024)
    path = tmp_path / "fuzz.mcap"
    for _ in range(40):
        corrupt = bytearray(data)
        for at in rng.integers(8, len(data), rng.integers(1, 4)):
            corrupt[at] ^= int(rng.integers(1, 256))
        path.write_bytes(bytes(corrupt[: int(rng.integers(len(data) // 2, len(data) + 1))]))
        log = read_log(path)
        _check_values(log, blocks)


# ------------------------------------------------------------------ decoding rules
def test_empty_schema_falls_back_to_the_bundled_definition(tmp_path):
    """A file written by the mcap library with an empty ros2msg schema still decodes."""
    from mcap.writer import Writer

    from gaitsym.logs import schema
    from gaitsym.logs.cdr import FixedLayout

    layout = FixedLayout.from_definitions(
        schema.bundled_definitions("gaitsym_msgs/HipAngles"), "gaitsym_msgs/msg/HipAngles"
    )
    values = {
        "stamp_ns": np.arange(5) * 10,
        "seq": np.arange(5),
        "left_rad": np.linspace(0, 1, 5),
        "right_rad": -np.linspace(0, 1, 5),
    }
    payloads = layout.pack(values)
    path = tmp_path / "empty_schema.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2")
        sid = writer.register_schema("gaitsym_msgs/msg/HipAngles", "ros2msg", b"")
        cid = writer.register_channel("/hips", "cdr", sid)
        for i in range(5):
            writer.add_message(
                cid, int(values["stamp_ns"][i]), bytes(payloads[i]), int(values["stamp_ns"][i])
            )
        writer.finish()
    log = read_log(path)
    assert np.array_equal(log.topics["/hips"].data["left_rad"], values["left_rad"])
    assert log.damage is None


def test_embedded_schema_wins_over_the_bundled_one(tmp_path):
    """A log written with other HipAngles fields decodes with its own (embedded) definition."""
    from mcap.writer import Writer
    from mcap_ros2._dynamic import serialize_dynamic

    text = "int64 stamp_ns\nfloat32 left_rad\nfloat32 right_rad\nuint8 quality\n"
    encode = serialize_dynamic("gaitsym_msgs/msg/HipAngles", text)["gaitsym_msgs/msg/HipAngles"]
    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2")
        sid = writer.register_schema("gaitsym_msgs/msg/HipAngles", "ros2msg", text.encode())
        cid = writer.register_channel(T.TOPIC_HIP_ANGLES, "cdr", sid)
        for i in range(4):
            writer.add_message(
                cid,
                i,
                encode({"stamp_ns": i, "left_rad": 0.5 * i, "right_rad": -0.25, "quality": i}),
                i,
            )
        writer.finish()
    data = read_log(path).topics[T.TOPIC_HIP_ANGLES].data
    assert data.dtype.names == ("stamp_ns", "left_rad", "right_rad", "quality")
    assert data["left_rad"].tolist() == [0.0, 0.5, 1.0, 1.5]
    assert data["quality"].tolist() == [0, 1, 2, 3]


def test_streaming_yields_chunk_sized_blocks(recorded):
    _, path, _, summary = recorded
    with LogReader(path) as reader:
        sizes = [len(b) for b in reader.iter_blocks([T.TOPIC_HIP_ANGLES])]
    assert len(sizes) == len(summary.chunk_indexes) - 1  # the first chunk: SessionInfo at t=0
    assert max(sizes) <= 0.5 * 400 + 1


def test_iter_chunks_groups_topics_per_chunk(recorded):
    blocks, path, _, _ = recorded
    wanted = [T.TOPIC_HIP_ANGLES, T.TOPIC_CONTROLLER_TICK]
    with LogReader(path) as reader:
        groups = list(reader.iter_chunks(wanted))
    assert all(set(g) == set(wanted) for g in groups)
    ticks = np.concatenate([g[T.TOPIC_CONTROLLER_TICK].data["tick"] for g in groups])
    assert np.array_equal(ticks, blocks[T.TOPIC_CONTROLLER_TICK]["tick"])
    for g in groups:  # a chunk covers one time window for every topic
        hip, tick = g[T.TOPIC_HIP_ANGLES].log_time_ns, g[T.TOPIC_CONTROLLER_TICK].log_time_ns
        assert abs(int(hip[0]) - int(tick[0])) < 5_000_000


def _two_channel_file(path, second_text: str | None = None) -> dict[str, np.ndarray]:
    """HipAngles on /hips from two channels, interleaved in time; the second channel's schema
    text is ``second_text`` (None: the same definition). Returns the values in time order."""
    from mcap.writer import Writer
    from mcap_ros2._dynamic import serialize_dynamic

    from gaitsym.logs import schema

    text = schema.full_definition("gaitsym_msgs/HipAngles")
    texts = [text, second_text or text]
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2")
        cids = []
        for i, t in enumerate(texts):
            sid = writer.register_schema(
                "gaitsym_msgs/msg/HipAngles"
                if i == 0 or second_text is None
                else "other_msgs/msg/HipAngles",
                "ros2msg",
                t.encode(),
            )
            cids.append(writer.register_channel("/hips", "cdr", sid))
        encoders = [
            serialize_dynamic("gaitsym_msgs/msg/HipAngles", t)["gaitsym_msgs/msg/HipAngles"]
            for t in texts
        ]
        stamps = []
        for k in range(10):  # channel k % 2 at time 5 k
            msg = {
                "stamp_ns": 5 * k,
                "seq": k,
                "left_rad": 0.1 * k,
                "right_rad": -0.1 * k,
                "quality": 0,
            }
            writer.add_message(cids[k % 2], 5 * k, encoders[k % 2](msg), 5 * k)
            stamps.append(5 * k)
        writer.finish()
    return {"stamp_ns": np.array(stamps), "left_rad": 0.1 * np.arange(10)}


def test_a_topic_on_two_channels_reads_complete_and_in_time_order(tmp_path):
    path = tmp_path / "two.mcap"
    expected = _two_channel_file(path)
    hips = read_log(path).topics["/hips"]
    assert hips.log_time_ns.tolist() == expected["stamp_ns"].tolist()
    assert np.allclose(hips.data["left_rad"], expected["left_rad"])
    with LogReader(path) as reader:  # both channels' blocks of the one chunk, none dropped
        groups = list(reader.iter_chunks(["/hips"]))
    assert (
        sorted(int(s) for g in groups for s in g["/hips"].data["stamp_ns"])
        == expected["stamp_ns"].tolist()
    )


def test_a_topic_on_channels_of_different_types_is_reported_not_merged(tmp_path):
    path = tmp_path / "mixed.mcap"
    _two_channel_file(path, "int64 stamp_ns\nfloat32 left_rad\nfloat32 right_rad\nuint8 quality\n")
    log = read_log(path)
    assert "/hips" not in log.topics
    assert "different message types" in log.undecodable["/hips"]
    with pytest.raises(InputError, match="/hips cannot be decoded"):
        read_log(path, topics=["/hips"])


@pytest.mark.parametrize("field_byte", [1, 6])  # low and high bytes of the record length
def test_damaged_chunk_length_resumes_at_the_next_listed_chunk(recorded, tmp_path, field_byte):
    """A flipped length field must not lose the chunks after it when the summary lists them."""
    blocks, _, data, summary = recorded
    chunk = summary.chunk_indexes[4]
    corrupt = bytearray(data)
    corrupt[chunk.chunk_start_offset + field_byte] ^= 0x40
    path = tmp_path / "len.mcap"
    path.write_bytes(bytes(corrupt))
    log = read_log(path)
    assert log.damage is not None
    recovered = _check_values(log, blocks)
    # everything outside the damaged chunk is recovered (the chunk itself too when its data
    # still passes the CRC: a longer length field only swallows the message index after it)
    total = sum(len(b["stamp_ns"]) for b in blocks.values())
    in_chunk = sum(
        int(
            np.sum(
                (b["stamp_ns"] >= chunk.message_start_time)
                & (b["stamp_ns"] <= chunk.message_end_time)
            )
        )
        for b in blocks.values()
    )
    assert recovered >= total - in_chunk
    assert "resumed at the next chunk" in log.damage.reason or log.damage.skipped_chunks


def test_fast_path_equals_mcap_ros2_on_a_recorded_log(recorded):
    """Field for field, on the same file, for every gaitsym fixed-size topic."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _, path, _, _ = recorded
    topics = [T.TOPIC_HIP_ANGLES, T.TOPIC_SEA_STATE, T.TOPIC_CONTROLLER_TICK, T.TOPIC_BO_EPISODE]
    log = read_log(path, topics=topics)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        reference: dict[str, list] = {}
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            reference.setdefault(channel.topic, []).append((message.log_time, decoded))
    for topic in topics:
        data = log.topics[topic]
        assert data.log_time_ns.tolist() == [t for t, _ in reference[topic]]
        for name in data.data.dtype.names:
            assert data.data[name].tolist() == [getattr(m, name) for _, m in reference[topic]], (
                topic,
                name,
            )
        frame = data.to_pandas()
        assert list(frame.columns) == ["log_time_ns", *data.data.dtype.names]
