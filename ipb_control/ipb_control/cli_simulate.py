"""Replay a recording through the plant model (open loop, or its own law in closed loop).

``ipb simulate`` is :mod:`ipb_sim.cli_simulate` given ``ipb_control``'s
closed-loop replay (:func:`ipb_control.replay.closed_loop_replay`) for
``--closed-loop``.  The replay is passed down, not looked up: ``ipb_sim``
never imports ``ipb_control``.
"""
from ipb_sim import cli_simulate as simulate_cli

from .replay import closed_loop_replay

add_arguments = simulate_cli.add_arguments


def main(args):
    """Run the open- or closed-loop replay."""
    return simulate_cli.main(args, replay_law=closed_loop_replay)
