"""``python -m uav_fuzzy_sim.evaluation.montecarlo``."""
import sys

from .cli import main

sys.exit(main())
