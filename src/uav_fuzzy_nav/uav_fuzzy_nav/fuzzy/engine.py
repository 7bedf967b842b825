"""Mamdani max-min inference with centroid defuzzification, on scalars or numpy arrays.

Built once from a :class:`FuzzyDefinition` (like scikit-fuzzy's ``ControlSystem``);
each evaluation is a pure function of its inputs (like one ``ControlSystemSimulation``
step, without its state or cost).

Semantics, matching ``skfuzzy.control`` with ``clip_to_bounds=True``:

* inputs outside their universe are clipped to it;
* rule strength = min of the antecedent memberships (AND = min);
* each output term is clipped at the max strength of the rules concluding it
  (implication = min, aggregation = max);
* crisp output = centroid of the aggregated set: with ``centroid: sampled`` (the default) sampled
  on ``resolution`` points of the output universe and integrated as a piecewise-linear function
  (as skfuzzy's centroid); with ``centroid: exact`` integrated in closed form between the
  breakpoints of the clipped triangles/trapezoids (no discretization error).

Where no rule fires (aggregated area zero, only possible for definitions whose terms do
not cover their universe), the output's documented ``default`` is returned: no exception.
Non-finite inputs raise ``ValueError`` naming the input: callers sanitize first.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from .definition import FuzzyDefinition, load_definition

# the compiled path (None without numba: the numpy path below gives the same numbers, slower);
# from ..jit so that the on-disk cache is keyed by the kernels' sources (jit/cache.py)
from ..jit import numba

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
            self._scratch = make_scratch(self._compiled)

    @property
    def tables(self):
        """The compiled tables (for numba kernels calling ``infer_row``), or None if this system
        has terms the compiled path does not cover."""
        return self._compiled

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
            if self.definition.centroid == "exact":
                traps = np.array([_trapezoid_params(mf) for _, mf in var.terms])[None]
                t_max = len(var.terms)
                work = (np.empty(t_max, dtype=np.int64), np.empty(4 * t_max + 2), np.empty(t_max), np.empty(t_max))
                for n in range(len(flat)):
                    crisp[n] = _centroid_exact(cut[n:n + 1], 0, traps, t_max, var.universe[0], var.universe[1],
                                               var.default, *work)
                out[var.name] = float(crisp[0]) if scalar else crisp.reshape(shape)
                continue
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
            out = np.empty(len(self.output_names))
            _infer_row(x1, x2, c, self._scratch, out)
            return {name: float(out[o]) for o, name in enumerate(self.output_names)}
        arrays = self._prepare(inputs)
        a, b = (np.ascontiguousarray(arrays[n], dtype=float).ravel() for n in self.input_names)
        out = np.empty((len(self.output_names), a.size))
        _infer(a, b, c, self._scratch, out)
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


SAMPLED, EXACT = 0, 1  # the ``method`` entry of the compiled tables


def _compile(definition, rules, outputs):
    """The tables of ``infer_row`` (a plain tuple, so that numba kernels can take it): input
    trapezoids, universes, rule term indices, the sampled output terms (padded to the largest
    term count) with each term's support on the grid, the output terms as trapezoids (for the
    exact centroid), term counts, output universes, defaults and the method."""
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
    traps = np.zeros((n_out, t_max, 4))
    n_terms = np.zeros(n_out, dtype=np.int64)
    out_uni = np.zeros((n_out, 2))
    defaults = np.zeros(n_out)
    for o, (var, grid, mf, _) in enumerate(outputs):
        rout[:, o] = [var.term_names.index(dict(r.consequents)[var.name]) for r in rules]
        mfs[o, : len(mf)] = mf
        grids[o] = grid
        defaults[o] = var.default
        n_terms[o] = len(var.terms)
        out_uni[o] = var.universe
        for t, (_, term) in enumerate(var.terms):
            if term.shape in ("triangle", "trapezoid"):
                traps[o, t] = _trapezoid_params(term)
        for t in range(len(mf)):
            nz = np.flatnonzero(mf[t] > 0.0)
            support[o, t] = (max(nz[0] - 1, 0), min(nz[-1] + 2, g)) if nz.size else (0, 0)
    method = EXACT if definition.centroid == "exact" else SAMPLED
    return (p1, p2, uni, r1, r2, rout, mfs, grids, support, traps, n_terms, out_uni, defaults, method)


def make_scratch(tables):
    """Work arrays of ``infer_row`` for one system (allocated once, reused every call)."""
    p1, p2, _, _, _, _, mfs, _, _, _, _, _, _, _ = tables
    n_out, t_max, _ = mfs.shape
    return (np.empty(p1.shape[0]), np.empty(p2.shape[0]), np.empty((n_out, t_max)),
            np.empty(t_max, dtype=np.int64), np.empty(4 * t_max + 2), np.empty(t_max), np.empty(t_max))


def _infer_row_py(x1, x2, tables, scratch, out):
    """One inference: memberships (trapezoids), rule strengths (AND = min), the clip level of
    each output term (max), then the centroid of the aggregate, into ``out`` (n_out,)."""
    p1, p2, uni, r1, r2, rout, mfs, grids, support, traps, n_terms, out_uni, defaults, method = tables
    mu1, mu2, cut, active, xs, y0, y1 = scratch
    n_out = mfs.shape[0]
    a = min(max(x1, uni[0, 0]), uni[0, 1])
    b = min(max(x2, uni[1, 0]), uni[1, 1])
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
        if method == EXACT:
            out[o] = _centroid_exact(cut, o, traps, n_terms[o], out_uni[o, 0], out_uni[o, 1], defaults[o],
                                     active, xs, y0, y1)
        else:
            out[o] = _centroid_sampled(cut, o, mfs, grids, support, defaults[o], active)


def _centroid_sampled_py(cut, o, mfs, grids, support, default, active):
    """Centroid of the aggregate (max of the clipped terms) sampled on the output grid over the
    support of the terms that fire, integrated as a piecewise-linear function (skfuzzy's rule)."""
    t_max, g = mfs.shape[1], mfs.shape[2]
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
    return moment / area if area > 0.0 else default


def _centroid_exact_py(cut, o, traps, n_terms, u_lo, u_hi, default, active, xs, y0, y1):
    """Exact centroid of the aggregate of clipped trapezoids over the universe [u_lo, u_hi].

    Between consecutive breakpoints (the universe ends, each firing term's feet and the points
    where it reaches its clip level) every clipped term is linear; the aggregate there is the
    upper envelope of those lines, followed from left to right through its crossings, and each
    linear piece is integrated in closed form. Lines are taken from two interior points of the
    interval, so vertical edges (shoulders) need no special case."""
    n_active = 0
    n_x = 2
    xs[0] = u_lo
    xs[1] = u_hi
    for t in range(n_terms):
        c = cut[o, t]
        if c > 0.0:
            active[n_active] = t
            n_active += 1
            a, b, cc, d = traps[o, t, 0], traps[o, t, 1], traps[o, t, 2], traps[o, t, 3]
            for x in (a, a + c * (b - a), d - c * (d - cc), d):
                xs[n_x] = min(max(x, u_lo), u_hi)
                n_x += 1
    if n_active == 0:
        return default
    for i in range(1, n_x):  # insertion sort (at most 4 per term + 2 points)
        v = xs[i]
        j = i - 1
        while j >= 0 and xs[j] > v:
            xs[j + 1] = xs[j]
            j -= 1
        xs[j + 1] = v
    area = 0.0
    moment = 0.0
    for i in range(n_x - 1):
        xa, xb = xs[i], xs[i + 1]
        w = xb - xa
        if not w > 0.0:
            continue
        q1, q3 = xa + 0.25 * w, xa + 0.75 * w
        n_lines = 0
        for j in range(n_active):
            t = active[j]
            if traps[o, t, 0] >= xb or traps[o, t, 3] <= xa:
                continue  # this term is zero on the whole interval
            c = cut[o, t]
            m1 = _trap(q1, traps[o, t, 0], traps[o, t, 1], traps[o, t, 2], traps[o, t, 3])
            m3 = _trap(q3, traps[o, t, 0], traps[o, t, 1], traps[o, t, 2], traps[o, t, 3])
            m1 = c if c < m1 else m1
            m3 = c if c < m3 else m3
            y0[n_lines] = 1.5 * m1 - 0.5 * m3  # the line through both, at the interval ends
            y1[n_lines] = 1.5 * m3 - 0.5 * m1
            n_lines += 1
        if n_lines == 0:
            continue
        # the line on top at the left end (ties: the steeper one stays on top)
        cur = 0
        for j in range(1, n_lines):
            if y0[j] > y0[cur] or (y0[j] == y0[cur] and y1[j] - y0[j] > y1[cur] - y0[cur]):
                cur = j
        s = 0.0
        while True:
            slope = y1[cur] - y0[cur]
            nxt = -1
            s_next = 1.0
            for j in range(n_lines):
                sl = y1[j] - y0[j]
                if sl > slope:
                    sc = (y0[cur] - y0[j]) / (sl - slope)  # where line j overtakes the current one
                    if sc > s and (sc < s_next or (sc == s_next and nxt >= 0 and sl > y1[nxt] - y0[nxt])):
                        s_next = sc
                        nxt = j
            ya = max(y0[cur] + slope * s, 0.0)
            yb = max(y0[cur] + slope * s_next, 0.0)
            x0 = xa + s * w
            dx = (s_next - s) * w
            area += 0.5 * dx * (ya + yb)
            moment += dx * (x0 * 0.5 * (ya + yb) + dx * (ya + 2.0 * yb) / 6.0)
            if nxt < 0:
                break
            s = s_next
            cur = nxt
    return moment / area if area > 0.0 else default


def _infer_py(x1, x2, tables, scratch, out):
    """Every row of ``x1``, ``x2`` (N,) into ``out`` (n_out, N)."""
    n_out = out.shape[0]
    col = np.empty(n_out)
    for n in range(x1.shape[0]):
        _infer_row(x1[n], x2[n], tables, scratch, col)
        for o in range(n_out):
            out[o, n] = col[o]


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
    _centroid_sampled = numba.njit(cache=True)(_centroid_sampled_py)
    _centroid_exact = numba.njit(cache=True)(_centroid_exact_py)
    _infer_row = numba.njit(cache=True)(_infer_row_py)
    _infer = numba.njit(cache=True)(_infer_py)
else:  # pragma: no cover
    _trap, _centroid_sampled, _centroid_exact = _trap_py, _centroid_sampled_py, _centroid_exact_py
    _infer_row, _infer = _infer_row_py, _infer_py

#: one inference of a compiled system, callable from other numba kernels:
#: ``infer_row(x1, x2, fis.tables, make_scratch(fis.tables), out)``
infer_row = _infer_row
