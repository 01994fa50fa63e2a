"""Replay a recorded voltage through the plant model and write the simulated bag.

``ipb simulate --rig RIG --input REC.mcap --out SIM.mcap`` drives the model
with /ipb/motor/voltage of REC (zero-order hold at the recorded times) from
the first recorded state and writes /ipb/joint_states at the same stamps,
plus /ipb/sim/true_joint_states and the input voltage, to SIM.
"""
import time

import numpy as np

from ipb_msgs import contract
from .replay import replay
from .rig import load_rig


def add_arguments(parser):
    parser.add_argument("--rig", default="thesis", help="rig preset or YAML (default %(default)s)")
    parser.add_argument("--input", required=True, help="recorded bag with /ipb/joint_states and /ipb/motor/voltage")
    parser.add_argument("--out", required=True, help="simulated bag to write")


def main(args):
    from ipb_msgs import bag

    rig = load_rig(args.rig)
    t, pos, vel = bag.read_joint_states(args.input)
    counts = bag.topics(args.input)
    if counts.get(contract.MOTOR_VOLTAGE):
        t_cmd, u_cmd = bag.read_float64(args.input)
    else:
        t_cmd, u_cmd = np.array([]), np.array([])
    start = time.perf_counter()
    t, pos, q, states = replay(rig, t, pos, vel, t_cmd, u_cmd)
    wall = time.perf_counter() - start
    with bag.BagWriter(args.out) as out:
        for k in range(len(t)):
            out.write_joint_state(contract.JOINT_STATES, t[k], q[k])
            out.write_joint_state(contract.SIM_TRUE_JOINT_STATES, t[k], states[k, :2], states[k, 2:])
        for tc, uc in zip(t_cmd, u_cmd):
            out.write_float64(contract.MOTOR_VOLTAGE, tc, uc)
    rms = np.sqrt(np.mean((q - pos) ** 2, axis=0))
    print(f"simulated {t[-1] - t[0]:.2f} s ({len(t)} samples, {len(t_cmd)} commands) of rig "
          f"{rig.name} in {wall:.2f} s -> {args.out}; RMS sim-vs-recording x {rms[0]:.4g} m, "
          f"theta {rms[1]:.4g} rad")
    return 0
