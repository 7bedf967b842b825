"""The compiled closed loop against the numpy reference: ray cast, dynamics, static separation,
the fused step on recorded states of all six scenarios, and the Monte Carlo on a saved set."""
import functools
from pathlib import Path

import numpy as np
import pytest

from uav_fuzzy_nav import compiled as nav_compiled
from uav_fuzzy_nav.guidance import CascadeController
from uav_fuzzy_nav.profile import load_profile, with_cruise_speed, with_guidance
from uav_fuzzy_sim.sim import compiled
from uav_fuzzy_sim.evaluation import encounters as enc
from uav_fuzzy_sim.evaluation import montecarlo as mc
from uav_fuzzy_sim.sim.dynamics import UAVState, step
from uav_fuzzy_sim.sim.loop import FusedLoop, closed_loop_step, start_state
from uav_fuzzy_sim.sim.engines import REFERENCE
from uav_fuzzy_sim.sim.faults import SensorFaults
from uav_fuzzy_sim.sim.scenario import load_scenario, scenario_names
from uav_fuzzy_sim.sim.world import Circle, Polygon, World

pytestmark = pytest.mark.skipif(not nav_compiled.AVAILABLE, reason="numba not installed")
DATA = Path(__file__).resolve().parents[1] / "data"


def random_world(rng, n_poly=6, n_circles=4):
    polys = []
    for i in range(n_poly):
        c = rng.uniform(-15, 15, 2)
        k = rng.integers(3, 8)
        a = np.sort(rng.uniform(0, 2 * np.pi, k))
        polys.append(Polygon(f"p{i}", c + rng.uniform(0.5, 3, k)[:, None] * np.stack([np.cos(a), np.sin(a)], 1)))
    circles = tuple(Circle(f"c{i}", rng.uniform(-15, 15, 2), rng.uniform(0.3, 2.5)) for i in range(n_circles))
    return World(polygons=tuple(polys), circles=circles)


def test_ray_cast_kernel_is_bit_identical_to_the_numpy_reference():
    rng = np.random.default_rng(1)
    for trial in range(5):
        world = random_world(rng)
        origin = rng.uniform(-18, 18, (64, 2))
        angles = rng.uniform(-np.pi, np.pi, (64, 1)) + np.linspace(-2.36, 2.36, 271)[None]
        a = world.cast(origin, angles, 10.0)
        b = world.cast_reference(origin, angles, 10.0)
        np.testing.assert_array_equal(a, b)
        assert np.isfinite(b).mean() > 0.05  # the rays hit things
        q = world.cast(origin, angles, 10.0, quantize=True)
        np.testing.assert_array_equal(q, b.astype(np.float32).astype(np.float64))
    # through a vertex, from inside a circle, and an empty world
    square = World(polygons=(Polygon("sq", np.array([[1.0, -1.0], [3.0, -1.0], [3.0, 1.0], [1.0, 1.0]])),),
                   circles=(Circle("c", np.array([0.0, 0.0]), 0.5),))
    rays = np.array([[np.arctan2(1.0, 1.0), 0.0, np.pi]])
    np.testing.assert_array_equal(square.cast(np.array([[0.0, 0.0]]), rays, 10.0),
                                  square.cast_reference(np.array([[0.0, 0.0]]), rays, 10.0))
    assert np.isinf(World().cast(np.zeros((2, 2)), np.zeros((2, 5)), 10.0)).all()
    # a 10 km edge: the reference's 1e-9-of-an-edge tolerance must survive the bounding-circle skip
    long = World(polygons=(Polygon("s", np.array([[0.0, 0.0], [1e4, 1.0], [1e4, -1.0]])),))
    o, a = np.array([[-5e-6, -5.0]]), np.array([[np.pi / 2]])
    np.testing.assert_array_equal(long.cast(o, a, 10.0), long.cast_reference(o, a, 10.0))


def test_dynamics_and_static_separation_kernels_equal_the_reference():
    rng = np.random.default_rng(2)
    for name in ("agile", "paper"):
        lim = load_profile(name).vehicle
        dp = compiled.dynamics_params(lim)
        n = 500
        st = UAVState.make(rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-np.pi, np.pi, n),
                           rng.uniform(1, 2, n), rng.uniform(-0.6, 0.6, n))
        v_c, w_c = rng.uniform(0, 3, n), rng.uniform(-1, 1, n)
        v_c[:5], w_c[5:10] = np.nan, np.inf  # non-finite commands: v_min and 0
        ref = step(st, v_c, w_c, lim)
        for b in range(n):
            got = compiled.dynamics_row(st.x_m[b], st.y_m[b], st.psi_rad[b], st.v_m_s[b], st.omega_rad_s[b],
                                        v_c[b], w_c[b], dp)
            want = (ref.x_m[b], ref.y_m[b], ref.psi_rad[b], ref.v_m_s[b], ref.omega_rad_s[b])
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    world = random_world(rng)
    pts = rng.uniform(-18, 18, (400, 2))
    ref = world.static_separation(pts).min(axis=1)
    got = [compiled.static_separation_row(p[0], p[1], *world.kernel_arrays[:3], world.kernel_arrays[4]) for p in pts]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    assert (ref < 0).any()  # some points inside an obstacle


@functools.lru_cache(maxsize=1)  # s6 is recorded for two tests, one after the other (FusedLoop copies its inputs)
def _recorded(name):
    """The reference loop over the whole scenario: every state and step record."""
    sc = load_scenario(name)
    ctrl = CascadeController.from_config(sc.profile)
    s0 = sc.start
    st = start_state(UAVState.make(s0.x_m, s0.y_m, np.radians(s0.psi_deg), s0.v_m_s), sc.waypoints,
                     len(sc.world.intruders))
    out = []
    for _ in range(int(round(sc.duration_s / sc.profile.vehicle.dt_s))):
        new, rec = closed_loop_step(st, sc.world, ctrl, engine=REFERENCE)
        out.append((st, new, rec))
        st = new
    return sc, ctrl, out


class StepCompare:
    """Per-step values of both sides, compared once at the end (a numpy assertion per field and
    step was a third of the test's time); a failure names the field and the first step."""

    def __init__(self):
        self.rows: dict[str, list] = {}

    def add(self, k: int, field: str, got, want, atol: float | None) -> None:
        self.rows.setdefault(field, []).append((k, np.ravel(np.asarray(got, dtype=float)),
                                                np.ravel(np.asarray(want, dtype=float)), atol))

    def check(self, name: str) -> None:
        for field, rows in self.rows.items():
            got, want = np.stack([r[1] for r in rows]), np.stack([r[2] for r in rows])
            atol = rows[0][3]
            same = (got == want) | (np.isnan(got) & np.isnan(want))
            ok = same if atol is None else same | (np.abs(got - want) <= atol)
            bad = ~ok.all(axis=1)
            if bad.any():
                i = int(np.argmax(bad))
                pytest.fail(f"{name}: {field} differs first at step {rows[i][0]}: {got[i]} != {want[i]}"
                            f" ({int(bad.sum())} of {len(rows)} steps)")


@pytest.mark.parametrize("name", scenario_names())
def test_compiled_steps_equal_the_reference_on_every_recorded_state_of_each_scenario(name):
    sc, ctrl, recorded = _recorded(name)
    modes = set()
    cmp = StepCompare()
    uav_fields = ("x_m", "y_m", "psi_rad", "v_m_s", "omega_rad_s")
    for k, (before, after, rec) in enumerate(recorded):
        c = rec.command
        modes.add(int(c.mode[0]))
        if k % 3 == 0:  # the compiled stages (what run.py and the baselines use)
            new, rec2 = closed_loop_step(before, sc.world, ctrl)
            for field in uav_fields:
                cmp.add(k, f"stages {field}", getattr(new.uav, field), getattr(after.uav, field), 1e-9)
            for field in ("mode", "critical_kind", "critical_index", "direction"):
                cmp.add(k, f"stages {field}", getattr(rec2.command, field), getattr(c, field), None)
        fused = FusedLoop(before, sc.world, ctrl)  # the fused step (FusedLoop, the Monte Carlo)
        cmd = fused.step()
        new = fused.state()
        cmp.add(k, "fused v, omega, eta", cmd[:, [0, 1, 3]], np.stack([c.v_m_s, c.omega_rad_s, c.eta], 1), 1e-9)
        cmp.add(k, "fused mode, critical kind and index, direction", cmd[:, [2, 4, 5, 6]],
                np.stack([c.mode, c.critical_kind, c.critical_index, c.direction], 1), None)
        for field in uav_fields:
            cmp.add(k, f"fused {field}", getattr(new.uav, field), getattr(after.uav, field), 1e-9)
        for part, field in (("mission", "status"), ("mission", "active"), ("guidance", "mode"),
                            ("guidance", "direction"), ("guidance", "static_direction")):
            cmp.add(k, f"fused {part}.{field}", getattr(getattr(new, part), field),
                    getattr(getattr(after, part), field), None)
    cmp.check(name)
    assert len(modes) >= 2  # the scenario left cruise


def test_fused_loop_flies_a_scenario_like_the_reference_to_the_end():
    sc, ctrl, recorded = _recorded("s6_fast_uav_intruder")
    fused = FusedLoop(recorded[0][0], sc.world, ctrl)
    for _ in recorded:
        fused.step()
    end = fused.state().uav
    ref = recorded[-1][1].uav
    np.testing.assert_allclose([end.x_m[0], end.y_m[0]], [ref.x_m[0], ref.y_m[0]], rtol=0, atol=1e-6)


def test_monte_carlo_results_are_unchanged_by_the_compiled_path_on_a_saved_set():
    """A saved set (tests/data, with static fields) through both engines and several controllers:
    the same per-encounter results, so the same p_los and p_nmac."""
    es = enc.load(DATA / "mc_saved_set.yaml")
    prof = load_profile("agile")
    prof = with_cruise_speed(prof, es.own_speed_m_s)
    for ctrl in ("none", "fuzzy", "fuzzy_tuned", "velocity_obstacle"):  # none: U_I alone in the fused kernel
        a = mc.run_set(es, ctrl, prof, chunk=40, progress=False)
        b = mc.run_set(es, ctrl, prof, chunk=40, progress=False, engine="reference")
        for key in a:
            x, y = a[key], b[key]
            np.testing.assert_array_equal(np.isnan(x.astype(float)), np.isnan(y.astype(float)), err_msg=f"{ctrl} {key}")
            ok = ~np.isnan(x.astype(float))
            np.testing.assert_allclose(x[ok].astype(float), y[ok].astype(float), rtol=0, atol=1e-9,
                                       err_msg=f"{ctrl} {key}")
        for thr in (prof.guidance.r_a_m, 0.5):
            assert (a["min_sep_m"] < thr).mean() == (b["min_sep_m"] < thr).mean()
    assert np.isfinite(a["min_static_m"]).any()


def test_sum_flies_the_same_encounters_in_both_engines_and_changes_them():
    """SUM (conflict.protected_distance) in the fused kernel (the sensing vector's widening)
    against the reference's stages, on the first encounters of the saved set; and it widens the
    avoidance: the same encounters fly differently from SUM off."""
    es = enc.load(DATA / "mc_saved_set.yaml").take(slice(0, 12))
    prof = with_cruise_speed(load_profile("agile"), es.own_speed_m_s)
    mitigated = with_guidance(prof, sum_z=2.0, sum_position_sigma_m=0.3, sum_velocity_sigma_m_s=0.1)
    a = mc.run_set(es, "fuzzy", mitigated, chunk=12, progress=False)
    b = mc.run_set(es, "fuzzy", mitigated, chunk=12, progress=False, engine="reference")
    for key in ("min_sep_m", "alerted", "path_m", "progress_m"):
        np.testing.assert_allclose(a[key].astype(float), b[key].astype(float), rtol=0, atol=1e-9, err_msg=key)
    plain = mc.run_set(es, "fuzzy", prof, chunk=12, progress=False)
    assert a["alerted"].sum() >= plain["alerted"].sum()
    assert not np.allclose(a["min_sep_m"], plain["min_sep_m"])


@pytest.mark.parametrize("profile", ["agile", "paper"])
def test_the_manoeuvre_resolution_flies_the_same_encounters_in_both_engines(profile):
    """fuzzy_manoeuvre (the study's profile: the fused kernel's plan_row against manoeuvre.py's
    numpy reference) on the first encounters of the saved set: the same per-encounter results."""
    es = enc.load(DATA / "mc_saved_set.yaml").take(slice(0, 6))
    prof = load_profile(profile)
    prof = with_cruise_speed(prof, es.own_speed_m_s)
    a = mc.run_set(es, "fuzzy_manoeuvre", prof, chunk=6, progress=False)
    b = mc.run_set(es, "fuzzy_manoeuvre", prof, chunk=6, progress=False, engine="reference")
    for key in ("min_sep_m", "alerted", "path_m", "progress_m"):
        np.testing.assert_allclose(a[key].astype(float), b[key].astype(float), rtol=0, atol=1e-9, err_msg=key)
    assert a["alerted"].any()


#: encounters of the study's test set (seed 2001) whose intruder overtakes through the blind sector
#: behind the field of regard (docs/evaluation.md "The induced losses, one by one")
BLIND_SECTOR = [4169, 5350, 3584, 4559]


@pytest.mark.parametrize("profile", ["agile", "paper"])
def test_the_blind_sector_memory_flies_the_same_in_both_engines_and_keeps_those_intruders_off(profile):
    """perception.remember in closed_loop_step (numpy) against the fused kernel's mirror, on the
    encounters whose losses it exists for; without memory both engines lose r_a in some of them
    while straight flight does not, with it none does."""
    from uav_fuzzy_sim.evaluation import study
    base = load_profile(profile)
    es = study.SetSpec("test", 10000, 2001, 1.5, (-2.0, 2.0), (0.5, 1.5), (15.0, 55.0)).generate(base).take(
        np.array(BLIND_SECTOR))
    prof = with_cruise_speed(base, 1.5)
    r_a = prof.guidance.r_a_m
    straight = mc.run_set(es, "none", prof, chunk=4, progress=False)["min_sep_m"]
    assert (straight >= r_a).all()
    results = {}
    for memory in (0.0, 60.0):
        flown = with_guidance(load_profile(f"{profile}_manoeuvre"), cruise_speed_m_s=1.5, intruder_memory_s=memory)
        a = mc.run_set(es, "fuzzy_manoeuvre", flown, chunk=4, progress=False)
        b = mc.run_set(es, "fuzzy_manoeuvre", flown, chunk=4, progress=False, engine="reference")
        for key in ("min_sep_m", "alerted", "path_m", "progress_m"):
            np.testing.assert_allclose(a[key].astype(float), b[key].astype(float), rtol=0, atol=1e-9,
                                       err_msg=f"{memory} {key}")
        results[memory] = a["min_sep_m"]
    assert (results[0.0] < r_a).any()
    assert (results[60.0] >= r_a).all()


def test_the_fused_loop_carries_the_memory_in_its_state():
    """FusedLoop's state() gives the memory back, and a loop started from it goes on alike."""
    sc, ctrl, recorded = _recorded("s6_fast_uav_intruder")
    prof = with_guidance(ctrl.profile, intruder_memory_s=5.0)
    from uav_fuzzy_nav.guidance import CascadeController
    mem_ctrl = CascadeController.from_config(prof)
    start = recorded[0][0]
    whole = FusedLoop(start, sc.world, mem_ctrl)
    for _ in range(200):
        whole.step()
    first = FusedLoop(start, sc.world, mem_ctrl)
    for _ in range(100):
        first.step()
    mid = first.state()
    assert np.isfinite(mid.memory.t_s).any()  # the intruder was seen
    second = FusedLoop(mid, sc.world, mem_ctrl)
    for _ in range(100):
        second.step()
    a, b = whole.state(), second.state()
    np.testing.assert_array_equal([a.uav.x_m, a.uav.y_m], [b.uav.x_m, b.uav.y_m])
    np.testing.assert_array_equal(a.memory.t_s, b.memory.t_s)


def test_bad_engine_is_refused():
    es = enc.generate(2, 0, load_profile("agile"))
    with pytest.raises(ValueError, match="engine"):
        mc.run_chunk(es, "fuzzy", load_profile("agile"), SensorFaults(), 0, engine="fast")
