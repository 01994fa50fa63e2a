"""``ipb identify motor``: offline on bags, bad input, a port that is not a DAQ."""
import json
import os

import numpy as np
import pytest

from ipb_bringup.cli import main as ipb_main
from ipb_msgs import bag, contract
from ipb_msgs.rig import load_rig
from test_identify_fit import independent_recording


def write_bag(path, t, x, theta, u):
    with bag.BagWriter(path) as out:
        for k in range(t.size):
            out.write_joint_state(contract.JOINT_STATES, t[k] + 1.0, (x[k], theta[k]))
            if k == 0 or u[k] != u[k - 1]:
                out.write_float64(contract.MOTOR_VOLTAGE, t[k] + 1.0, u[k])


def test_offline_writes_a_rig_that_loads(tmp_path, capsys):
    steps, _truth = independent_recording()
    t = np.concatenate([s.t0 + np.arange(s.x.size) * s.dt for s in steps])
    x = np.concatenate([s.x for s in steps])
    th = np.concatenate([s.theta for s in steps])
    u = np.concatenate([s.u for s in steps])
    # the steps back to back, 0 V between them so each keeps its own level
    keep = np.concatenate([[True], np.diff(t) > 0])
    path = str(tmp_path / "rec.mcap")
    write_bag(path, np.arange(keep.sum()) * steps[0].dt, x[keep], th[keep], u[keep])
    out = tmp_path / "out"
    assert ipb_main(["identify", "motor", path, "--rig", "upgraded", "--out", str(out), "--resistance", "4.5562",
                     "--datasheet", "upgraded"]) == 0
    rig = load_rig(str(out / "identified.yaml"))
    doc = json.loads((out / "identification.json").read_text())
    assert rig.actuator["resistance"] == 4.5562 and "multimeter" in " ".join(doc["notes"])
    assert set(doc["held_out"]) == {"fitted", "rig file", "datasheet"}
    assert "table 3.7" in (out / "index.html").read_text() and "data:image/png" in (out / "index.html").read_text()
    assert ipb_main(["rig", "check", str(out / "identified.yaml")]) == 0


def test_recording_without_excitation(tmp_path, capsys):
    t = np.arange(3000) * 1e-3
    path = str(tmp_path / "still.mcap")
    write_bag(path, t, 0 * t, 0 * t, 0 * t)
    code = ipb_main(["identify", "motor", path, "--rig", "upgraded", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no voltage steps" in err[0] and "record" in err[0]


@pytest.mark.parametrize("argv, match", [
    (["identify", "motor", "--rig", "upgraded", "--out", "o"], "a recording or --port"),
    (["identify", "motor", "nothing.mcap", "--rig", "upgraded", "--out", "o"], "no such file"),
])
def test_bad_arguments(argv, match, capsys, tmp_path):
    assert ipb_main(argv) == 2
    assert match in capsys.readouterr().err


def test_port_that_is_not_a_daq(tmp_path, capsys):
    master, slave = os.openpty()
    try:
        code = ipb_main(["identify", "motor", "--port", os.ttyname(slave), "--rig", "upgraded",
                         "--out", str(tmp_path), "--yes"])
    finally:
        os.close(master)
        os.close(slave)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no DAQ telemetry" in err[0]
