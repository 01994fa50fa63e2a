"""Every import of a package is a declared dependency (package.xml rosdep key, or setup.py for pip).

An import of a third-party or ROS module must appear in the package's ``package.xml``
(``exec_depend``/``depend``, by its rosdep key) and, unless it is a ROS package, in
``setup.py`` ``install_requires`` (by its PyPI name): ``rosdep install`` or ``pip install`` of a
single package then gives something that imports.  Modules with no rosdep key (``mcap``,
``mcap_ros2``, ``rosbags``, ``numba``, ``foxglove``, ``pysindy``, ``osqp``, ``dask``, ``distributed``) are pip-only: setup.py only, listed in docs/ros.md.
"""
import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("ipb_msgs", "ipb_sim", "ipb_control", "ipb_daq", "ipb_vision", "ipb_bringup")
ROS = {"rclpy", "sensor_msgs", "std_msgs", "std_srvs", "diagnostic_msgs", "rcl_interfaces",
       "rosgraph_msgs", "builtin_interfaces", "launch", "launch_ros", *PACKAGES}
#: import name -> (rosdep key or None for pip-only, PyPI name)
THIRD_PARTY = {"numpy": ("python3-numpy", "numpy"), "scipy": ("python3-scipy", "scipy"),
               "yaml": ("python3-yaml", "PyYAML"), "serial": ("python3-serial", "pyserial"),
               "cv2": ("python3-opencv", "opencv-python-headless"),
               "matplotlib": ("python3-matplotlib", "matplotlib"), "control": ("python3-control", "control"),
               "mcap": (None, "mcap"), "mcap_ros2": (None, "mcap-ros2-support"),
               "rosbags": (None, "rosbags"), "numba": (None, "numba"), "foxglove": (None, "foxglove-sdk"),
               "pysindy": (None, "pysindy"), "osqp": (None, "osqp"),
               "dask": (None, "dask"), "distributed": (None, "distributed")}
PIP_ONLY = sorted(pip for key, pip in THIRD_PARTY.values() if key is None)


def imports(pkg):
    mods = set()
    for path in (ROOT / pkg / pkg).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                mods |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                mods.add(node.module.split(".")[0])
    return {m for m in mods if m not in sys.stdlib_module_names and m != pkg}


def declared(pkg):
    xml = (ROOT / pkg / "package.xml").read_text()
    keys = set(re.findall(r"<(?:exec_)?depend(?:\s[^>]*)?>([^<]+)</(?:exec_)?depend>", xml))
    setup = (ROOT / pkg / "setup.py").read_text()
    requires = re.search(r"install_requires=\[([^\]]*)\]", setup).group(1)
    return keys, {r.split("=")[0].split("<")[0].split(">")[0].strip() for r in re.findall(r'"([^"]+)"', requires)}


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_import_is_declared(pkg):
    keys, requires = declared(pkg)
    for mod in sorted(imports(pkg)):
        if mod in ROS:
            assert mod in keys, f"{pkg} imports {mod}: add <exec_depend>{mod}</exec_depend>"
            continue
        assert mod in THIRD_PARTY, f"{pkg} imports {mod}: not in this test's table of known dependencies"
        key, pip = THIRD_PARTY[mod]
        if key is not None:
            assert key in keys, f"{pkg} imports {mod}: add <exec_depend>{key}</exec_depend>"
        assert pip in requires, f"{pkg} imports {mod}: add {pip!r} to install_requires"


def test_pip_only_dependencies_are_documented():
    text = (ROOT / "docs" / "ros.md").read_text()
    for pip in PIP_ONLY:
        assert f"`{pip}`" in text
