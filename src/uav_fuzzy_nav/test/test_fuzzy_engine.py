"""The Mamdani engine against scikit-fuzzy (the reference) and its documented edge semantics.

    python src/uav_fuzzy_nav/test/test_fuzzy_engine.py --regenerate

writes the stored scikit-fuzzy outputs (data/skfuzzy_reference.npz) again, after a rule table,
a membership function or scikit-fuzzy itself changed (the test says when it must be done).
"""
import hashlib
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import skfuzzy
from uav_fuzzy_nav.fuzzy import FuzzySystem, load_definition
from uav_fuzzy_nav.fuzzy.reference import skfuzzy_simulation
from uav_fuzzy_nav.fuzzy.definition import definition_from_mapping

N_RANDOM = 10_000


def skfuzzy_system(defn, input_step=0.01):
    """scikit-fuzzy ControlSystemSimulation built from the same definition (inputs sampled finely)."""
    return skfuzzy_simulation(defn, input_step)


def random_inputs(defn, n, seed):
    rng = np.random.default_rng(seed)
    x = {v.name: rng.uniform(*v.universe, n) for v in defn.inputs}
    # cover the universe edges and the exact term breakpoints too
    for v in defn.inputs:
        pts = sorted({p for _, mf in v.terms for p in mf.params if v.universe[0] <= p <= v.universe[1]}
                     | set(v.universe))
        x[v.name][: len(pts)] = pts
    return x


REFERENCE = Path(__file__).resolve().parent / "data" / "skfuzzy_reference.npz"
LIVE_CHECK = 300  # of the stored outputs recomputed by scikit-fuzzy on every run


def skfuzzy_outputs(defn, x: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    sim = skfuzzy_system(defn)
    for k, v in x.items():
        sim.input[k] = v
    sim.compute()
    return {out.name: np.asarray(sim.output[out.name], dtype=float) for out in defn.outputs}


def reference_key(defn, x: dict[str, np.ndarray]) -> str:
    """What the stored outputs were computed from: the definition, the inputs, scikit-fuzzy's version."""
    h = hashlib.sha256(repr(defn).encode() + skfuzzy.__version__.encode())
    for k in sorted(x):
        h.update(k.encode() + np.ascontiguousarray(x[k], dtype=float).tobytes())
    return h.hexdigest()


def stored_reference(name: str, defn, x: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """scikit-fuzzy's outputs on the 10,000 inputs, from data/skfuzzy_reference.npz (computing them
    takes 35 s per system here). Refused when they were computed from another definition, other
    inputs or another scikit-fuzzy; a sample of them is recomputed live on every run."""
    with np.load(REFERENCE) as z:
        key = str(z[f"{name}/key"])
        assert key == reference_key(defn, x), (
            f"{REFERENCE.name} holds scikit-fuzzy outputs of another {name} definition, other inputs or another "
            f"scikit-fuzzy: run python {Path(__file__).name} --regenerate")
        ref = {out.name: z[f"{name}/{out.name}"] for out in defn.outputs}
    idx = np.random.default_rng(11).choice(len(next(iter(x.values()))), LIVE_CHECK, replace=False)
    live = skfuzzy_outputs(defn, {k: v[idx] for k, v in x.items()})
    for out in defn.outputs:  # the stored outputs are scikit-fuzzy's own
        np.testing.assert_allclose(ref[out.name][idx], live[out.name], rtol=0, atol=1e-12 * out.span)
    return ref


@pytest.mark.parametrize("name", ["oaflc", "ptflc"])
def test_agrees_with_skfuzzy_on_10000_random_inputs(name):
    """Both centroid rules (sampled, exact) within 1e-3 of the output range of scikit-fuzzy."""
    defn = load_definition(name)
    x = random_inputs(defn, N_RANDOM, seed=7)
    ref = stored_reference(name, defn, x)
    for centroid in ("sampled", "exact"):
        ours = FuzzySystem(replace(defn, centroid=centroid))(**x)
        for out in defn.outputs:
            err = np.abs(ours[out.name] - ref[out.name]) / out.span
            assert err.max() <= 1e-3, (name, centroid, out.name, err.max(), {k: v[err.argmax()] for k, v in x.items()})


def regenerate() -> None:
    arrays = {}
    for name in ("oaflc", "ptflc"):
        defn = load_definition(name)
        x = random_inputs(defn, N_RANDOM, seed=7)
        arrays[f"{name}/key"] = np.array(reference_key(defn, x))
        for out_name, values in skfuzzy_outputs(defn, x).items():
            arrays[f"{name}/{out_name}"] = values
    REFERENCE.parent.mkdir(exist_ok=True)
    np.savez_compressed(REFERENCE, **arrays)
    print(f"wrote {REFERENCE}")


SHAPES_SYSTEM = {
    "name": "shapes",
    "inputs": {
        "a": {"universe": [0.0, 10.0], "terms": {
            "lo": {"shape": "sigmoid", "params": [3.0, -2.0]},
            "mid": {"shape": "gbell", "params": [2.0, 2.0, 5.0]},
            "hi": {"shape": "gaussian", "params": [8.0, 1.5]}}},
        "b": {"universe": [-1.0, 1.0], "terms": {
            "neg": {"shape": "trapezoid", "params": [-1.0, -1.0, -0.5, 0.2]},
            "pos": {"shape": "triangle", "params": [-0.2, 1.0, 1.0]}}},
    },
    "outputs": {
        "y": {"universe": [0.0, 1.0], "default": 0.5, "terms": {
            "small": {"shape": "gaussian", "params": [0.2, 0.1]},
            "big": {"shape": "gbell", "params": [0.15, 3.0, 0.8]}}},
    },
    "rules": {"rows": "a", "columns": "b", "outputs": ["y"], "column_terms": ["neg", "pos"],
              "table": {"lo": ["small", "big"], "mid": ["big", "small"], "hi": ["small", "small"]}},
    "resolution": 1001,
}


def test_all_five_shapes_agree_with_skfuzzy():
    defn = definition_from_mapping(SHAPES_SYSTEM, "shapes")
    x = random_inputs(defn, 3000, seed=3)
    ours = FuzzySystem(defn)(**x)
    sim = skfuzzy_system(defn, input_step=0.001)
    for k, v in x.items():
        sim.input[k] = v
    sim.compute()
    assert np.abs(ours["y"] - sim.output["y"]).max() <= 1e-3


def test_scalar_and_array_give_the_same_numbers():
    fis = FuzzySystem.load("oaflc")
    d = np.array([0.5, 3.3, 7.0, 9.9])
    th = np.array([-120.0, -5.0, 20.0, 100.0])
    arr = fis(d_o=d, theta_o1=th)
    for i in range(len(d)):
        one = fis(d_o=float(d[i]), theta_o1=float(th[i]))
        assert isinstance(one["v"], float)
        assert one["v"] == pytest.approx(arr["v"][i], abs=1e-12)
        assert one["omega"] == pytest.approx(arr["omega"][i], abs=1e-12)
    grid = fis(d_o=np.full((2, 3), 4.0), theta_o1=np.zeros((2, 3)))
    assert grid["omega"].shape == (2, 3)


def test_inputs_outside_the_universe_are_clipped():
    fis = FuzzySystem.load("ptflc")
    assert fis(theta_w=500.0, theta_o2=-30.0) == fis(theta_w=180.0, theta_o2=0.0)


def test_non_finite_input_is_refused_with_its_name():
    fis = FuzzySystem.load("oaflc")
    with pytest.raises(ValueError, match="theta_o1"):
        fis(d_o=1.0, theta_o1=float("nan"))
    with pytest.raises(TypeError, match="missing"):
        fis(d_o=1.0)


def test_no_rule_fired_returns_the_documented_default():
    data = {**SHAPES_SYSTEM, "inputs": {
        "a": {"universe": [0.0, 10.0], "terms": {"lo": {"shape": "triangle", "params": [0, 1, 2]},
                                                  "mid": {"shape": "triangle", "params": [2, 3, 4]},
                                                  "hi": {"shape": "triangle", "params": [4, 5, 6]}}},
        "b": SHAPES_SYSTEM["inputs"]["b"]}}
    fis = FuzzySystem(definition_from_mapping(data, "gap"))
    assert fis(a=8.0, b=0.0)["y"] == 0.5  # a = 8 is in no term: nothing fires
    assert fis(a=1.0, b=-1.0)["y"] != 0.5


@pytest.mark.parametrize("name,limits", [("oaflc", {"v": (1.0, 2.0), "omega": (-5.0, 5.0)}),
                                         ("ptflc", {"v": (1.0, 2.0), "omega": (-5.0, 5.0)})])
def test_extreme_outputs_are_reachable(name, limits):
    """A single extreme term alone defuzzifies exactly to the Table 3 limit (universes extended)."""
    fis = FuzzySystem.load(name)
    for out, (lo, hi) in limits.items():
        var = fis.definition.variable(out)
        grid = np.linspace(*var.universe, fis.definition.resolution)
        from uav_fuzzy_nav.fuzzy import centroid
        first = centroid(grid, var.terms[0][1](grid)[None], 0.0)[0]
        last = centroid(grid, var.terms[-1][1](grid)[None], 0.0)[0]
        # exact up to the sampling of the output grid (breakpoints need not be grid points)
        assert first == pytest.approx(lo, abs=1e-5) and last == pytest.approx(hi, abs=1e-5)


def test_oaflc_reaches_full_turn_and_minimum_speed_close_ahead():
    fis = FuzzySystem.load("oaflc")
    out = fis(d_o=1.0, theta_o1=-15.0)  # very close, slightly right: very_slow PB only
    assert out["v"] == pytest.approx(1.0, abs=1e-5)
    assert out["omega"] == pytest.approx(5.0, abs=1e-5)


@pytest.mark.parametrize("name", ["oaflc", "ptflc"])
def test_compiled_path_equals_the_numpy_path(name):
    """The numba kernel (default for triangle/trapezoid inputs) and the numpy path agree to rounding."""
    fis = FuzzySystem.load(name)
    assert fis._compiled is not None
    x = random_inputs(fis.definition, 5000, seed=11)
    fast = fis(**x)
    compiled, fis._compiled = fis._compiled, None
    try:
        slow = fis(**x)
        one_slow = fis(**{k: float(v[3]) for k, v in x.items()})
    finally:
        fis._compiled = compiled
    for out in fis.definition.output_names:
        assert np.abs(fast[out] - slow[out]).max() <= 1e-12
        assert fis(**{k: float(v[3]) for k, v in x.items()})[out] == pytest.approx(one_slow[out], abs=1e-12)


if __name__ == "__main__":
    if sys.argv[1:] != ["--regenerate"]:
        sys.exit(f"usage: python {Path(__file__).name} --regenerate")
    regenerate()
