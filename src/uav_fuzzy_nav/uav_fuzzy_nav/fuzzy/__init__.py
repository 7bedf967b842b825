"""Fuzzy systems as data (definition), their Mamdani engine, and FLL export."""
from .definition import FuzzyDefinition, MembershipFunction, Rule, Variable, load_definition
from .engine import FuzzySystem, centroid

__all__ = ["FuzzyDefinition", "MembershipFunction", "Rule", "Variable", "load_definition",
           "FuzzySystem", "centroid"]
