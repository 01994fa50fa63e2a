"""ipb_bringup.viewer.layout: the shipped Foxglove layout is the generated one and names only served channels."""
import json
import re
from pathlib import Path

from ipb_bringup.viewer import feed, layout, server

SHIPPED = Path(__file__).resolve().parents[1] / "docs" / "foxglove" / "ipb_layout.json"


def test_shipped_layout_is_current():
    assert SHIPPED.read_text() == layout.layout_json()


def test_every_plotted_path_is_a_served_channel_field():
    text = SHIPPED.read_text()
    data = json.loads(text)
    assert data["version"] == 1
    served = set(server.SCHEMAS) | {feed.SCENE, feed.TF, feed.IMAGE}
    for path in re.findall(r'"value": "([^"]+)"', text):
        topic, _, field = path.rpartition(".")
        assert topic in served, path
        schema = server.SCHEMAS[topic]
        assert field in schema["properties"], path
    assert feed.SCENE in text and feed.IMAGE in text
