"""Kept name: the module is ``uav_fuzzy_sim.graph.sim_node`` (this name is an alias of it)."""
import importlib
import sys

if __name__ == "__main__":  # `python -m uav_fuzzy_sim.sim_node`, as before
    from uav_fuzzy_sim.graph.sim_node import main

    raise SystemExit(main())
sys.modules[__name__] = importlib.import_module("uav_fuzzy_sim.graph.sim_node")
