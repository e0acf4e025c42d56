"""A recording with records that are not what they say is replayed around them, and says so."""

from __future__ import annotations

import pytest

from glassbot.config import Config
from glassbot.viz import topics

pytest.importorskip("mcap")


def test_undecodable_records_are_counted_and_skipped() -> None:
    from glassbot.replay.engine import Replay
    from glassbot.replay.recording import Meta, Record

    r = Replay(Config())
    r.feed(Meta(topics.METADATA_NAME, {}))
    for topic, data in [
        (topics.RAW_LIDAR, b"{not json"),
        (topics.RAW_BASE, b'{"session": 1, "direction": "rx", "stamp": 1.0, "data": "abc"}'),  # bad base64
        (topics.STEP, b'{"stamp": 1.0}'),  # no counters
        (topics.ODOM, b"[]"),
    ]:
        r.feed(Record(topic, "json", None, data, 0))
    r.finish()
    assert r.stats.malformed == 4
    assert r.stats.scans_mapped == 0
