"""The one ``main`` every ipb node uses (ros2/examples style).

It puts DDS on loopback before rclpy starts (see :mod:`ipb_msgs.dds`), builds
the node, spins it and shuts down quietly on SIGINT, SIGTERM or external
shutdown, with no traceback.

Stops go through one path (:class:`ipb_msgs.lifeline.Stopper`), not rclpy's
signal handlers: those shut the context down inside the signal, so a node
could no longer publish its last 0 V, and Python's own SIGINT handler raised
``KeyboardInterrupt`` wherever the main thread was (inside ``destroy_node``,
when the terminal and ``ros2 launch`` both sent SIGINT).  On a stop request
the stopper thread calls the node's ``on_stop()`` (the controller commands
0 V, the DAQ bridge brakes) while the context is still up, then shuts the
context down; ``rclpy.spin`` returns, ``close()`` finishes the node's files
and the node is destroyed once.  When the launcher of the graph died
(:mod:`ipb_msgs.lifeline`), the process ends right after ``close()`` and
within :data:`ipb_msgs.lifeline.DEATH_BUDGET_S` in any case.

A node whose class sets ``LINGER_S`` (the data sources: the plant, the DAQ
bridge) keeps its DDS entities that long after ``close()``: a best-effort
reader drops what is still in its receive queue from a writer that has gone,
so a recorder starved of CPU lost what the source sent in its last 0.1-1 s
(docs/results.md, "Recorder at the stop").
"""
import gc
import sys

from .dds import apply_loopback_env
from .lifeline import Stopper


def spin_node(node_class, args=None):
    """Create ``node_class()`` and spin it until stopped; returns the exit code."""
    apply_loopback_env()
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    holder = {}

    def on_stop(reason):
        node = holder.get("node")
        if node is not None and hasattr(node, "on_stop"):
            node.on_stop()
        rclpy.try_shutdown()  # wakes the executor: rclpy.spin returns

    stopper = Stopper(on_stop).install()
    # Jazzy's rclpy.init() is not yet a context manager (that came in Kilted).
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    code = 0
    try:
        # Everything imported and built at start (numpy, scipy, numba, the rig) lives for the
        # whole run: out of the collector's reach, so a full collection is not a 100 ms stall in
        # the middle of a 1 kHz loop.  The one full collection runs before the node exists: it
        # holds the GIL for 65-80 ms, and a node's loop thread starts inside its constructor (a
        # controller whose first command had released the bench was deaf for that long and left
        # the motor at -12 V, docs/results.md "The first balance").  What the constructor built
        # is frozen uncollected (freezing costs microseconds).
        gc.collect()
        gc.freeze()
        if stopper.reason is None:
            holder["node"] = node_class()
        gc.freeze()
        if stopper.reason is None and "node" in holder:
            rclpy.spin(holder["node"])
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A stop shut the context down while a callback was publishing
        # ("publisher's context is invalid"): that is a clean stop, anything else is not.
        if stopper.reason is None:
            raise
    finally:
        node = holder.pop("node", None)
        code = _finish(node, stopper)
        rclpy.try_shutdown()
    return code


def _finish(node, stopper):
    """``close()`` (files), then ``destroy_node()`` once; returns the exit code."""
    code = 0
    if node is None:
        return code
    try:
        if hasattr(node, "close"):  # nodes that hold files (the recorder) finish them here
            node.close()
    except OSError as exc:  # e.g. its output folder was removed under it
        print(f"{node.get_name()}: could not finish: {exc}", file=sys.stderr, flush=True)
        code = 1
    stopper.finished(code)  # the launcher is gone: nothing to tell the graph, exit now
    stopper.linger(getattr(node, "LINGER_S", 0.0), code)
    node.destroy_node()
    return code


#: How long a data source keeps its writers after its last sample [s]: with it, 0 of 12 HIL runs
#: beside stress-ng lost a sample at the stop (11 of 12 without, docs/results.md); inside the
#: graph's budget for its sources (1.35 s of 4.5 s, :meth:`ipb_bringup.graph.Graph.stop`).
SOURCE_LINGER_S = 0.8


def run(node_class):
    """Entry point helper: ``main = lambda: run(MyNode)``."""
    sys.exit(spin_node(node_class, sys.argv))
