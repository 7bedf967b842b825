"""Kept name: the stages live in ``uav_fuzzy_nav.resolution`` (one file per method); this name is an alias of it."""
import importlib
import sys

sys.modules[__name__] = importlib.import_module("uav_fuzzy_nav.resolution")
