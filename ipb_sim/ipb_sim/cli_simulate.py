"""Replay a recording through the plant model and write the simulated bag.

``ipb simulate --rig RIG --input REC.mcap --out SIM.mcap`` drives the model
with /ipb/motor/voltage of REC (zero-order hold at the recorded times) from
the first recorded state and writes /ipb/joint_states at the same stamps,
plus /ipb/sim/true_joint_states and the input voltage, to SIM.

``ipb simulate --closed-loop REC.mcap --rig RIG [--controller NAME
--law-param KEY=VALUE ...] --out SIM.mcap`` runs REC's own control law
against the model instead (:mod:`ipb_control.replay`): the law, its gains,
set-point steps and dither come from what the controller node recorded on
/ipb/control/status, or from ``--controller``.  SIM then holds the simulated
measurement, truth and commands of the closed loop.
"""
import time

import numpy as np

from ipb_msgs import contract
from ipb_msgs.arguments import number
from ipb_msgs.errors import UsageError
from ipb_msgs.outputs import Outputs
from .replay import replay
from ipb_msgs.rig import load_rig


#: Most samples from a state to its command accepted (a bench answers within 1-2; beyond, a typo).
MAX_COMMAND_DELAY = 1000


def add_arguments(parser):
    parser.add_argument("--rig", default="thesis", help="rig preset or YAML (default %(default)s)")
    parser.add_argument("--input", help="recorded bag with /ipb/joint_states and /ipb/motor/voltage "
                                        "(open loop: replay its voltage)")
    parser.add_argument("--closed-loop", metavar="REC.mcap",
                        help="recorded bag of a controlled run: replay its control law against the model")
    parser.add_argument("--controller", metavar="NAME",
                        help="--closed-loop: the law to run (default: the one REC recorded)")
    parser.add_argument("--law-param", action="append", default=[], metavar="KEY=VALUE",
                        help="--closed-loop: a parameter of --controller, value as YAML (repeatable)")
    parser.add_argument("--command-delay", type=number(0, MAX_COMMAND_DELAY, integer=True), default=None,
                        metavar="N",
                        help="--closed-loop: samples from a state to its command (default: measured)")
    parser.add_argument("--out", required=True, help="simulated bag to write")


def main(args, replay_law=None):
    if bool(args.input) == bool(args.closed_loop):
        raise UsageError("give exactly one of --input REC.mcap (open loop) and --closed-loop REC.mcap")
    if args.closed_loop:
        return closed_loop_main(args, replay_law)
    if args.controller or args.law_param or args.command_delay is not None:
        raise UsageError("--controller, --law-param and --command-delay need --closed-loop")
    with Outputs(inputs=[args.input, args.rig], out=args.out) as outs:
        return open_loop_main(args, outs)


def open_loop_main(args, outs):
    """``--input``: see the module docstring; writes ``outs.out``."""
    from ipb_msgs import bag

    rig = load_rig(args.rig)
    t, pos, vel = bag.read_joint_states(args.input)
    counts = bag.topics(args.input)
    if counts.get(contract.MOTOR_VOLTAGE):
        t_cmd, u_cmd = bag.read_commands(args.input)
    else:
        t_cmd, u_cmd = np.array([]), np.array([])
    start = time.perf_counter()
    t, pos, q, states = replay(rig, t, pos, vel, t_cmd, u_cmd)
    wall = time.perf_counter() - start
    with bag.BagWriter(outs.out) as out:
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


def parse_law_params(items):
    """``["K=[1, 2, 3, 4]", "x_ref=0.1"]`` -> dict (values read as YAML: numbers, lists, text)."""
    import yaml

    out = {}
    for item in items or ():
        key, sep, value = str(item).partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--law-param {item!r}: use KEY=VALUE")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise UsageError(f"--law-param {item!r}: cannot read the value") from None
    return out


def closed_loop_main(args, replay_fn):
    """``--closed-loop``: see the module docstring.

    ``replay_fn`` is :func:`ipb_control.replay.closed_loop_replay` (``ipb simulate`` is
    :mod:`ipb_control.cli_simulate`, which passes it: ``ipb_sim`` never imports ``ipb_control``).
    """
    with Outputs(inputs=[args.closed_loop, args.rig], out=args.out) as outs:
        return _closed_loop(args, outs, replay_fn)


def _closed_loop(args, outs, replay_fn):
    from ipb_msgs import bag

    from .loop_recording import load_loop_recording

    if replay_fn is None:
        raise UsageError("--closed-loop needs the closed-loop replay of ipb_control (run it as `ipb simulate`)")
    if args.law_param and not args.controller:
        raise UsageError("--law-param needs --controller")
    rig = load_rig(args.rig)
    rec = load_loop_recording(args.closed_loop)
    if args.command_delay is not None and args.command_delay >= rec.t.size:
        raise UsageError(f"--command-delay {args.command_delay}: the recording has only {rec.t.size} samples")
    law = None
    if args.controller:
        law = {"controller": args.controller, "params": parse_law_params(args.law_param)}
    start = time.perf_counter()
    tr = replay_fn(rec, rig, law, command_delay=args.command_delay)  # raises IpbErrors on bad input
    wall = time.perf_counter() - start
    with bag.BagWriter(outs.out) as out:
        for k in range(tr.t.size):
            out.write_joint_state(contract.JOINT_STATES, tr.t[k], tr.q_sim[k])
            out.write_joint_state(contract.SIM_TRUE_JOINT_STATES, tr.t[k], tr.state_sim[k, :2],
                                  tr.state_sim[k, 2:])
            out.write_float64(contract.MOTOR_VOLTAGE, tr.t[k], tr.u_sim[k])
    print(f"closed loop: {tr.law} ({tr.law_source}); command {tr.command_delay} sample(s) after its "
          f"state, law vs recorded commands {tr.law_match_rms:.3g} V RMS; from the "
          f"{tr.initial_state_source}")
    if tr.trip:
        print(f"  the simulated envelope tripped at t = {tr.trip[0] - tr.t[0]:.2f} s ({tr.trip[1]})")
    for note in tr.notes:
        print(f"  note: {note}")
    print(f"simulated {tr.t[-1] - tr.t[0]:.2f} s ({tr.t.size} samples) of rig {rig.name} in "
          f"{wall:.2f} s -> {args.out}; RMS sim-vs-recording x {tr.rms['x']:.4g} m, "
          f"theta {tr.rms['theta']:.4g} rad")
    return 0
