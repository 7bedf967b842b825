"""Mamdani max-min inference with centroid defuzzification, on scalars or numpy arrays.

Built once from a :class:`FuzzyDefinition` (like scikit-fuzzy's ``ControlSystem``);
each evaluation is a pure function of its inputs (like one ``ControlSystemSimulation``
step, without its state or cost).

Semantics, matching ``skfuzzy.control`` with ``clip_to_bounds=True``:

* inputs outside their universe are clipped to it;
* rule strength = min of the antecedent memberships (AND = min);
* each output term is clipped at the max strength of the rules concluding it
  (implication = min, aggregation = max);
* crisp output = centroid of the aggregated set, sampled on ``resolution`` points of the
  output universe and integrated as a piecewise-linear function (as skfuzzy's centroid).

Where no rule fires (aggregated area zero, only possible for definitions whose terms do
not cover their universe), the output's documented ``default`` is returned: no exception.
Non-finite inputs raise ``ValueError`` naming the input: callers sanitize first.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from .definition import FuzzyDefinition, load_definition

ArrayLike = float | np.ndarray

_CHUNK = 2048  # rows per block when aggregating over the output grid (bounds memory)


class FuzzySystem:
    """A compiled Mamdani system; call it with keyword inputs, get a dict of outputs.

    Examples
    --------
    >>> oaflc = FuzzySystem.load("oaflc")            # doctest: +SKIP
    >>> oaflc(d_o=2.0, theta_o1=-10.0)               # doctest: +SKIP
    {'v': 1.04..., 'omega': 4.1...}
    """

    def __init__(self, definition: FuzzyDefinition):
        self.definition = definition
        self.input_names = definition.input_names
        self.output_names = definition.output_names
        rules = definition.rules
        # Antecedent term index of each rule, per input.
        self._ante = {
            var.name: np.array([var.term_names.index(dict(r.antecedents)[var.name]) for r in rules])
            for var in definition.inputs
        }
        self._outputs = []
        for var in definition.outputs:
            grid = np.linspace(var.universe[0], var.universe[1], definition.resolution)
            mfs = np.stack([mf(grid) for _, mf in var.terms])  # (T, G)
            cons = np.array([var.term_names.index(dict(r.consequents)[var.name]) for r in rules])
            rules_of_term = [np.flatnonzero(cons == t) for t in range(len(var.terms))]
            self._outputs.append((var, grid, mfs, rules_of_term))

    @classmethod
    def load(cls, name_or_path: str) -> "FuzzySystem":
        """Build from ``config/fuzzy/<name>.yaml`` or a YAML path."""
        return cls(load_definition(name_or_path))

    def memberships(self, name: str, x: ArrayLike) -> np.ndarray:
        """Membership of ``x`` (clipped to the universe) in each term of input ``name``: (..., T)."""
        var = self.definition.variable(name)
        x = np.clip(np.asarray(x, dtype=float), *var.universe)
        return np.stack([mf(x) for _, mf in var.terms], axis=-1)

    def rule_strengths(self, **inputs: ArrayLike) -> np.ndarray:
        """Firing strength of every rule (table cell, row-major): shape (..., R)."""
        arrays = self._prepare(inputs)
        strength = None
        for name, x in arrays.items():
            mu = self.memberships(name, x)[..., self._ante[name]]
            strength = mu if strength is None else np.minimum(strength, mu)
        return strength

    def __call__(self, **inputs: ArrayLike) -> dict[str, ArrayLike]:
        """Evaluate the system; scalars in give floats out, arrays (broadcast) give arrays."""
        scalar = all(np.ndim(v) == 0 for v in inputs.values())
        strength = self.rule_strengths(**inputs)
        shape = strength.shape[:-1]
        flat = strength.reshape(-1, strength.shape[-1])
        out: dict[str, ArrayLike] = {}
        for var, grid, mfs, rules_of_term in self._outputs:
            cut = np.stack(
                [flat[:, idx].max(axis=1) if idx.size else np.zeros(len(flat)) for idx in rules_of_term],
                axis=1,
            )  # (N, T): clipping level of each output term
            crisp = np.empty(len(flat))
            for start in range(0, len(flat), _CHUNK):
                block = cut[start:start + _CHUNK]
                agg = np.minimum(block[:, 0, None], mfs[0])
                for t in range(1, len(mfs)):
                    np.maximum(agg, np.minimum(block[:, t, None], mfs[t]), out=agg)
                crisp[start:start + _CHUNK] = centroid(grid, agg, var.default)
            out[var.name] = float(crisp[0]) if scalar else crisp.reshape(shape)
        return out

    evaluate = __call__

    def _prepare(self, inputs: Mapping[str, ArrayLike]) -> dict[str, np.ndarray]:
        missing = [n for n in self.input_names if n not in inputs]
        extra = [n for n in inputs if n not in self.input_names]
        if missing or extra:
            raise TypeError(
                f"{self.definition.name}: inputs are {list(self.input_names)}; "
                f"missing {missing}, unexpected {extra}"
            )
        arrays = {n: np.asarray(inputs[n], dtype=float) for n in self.input_names}
        for name, arr in arrays.items():
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{self.definition.name}: input {name} is not finite")
        return dict(zip(self.input_names, np.broadcast_arrays(*arrays.values())))


def centroid(grid: np.ndarray, mu: np.ndarray, default: float) -> np.ndarray:
    """Centroid of piecewise-linear sets ``mu`` (N, G) sampled on ``grid`` (G,); ``default`` where empty.

    Exact for the linear interpolant between samples (the rule skfuzzy's centroid uses).
    """
    dx = np.diff(grid)
    y1, y2 = mu[:, :-1], mu[:, 1:]
    area = (0.5 * dx * (y1 + y2)).sum(axis=1)
    moment = (dx * (grid[:-1] * 0.5 * (y1 + y2) + dx * (y1 + 2.0 * y2) / 6.0)).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        value = moment / area
    return np.where(area > 0.0, value, default)
