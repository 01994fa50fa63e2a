"""The whole simulated graph on rclpy's public executor path (private fast paths ruled out)."""
import math

import numpy as np
import pytest

from conftest import ipb_command
from ipb_msgs import bag

pytestmark = pytest.mark.ros


def test_bringup_balances_on_the_public_path_and_says_so_on_diagnostics(tmp_path, ros_env):
    out = tmp_path / "public.mcap"
    env = dict(ros_env, IPB_PRIVATE_API="0")
    proc = ipb_command("bringup", "sim", "--duration", "3", "--record", str(out), env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    t, pos, _ = bag.read_joint_states(out)
    assert t[-1] - t[0] > 2.5
    assert abs(math.degrees(pos[-1, 1] - math.pi)) < 1.0  # 5 deg start: balanced without the fast paths
    warned = set()
    for _, msg in bag.read_bag(out, ["/diagnostics"])["/diagnostics"]:
        for s in msg.status:
            if s.name.endswith(": fast path"):
                assert s.level == 1 and "IPB_PRIVATE_API=0" in s.message  # WARN, with the reason
                warned.add(s.name.split(":")[0])
    assert {"/ipb/plant", "/ipb/ipb_controller", "/ipb/recorder"} <= warned, warned
    assert np.all(np.isfinite(pos))
