"""The rig description moved to :mod:`ipb_msgs.rig` (it is part of the contract between packages).

This name stays for code written against the old path; new code imports ``ipb_msgs.rig``.
"""
from ipb_msgs.rig import Rig, RigError, load_rig, preset_names, rig_from_dict  # noqa: F401
