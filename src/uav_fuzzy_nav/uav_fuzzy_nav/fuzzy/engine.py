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

try:  # the compiled path; without numba the numpy path below gives the same numbers, slower
    import numba
except ImportError:  # pragma: no cover
    numba = None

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

        # Compiled path (numba): every input term is a triangle or trapezoid.
        self._compiled = None
        if numba is not None and len(definition.inputs) == 2 and all(
                mf.shape in ("triangle", "trapezoid") for v in definition.inputs for _, mf in v.terms):
            self._compiled = _compile(definition, rules, self._outputs)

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
        if self._compiled is not None:
            return self._call_compiled(inputs, scalar)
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

    def _call_compiled(self, inputs: Mapping[str, ArrayLike], scalar: bool) -> dict[str, ArrayLike]:
        c = self._compiled
        if scalar and len(inputs) == 2:
            try:
                x1, x2 = float(inputs[self.input_names[0]]), float(inputs[self.input_names[1]])
            except KeyError:
                self._prepare(inputs)  # raises the documented TypeError
                raise
            if not (np.isfinite(x1) and np.isfinite(x2)):
                self._prepare(inputs)  # raises the documented ValueError
            out = np.empty((len(self.output_names), 1))
            _infer(np.array([x1]), np.array([x2]), *c, out)
            return {name: float(out[o, 0]) for o, name in enumerate(self.output_names)}
        arrays = self._prepare(inputs)
        a, b = (np.ascontiguousarray(arrays[n], dtype=float).ravel() for n in self.input_names)
        out = np.empty((len(self.output_names), a.size))
        _infer(a, b, *c, out)
        shape = arrays[self.input_names[0]].shape
        return {name: out[o].reshape(shape) for o, name in enumerate(self.output_names)}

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


def _trapezoid_params(mf) -> tuple[float, float, float, float]:
    p = mf.params
    return (p[0], p[1], p[1], p[2]) if mf.shape == "triangle" else tuple(p)


def _compile(definition, rules, outputs):
    """Arrays for ``_infer``: input trapezoids, universes, rule term indices, sampled output
    terms (padded to the largest term count) and each term's support on the grid."""
    v1, v2 = definition.inputs
    p1 = np.array([_trapezoid_params(mf) for _, mf in v1.terms])
    p2 = np.array([_trapezoid_params(mf) for _, mf in v2.terms])
    uni = np.array([v1.universe, v2.universe])
    r1 = np.array([v1.term_names.index(dict(r.antecedents)[v1.name]) for r in rules])
    r2 = np.array([v2.term_names.index(dict(r.antecedents)[v2.name]) for r in rules])
    n_out, t_max, g = len(outputs), max(len(o[2]) for o in outputs), definition.resolution
    rout = np.zeros((len(rules), n_out), dtype=np.int64)
    mfs = np.zeros((n_out, t_max, g))
    grids = np.zeros((n_out, g))
    support = np.zeros((n_out, t_max, 2), dtype=np.int64)
    defaults = np.zeros(n_out)
    for o, (var, grid, mf, _) in enumerate(outputs):
        rout[:, o] = [var.term_names.index(dict(r.consequents)[var.name]) for r in rules]
        mfs[o, : len(mf)] = mf
        grids[o] = grid
        defaults[o] = var.default
        for t in range(len(mf)):
            nz = np.flatnonzero(mf[t] > 0.0)
            support[o, t] = (max(nz[0] - 1, 0), min(nz[-1] + 2, g)) if nz.size else (0, 0)
    return p1, p2, uni, r1, r2, rout, mfs, grids, support, defaults


def _infer_py(x1, x2, p1, p2, uni, r1, r2, rout, mfs, grids, support, defaults, out):
    """Row by row: memberships (trapezoids), rule strengths (min), term cuts (max), then the
    aggregated set (max of clipped terms) sampled on the output grid over the support of the
    terms that fire, and its piecewise-linear centroid; compiled with numba when available."""
    n_out, t_max, g = mfs.shape
    mu1 = np.empty(p1.shape[0])
    mu2 = np.empty(p2.shape[0])
    cut = np.empty((n_out, t_max))
    active = np.empty(t_max, dtype=np.int64)
    for n in range(x1.shape[0]):
        a = min(max(x1[n], uni[0, 0]), uni[0, 1])
        b = min(max(x2[n], uni[1, 0]), uni[1, 1])
        for t in range(p1.shape[0]):
            mu1[t] = _trap(a, p1[t, 0], p1[t, 1], p1[t, 2], p1[t, 3])
        for t in range(p2.shape[0]):
            mu2[t] = _trap(b, p2[t, 0], p2[t, 1], p2[t, 2], p2[t, 3])
        cut[:, :] = 0.0
        for r in range(r1.shape[0]):
            strength = min(mu1[r1[r]], mu2[r2[r]])
            for o in range(n_out):
                k = rout[r, o]
                if strength > cut[o, k]:
                    cut[o, k] = strength
        for o in range(n_out):
            lo, hi, n_active = g, 0, 0
            for t in range(t_max):
                if cut[o, t] > 0.0:
                    active[n_active] = t
                    n_active += 1
                    lo = min(lo, support[o, t, 0])
                    hi = max(hi, support[o, t, 1])
            area = 0.0
            moment = 0.0
            prev = 0.0
            for i in range(lo, hi):
                y = 0.0
                for j in range(n_active):
                    t = active[j]
                    c = cut[o, t]
                    m = mfs[o, t, i]
                    v = c if c < m else m
                    if v > y:
                        y = v
                if i > lo:
                    x0 = grids[o, i - 1]
                    dx = grids[o, i] - x0
                    area += 0.5 * dx * (prev + y)
                    moment += dx * (x0 * 0.5 * (prev + y) + dx * (prev + 2.0 * y) / 6.0)
                prev = y
            out[o, n] = moment / area if area > 0.0 else defaults[o]


def _trap_py(x, a, b, c, d):
    if b == a:
        up = 1.0 if x >= a else 0.0
    else:
        up = min(max((x - a) / (b - a), 0.0), 1.0)
    if d == c:
        down = 1.0 if x <= d else 0.0
    else:
        down = min(max((d - x) / (d - c), 0.0), 1.0)
    return min(up, down)


if numba is not None:
    _trap = numba.njit(cache=True, inline="always")(_trap_py)
    _infer = numba.njit(cache=True)(_infer_py)
else:  # pragma: no cover
    _trap, _infer = _trap_py, _infer_py
