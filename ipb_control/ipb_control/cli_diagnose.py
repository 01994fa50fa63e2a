"""Locate a sim-vs-real mismatch, name the missing physics, fit it, write the improved rig.

``ipb diagnose`` is :mod:`ipb_sim.diagnose.cli` given ``ipb_control``'s
closed-loop replay (:func:`ipb_control.replay.closed_loop_replay`), so a
closed-loop recording's report also runs its own law against each model.
The replay is passed down, not looked up: ``ipb_sim`` never imports ``ipb_control``.
"""
from ipb_sim.diagnose import cli as diagnose_cli

from .replay import closed_loop_replay

add_arguments = diagnose_cli.add_arguments


def main(args):
    """Run the diagnosis with the closed-loop replay."""
    return diagnose_cli.main(args, replay=closed_loop_replay)
