"""ipb_msgs.private_api: the rclpy/rcl versions and symbols the private fast paths were written for."""
import pytest

from ipb_msgs import private_api


@pytest.mark.parametrize("version, ok", [("7.1.5", True), ("7.1", True), ("7.1.12", True),
                                         ("7.2.0", False), ("7.10.1", False), ("6.1.5", False)])
def test_version_series(monkeypatch, version, ok):
    monkeypatch.setattr(private_api, "package_version", lambda name: version)
    problem = private_api.version_problem("rclpy")
    assert (problem is None) == ok
    if not ok:
        assert problem == f"rclpy {version} is not the tested 7.1.x"


def test_unknown_version_is_a_problem(monkeypatch):
    monkeypatch.setattr(private_api, "package_version", lambda name: None)
    assert private_api.version_problem("rcl") == "rcl version unknown (tested 9.2.x)"


def test_this_install_is_the_tested_one(monkeypatch):
    # the wheels requirements.txt pins are inside TESTED: the fast paths are used here
    monkeypatch.delenv(private_api.ENV, raising=False)
    import rclpy  # noqa: F401 - maps librcl.so, as every node process has
    assert private_api.package_version("rclpy").startswith("7.1.")
    assert private_api.package_version("rcl").startswith("9.2.")
    assert private_api.waitset_problem() is None
    assert private_api.rcl_callback_problem() is None


@pytest.mark.parametrize("value, waitset_off, callback_off", [
    ("0", True, True), ("off", True, True), ("waitset", False, True), ("1", False, False), ("", False, False)])
def test_environment_switch(monkeypatch, value, waitset_off, callback_off):
    monkeypatch.setenv(private_api.ENV, value)
    assert (private_api.waitset_problem() is not None) == waitset_off
    assert (private_api.rcl_callback_problem() is not None) == callback_off


class _Sig:
    def __init__(self, doc):
        self.__doc__ = doc


def _fake_impl(doc, methods=private_api.WAITSET_METHODS):
    cls = type("WaitSet", (), {m: None for m in methods})
    cls.__init__ = _Sig(doc)
    return type("impl", (), {"WaitSet": cls})


GOOD = ("__init__(self: rclpy._rclpy_pybind11.WaitSet, arg0: int, arg1: int, arg2: int, arg3: int, "
        "arg4: int, arg5: int, arg6: rclpy._rclpy_pybind11.Context) -> None")


@pytest.mark.parametrize("impl, expect", [
    (_fake_impl(GOOD), None),
    (_fake_impl(GOOD.replace("arg5: int, ", "")), "signature changed"),
    (_fake_impl(GOOD.replace("arg6: rclpy._rclpy_pybind11.Context", "arg6: int")), "signature changed"),
    (_fake_impl(GOOD, methods=("wait",)), "lacks clear_entities"),
    (type("impl", (), {}), "no _rclpy.WaitSet"),
])
def test_waitset_signature_check(impl, expect):
    problem = private_api._waitset_signature_problem(impl)
    assert problem is None if expect is None else expect in problem


def test_version_is_read_from_package_xml(tmp_path, monkeypatch):
    share = tmp_path / "share" / "rclpy"
    share.mkdir(parents=True)
    (share / "package.xml").write_text("<package><name>rclpy</name><version> 7.1.9 </version></package>")
    private_api.package_version.cache_clear()
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    try:
        assert private_api.package_version("rclpy") == "7.1.9"
    finally:
        private_api.package_version.cache_clear()
