"""Every ipb exception type derives from ipb_msgs.errors.IpbError (and still from ValueError)."""
import importlib
import inspect
import pkgutil

import pytest

from ipb_msgs.errors import IpbError, UsageError

PACKAGES = ("ipb_msgs", "ipb_sim", "ipb_control", "ipb_daq", "ipb_vision", "ipb_bringup")


def _modules():
    for name in PACKAGES:
        pkg = importlib.import_module(name)
        for info in pkgutil.walk_packages(pkg.__path__, name + "."):
            if ".nodes." in info.name or info.name.endswith(".nodes") or ".launch" in info.name:
                continue  # ROS wiring: imports rclpy, defines no error types
            yield info.name


def _error_classes():
    found = []
    for name in _modules():
        module = importlib.import_module(name)
        for _, obj in inspect.getmembers(module, inspect.isclass):
            if (obj.__module__ == name and issubclass(obj, Exception) and not issubclass(obj, Warning)
                    and obj is not IpbError):
                found.append(obj)
    return found


ERRORS = _error_classes()


def test_the_packages_define_about_thirty_error_types():
    assert len(ERRORS) >= 30


@pytest.mark.parametrize("cls", ERRORS, ids=lambda c: f"{c.__module__}.{c.__name__}")
def test_error_type_derives_from_ipb_error_and_value_error(cls):
    assert issubclass(cls, IpbError) and issubclass(cls, ValueError)


def test_usage_error_is_an_ipb_error():
    assert issubclass(UsageError, IpbError) and issubclass(UsageError, ValueError)
