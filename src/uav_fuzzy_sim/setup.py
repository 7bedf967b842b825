"""ament_python package: point-mass simulation, scenarios and the fast-time runner."""
import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "uav_fuzzy_sim"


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
        ("share/" + PACKAGE + "/foxglove", ["foxglove/uav_fuzzy_nav.layout.json"]),
    ] + config_files(),
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="uav_fuzzy_nav maintainers",
    maintainer_email="maintainers@uav-fuzzy-nav.org",
    description="Point-mass UAV simulation and scenarios for uav_fuzzy_nav.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": [
        "run = uav_fuzzy_sim.evaluation.run:main",
        "uav_sim = uav_fuzzy_sim.graph.sim_node:main",
        "bringup = uav_fuzzy_sim.graph.bringup:main",
    ]},
)
