"""scikit-fuzzy built from one of our definitions: the reference the engine is checked and
benchmarked against (tests and bench only; never used at run time)."""
import numpy as np

from .definition import FuzzyDefinition


def skfuzzy_simulation(defn: FuzzyDefinition, input_step: float = 0.01, cache: bool = False):
    """A ``skfuzzy.control.ControlSystemSimulation`` of ``defn``: inputs sampled every ``input_step``,
    outputs on the definition's own grid, one skfuzzy rule per table cell. ``cache`` off by default
    so that repeated inputs are really computed."""
    import skfuzzy.control as ctrl

    variables = {}
    for var in defn.inputs:
        u = np.linspace(*var.universe, int(round((var.universe[1] - var.universe[0]) / input_step)) + 1)
        ant = ctrl.Antecedent(u, var.name)
        for term, mf in var.terms:
            ant[term] = mf(u)
        variables[var.name] = ant
    for var in defn.outputs:
        u = np.linspace(*var.universe, defn.resolution)
        con = ctrl.Consequent(u, var.name, defuzzify_method="centroid")
        for term, mf in var.terms:
            con[term] = mf(u)
        variables[var.name] = con
    rules = []
    for rule in defn.rules:
        (i1, t1), (i2, t2) = rule.antecedents
        rules.append(ctrl.Rule(variables[i1][t1] & variables[i2][t2], [variables[o][t] for o, t in rule.consequents]))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=cache)
