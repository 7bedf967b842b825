"""Reference engines built from our definitions: scikit-fuzzy and pyfuzzylite (GPL-3.0; bench and
tests only, never imported by the packages)."""
import numpy as np


def skfuzzy_simulation(defn, input_step=0.01, cache=False):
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
    rules = [ctrl.Rule(variables[r.antecedents[0][0]][r.antecedents[0][1]] & variables[r.antecedents[1][0]][r.antecedents[1][1]],
                       [variables[o][t] for o, t in r.consequents]) for r in defn.rules]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=cache)


def fuzzylite_engine(defn):
    import fuzzylite as fl

    from uav_fuzzy_nav.fuzzy.fll import to_fll
    return fl.FllImporter().from_string(to_fll(defn))
