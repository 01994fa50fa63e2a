"""A three-machine graph over network namespaces, with faults injected by nftables.

"bench" (firmware emulator + DAQ bridge, 198.18.0.1), "ctl" (controller,
198.18.0.2) and "rec" (recorder, 198.18.0.3) run in their own network
namespaces on one bridged /24 with no default route, using the shipped
multi-machine Fast DDS profile (UDPv4 on those addresses only, no shared
memory).  Timeline (wall clock): normal, then 5 % random loss in and out of
ctl and rec, then a 2 s cut between ctl and bench, then normal.  The
recorder's bag (read afterwards) must show: the graph discovered itself
across machines; the controller commanded 0 V on stale input during the cut
and commanded again after; the bridge braked (commands stale, firmware
braking/watchdog flags); the recorder wrote every message it received; the
summary counts the samples the loss took.
"""
import json
import os
import re
import signal
import subprocess
import time

import numpy as np
import pytest

from ipb_bringup.graph import NodeSpec
from netns import Lab, missing_requirements

pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.skipif(bool(missing_requirements()), reason=missing_requirements() or "ok")]

PHASES = {"normal": 4.0, "loss": 6.0, "cut": 2.0, "after": 5.0}  # wall seconds, in this order


def start(lab, machine, spec, env, log):
    return subprocess.Popen([*lab.prefix(machine), *spec.command()], env=env, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)


def stop_all(procs):
    for sig in (signal.SIGINT, signal.SIGKILL):
        for p in procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass
        end = time.monotonic() + 10
        while time.monotonic() < end and any(p.poll() is None for p in procs):
            time.sleep(0.05)
    return [p.wait(5) for p in procs]


def wait_for(predicate, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not predicate():
        time.sleep(0.1)
    return predicate()


def test_three_machines_survive_loss_and_a_cut(tmp_path, ros_env):
    from ipb_bringup.summary import summarize
    from ipb_msgs import bag, contract
    from ipb_msgs.dds import multimachine_profile_path

    env = dict(ros_env, IPB_DDS_PROFILE=multimachine_profile_path())
    link, out = str(tmp_path / "daq"), tmp_path / "run.mcap"
    controller = NodeSpec("ipb_control", "controller", {
        "rig": "thesis", "controller": "profile", "profile.kind": "sine", "profile.amplitude": 2.0,
        "profile.frequency": 0.5, "deviation_cutoff_deg": 360.0})
    logs = {name: open(tmp_path / f"{name}.log", "w") for name in ("emulator", "bridge", "controller", "recorder")}
    marks = {}
    with Lab(["bench", "ctl", "rec"], os.getpid() % 100000) as lab:
        assert "default" not in lab.routes("ctl")
        netem = lab.netem_error("ctl")
        procs = []
        try:
            procs.append(start(lab, "bench", NodeSpec("ipb_sim", "emulator", {"link": link, "rig": "thesis"}),
                               env, logs["emulator"]))
            procs.append(start(lab, "bench", NodeSpec("ipb_daq", "bridge", {
                "port": link, "rig": "thesis", "reconnect_period": 0.2}), env, logs["bridge"]))
            procs.append(start(lab, "ctl", controller, env, logs["controller"]))
            procs.append(start(lab, "rec", NodeSpec("ipb_bringup", "recorder", {"output": str(out)}),
                               env, logs["recorder"]))
            wanted = (contract.JOINT_STATES, contract.MOTOR_VOLTAGE, "/diagnostics", "/ipb/control/status")
            found = wait_for(lambda: all(f"recording {t} " in (tmp_path / "recorder.log").read_text()
                                         for t in wanted), 90)
            assert found, (tmp_path / "recorder.log").read_text()
            time.sleep(1.0)  # the new subscriptions match
            marks["normal"] = time.time()
            time.sleep(PHASES["normal"])
            marks["loss"] = time.time()
            lab.random_loss("ctl", 5)
            lab.random_loss("rec", 5)
            time.sleep(PHASES["loss"])
            lab.heal("ctl")
            lab.heal("rec")
            marks["cut"] = time.time()
            lab.cut("ctl", "bench")
            time.sleep(PHASES["cut"])
            marks["after"] = time.time()  # before healing: commands flow again while heal() returns
            lab.heal("ctl")
            time.sleep(PHASES["after"])
            marks["end"] = time.time()
        finally:
            codes = stop_all(procs)
            for fh in logs.values():
                fh.close()
    assert codes[3] == 0, (tmp_path / "recorder.log").read_text()

    data = bag.read_bag(str(out))
    # discovery across the three machines: the bench's states and the controller's commands in rec's bag
    assert len(data.get(contract.JOINT_STATES, [])) > 1000 and len(data.get(contract.MOTOR_VOLTAGE, [])) > 500

    def during(topic, start, end):
        return [m for t, m in data.get(topic, []) if start <= t < end]

    volts_before = [m.data for m in during(contract.MOTOR_VOLTAGE, marks["normal"], marks["loss"])]
    volts_cut = [m.data for m in during(contract.MOTOR_VOLTAGE, marks["cut"] + 0.5, marks["after"])]
    volts_after = [m.data for m in during(contract.MOTOR_VOLTAGE, marks["after"] + 1.0, marks["end"])]
    assert max(np.abs(volts_before)) > 0.5                       # the sine was commanded
    assert volts_cut and max(np.abs(volts_cut)) == 0.0           # stale input: 0 V, heard by rec
    assert max(np.abs(volts_after)) > 0.5                        # and commanding again after the cut
    reasons = [json.loads(m.data)["reason"] for _, m in data["/ipb/control/status"]]
    assert "stale_state" in reasons and reasons[-1] == "ok"

    diags = [{kv.key: kv.value for kv in s.values}
             for m in during("/diagnostics", marks["cut"] + 0.3, marks["after"] + 0.5)
             for s in m.status if s.name == "/ipb/daq_bridge: serial link"]
    assert any(d["commands_stale"] == "True" for d in diags), diags
    flags = {f for d in diags for f in d.get("flags", "").split(",")}
    assert {"braking", "watchdog"} <= flags, diags                # BRAKE sent, firmware watchdog holds it

    wrote = int(re.search(r"wrote (\d+) messages", (tmp_path / "recorder.log").read_text()).group(1))
    assert wrote == sum(len(v) for v in data.values())           # nothing received was lost on the way to disk
    text, facts = summarize(str(out))
    assert facts["missing_samples"] > 0 and "samples missing" in text  # the 5 % loss, counted
    loss = [t for t, _ in data[contract.JOINT_STATES] if marks["loss"] <= t < marks["cut"]]
    report = {"netem": netem or "available", "summary": text, "loss_phase_states": len(loss),
              "missing_samples": facts["missing_samples"], "gaps": facts["gaps"],
              "longest_gap_s": facts["longest_gap"], "commands_cut": len(volts_cut), "recorded": wrote}
    (tmp_path / "report.json").write_text(json.dumps(report, indent=2))
    print(json.dumps(report, indent=2))
