"""Kept name: the module is ``uav_fuzzy_sim.sim.loop`` (this name is an alias of it)."""
import importlib
import sys

sys.modules[__name__] = importlib.import_module("uav_fuzzy_sim.sim.loop")
