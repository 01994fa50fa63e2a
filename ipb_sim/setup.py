"""ament_python package ipb_sim; also pip-installable (see README)."""
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "ipb_sim"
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
    install_requires=["setuptools", "PyYAML", "dask", "distributed", "matplotlib", "numba", "numpy",
                      "opencv-python-headless", "pysindy", "scipy"],
    zip_safe=True,
    maintainer="ipb developers",
    maintainer_email="ipb@example.org",
    description=_DESCRIPTION,
    license="MIT",
    entry_points={"console_scripts": ['plant = ipb_sim.nodes.plant_node:main', 'camera = ipb_sim.camera.camera_node:main', 'emulator = ipb_sim.daq_emulator_main:main']},
)
