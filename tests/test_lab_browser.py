"""The lab panel in a real browser on a real graph: what a student does, checked on the ROS side.

Debian's chromium, headless, over the DevTools protocol (``tests/chromium_cdp.py``); the graph is
plant + controller + viewer in lockstep (``tests/lab_graph.py``); the ROS side is read with the
real ``ros2`` command (``ros2 param get``) and an rclpy subscription to ``/ipb/control/status``.
"""
import json
from pathlib import Path

import pytest

from chromium_cdp import Browser, available, free_port
from conftest import spin_until
from lab_graph import TOKEN, LabGraph
from test_ros2_cli import ros2, ros2_cmd  # noqa: F401  (the session's ros2 CLI fixture)

pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.skipif(not available(), reason="chromium not installed (apt-get install chromium)")]
SCREENSHOT = Path(__file__).resolve().parents[1] / "docs" / "img" / "viewer_lab_panel.png"
NODE = "/ipb/ipb_controller"


def _param(env, name):
    out = ros2_cmd(env, "param", "get", NODE, name, "--no-daemon")
    return out.stdout.strip()


def _click(browser, element_id):
    assert browser.evaluate(f"!document.getElementById('{element_id}').disabled"), element_id
    browser.evaluate(f"document.getElementById('{element_id}').click()")


def _answered(browser, action, timeout=30.0):
    """Wait for the page's answer to ``action``; returns it (code, ok, text, ms)."""
    assert browser.wait_for(f"ipb.lab.answer && ipb.lab.answer.action === '{action}' && ipb.lab.answer.fresh !== false",
                            timeout), browser.evaluate("JSON.stringify(ipb.lab.answer)")
    answer = browser.evaluate("ipb.lab.answer")
    browser.evaluate("ipb.lab.answer.fresh = false")
    return answer


def _choose_law(browser, law):
    browser.evaluate(f"(() => {{ const s = document.getElementById('law'); s.value = '{law}';"
                     " s.dispatchEvent(new Event('change')); })()")
    _click(browser, "swap")


def _set_gain(browser, name, text):
    field = "in_" + name.replace(".", "_")
    browser.evaluate(f"(() => {{ const i = document.getElementById('{field}'); i.value = {json.dumps(text)};"
                     f" i.dispatchEvent(new Event('input')); }})()")
    _click(browser, "set_" + name.replace(".", "_"))


@pytest.fixture
def statuses(ros_node):
    from std_msgs.msg import String

    from ipb_msgs import qos

    seen = []
    ros_node.create_subscription(String, "/ipb/control/status", lambda m: seen.append(json.loads(m.data)),
                                 qos.LATCHED)
    return seen


def _pulse_moves_the_cart(browser, graph, ros_node):
    from sensor_msgs.msg import JointState

    from ipb_msgs import qos

    xs = []
    sub = ros_node.create_subscription(JointState, "/ipb/joint_states", lambda m: xs.append(m.position[0]),
                                       qos.SENSOR)
    try:
        assert spin_until(ros_node, lambda: len(xs) >= 200, 60), len(xs)
        before = max(xs) - min(xs)  # how much the balanced cart moves by itself
        xs.clear()
        browser.evaluate("document.getElementById('step_kind').value = 'pulse';"
                         "document.getElementById('pulse_volts').value = '6';"
                         "document.getElementById('pulse_seconds').value = '0.2'")
        _click(browser, "step")
        assert _answered(browser, "step")["ok"]
        assert spin_until(ros_node, lambda: xs and max(xs) - min(xs) > before + 0.005, 90), (before, xs[-5:])
    finally:
        ros_node.destroy_subscription(sub)
    assert "voltage pulse: +6.000 V for 0.200 s" in graph.log("plant")
    assert browser.wait_for("ipb.lab.state.kpis !== null && ipb.lab.state.kpis.disturbance"
                            " && ipb.lab.state.kpis.disturbance.startsWith('voltage pulse')", 90), \
        browser.evaluate("JSON.stringify(ipb.lab.state)")
    kpis = browser.evaluate("ipb.lab.state.kpis")
    assert kpis["disturbance"] == "voltage pulse of +6 V for 0.2 s" and not kpis["fallen"], kpis
    assert kpis["peak_cart_excursion_m"] > 0.005 and kpis["peak_deviation_deg"] > 0.2, kpis
    assert "KPIs of the voltage pulse" in browser.evaluate("document.getElementById('step_state').textContent")


def test_a_student_tunes_swaps_disarms_and_taps(ros2, ros_env, ros_node, statuses, tmp_path):  # noqa: F811
    graph = LabGraph(ros_env, tmp_path)
    browser = None
    try:
        graph.wait(lambda s: s["reachable"] and s["law"] == "lqr", 90)
        browser = Browser(graph.url + f"?token={TOKEN}", free_port())
        assert browser.wait_for("ipb.connected && ipb.lab.reachable && ipb.lab.state && ipb.lab.state.reachable", 60)
        assert browser.evaluate("location.search") == ""  # the token left the address bar
        # swap the law from the page's list of installed laws: ros2 param get shows it
        assert set(browser.evaluate("[...document.getElementById('law').options].map(o => o.value)")) >= \
            {"lqr", "pid", "pid_thesis", "zero"}
        _choose_law(browser, "pid")
        assert _answered(browser, "law")["ok"]
        assert _param(ros2, "controller").endswith("pid")
        # the gains of the new law appear from its descriptors
        assert browser.wait_for("!!document.getElementById('in_pid_kp')", 20)
        assert "[V/rad]" in browser.evaluate("document.getElementById('desc_pid_kp').textContent")
        # change a gain: the law's record on /ipb/control/status shows it
        _set_gain(browser, "pid.kp", "130")
        assert _answered(browser, "param")["ok"]
        assert spin_until(ros_node, lambda: statuses and statuses[-1]["law"]["controller"] == "pid"
                          and statuses[-1]["law"]["params"].get("kp") == 130.0, 20), statuses[-1:]
        # an invalid gain: refused with the node's reason, the old value kept
        _set_gain(browser, "pid.derivative_cutoff_hz", "-5")
        refused = _answered(browser, "param")
        assert not refused["ok"] and "out of range" in refused["text"], refused
        assert "out of range" in browser.evaluate("document.getElementById('res_pid_derivative_cutoff_hz').textContent")
        assert _param(ros2, "pid.derivative_cutoff_hz").endswith("40.0")
        # a string where a number belongs: refused by the viewer, nothing sent
        _set_gain(browser, "pid.kd", "\"fast\"")
        assert "number is needed" in _answered(browser, "param")["text"]
        assert _param(ros2, "pid.kd").endswith("8.0")
        # back to LQR, then a step experiment: tap the rod, read the KPIs once the window is over
        _choose_law(browser, "lqr")
        assert _answered(browser, "law")["ok"]
        browser.evaluate("document.getElementById('tap_size').value = '0.4';"
                         "document.getElementById('window').value = '3'")
        _click(browser, "step")
        assert _answered(browser, "step")["ok"]
        assert browser.wait_for("ipb.lab.state.kpis !== null && document.getElementById('kpis').rows.length > 5", 90)
        kpis = browser.evaluate("ipb.lab.state.kpis")
        assert kpis["tap_rad_s"] == 0.4 and not kpis["fallen"] and kpis["peak_deviation_deg"] > 0.2
        assert kpis["peak_cart_excursion_m"] > 0 and kpis["rms_v"] > 0
        assert "tap: +0.400 rad/s" in graph.log("plant")
        browser.screenshot(SCREENSHOT)
        # the other disturbance: a voltage pulse (6 V for 0.2 s) as a step experiment; on the ROS side
        # the plant applied it and the cart, still at rest after the tap, moved on /ipb/joint_states
        _pulse_moves_the_cart(browser, graph, ros_node)
        # Escape disarms (ros2 param get shows it), the arm button arms again
        browser.call("Input.dispatchKeyEvent", type="keyDown", key="Escape", code="Escape",
                     windowsVirtualKeyCode=27)
        assert _answered(browser, "arm")["ok"]
        assert _param(ros2, "armed").endswith("False")
        assert browser.wait_for("document.getElementById('armed').textContent.startsWith('disarmed')", 10)
        _click(browser, "arm")
        assert _answered(browser, "arm")["ok"]
        assert _param(ros2, "armed").endswith("True")
    finally:
        if browser is not None:
            browser.close()
        graph.close()


def test_a_student_records_diagnoses_and_opens_the_report(ros_env, tmp_path):
    """The plant swings with a pendulum Coulomb friction the viewer's rig does not have: found."""
    from ipb_msgs.rig import load_rig

    rig = tmp_path / "rubbing_pivot.yaml"
    load_rig("thesis").with_overrides({"effects": [{"name": "pendulum_coulomb_friction", "torque": 5e-4}]}).save(rig)
    graph = LabGraph(ros_env, tmp_path, plant_rig=str(rig), controller="zero", initial="[0.0, 0.6, 0.0, 0.0]",
                     viewer_rig="thesis", lockstep=False)
    browser = None
    try:
        graph.wait(lambda s: s["reachable"] and s["law"] == "zero", 90)
        browser = Browser(graph.url + f"?token={TOKEN}", free_port())
        assert browser.wait_for("ipb.connected && ipb.lab.reachable && ipb.lab.state && ipb.lab.state.reachable", 60)
        browser.evaluate("document.getElementById('rec_name').value = 'swing1'")
        _click(browser, "rec_start")
        assert _answered(browser, "record_start")["ok"]
        # while it runs: the size and the messages per topic grow on the page, not only at stop
        live = "ipb.lab.state.recording && ipb.lab.state.recording.running && (ipb.lab.state.recording.messages || {})"
        assert browser.wait_for(f"{live}['/ipb/joint_states'] > 0", 60), browser.evaluate("JSON.stringify(ipb.lab.state)")
        first = browser.evaluate(f"[{live}['/ipb/joint_states'], ipb.lab.state.recording.size_bytes]")
        assert browser.wait_for(f"{live}['/ipb/joint_states'] > {first[0]} && ipb.lab.state.recording.size_bytes > "
                                f"{first[1]} && document.getElementById('rec_counts').textContent.includes("
                                f"'/ipb/joint_states: ' + {live}['/ipb/joint_states'])", 60)
        assert browser.wait_for("ipb.lab.state.recording && ipb.lab.state.recording.duration_s > 15"
                                " && ipb.lab.state.recording.size_bytes > 0", 60)
        assert "MB" in browser.evaluate("document.getElementById('rec_state').textContent")
        assert " messages, " in browser.evaluate("document.getElementById('rec_state').textContent")
        _click(browser, "rec_stop")
        assert _answered(browser, "record_stop")["ok"]
        counts = browser.evaluate("ipb.lab.state.recording.messages")
        assert counts["/ipb/joint_states"] > 1000 and counts["/ipb/motor/voltage"] > 1000, counts
        assert "/ipb/joint_states: " in browser.evaluate("document.getElementById('rec_counts').textContent")
        browser.evaluate("document.getElementById('effects').value = 'pendulum_coulomb_friction'")
        _click(browser, "diagnose")
        assert _answered(browser, "diagnose")["ok"]
        assert browser.wait_for("ipb.lab.state.diagnosis && ipb.lab.state.diagnosis.running"
                                " && document.getElementById('diag_state').textContent.startsWith('diagnosing')", 30)
        assert browser.wait_for("!!document.getElementById('report_link')", 600), \
            browser.evaluate("JSON.stringify(ipb.lab.state.diagnosis)")
        verdict = browser.evaluate("document.getElementById('verdict').textContent")
        assert "found: pendulum_coulomb_friction" in verdict, verdict
        # the report opens from the page and carries the verdict in words
        href = browser.evaluate("document.getElementById('report_link').href")
        browser.call("Page.navigate", url=href)
        assert browser.wait_for("document.title.startsWith('ipb diagnose') || document.body.innerText.includes('Verdict')", 30)
        text = browser.evaluate("document.body.innerText")
        assert "Verdict" in text and "pendulum_coulomb_friction" in text
    finally:
        if browser is not None:
            browser.close()
        graph.close()
