"""Fuzzy system definitions: YAML -> validated, frozen description (no evaluation here).

A definition holds universes, membership functions and the rule table written as a
matrix shaped like the paper's Table 1 / Table 2 (rows x columns, one cell = one output
term per output). The engine (``engine.py``), the FLL export (``fll.py``) and the
scikit-fuzzy reference in the tests are all built from this one object.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..configio import ConfigError, load_yaml, resolve

#: Shapes both scikit-fuzzy and fuzzylite's FLL have, with their parameter lists:
#: triangle [a, b, c]; trapezoid [a, b, c, d]; gaussian [mean, sigma];
#: gbell [width, slope, center] (1 / (1 + |(x - center) / width|^(2 slope)));
#: sigmoid [inflection, slope] (1 / (1 + exp(-slope (x - inflection)))).
#: defuzzification rules (``FuzzyDefinition.centroid``)
CENTROIDS = ("sampled", "exact")

SHAPES: dict[str, int] = {"triangle": 3, "trapezoid": 4, "gaussian": 2, "gbell": 3, "sigmoid": 2}


@dataclass(frozen=True)
class MembershipFunction:
    """One term's membership function: a shape from ``SHAPES`` and its parameters."""

    shape: str
    params: tuple[float, ...]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Membership degree of ``x`` (any array shape), in [0, 1]."""
        x = np.asarray(x, dtype=float)
        p = self.params
        if self.shape == "triangle":
            return _trapezoid(x, p[0], p[1], p[1], p[2])
        if self.shape == "trapezoid":
            return _trapezoid(x, *p)
        if self.shape == "gaussian":
            return np.exp(-0.5 * ((x - p[0]) / p[1]) ** 2)
        if self.shape == "gbell":
            return 1.0 / (1.0 + np.abs((x - p[2]) / p[0]) ** (2.0 * p[1]))
        if self.shape == "sigmoid":
            return 1.0 / (1.0 + np.exp(-p[1] * (x - p[0])))
        raise AssertionError(self.shape)


def _trapezoid(x: np.ndarray, a: float, b: float, c: float, d: float) -> np.ndarray:
    """Trapezoid with vertical edges allowed (a == b or c == d are shoulders)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(x >= a, 1.0, 0.0) if b == a else np.clip((x - a) / (b - a), 0.0, 1.0)
        down = np.where(x <= d, 1.0, 0.0) if d == c else np.clip((d - x) / (d - c), 0.0, 1.0)
    return np.minimum(up, down)


@dataclass(frozen=True)
class Variable:
    """A linguistic variable: universe [lo, hi], ordered terms, and (outputs) a default."""

    name: str
    universe: tuple[float, float]
    terms: tuple[tuple[str, MembershipFunction], ...]
    default: float | None = None  # outputs only: value where no rule fires

    @property
    def term_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.terms)

    def term(self, name: str) -> MembershipFunction:
        return dict(self.terms)[name]

    @property
    def span(self) -> float:
        return self.universe[1] - self.universe[0]


@dataclass(frozen=True)
class Rule:
    """IF in1 is t1 AND in2 is t2 THEN out1 is u1, out2 is u2 (Mamdani, AND = min)."""

    antecedents: tuple[tuple[str, str], ...]
    consequents: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class FuzzyDefinition:
    """A complete Mamdani system: the rule table is kept as the matrix the paper prints."""

    name: str
    description: str
    inputs: tuple[Variable, ...]
    outputs: tuple[Variable, ...]
    row_input: str
    column_input: str
    row_terms: tuple[str, ...]
    column_terms: tuple[str, ...]
    table: tuple[tuple[tuple[str, ...], ...], ...]  # [row][column] -> (term per output)
    resolution: int
    source: str = ""
    #: ``sampled``: centroid of the aggregate sampled on ``resolution`` points (scikit-fuzzy's
    #: rule); ``exact``: integrated between its breakpoints (output terms triangles/trapezoids)
    centroid: str = "sampled"

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.outputs)

    def variable(self, name: str) -> Variable:
        for var in self.inputs + self.outputs:
            if var.name == name:
                return var
        raise KeyError(name)

    @property
    def rules(self) -> tuple[Rule, ...]:
        """The table expanded to one rule per cell, row-major (as read off Table 1/2)."""
        out = []
        for r, row_term in enumerate(self.row_terms):
            for c, col_term in enumerate(self.column_terms):
                out.append(Rule(
                    antecedents=((self.row_input, row_term), (self.column_input, col_term)),
                    consequents=tuple(zip(self.output_names, self.table[r][c])),
                ))
        return tuple(out)

    def cell(self, row_term: str, column_term: str) -> dict[str, str]:
        """The output terms of one table cell, e.g. ``cell('far', 'NS') == {'v': 'medium', 'omega': 'PS'}``."""
        r, c = self.row_terms.index(row_term), self.column_terms.index(column_term)
        return dict(zip(self.output_names, self.table[r][c]))


def _variable(name: str, data: Any, where: str, is_output: bool) -> Variable:
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: must be a mapping")
    known = {"universe", "terms"} | ({"default"} if is_output else set())
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})")
    uni = data.get("universe")
    if (not isinstance(uni, (list, tuple)) or len(uni) != 2
            or not all(isinstance(u, (int, float)) and not isinstance(u, bool) for u in uni)
            or not np.all(np.isfinite(uni)) or not uni[0] < uni[1]):
        raise ConfigError(f"{where}.universe: must be [lo, hi] with finite lo < hi, got {uni!r}")
    terms_data = data.get("terms")
    if not isinstance(terms_data, Mapping) or not terms_data:
        raise ConfigError(f"{where}.terms: must be a non-empty mapping of term name -> membership")
    terms = []
    for term_name, mf in terms_data.items():
        twhere = f"{where}.terms.{term_name}"
        if not isinstance(mf, Mapping) or set(mf) != {"shape", "params"}:
            raise ConfigError(f"{twhere}: must be {{shape: ..., params: [...]}}")
        shape, params = mf["shape"], mf["params"]
        if shape not in SHAPES:
            raise ConfigError(f"{twhere}.shape: must be one of {', '.join(SHAPES)}, got {shape!r}")
        if (not isinstance(params, (list, tuple)) or len(params) != SHAPES[shape]
                or not all(isinstance(p, (int, float)) and not isinstance(p, bool) for p in params)
                or not np.all(np.isfinite(params))):
            raise ConfigError(f"{twhere}.params: {shape} needs {SHAPES[shape]} finite numbers, got {params!r}")
        params = tuple(float(p) for p in params)
        if shape in ("triangle", "trapezoid") and list(params) != sorted(params):
            raise ConfigError(f"{twhere}.params: must be non-decreasing, got {list(params)}")
        if shape in ("gaussian", "gbell") and params[0 if shape == "gbell" else 1] <= 0:
            raise ConfigError(f"{twhere}.params: width must be > 0, got {list(params)}")
        terms.append((str(term_name), MembershipFunction(shape, params)))
    default = None
    if is_output:
        default = data.get("default")
        if (not isinstance(default, (int, float)) or isinstance(default, bool)
                or not uni[0] <= default <= uni[1]):
            raise ConfigError(f"{where}.default: must be a number inside the universe {list(uni)}, got {default!r}")
        default = float(default)
    return Variable(name, (float(uni[0]), float(uni[1])), tuple(terms), default)


def definition_from_mapping(data: Mapping[str, Any], source: str = "<mapping>") -> FuzzyDefinition:
    """Validate a parsed YAML mapping into a FuzzyDefinition; errors name ``source`` and the key."""
    known = {"name", "description", "inputs", "outputs", "rules", "resolution", "centroid"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{source}: unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})")
    for key in ("name", "inputs", "outputs", "rules"):
        if key not in data:
            raise ConfigError(f"{source}: {key}: missing required key")
    inputs_d, outputs_d = data["inputs"], data["outputs"]
    if not isinstance(inputs_d, Mapping) or len(inputs_d) != 2:
        raise ConfigError(f"{source}: inputs: must map exactly two input names (rows and columns of the table)")
    if not isinstance(outputs_d, Mapping) or not outputs_d:
        raise ConfigError(f"{source}: outputs: must be a non-empty mapping")
    inputs = tuple(_variable(n, d, f"{source}: inputs.{n}", False) for n, d in inputs_d.items())
    outputs = tuple(_variable(n, d, f"{source}: outputs.{n}", True) for n, d in outputs_d.items())
    by_name = {v.name: v for v in inputs + outputs}

    rules = data["rules"]
    rw = f"{source}: rules"
    if not isinstance(rules, Mapping):
        raise ConfigError(f"{rw}: must be a mapping")
    rknown = {"rows", "columns", "outputs", "column_terms", "table"}
    unknown = sorted(set(rules) - rknown)
    if unknown:
        raise ConfigError(f"{rw}: unknown key {unknown[0]!r} (known: {', '.join(sorted(rknown))})")
    for key in sorted(rknown):
        if key not in rules:
            raise ConfigError(f"{rw}.{key}: missing required key")
    row_in, col_in = rules["rows"], rules["columns"]
    if {row_in, col_in} != {v.name for v in inputs}:
        raise ConfigError(f"{rw}.rows/columns: must name the two inputs {[v.name for v in inputs]}, got {[row_in, col_in]}")
    if list(rules["outputs"]) != [v.name for v in outputs]:
        raise ConfigError(f"{rw}.outputs: must list the outputs in order {[v.name for v in outputs]}, got {rules['outputs']!r}")
    col_terms = tuple(rules["column_terms"])
    if sorted(col_terms) != sorted(by_name[col_in].term_names) or len(set(col_terms)) != len(col_terms):
        raise ConfigError(f"{rw}.column_terms: must be each term of {col_in} once {list(by_name[col_in].term_names)}, got {list(col_terms)}")
    table_d = rules["table"]
    if not isinstance(table_d, Mapping):
        raise ConfigError(f"{rw}.table: must map each term of {row_in} to a row")
    row_terms = tuple(str(k) for k in table_d)
    if sorted(row_terms) != sorted(by_name[row_in].term_names):
        raise ConfigError(f"{rw}.table: rows must be the terms of {row_in} {list(by_name[row_in].term_names)}, got {list(row_terms)}")
    table = []
    for row_term, row in table_d.items():
        w = f"{rw}.table.{row_term}"
        if not isinstance(row, (list, tuple)) or len(row) != len(col_terms):
            raise ConfigError(f"{w}: must have {len(col_terms)} cells (one per column term), got {row!r}")
        cells = []
        for c, cell in enumerate(row):
            cw = f"{w}[{c}] ({col_terms[c]})"
            words = str(cell).split()
            if len(words) != len(outputs):
                raise ConfigError(f"{cw}: must be {len(outputs)} terms '{' '.join(v.name for v in outputs)}', got {cell!r}")
            for word, out in zip(words, outputs):
                if word not in out.term_names:
                    raise ConfigError(f"{cw}: {word!r} is not a term of {out.name} {list(out.term_names)}")
            cells.append(tuple(words))
        table.append(tuple(cells))
    resolution = data.get("resolution", 1001)
    if isinstance(resolution, bool) or not isinstance(resolution, int) or not 11 <= resolution <= 100001:
        raise ConfigError(f"{source}: resolution: must be an integer in [11, 100001], got {resolution!r}")
    centroid = data.get("centroid", "sampled")
    if centroid not in CENTROIDS:
        raise ConfigError(f"{source}: centroid: must be one of {', '.join(CENTROIDS)}, got {centroid!r}")
    if centroid == "exact":
        for out in outputs:
            for term, mf in out.terms:
                if mf.shape not in ("triangle", "trapezoid"):
                    raise ConfigError(f"{source}: outputs.{out.name}.terms.{term}: centroid exact needs triangle "
                                      f"or trapezoid output terms, got {mf.shape}")
    return FuzzyDefinition(
        name=str(data["name"]), description=str(data.get("description", "")),
        inputs=inputs, outputs=outputs, row_input=row_in, column_input=col_in,
        row_terms=row_terms, column_terms=col_terms, table=tuple(table),
        resolution=resolution, source=source, centroid=centroid,
    )


def load_definition(name_or_path: str | os.PathLike[str]) -> FuzzyDefinition:
    """Load ``config/fuzzy/<name>.yaml`` (or a path) into a validated FuzzyDefinition."""
    path = resolve("fuzzy", name_or_path)
    return definition_from_mapping(load_yaml(path), source=Path(path).name)
