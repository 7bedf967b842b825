"""``python -m uav_fuzzy_nav.container``: several of our nodes in one process under one executor.

What a ROS 2 component container does, for rclpy nodes: each ``--node MODULE`` group names a
node module (one that runs alone with ``python -m MODULE``; its ``NODE`` is the node class) and
the ROS arguments of that node alone, exactly as it would take them on its own command line::

    python -m uav_fuzzy_nav.container \\
        --node uav_fuzzy_nav.detector_node --ros-args --params-file det.yaml -r __ns:=/uav1 \\
        --node uav_fuzzy_nav.controller_node --ros-args --params-file ctl.yaml -r __ns:=/uav1

Each node keeps its own name, namespace, parameters, remappings, lifecycle services and
logger (every log line names it); ``autostart`` works per node. The process runs until every
node has been shut down through its lifecycle (exit 0), or SIGINT/SIGTERM (exit 0); a bad
parameter of any node exits 2 naming it, an exception in any node's callback exits 1. One
executor thread serves them all: composition saves a process, an interpreter and the numba
runtime per node (about 1.2 s of CPU and 150 MiB each here) and a context switch per message,
and gives up isolation (one node's fault stops its companions) and the use of a second core
(docs/ros-interface.md "Composition").
"""
from __future__ import annotations

import functools
import importlib
import sys

from .ros.spin import run_nodes

USAGE = "usage: python -m uav_fuzzy_nav.container --node MODULE [--ros-args ...] [--node MODULE [--ros-args ...]] ..."


class UsageError(ValueError):
    """A command line the container cannot run."""


def parse(argv: list[str]) -> list[tuple[str, list[str]]]:
    """``[(module, that node's ROS arguments)]`` of a container command line (UsageError naming
    what is wrong: no ``--node``, a group without a module, arguments outside ``--ros-args``)."""
    if not argv or argv[0] != "--node":
        raise UsageError(f"expected --node MODULE first, got {argv[0]!r}" if argv else "no --node given")
    groups: list[tuple[str, list[str]]] = []
    for token in argv:
        if token == "--node":
            groups.append(("", []))
        elif not groups[-1][0]:
            if token.startswith("-"):
                raise UsageError(f"--node needs a module name, got {token!r}")
            groups[-1] = (token, [])
        else:
            groups[-1][1].append(token)
    for module, args in groups:
        if not module:
            raise UsageError("--node needs a module name")
        if args and args[0] != "--ros-args":
            raise UsageError(f"{module}: its arguments must start with --ros-args, got {args[0]!r}")
    return groups


def node_class(module: str):
    """The ``NODE`` class of a node module (UsageError naming the module otherwise)."""
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise UsageError(f"{module}: cannot import it: {exc}") from exc
    cls = getattr(mod, "NODE", None)
    if cls is None:
        raise UsageError(f"{module}: not a node module (it has no NODE)")
    return cls


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] in (["-h"], ["--help"]):
        print(f"{USAGE}\n\n{__doc__}")
        return 0
    try:
        groups = parse(argv)
        makers = [functools.partial(node_class(module), cli_args=args, use_global_arguments=False)
                  for module, args in groups]
    except UsageError as exc:
        print(f"error: {exc}\n{USAGE}", file=sys.stderr)
        return 2
    # no process-wide ROS arguments: each node's are its own (cli_args above)
    return run_nodes(makers, args=[sys.argv[0]])


if __name__ == "__main__":
    raise SystemExit(main())
