"""Keep DDS on loopback: the environment every ipb ROS process starts with.

The shipped Fast DDS profile (``config/fastdds_loopback.xml``) turns the
builtin transports off and uses UDPv4 restricted by ``interfaceWhiteList`` to
127.0.0.1 plus shared memory, with 127.0.0.1 as the only initial peer, so no
socket is bound to, and no datagram sent to, any other address.  Fast DDS 2.x
reads ``FASTRTPS_DEFAULT_PROFILES_FILE`` (it ignores the ``FASTDDS_`` name).
Do not combine it with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: that
reopens sockets on other interfaces.

For a multi-machine graph set ``IPB_DDS_PROFILE`` to the shipped
``config/fastdds_multimachine.xml`` (:func:`multimachine_profile_path`; UDPv4
on the bench network's interfaces only, edit its addresses) or to your own
profile; ``IPB_DDS_PROFILE=off`` leaves the DDS environment as the user set it.
"""
import os
from importlib import resources

PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
SWITCH_ENV = "IPB_DDS_PROFILE"


def profile_path():
    """Absolute path of the shipped loopback Fast DDS profile."""
    return str(resources.files("ipb_msgs").joinpath("config/fastdds_loopback.xml"))


def multimachine_profile_path():
    """Absolute path of the shipped multi-machine Fast DDS profile (edit its addresses)."""
    return str(resources.files("ipb_msgs").joinpath("config/fastdds_multimachine.xml"))


def loopback_env(env=None, domain_id=None):
    """Return a copy of ``env`` (default ``os.environ``) set up for loopback DDS.

    Parameters
    ----------
    env : mapping, optional
        Environment to start from.
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` to use; kept from ``env`` when None.

    ``IPB_DDS_PROFILE=off`` disables the profile (multi-machine graphs);
    ``IPB_DDS_PROFILE=/path.xml`` uses another profile.
    """
    out = dict(os.environ if env is None else env)
    switch = out.get(SWITCH_ENV, "")
    if switch.lower() != "off":
        out[PROFILE_ENV] = switch if switch else profile_path()
        out.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        out.pop("ROS_LOCALHOST_ONLY", None)
    out.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if domain_id is not None:
        out["ROS_DOMAIN_ID"] = str(int(domain_id))
    return out


def apply_loopback_env(domain_id=None):
    """Apply :func:`loopback_env` to this process; call before ``rclpy.init``."""
    new = loopback_env(domain_id=domain_id)
    for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY"):
        if key not in new:
            os.environ.pop(key, None)
    os.environ.update(new)
    return new
