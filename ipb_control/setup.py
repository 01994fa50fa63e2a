"""ament_python package ipb_control; also pip-installable (see README)."""
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "ipb_control"
# One source of truth for the description: package.xml.
_XML = (Path(__file__).parent / "package.xml").read_text()
_DESCRIPTION = _XML.split("<description>")[1].split("</description>")[0]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    include_package_data=True,
    package_data={PACKAGE: ["**/*.yaml", "**/*.xml", "**/*.msg"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/launch", glob("launch/*.py")),
        ("share/" + PACKAGE + "/config", glob("config/*")),
    ],
    install_requires=["setuptools", "PyYAML", "control", "numpy", "scipy", "osqp"],
    zip_safe=True,
    maintainer="ipb developers",
    maintainer_email="ipb@example.org",
    description=_DESCRIPTION,
    license="MIT",
    entry_points={"console_scripts": ['controller = ipb_control.nodes.controller_node:main', 'calibration = ipb_control.nodes.calibration_node:main'],
                  # laws beyond plugin.BUILTIN, found by name through this group (ipb_control.plugin)
                  "ipb.controllers": ["mpc = ipb_control.laws.mpc:MPCController"]},
)
