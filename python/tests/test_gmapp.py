"""The Python module against the command line (the same JSON for the same input), its objects,
zero-copy views and errors. Run by ctest (python_tests) with PYTHONPATH=<build>/python and
GMAPP_CLI=<the gmapp executable>."""

import json
import os
import subprocess

import numpy as np
import pytest

import gmapp

CLI = os.environ.get("GMAPP_CLI", "gmapp")


def cli_json(*args):
    out = subprocess.run([CLI, *args], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def without_time(d):
    return {k: v for k, v in d.items() if k != "time_us"}


def wall(n=200):
    """A wall of spheres at x = 1 in the y-z plane."""
    ys, zs = np.meshgrid(np.linspace(-0.5, 0.5, n // 10), np.linspace(-0.25, 0.25, 10))
    return np.column_stack([np.ones(ys.size), ys.ravel(), zs.ravel(), np.full(ys.size, 0.02)]).astype(np.float32)


def test_version_and_listings_are_the_clis():
    assert gmapp.__version__.count(".") == 2
    assert gmapp.heuristics() == cli_json("heuristics", "--json")
    assert gmapp.scenes() == cli_json("scenes", "--json")
    assert {"name": "trap"}.items() <= gmapp.scenes()[0].items()


def test_forces_on_a_scene_is_the_clis():
    py = gmapp.forces(world="trap", heuristic="apf", pose=(0.0, -0.3, 0.0), params={"r_d": 0.5})
    cl = cli_json("forces", "--world", "trap", "--heuristic", "apf", "--pose", "0,-0.3,0", "--param", "r_d=0.5", "--json")
    assert without_time(py) == without_time(cl)
    assert py["contributing"] > 0


def test_forces_on_an_array_is_the_clis_on_the_same_file(tmp_path):
    spheres = wall()
    f = tmp_path / "wall.json"
    f.write_text(json.dumps({"spheres": spheres.astype(float).tolist()}))
    for heuristic in ("apf", "mfi", "obstacle"):
        py = gmapp.forces(world=spheres, heuristic=heuristic, pose=[0.8, 0.1, 0.0], goal=[2.0, 0.0, 0.0])
        cl = cli_json("forces", "--world", str(f), "--heuristic", heuristic, "--pose", "0.8,0.1,0", "--goal", "2,0,0", "--json")
        assert without_time(py) == without_time(cl), heuristic


def test_plan_is_the_clis():
    py = gmapp.plan("trap", planner="apf", steps=40, device="cpu", trials=2, seed=3)
    cl = cli_json("plan", "--scene", "trap", "--planner", "apf", "--steps", "40", "--device", "cpu", "--trials", "2",
                  "--seed", "3", "--json")
    assert py.keys() == cl.keys()
    for k in ("scene", "planner", "agents", "steps", "device", "robot", "trials", "collision_checker"):
        assert py[k] == cl[k], k
    assert len(py["per_trial"]) == 2 and py["per_trial"][0].keys() == cl["per_trial"][0].keys()
    with pytest.raises(ValueError, match="--trials"):
        gmapp.plan("trap", trials=0)
    with pytest.raises(ValueError, match="agents"):
        gmapp.plan("trap", agents=0)


def test_sphere_world_views_share_the_memory():
    w = gmapp.SphereWorld(wall())
    assert len(w) == 200
    x = w.x
    assert x.dtype == np.float32 and x.shape == (200,)
    assert x.__array_interface__["data"][0] == w.x.__array_interface__["data"][0], "a view, not a copy"
    assert not x.flags.writeable
    np.testing.assert_array_equal(w.spheres(), wall())
    del w
    assert float(x[0]) == 1.0, "the view keeps the world alive"


def test_force_engine_batch_matches_the_single_queries():
    spheres = wall()
    eng = gmapp.ForceEngine("grid").set_world(spheres)
    rng = np.random.default_rng(1)
    pos = np.column_stack([rng.uniform(0.6, 0.95, 1000), rng.uniform(-0.5, 0.5, 1000), rng.uniform(-0.2, 0.2, 1000)])
    r = eng.reduce(pos, heuristic="apf")
    assert r["force"].shape == (1000, 3) and r["min_distance"].shape == (1000,)
    for i in (0, 17, 999):
        one = gmapp.forces(world=spheres, heuristic="apf", pose=pos[i])
        np.testing.assert_allclose(r["force"][i], one["force"], rtol=1e-6)
        assert r["contributing"][i] == one["contributing"]
    # The same rows on the scalar reference agree to float rounding.
    ref = gmapp.ForceEngine("scalar").set_world(spheres).reduce(pos, heuristic="apf")
    np.testing.assert_allclose(r["force"], ref["force"], rtol=1e-4, atol=1e-4)


def test_planner_plans_trap():
    p = gmapp.Planner("multi", steps=50).set_world(gmapp.SphereWorld.from_scene("trap"))
    r = p.plan(position=(0.0, -2.0, 0.0), goal=(0.0, 2.0, 0.0))
    assert 0 <= r["best"] < p.agents
    assert r["positions"].shape == (p.agents, 50, 3)
    assert r["costs"]["total"].shape == (p.agents,)
    assert r["costs"]["total"][r["best"]] == r["costs"]["total"].min()
    np.testing.assert_allclose(r["positions"][:, 0], np.tile([0.0, -2.0, 0.0], (p.agents, 1)))


@pytest.mark.parametrize(
    "call",
    [
        lambda: gmapp.SphereWorld(np.zeros((3, 3))),  # wrong shape
        lambda: gmapp.SphereWorld(np.array([[0, 0, 0, np.nan]])),  # NaN
        lambda: gmapp.SphereWorld(np.array([[0, 0, 0, -1.0]])),  # negative radius
        lambda: gmapp.SphereWorld("not an array"),
        lambda: gmapp.ForceEngine("nope"),
        lambda: gmapp.ForceEngine("grid").reduce(np.zeros((2, 3))),  # no world
        lambda: gmapp.ForceEngine("grid").set_world(wall()).reduce(np.zeros((2, 2))),
        lambda: gmapp.ForceEngine("grid").set_world(wall()).reduce(np.zeros((2, 3)), heuristic="nope"),
        lambda: gmapp.ForceEngine("grid").set_world(wall()).reduce(np.zeros((2, 3)), params={"r_d": -1}),
        lambda: gmapp.ForceEngine("grid").set_world(wall()).reduce(np.zeros((2, 3)), velocities=np.zeros((3, 3))),
        lambda: gmapp.forces(world="trap", heuristic="apf", pose=(0, 0)),
        lambda: gmapp.forces(world="no-such-scene.json", heuristic="apf", pose=(0, 0, 0)),
        lambda: gmapp.forces(world="trap", heuristic="apf", pose=(0, 0, 0), params={"eps": 0.5, "r_d": 0.1}),
        lambda: gmapp.Planner("multi", steps=1),
        lambda: gmapp.Planner("multi").plan(position=(0, 0, 0), goal=(1, 0, 0)),  # no world
    ],
)
def test_bad_input_is_a_value_error_with_the_message(call):
    with pytest.raises(ValueError) as e:
        call()
    assert str(e.value)
