"""``ros2 launch ipb_bringup sim.launch.py [rig:=thesis] [controller:=zero] [theta0_deg:=...] [output:=run.mcap]``

The simulated bench on a full ROS 2 install: the same three nodes that
``ipb bringup sim`` starts on pip-only machines.  The loopback Fast DDS
profile is applied by each node (ipb_msgs.node_main); set IPB_DDS_PROFILE=off
for a multi-machine graph.
"""
import math

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    rig = LaunchConfiguration("rig").perform(context)
    controller = LaunchConfiguration("controller").perform(context)
    theta0 = LaunchConfiguration("theta0_deg").perform(context)
    # theta0_deg is measured from upright (a control experiment); empty = hanging at 30 degrees
    theta = math.pi + math.radians(float(theta0)) if theta0 else math.radians(30.0)
    output = LaunchConfiguration("output").perform(context)
    recorder_params = {"output": output} if output else {}
    return [
        Node(package="ipb_sim", executable="plant", name="plant",
             parameters=[{"rig": rig, "initial_state": [0.0, theta, 0.0, 0.0],
                          "wait_for_subscribers": 2}]),
        Node(package="ipb_control", executable="controller", name="ipb_controller",
             parameters=[{"rig": rig, "controller": controller}]),
        Node(package="ipb_bringup", executable="recorder", name="recorder",
             parameters=[recorder_params]),
    ]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("rig", default_value="thesis"),
        DeclareLaunchArgument("controller", default_value="zero"),
        DeclareLaunchArgument("theta0_deg", default_value=""),
        DeclareLaunchArgument("output", default_value=""),
        OpaqueFunction(function=_nodes),
    ])
