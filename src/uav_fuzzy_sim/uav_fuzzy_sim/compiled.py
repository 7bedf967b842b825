"""Kept name: the kernels are ``uav_fuzzy_sim.sim.compiled`` (this name is an alias of it), and
``python -m uav_fuzzy_sim.compiled`` is the warm-up, ``uav_fuzzy_sim.evaluation.warmup``."""
import importlib
import sys

if __name__ == "__main__":  # `python -m uav_fuzzy_sim.compiled`, as before
    from uav_fuzzy_sim.evaluation.warmup import main

    raise SystemExit(main())
sys.modules[__name__] = importlib.import_module("uav_fuzzy_sim.sim.compiled")
