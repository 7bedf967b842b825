"""Both package.xml files are valid ament_python manifests and declare every third-party module
their code imports: as a rosdep key, or as a pip-only comment (docs/architecture.md "Dependencies")."""
import ast
import subprocess
import sys
from pathlib import Path

import catkin_pkg.package

SRC = Path(__file__).resolve().parents[2]
#: import name -> the rosdep key, or the pip name a pip-only comment must mention
KEYS = {"numpy": "python3-numpy", "yaml": "python3-yaml", "numba": "python3-numba", "matplotlib": "python3-matplotlib",
        "networkx": "python3-networkx", "dask": "python3-dask", "tqdm": "python3-tqdm",
        "hypothesis": "python3-hypothesis", "pytest": "python3-pytest", "websockets": "python3-websockets",
        "catkin_pkg": "python3-catkin-pkg",
        # montecarlo's cluster: distributed (dask[distributed]) and cloudpickle, which dask itself
        # depends on, come with the python3-dask key (package.xml says so)
        "distributed": "python3-dask", "cloudpickle": "python3-dask"}
PIP_ONLY = {"pyrvo": "pyrvo", "skfuzzy": "scikit-fuzzy", "rosbags": "rosbags", "mcap": "mcap",
            "mcap_ros2": "mcap-ros2-support", "foxglove": "foxglove-sdk", "fuzzylite": "pyfuzzylite",
            "pymap3d": "pymap3d", "pymavlink": "pymavlink", "mavsdk": "mavsdk"}
OURS = {"uav_fuzzy_nav", "uav_fuzzy_sim"}


def _imports(folder: Path) -> set[str]:
    names = set()
    for path in folder.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
    local = {p.stem for p in folder.rglob("*.py")}  # a test module importing a sibling's helpers
    return names - set(sys.stdlib_module_names) - OURS - local - {"__future__"}


def test_colcon_sees_two_ament_python_packages():
    out = subprocess.run(["colcon", "list"], cwd=SRC.parent, capture_output=True, text=True, check=True).stdout
    assert "uav_fuzzy_nav\tsrc/uav_fuzzy_nav\t(ros.ament_python)" in out, out
    assert "uav_fuzzy_sim\tsrc/uav_fuzzy_sim\t(ros.ament_python)" in out, out


def test_every_imported_module_is_declared():
    for pkg in OURS:
        manifest = SRC / pkg / "package.xml"
        parsed = catkin_pkg.package.parse_package(manifest)
        text = manifest.read_text()
        for kind, folder, declared in (("exec", SRC / pkg / pkg, parsed.exec_depends),
                                       ("test", SRC / pkg / "test", parsed.exec_depends + parsed.test_depends)):
            keys = {d.name for d in declared}
            for module in sorted(_imports(folder)):
                if module in PIP_ONLY:
                    assert "pip-only" in text and PIP_ONLY[module] in text, f"{pkg}: {module} ({kind}) not named"
                else:
                    assert KEYS.get(module, module) in keys, f"{pkg}/package.xml: {kind} dependency {module} missing"
