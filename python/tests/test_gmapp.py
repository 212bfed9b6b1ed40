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


def test_planner_remembers_where_the_robot_stayed():
    # A robot that stays 10 s in front of a wall: with the memory the rollouts that stay there cost
    # more than without it; timed cycles are reproducible, and reset() forgets.
    world = gmapp.SphereWorld.from_scene("trap")
    on = gmapp.Planner("multi", steps=50).set_world(world)
    off = gmapp.Planner("multi", steps=50, memory=False).set_world(world)
    here, goal = (0.0, -1.3, 0.0), (0.0, 2.0, 0.0)
    for k in range(101):
        r_on = on.plan(position=here, goal=goal, time=0.1 * k)
        r_off = off.plan(position=here, goal=goal, time=0.1 * k)
    extra = r_on["costs"]["total"] - r_off["costs"]["total"]
    assert (extra >= 0).all() and extra.max() > 0.05
    on.reset()
    again = on.plan(position=here, goal=goal, time=0.0)
    np.testing.assert_array_equal(again["costs"]["total"], off.plan(position=here, goal=goal, time=0.0)["costs"]["total"])


def test_planner_far_field_for_dense_worlds():
    # The far field changes the rollouts of a dense world a little (aggregates of distant spheres),
    # not at all where every sphere is near; a ratio outside [0, 1) or a non-grid policy is refused.
    world = gmapp.SphereWorld.from_scene("bookshelf")
    exact = gmapp.Planner("multi", steps=40).set_world(world)
    far = gmapp.Planner("multi", steps=40, far_field=0.3).set_world(world)
    start, goal = (0.3, 0.0, 0.49), (0.75, -0.1, 0.6)
    a = exact.plan(position=start, goal=goal, time=0.0)
    b = far.plan(position=start, goal=goal, time=0.0)
    assert a["positions"].shape == b["positions"].shape
    d = np.abs(a["positions"] - b["positions"])
    assert d.max() > 0  # the aggregates changed some rollouts
    assert np.median(d) < 1e-3  # most samples within a millimetre
    assert d[:, :10].max() < 0.05  # and the first steps of every rollout within 5 cm
    with pytest.raises(ValueError, match="theta"):
        gmapp.Planner("multi", far_field=1.5)
    with pytest.raises(ValueError, match="grid backend"):
        gmapp.Planner("multi", policy="simd", far_field=0.3)


def test_planner_takes_any_number_of_agents():
    assert gmapp.Planner("multi").agents == 16 and gmapp.Planner("apf", agents=1).agents == 1
    p = gmapp.Planner("multi", steps=20, agents=40).set_world(gmapp.SphereWorld.from_scene("trap"))
    r = p.plan(position=(0.0, -2.0, 0.0), goal=(0.0, 2.0, 0.0))
    assert p.agents == 40 and r["positions"].shape == (40, 20, 3)
    with pytest.raises(ValueError, match=r"\[1, 4096\]"):
        gmapp.Planner("multi", agents=5000)
    with pytest.raises(ValueError, match=r"\[1, 2\]"):
        gmapp.Planner("mfi", agents=3)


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


DATA = os.environ.get("GMAPP_DATA_DIR", "")
KITCHEN = os.path.join(DATA, "real", "7scenes_redkitchen_frame-000150.depth.png")
KITCHEN_K = (585.0, 585.0, 320.0, 240.0)


def real_file(path):
    if not DATA:
        pytest.skip("GMAPP_DATA_DIR is not set (it names the folder holding real/); real-data test skipped")
    if not os.path.exists(path):
        pytest.skip("real-data file %s is missing" % path)
    return path


def without_timings(d):
    return {k: v for k, v in d.items() if k not in ("timings_ms", "inputs", "spheres", "world")}


def test_perceive_a_real_depth_image_from_its_file_and_as_an_array_is_the_clis():
    f = real_file(KITCHEN)
    depth = gmapp.read_depth(f)
    assert depth.dtype == np.uint16 and depth.shape == (480, 640)
    assert int((depth > 0).sum()) == 270326  # the file's README: valid pixels
    opts = dict(intrinsics=KITCHEN_K, depth_scale=0.001, voxel=0.05, crop=(-2, -2, 0, 2, 2, 3), device="cpu")
    from_file = gmapp.perceive(depth=f, **opts)
    from_array = gmapp.perceive(depth=depth, **opts)
    cl = cli_json("perceive", "--depth", f, "--intrinsics", "585,585,320,240", "--depth-scale", "0.001", "--voxel", "0.05",
                  "--crop", "-2,-2,0,2,2,3", "--device", "cpu", "--json")
    assert without_timings(from_file) == without_timings(cl) == without_timings(from_array)
    assert from_file["inputs"] == [f] and from_array["inputs"] == ["depth[0]"]
    n = cl["spheres"]
    assert n > 1000
    assert from_array["spheres"].shape == (n, 4) and len(from_array["world"]) == n
    np.testing.assert_array_equal(from_file["spheres"], from_array["spheres"])
    np.testing.assert_allclose(from_array["spheres"][:, 3], 0.025)
    # Every sphere centre lies where the camera saw depth: 0.9 m to 2.9 m in front of it.
    assert from_array["spheres"][:, 2].min() > 0.9 and from_array["spheres"][:, 2].max() < 2.9
    assert set(from_file["timings_ms"]) == set(cl["timings_ms"])


def test_perceive_clouds_with_extrinsics_and_the_panda_self_filter():
    rng = np.random.default_rng(4)
    cloud = rng.uniform(-1, 1, (5000, 3)).astype(np.float32)
    cloud[:10] = np.nan  # invalid points are counted, not refused
    r = gmapp.perceive(cloud=[cloud, cloud], extrinsics=[(0, 0, 0), (0, 0, 0.5, 1, 0, 0, 0)], voxel=0.1, robot="panda",
                       device="cpu")
    assert r["points_in"] == 10000 and r["invalid"] == 20 and r["self_filtered"] > 0
    # The same as a Pipeline loop with the same frames.
    pipe = gmapp.Pipeline(voxel=0.1, device="cpu").set_panda()
    out = pipe.run([{"cloud": cloud}, {"cloud": cloud, "extrinsics": (0, 0, 0.5)}])
    assert out["counts"]["spheres"] == r["spheres"].shape[0] == len(out["world"])
    assert out["counts"]["self_filtered"] == r["self_filtered"]
    np.testing.assert_array_equal(out["world"].spheres(), r["spheres"])
    # A cloud read from a file is the same array the pipeline reads.
    f = real_file(os.path.join(DATA, "real", "stanford_bunny_bun000.ply"))
    pts = gmapp.read_cloud(f)
    assert pts.ndim == 2 and pts.shape[1] == 3 and pts.shape[0] > 1000
    a, b = gmapp.perceive(cloud=f, voxel=0.01), gmapp.perceive(cloud=pts, voxel=0.01)
    assert without_timings(a) == without_timings(b)


def test_pipeline_runs_depth_frames_and_plans_in_the_result():
    f = real_file(KITCHEN)
    depth = gmapp.read_depth(f)
    pipe = gmapp.Pipeline(voxel=0.05, crop=(-2, -2, 0, 2, 2, 3), min_points=2)
    out = pipe.run([{"depth": depth, "intrinsics": KITCHEN_K, "depth_scale": 0.001}])
    ref = gmapp.perceive(depth=depth, intrinsics=KITCHEN_K, voxel=0.05, crop=(-2, -2, 0, 2, 2, 3), min_points=2, device="cpu")
    np.testing.assert_array_equal(out["world"].spheres(), ref["spheres"])
    p = gmapp.Planner("multi", steps=40).set_world(out["world"])
    r = p.plan(position=(0.0, 0.0, 0.3), goal=(0.0, 0.0, 0.8))
    assert r["positions"].shape == (p.agents, 40, 3) and np.isfinite(r["positions"]).all()


def test_scene_and_simulate_repeat_bit_for_bit_with_a_fixed_plan_time():
    s = gmapp.Scene("trap")
    assert s.name == "trap" and not s.dynamic and s.robot == "pointmass"
    np.testing.assert_allclose(s.start, [0, -2, 0, 1, 0, 0, 0])
    np.testing.assert_array_equal(s.sample().spheres(), gmapp.SphereWorld.from_scene("trap").spheres())
    assert gmapp.Scene("trap", variation=1).start[0] != 0.0
    d = s.distance(np.array([[0.0, -2.0, 0.0], [0.0, 0.0, 0.0]]))
    assert d.shape == (2,) and d[0] > 0.5
    assert gmapp.Scene.from_json(s.to_json()).name == "trap"
    runs = []
    for _ in range(2):
        p = gmapp.Planner("multi", steps=200, threads=1)
        runs.append(gmapp.simulate(s, p, fixed_plan_time=0.005))
    a, b = runs
    assert a["success"] and not a["collided"]
    assert a["path"].shape[1] == 3 and a["agent"].shape == (a["path"].shape[0],)
    np.testing.assert_array_equal(a["path"], b["path"])
    np.testing.assert_array_equal(a["agent"], b["agent"])
    assert a["t_m_s"] == b["t_m_s"] and a["switches"] == b["switches"]
    assert np.linalg.norm(a["path"][-1] - s.goal[:3]) <= 0.1 + 1e-6


def test_control_and_scene_export_are_the_clis(tmp_path):
    py = gmapp.control("trap", ticks=300, rate=1000, steps=20, no_fifo=True)
    cl = cli_json("control", "--scene", "trap", "--ticks", "300", "--rate", "1000", "--steps", "20", "--no-fifo", "--json")
    assert py.keys() == cl.keys()
    assert py["ticks"] >= 300 and cl["ticks"] >= 300 and py["scene"] == cl["scene"] == "trap"
    out = tmp_path / "opening.json"
    d = gmapp.scene("export", "opening", out=str(out))
    cl_text = subprocess.run([CLI, "scene", "export", "opening"], check=True, capture_output=True, text=True).stdout
    assert d == json.loads(cl_text) == json.loads(out.read_text())
    assert gmapp.version() == gmapp.__version__


@pytest.mark.parametrize(
    "call",
    [
        lambda: gmapp.perceive(),  # no input
        lambda: gmapp.perceive(depth=np.zeros((4, 4), np.float32), intrinsics=(1, 1, 2, 2)),  # metres, not raw
        lambda: gmapp.perceive(depth=np.zeros((4, 4), np.uint16)),  # no intrinsics
        lambda: gmapp.perceive(depth=np.full((4, 4), 70000), intrinsics=(1, 1, 2, 2)),  # beyond 16 bits
        lambda: gmapp.perceive(depth=np.zeros(4, np.uint16), intrinsics=(1, 1, 2, 2)),  # 1-D
        lambda: gmapp.perceive(depth=[np.zeros((4, 4), np.uint16)] * 3, intrinsics=[(1, 1, 2, 2)] * 2),
        lambda: gmapp.perceive(cloud=np.zeros((4, 2))),
        lambda: gmapp.perceive(cloud=np.zeros((4, 3)), voxel=-1),
        lambda: gmapp.perceive(cloud=np.zeros((4, 3)), extrinsics=[(0, 0, 0), (0, 0, 0)]),
        lambda: gmapp.perceive(cloud=np.zeros((4, 3)), extrinsics=(0, 0, 0, 0, 0, 0, 0)),  # zero quaternion
        lambda: gmapp.perceive(cloud="no-such-file.ply"),
        lambda: gmapp.perceive(cloud=np.zeros((4, 3)), joints=[0] * 7),  # joints without the Panda
        lambda: gmapp.read_depth("no-such-file.png"),
        lambda: gmapp.Pipeline(voxel=0),
        lambda: gmapp.Pipeline(device="tpu"),
        lambda: gmapp.Pipeline().run([{"cloud": np.zeros((2, 3)), "depth": np.zeros((2, 2), np.uint16)}]),
        lambda: gmapp.Pipeline().run([{"depth": np.zeros((2, 2), np.uint16)}]),  # no intrinsics
        lambda: gmapp.Pipeline().run([{"cloud": np.zeros((2, 3)), "extrinsic": (0, 0, 0)}]),  # misspelt key
        lambda: gmapp.Pipeline().run([np.zeros((2, 3))]),  # not a dict
        lambda: gmapp.Pipeline().set_panda([0.0] * 6),
        lambda: gmapp.Scene("no-such-scene"),
        lambda: gmapp.Scene("trap", variation=-1),
        lambda: gmapp.Scene("trap").sample(float("nan")),
        lambda: gmapp.Scene.from_json("{"),
        lambda: gmapp.simulate(gmapp.Scene("trap"), gmapp.Planner("apf", steps=20), fixed_plan_time=-1),
        lambda: gmapp.control("trap", ticks=0),
        lambda: gmapp.scene("export", "no-such-scene"),
    ],
)
def test_bad_perception_and_scene_input_is_a_value_error(call):
    with pytest.raises(ValueError) as e:
        call()
    assert str(e.value)


def runs_without_the_gil(work):
    """Whether this thread runs Python code in the middle of `work` running on another thread. A
    call that holds the GIL lets this thread run only at its ends (a thread switch may fall just
    before or just after it), never in the middle third."""
    import threading
    import time

    span = []
    t = threading.Thread(target=lambda: (span.append(time.perf_counter()), work(), span.append(time.perf_counter())))
    seen = []
    t.start()
    while len(span) < 2:
        seen.append(time.perf_counter())
    t.join()
    t0, t1 = span
    assert t1 - t0 > 0.05, "the work is too short to tell (%.3f s)" % (t1 - t0)
    return any(t0 + (t1 - t0) / 3 < s < t1 - (t1 - t0) / 3 for s in seen)


def test_the_gil_is_released_in_reductions_plans_and_pipeline_runs():
    rng = np.random.default_rng(2)
    spheres = np.column_stack([rng.uniform(-1, 1, (20000, 3)), np.full(20000, 0.02)])
    eng = gmapp.ForceEngine("scalar", threads=1).set_world(spheres)
    agents = rng.uniform(-1, 1, (20000, 3))
    assert runs_without_the_gil(lambda: eng.reduce(agents, heuristic="apf", params={"r_d": 0.5}))
    p = gmapp.Planner("multi", steps=2000, threads=1).set_world(spheres)
    assert runs_without_the_gil(lambda: p.plan(position=(0, 0, 2), goal=(0, 0, -2)))
    cloud = rng.uniform(-1, 1, (2000000, 3)).astype(np.float32)
    pipe = gmapp.Pipeline(voxel=0.01)
    assert runs_without_the_gil(lambda: pipe.run([{"cloud": cloud}]))
    # The check itself: a call that keeps the GIL (numpy's sort of a large array does) is caught.
    big = rng.uniform(size=20000000)
    assert not runs_without_the_gil(lambda: big.tolist())


@pytest.mark.skipif(not gmapp.cuda_available(), reason="no usable GPU (the CUDA half runs on the GPU machine)")
def test_cuda_reductions_and_rollouts_agree_with_the_cpu():
    rng = np.random.default_rng(5)
    spheres = np.column_stack([rng.uniform(-1, 1, (50000, 3)), np.full(50000, 0.02)])
    pos = rng.uniform(-1, 1, (1000, 3))
    ref = gmapp.ForceEngine("scalar").set_world(spheres).reduce(pos, heuristic="apf", params={"r_d": 0.3})
    for policy in ("cuda", "cuda_grid", "cuda_brute"):
        r = gmapp.ForceEngine(policy).set_world(spheres).reduce(pos, heuristic="apf", params={"r_d": 0.3})
        np.testing.assert_allclose(r["force"], ref["force"], rtol=1e-3, atol=1e-3, err_msg=policy)
        np.testing.assert_array_equal(r["contributing"], ref["contributing"], err_msg=policy)
    w = gmapp.SphereWorld.from_scene("trap")
    gpu = gmapp.Planner("multi", steps=100, policy="cuda").set_world(w)
    cpu = gmapp.Planner("multi", steps=100, policy="grid").set_world(w)
    assert gpu.gpu_rollouts
    a, b = gpu.plan(position=(0, -2, 0), goal=(0, 2, 0)), cpu.plan(position=(0, -2, 0), goal=(0, 2, 0))
    np.testing.assert_allclose(a["positions"], b["positions"], atol=1e-3)
    assert a["best"] == b["best"]


def test_bench_is_the_clis(tmp_path):
    py = gmapp.bench("table1", scenes=["cluttered"], devices="cpu", steps=[20], trials=2, plan_time="fixed:5", quiet=True)
    f = tmp_path / "b.json"
    subprocess.run([CLI, "bench", "table1", "--scenes", "cluttered", "--devices", "cpu", "--steps", "20", "--trials", "2",
                    "--plan-time", "fixed:5", "--quiet", "--json", str(f)], check=True, capture_output=True)
    assert py == json.loads(f.read_text())
    assert py["cases"][0]["trials"][1]["variation"] == 1
    with pytest.raises(ValueError, match="--devices: 'tpu'"):
        gmapp.bench("table1", devices="tpu")


ROBOTS = os.path.join(DATA, "real", "robots") if DATA else os.path.normpath(
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data", "real", "robots"))
PANDA_URDF = os.path.join(ROBOTS, "example-robot-data", "robots", "panda_description", "urdf", "panda_collision.urdf")


@pytest.mark.skipif(not os.path.isfile(PANDA_URDF), reason="no robot descriptions in " + ROBOTS)
def test_robot_is_the_command_line_s_json():
    try:
        j = gmapp.robot(PANDA_URDF, "panda_hand_tcp", joints=[0, -0.7853981633974483, 0, -2.356194490192345, 0,
                                                              1.5707963267948966, 0.7853981633974483])
    except ValueError as e:
        if "without URDF support" in str(e):
            pytest.skip("gmapp built without URDF support")
        raise
    assert j["frames"]["panda_hand_tcp"]["position"] == pytest.approx([0.30689, 0, 0.48688], abs=1e-5)
    assert len(j["joints"]) == 7 and j["spheres"]
    ur5 = os.path.join(ROBOTS, "example-robot-data", "robots", "ur_description", "urdf", "ur5_robot.urdf")
    assert len(gmapp.robot(ur5, "tool0", base="base_link", package_path=ROBOTS, max_bulge=0.05)["joints"]) == 6
    with pytest.raises(ValueError, match="outside its limits"):
        gmapp.robot(PANDA_URDF, "panda_hand_tcp", joints=[0] * 7)


@pytest.mark.skipif(not os.path.isfile(PANDA_URDF), reason="no robot descriptions in " + ROBOTS)
def test_plan_takes_an_arm_from_its_urdf():
    scene = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "cli", "panda_near_goal.json")
    common = dict(planner="mfi", trials=1, plan_time="fixed:5")
    try:
        urdf = gmapp.plan(scene, robot=PANDA_URDF, tip="panda_hand_tcp", **common)
    except ValueError as e:
        if "without URDF support" in str(e):
            pytest.skip("gmapp built without URDF support")
        raise
    builtin = gmapp.plan(scene, robot="panda", **common)
    assert urdf["robot"] == "urdf" and urdf["joints"] == 7 and builtin["robot"] == "panda"
    assert urdf["per_trial"][0]["t_m_s"] == builtin["per_trial"][0]["t_m_s"]
    assert urdf["success_rate"] == builtin["success_rate"] == 1.0
    with pytest.raises(ValueError, match="needs --tip"):
        gmapp.plan(scene, robot=PANDA_URDF, **common)

