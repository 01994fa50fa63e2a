"""The viewer page in a real browser (Debian's chromium, headless, over the DevTools protocol)."""
import math
import types

import pytest

from chromium_cdp import Browser, available, free_port
from ipb_bringup.viewer import feed, scene, server
from ipb_msgs import contract
from ipb_msgs.rig import load_rig
from test_viewer_server import joint_state

pytestmark = pytest.mark.skipif(not available(), reason="chromium not installed (apt-get install chromium)")
GEOM = scene.BenchGeometry.from_rig(load_rig("thesis"))


@pytest.fixture
def page():
    srv = server.ViewerServer(port=0, http_port=0, geometry=GEOM)
    browser = Browser(srv.page_url, free_port())
    yield srv, feed.Feed(GEOM), browser
    browser.close()
    srv.close()


def test_page_connects_and_the_drawn_cart_follows_x_within_one_frame(page):
    srv, fd, browser = page
    assert browser.wait_for("window.ipb && ipb.connected && Object.keys(ipb.channels).length > 5"), \
        browser.evaluate("JSON.stringify(window.ipb)")
    assert browser.wait_for("ipb.frames > 2")  # the page animates
    srv.tick()
    status = types.SimpleNamespace(data='{"controller": "lqr", "reason": "ok", "latched": false}')
    for k, x in enumerate([-0.5, -0.2, 0.0, 0.31, 0.6]):
        items = fd.handle(contract.JOINT_STATES, joint_state(1.0 + k, x, math.pi - 0.05 * k))
        items += fd.handle(feed.CONTROL_STATUS, status)
        for _ in range(40):  # the page's subscription may still be on its way: publish until it has it
            srv.publish(items)
            if browser.wait_for(f"ipb.x === {x}", 0.5):
                break
        assert browser.wait_for(f"ipb.drawn && ipb.drawn.x === {x}", 10.0)
        drawn = browser.evaluate("ipb.drawn")
        rx = browser.evaluate("ipb.rx_frame")
        assert drawn["first_frame"] - rx <= 1  # drawn in the next animation frame after it arrived
        assert drawn["cart_px"] == pytest.approx(drawn["origin_px"] + x * drawn["scale"])
        theta = math.pi - 0.05 * k
        assert drawn["bob_px"][0] == pytest.approx(drawn["origin_px"] + (x + 0.517 * math.sin(theta)) * drawn["scale"])
    assert "law lqr: running" in browser.evaluate("document.getElementById('status').textContent")


def test_page_survives_the_server_going_away_and_coming_back(page):
    srv, fd, browser = page
    assert browser.wait_for("ipb.connected")
    port, http_port = srv.port, srv.http_port
    srv.close()
    assert browser.wait_for("!ipb.connected", 10.0)
    # a viewer restarted on the same ports (the page's origin, which the WebSocket gate checks, stays the same)
    again = server.ViewerServer(port=port, http_port=http_port, geometry=GEOM)
    try:
        assert browser.wait_for("ipb.connected", 20.0)  # the page reconnects on its own
    finally:
        again.close()
        srv.close = lambda: None  # already closed
