"""The one ``main`` every ipb node uses (ros2/examples style).

It puts DDS on loopback before rclpy starts (see :mod:`ipb_msgs.dds`), builds
the node, spins it and shuts down quietly on Ctrl-C or external shutdown.

"""
import gc
import sys

from .dds import apply_loopback_env


def spin_node(node_class, args=None):
    """Create ``node_class()`` and spin it until interrupted; returns the exit code."""
    apply_loopback_env()
    import rclpy
    from rclpy.executors import ExternalShutdownException

    node = None
    # Jazzy's rclpy.init() is not yet a context manager (that came in Kilted).
    rclpy.init(args=args)
    try:
        node = node_class()
        # Everything imported and built so far (numpy, scipy, numba, the rig) lives for the
        # whole run: move it out of the collector's reach, so a full collection is not a
        # 100 ms stall in the middle of a 1 kHz loop.
        gc.collect()
        gc.freeze()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # SIGINT/SIGTERM shut the context down while a callback was publishing
        # ("publisher's context is invalid"): that is a clean stop, anything else is not.
        if rclpy.ok():
            raise
    finally:
        # Nodes that hold files (the recorder) finish them here, also on SIGINT/SIGTERM.
        if node is not None:
            if hasattr(node, "close"):
                node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def run(node_class):
    """Entry point helper: ``main = lambda: run(MyNode)``."""
    sys.exit(spin_node(node_class, sys.argv))
