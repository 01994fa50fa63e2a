"""``ros2 launch ipb_bringup hil.launch.py [name:=value ...]``: what ``ipb bringup`` starts, on a full ROS 2 install.

Arguments and defaults are ``ipb bringup``'s own (``ros2 launch ipb_bringup hil.launch.py --show-args``),
see :mod:`ipb_bringup.launch_graph`; ``namespace:=/bench2`` runs a second bench beside the first.
"""
from ipb_bringup.launch_graph import generate


def generate_launch_description():
    return generate("hil")
