"""Which private rclpy/rcl internals this process may use, checked once.

Two fast paths rest on interfaces that are not rclpy's public API:

* :mod:`ipb_msgs.fast_loop` builds ``_rclpy.WaitSet(n_subs, n_guards, n_timers,
  n_clients, n_services, n_events, context)`` (rclpy's pybind11 module, its
  positional counts) and drives it itself;
* :mod:`ipb_msgs.rcl_callbacks` loads ``librcl.so`` with ctypes and registers
  ``rcl_subscription_set_on_new_message_callback``.

Both were written and tested against ROS 2 Jazzy: rclpy 7.1.x and rcl 9.2.x
(:data:`TESTED`; the same range is stated in ``ipb_msgs/package.xml`` and
``requirements.txt``).  :func:`waitset_problem` and :func:`rcl_callback_problem`
return ``None`` when the path may be used, else the reason in one line; the
callers then fall back to the public executor path and say so on
``/diagnostics``.  ``IPB_PRIVATE_API=0`` in the environment forces both
fallbacks (``IPB_PRIVATE_API=waitset`` keeps only the wait set), so a user on
an untested rclpy or rmw can rule the fast paths out, and the tests can force
each fallback.
"""
import ctypes
import functools
import importlib.metadata
import os
import re
import sys

#: Package -> tested ``major.minor`` release series (ROS 2 Jazzy).
TESTED = {"rclpy": "7.1", "rcl": "9.2"}
#: Environment variable that disables the private paths ("0": both, "waitset": keep only the wait set).
ENV = "IPB_PRIVATE_API"
#: ``rcl_ret_t`` codes of rcl/types.h that mean "this rmw cannot do it".
RCL_RET_UNSUPPORTED = 3
#: ``_rclpy.WaitSet`` methods the loop calls.
WAITSET_METHODS = ("clear_entities", "add_subscription", "add_timer", "add_guard_condition", "wait",
                   "is_ready")


def _package_xml_version(share_dir, name):
    try:
        with open(os.path.join(share_dir, name, "package.xml"), encoding="utf-8") as fh:
            found = re.search(r"<version>\s*([^<\s]+)\s*</version>", fh.read())
    except OSError:
        return None
    return found.group(1) if found else None


def _loaded_library_prefix(soname):
    """Install prefix of a shared library this process has mapped (``<prefix>/lib/<soname>``)."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                path = line.rsplit(None, 1)[-1]
                if os.path.basename(path) == soname:
                    return os.path.dirname(os.path.dirname(path))
    except OSError:
        pass
    return None


@functools.lru_cache(maxsize=None)
def package_version(name):
    """Version of ROS package ``name`` from its ``package.xml``, or None when it cannot be found.

    Looked up in the ament index prefixes (``AMENT_PREFIX_PATH``), in the
    prefix of the loaded ``lib<name>.so`` (rcl), and in this Python's prefix
    (the PyPI wheels install ``share/<pkg>/package.xml`` there), then in the
    distribution metadata.
    """
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    lib_prefix = _loaded_library_prefix(f"lib{name}.so")
    if lib_prefix:
        prefixes.insert(0, lib_prefix)
    prefixes.append(sys.prefix)
    for prefix in prefixes:
        version = _package_xml_version(os.path.join(prefix, "share"), name)
        if version:
            return version
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def version_problem(name):
    """None when ``name``'s version is in :data:`TESTED`'s series, else why not."""
    version = package_version(name)
    if version is None:
        return f"{name} version unknown (tested {TESTED[name]}.x)"
    if version != TESTED[name] and not version.startswith(TESTED[name] + "."):
        return f"{name} {version} is not the tested {TESTED[name]}.x"
    return None


def _disabled(path):
    value = os.environ.get(ENV, "").strip().lower()
    if value in ("0", "off", "no", "false", "none"):
        return f"{ENV}={os.environ[ENV]}"
    if path == "rcl_callback" and value == "waitset":
        return f"{ENV}={os.environ[ENV]}"
    return None


def _waitset_signature_problem(rclpy_impl):
    cls = getattr(rclpy_impl, "WaitSet", None)
    if cls is None:
        return "rclpy has no _rclpy.WaitSet"
    missing = [m for m in WAITSET_METHODS if not hasattr(cls, m)]
    if missing:
        return f"_rclpy.WaitSet lacks {', '.join(missing)}"
    doc = (cls.__init__.__doc__ or "").splitlines()
    head = doc[0] if doc else ""
    # pybind11 writes the signature as the docstring's first line: six counts, then the context
    if head.count("arg") != 7 or "Context" not in head.rsplit("arg6", 1)[-1]:
        return f"_rclpy.WaitSet signature changed: {head.strip() or 'no signature'}"
    return None


def waitset_problem():
    """None when :mod:`ipb_msgs.fast_loop` may drive ``_rclpy.WaitSet`` itself, else the reason."""
    reason = _disabled("waitset") or version_problem("rclpy")
    if reason:
        return reason
    try:
        from rclpy.impl.implementation_singleton import rclpy_implementation
    except ImportError as exc:
        return f"rclpy's implementation module cannot be imported ({exc})"
    return _waitset_signature_problem(rclpy_implementation)


def rcl_callback_problem():
    """None when rcl's on-new-message callback may be registered through ctypes, else the reason."""
    reason = _disabled("rcl_callback") or waitset_problem() or version_problem("rcl")
    if reason:
        return reason
    try:
        lib = ctypes.CDLL("librcl.so")
        lib.rcl_subscription_set_on_new_message_callback  # noqa: B018 - the symbol must exist
    except (OSError, AttributeError) as exc:
        return f"librcl.so has no rcl_subscription_set_on_new_message_callback ({exc})"
    return None
