"""ament_python package: the pure navigation core (no ROS imports in the core modules)."""
import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "uav_fuzzy_nav"


def config_files():
    """Install this package's config/ into share/<pkg>/config (found through the ament index)."""
    out = []
    for sub in sorted({os.path.dirname(p) for p in glob(os.path.join("config", "**", "*.yaml"), recursive=True)}):
        out.append((os.path.join("share", PACKAGE, sub), sorted(glob(os.path.join(sub, "*.yaml")))))
    return out


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ] + config_files(),
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="uav_fuzzy_nav maintainers",
    maintainer_email="maintainers@uav-fuzzy-nav.org",
    description="Cascaded fuzzy reactive navigation core (Chak and Varatharajoo 2014).",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": [
        "fis = uav_fuzzy_nav.fis:main",
        "conflict_detector = uav_fuzzy_nav.detector_node:main",
        "fuzzy_controller = uav_fuzzy_nav.controller_node:main",
        "traffic = uav_fuzzy_nav.traffic_node:main",
        "ardupilot_bridge = uav_fuzzy_nav.ardupilot_node:main",
        "mavlink_bridge = uav_fuzzy_nav.mavlink_node:main",
        "container = uav_fuzzy_nav.container:main",
    ]},
)
