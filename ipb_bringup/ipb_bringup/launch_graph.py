"""What the launch files start: ``ipb bringup``'s own graph, one source of truth.

``ros2 launch ipb_bringup sim.launch.py`` (and ``hil``, ``vision``) declares
as launch arguments the ``ipb bringup`` options of :data:`LAUNCH_OPTIONS`,
with the defaults of ``ipb bringup``'s argument parser, and starts the nodes
:func:`ipb_bringup.cli_bringup.graph_nodes` builds from them, with the same
``--ros-args`` (:meth:`NodeSpec.ros_arguments`).  Nothing here imports
``launch``: the launch files do, so their defaults and nodes are tested on
machines without launch_ros.  Two differences, both because there is no
status monitor under ``ros2 launch``: the plant waits for one subscriber
less, and there is no live status line or summary.  ``namespace`` (default
``/ipb``) moves the whole bench, so two benches run side by side.
"""
import argparse

from ipb_msgs import contract

from . import cli_bringup

#: mode -> the ``ipb bringup`` options exposed as launch arguments (dest names).
LAUNCH_OPTIONS = {
    "sim": ("controller", "rig", "theta0", "hanging", "rate", "controller_rate", "record", "vision",
            "camera_lag", "lockstep"),
    "hil": ("controller", "rig", "theta0", "port", "controller_rate", "record"),
    "vision": ("camera_lag",),
}
#: vision.launch.py: the nodes ``ipb bringup sim --vision`` adds (camera and tracker).
VISION_EXECUTABLES = ("camera", "tracker")


def _parser():
    parser = argparse.ArgumentParser(prog="ipb bringup")
    cli_bringup.add_arguments(parser)
    return parser


def launch_arguments(mode):
    """``[(name, default as text, help)]`` of the launch file of ``mode`` (plus ``namespace``)."""
    parser = _parser()
    actions = {a.dest: a for a in parser._actions}  # noqa: SLF001 - argparse has no public listing
    out = []
    for dest in LAUNCH_OPTIONS[mode]:
        action = actions[dest]
        default = action.default
        text = "" if default is None else ("true" if default is True else "false" if default is False
                                           else str(default))
        out.append((dest, text, (action.help or "").replace("%(default)s", text)))
    out.append(("namespace", contract.NAMESPACE, "namespace of every node (two benches: two namespaces)"))
    return out


def _argv(mode, values):
    argv = ["sim" if mode == "vision" else mode]
    for dest in LAUNCH_OPTIONS[mode]:
        value = values.get(dest, "")
        flag = "--" + dest.replace("_", "-")
        if value in ("", None):
            continue
        if value in ("true", "false", True, False):
            if value in ("true", True):
                argv.append(flag)
        else:
            argv += [flag, str(value)]
    if mode == "vision":
        argv.append("--vision")
    return argv


def node_specs(mode, values=None):
    """The :class:`~ipb_bringup.graph.NodeSpec` list of ``mode`` for launch argument ``values``.

    ``values``: ``{name: text}`` as the launch arguments give them (missing = default).
    """
    values = dict(values or {})
    args = _parser().parse_args(_argv(mode, values))
    record = args.record or cli_bringup.default_record(args.mode)
    specs = cli_bringup.graph_nodes(args, record)
    if mode == "vision":
        specs = [s for s in specs if s.executable in VISION_EXECUTABLES]
    namespace = values.get("namespace") or contract.NAMESPACE
    for spec in specs:
        if spec.executable == "plant":  # no status monitor listening under ros2 launch
            spec.parameters["wait_for_subscribers"] = spec.parameters["wait_for_subscribers"] - 1
        if namespace != contract.NAMESPACE:
            spec.namespace = namespace
    return specs


def generate(mode):
    """The LaunchDescription of ``mode`` (imports launch and launch_ros: call it from a launch file)."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    names = [name for name, _, _ in launch_arguments(mode)]

    def nodes(context):
        values = {n: LaunchConfiguration(n).perform(context) for n in names}
        return [Node(package=s.package, executable=s.executable, output="screen",
                     ros_arguments=s.ros_arguments()) for s in node_specs(mode, values)]

    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, default, text in launch_arguments(mode)] + [OpaqueFunction(function=nodes)])
