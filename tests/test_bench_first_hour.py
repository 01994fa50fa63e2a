"""docs/first-hour.md, step by step: its commands run, in order, against the emulator on a pty.

The page's ``bash`` blocks are taken as written, with /tmp/ipb_daq, /tmp/ipb_hand and out/ moved
into the test's directory; the last block (the first balance, a ROS graph) is checked for its
options only: `ipb bringup hil` itself is tested by tests/test_daq_hil_ros.py.
"""
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ipb_bringup.cli import main as ipb_main
from ipb_msgs.rig import load_rig

DOC = Path(__file__).resolve().parents[1] / "docs" / "first-hour.md"


def commands(tmp):
    text = DOC.read_text()
    blocks = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    lines = [line.strip() for b in blocks for line in b.strip().splitlines() if line.strip()]
    out = []
    for line in lines:
        line = line.replace("/tmp/ipb_daq", f"{tmp}/daq").replace("/tmp/ipb_hand", f"{tmp}/hand")
        line = line.replace(" out/", f" {tmp}/out/")
        out.append(shlex.split(line.rstrip("&").strip()))
    return out


def test_the_page_has_the_steps_in_order(tmp_path):
    cmds = commands(tmp_path)
    heads = [c[0] if c[0] != "python" else c[2] for c in cmds]
    assert heads == ["ipb_sim.daq_emulator_main", "ipb", "ipb", "ipb", "ipb"]
    assert [c[1:3] for c in cmds[1:]] == [["bench", "check"], ["identify", "motor"], ["rig", "check"],
                                          ["bringup", "hil"]]
    assert "by hand" in DOC.read_text() and "C-clamps" in DOC.read_text()


@pytest.mark.slow
def test_the_documented_commands_run(tmp_path):
    cmds = commands(tmp_path)
    emu_cmd = [sys.executable] + cmds[0][1:] + ["--duration", "600"]
    emulator = subprocess.Popen(emu_cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 30
        while not (tmp_path / "hand").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert ipb_main(cmds[1][1:]) == 0                         # bench check: a healthy wiring
        assert ipb_main(cmds[2][1:]) == 0                         # identify motor with --check
        assert ipb_main(cmds[3][1:]) == 0                         # rig check of identified.yaml
    finally:
        emulator.terminate()
        emulator.wait(20)
    rig = load_rig(str(tmp_path / "out" / "motor" / "identified.yaml"))
    assert rig.actuator["type"] == "dc_motor"
    assert (tmp_path / "out" / "check" / "index.html").exists()
    assert "--rig" in cmds[4] and str(tmp_path / "out" / "motor" / "identified.yaml") in cmds[4]
