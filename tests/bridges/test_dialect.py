"""The committed generated module is what mavgen makes of dcl.xml today."""

from pathlib import Path

from bridges.dialect.generate import DIALECT_XML, GENERATED, generate
from bridges.mavlink import dialect


def test_regenerated_module_matches_the_committed_one(tmp_path: Path, capsys):
    out = generate(DIALECT_XML, tmp_path / "gen" / "dcl.py")
    capsys.readouterr()
    assert out.read_bytes() == GENERATED.read_bytes()


def test_range_message_has_the_fields_the_issue_asks_for():
    d = dialect()
    assert 52100 <= d.MAVLINK_MSG_ID_DCL_RANGE <= 59999
    assert 52100 <= d.MAVLINK_MSG_ID_DCL_GROUND_TRUTH <= 59999
    cls = d.mavlink_map[d.MAVLINK_MSG_ID_DCL_RANGE]
    assert set(cls.fieldnames) == {
        "time_usec",
        "target_system",
        "distance",
        "distance_std",
        "sensor_type",
    }
    names = {e.name for e in d.enums["DCL_RANGE_SENSOR"].values()}
    for kind in ("UWB", "RF", "ACOUSTIC", "OPTICAL", "OTHER"):
        assert f"DCL_RANGE_SENSOR_{kind}" in names
    assert "HEARTBEAT" in {c.msgname for c in d.mavlink_map.values()}  # common.xml included


def test_gateway_batches_carry_32_bit_node_ids_and_fit_one_frame():
    d = dialect()
    batch = d.mavlink_map[d.MAVLINK_MSG_ID_DCL_RANGE_BATCH]
    truth = d.mavlink_map[d.MAVLINK_MSG_ID_DCL_NODE_TRUTH_BATCH]
    for cls in (batch, truth):
        assert 52100 <= cls.id <= 59999
        assert cls.unpacker.size <= 255
    lengths = dict(zip(batch.ordered_fieldnames, batch.array_lengths, strict=True))
    assert lengths == {
        "time_usec": 0,
        "time_offset_usec": 12,
        "source_node": 12,
        "target_node": 12,
        "distance": 12,
        "distance_std": 12,
        "count": 0,
        "sensor_type": 0,
    }
    assert dict(zip(batch.ordered_fieldnames, batch.fieldtypes, strict=True))["source_node"] == (
        "uint32_t"
    )
