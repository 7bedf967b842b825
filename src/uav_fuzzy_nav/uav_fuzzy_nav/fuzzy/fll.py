"""Export a FuzzyDefinition in fuzzylite's FLL language (fuzzylite, pyfuzzylite, QtFuzzyLite).

Mapping of our semantics onto FLL: inputs ``lock-range: true`` (values clipped to the
universe, as our engine does), Minimum conjunction and implication, Maximum aggregation,
``Centroid <resolution>`` defuzzifier, the output's ``default`` where no rule fires.
Shapes: triangle -> Triangle a b c; trapezoid -> Trapezoid a b c d; gaussian -> Gaussian
mean sigma; gbell [width, slope, center] -> Bell center width slope; sigmoid
[inflection, slope] -> Sigmoid inflection slope.
"""
from __future__ import annotations

from .definition import FuzzyDefinition, MembershipFunction


def _num(x: float) -> str:
    return f"{x:.10g}" if x != int(x) else f"{x:.3f}"


def _term(name: str, mf: MembershipFunction) -> str:
    p = mf.params
    if mf.shape == "triangle":
        body = f"Triangle {_num(p[0])} {_num(p[1])} {_num(p[2])}"
    elif mf.shape == "trapezoid":
        body = "Trapezoid " + " ".join(_num(v) for v in p)
    elif mf.shape == "gaussian":
        body = f"Gaussian {_num(p[0])} {_num(p[1])}"
    elif mf.shape == "gbell":
        body = f"Bell {_num(p[2])} {_num(p[0])} {_num(p[1])}"
    elif mf.shape == "sigmoid":
        body = f"Sigmoid {_num(p[0])} {_num(p[1])}"
    else:  # pragma: no cover - validated at load
        raise ValueError(mf.shape)
    return f"  term: {name} {body}"


def to_fll(definition: FuzzyDefinition) -> str:
    """The system as FLL text (ends with a newline)."""
    lines = [f"Engine: {definition.name}"]
    if definition.description:
        lines.append(f"description: {definition.description}")
    for var in definition.inputs:
        lines += [f"InputVariable: {var.name}", "  enabled: true",
                  f"  range: {_num(var.universe[0])} {_num(var.universe[1])}", "  lock-range: true"]
        lines += [_term(n, mf) for n, mf in var.terms]
    for var in definition.outputs:
        lines += [f"OutputVariable: {var.name}", "  enabled: true",
                  f"  range: {_num(var.universe[0])} {_num(var.universe[1])}", "  lock-range: false",
                  "  aggregation: Maximum", f"  defuzzifier: Centroid {definition.resolution}",
                  f"  default: {_num(var.default)}", "  lock-previous: false"]
        lines += [_term(n, mf) for n, mf in var.terms]
    lines += ["RuleBlock: rules", "  enabled: true", "  conjunction: Minimum", "  disjunction: Maximum",
              "  implication: Minimum", "  activation: General"]
    for rule in definition.rules:
        ante = " and ".join(f"{v} is {t}" for v, t in rule.antecedents)
        cons = " and ".join(f"{v} is {t}" for v, t in rule.consequents)
        lines.append(f"  rule: if {ante} then {cons}")
    return "\n".join(lines) + "\n"
