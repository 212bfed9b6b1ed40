"""gmapp plan's reproducible trials, variations of scene files, traces and progress, run as a user
runs the tool. Run by ctest (cli.pytest) with GMAPP_CLI=<the gmapp executable>."""

import base64
import json
import os
import time

import numpy as np
import pytest

from gmapp_cli import run

HERE = os.path.dirname(os.path.abspath(__file__))
NEAR = os.path.join(HERE, "near_goal.json")  # a ball of radius 0.1 at (0.6, 0, 0); start (0, -0.3, 0)


def arr(x):
    """A trace array: {"f32"|"i32": base64, "shape": [...]}."""
    kind = "f32" if "f32" in x else "i32"
    a = np.frombuffer(base64.b64decode(x[kind]), dtype="<f4" if kind == "f32" else "<i4")
    return a.reshape(x["shape"])


def test_a_fixed_plan_time_prints_the_same_json_twice():
    args = ("plan", "--scene", NEAR, "--steps", "100", "--trials", "2", "--seed", "3", "--plan-time", "fixed:5", "--json",
            "--quiet")
    a, b = run(*args).stdout, run(*args).stdout
    assert a == b
    j = json.loads(a)
    assert j["plan_time"] == "fixed:5" and "t_c_ms" not in j
    measured = json.loads(run("plan", "--scene", NEAR, "--planner", "apf", "--json", "--quiet").stdout)
    assert measured["plan_time"] == "measured" and measured["t_c_ms"]["mean"] > 0


@pytest.mark.parametrize("bad", ["fixed:", "fixed:-1", "fixed:x", "5", "measure"])
def test_a_bad_plan_time_is_refused(bad):
    p = run("plan", "--scene", "trap", "--plan-time", bad, check=False)
    assert p.returncode == 2 and "--plan-time" in p.stderr


def test_scene_files_vary_like_built_in_scenes_and_stay_clear_of_the_obstacles():
    j = json.loads(run("plan", "--scene", NEAR, "--planner", "apf", "--trials", "4", "--seed", "0", "--plan-time",
                       "fixed:2", "--json", "--quiet").stdout)
    per = j["per_trial"]
    assert [t["variation"] for t in per] == [0, 1, 2, 3]
    assert per[0]["start"] == pytest.approx([0, -0.3, 0]) and per[0]["goal"] == pytest.approx([0, 0.3, 0])
    starts = {tuple(t["start"]) for t in per}
    assert len(starts) == 4, "every variation has its own start"
    for t in per[1:]:
        for p in (t["start"], t["goal"]):
            assert abs(p[0]) <= 0.5 + 1e-6 and abs(p[2]) <= 0.5 + 1e-6
            clearance = np.linalg.norm(np.subtract(p, [0.6, 0, 0])) - 0.1
            assert clearance >= 0.02 + 0.05 - 1e-6


def test_the_trace_holds_every_trial_the_scene_and_compact_rollouts(tmp_path):
    f = tmp_path / "t.json"
    j = json.loads(run("plan", "--scene", NEAR, "--planner", "apf", "--trials", "2", "--seed", "1", "--trace", str(f),
                       "--plan-time", "fixed:2", "--json", "--quiet").stdout)
    t = json.loads(f.read_text())
    assert t["format"] == "gmapp-trace" and t["version"] == 2
    assert t["scene"]["balls"][0]["radius"] == pytest.approx(0.1)
    world = arr(t["world"]["spheres"])
    assert world.shape[1] == 4 and world.shape[0] > 50
    assert np.all(np.linalg.norm(world[:, :3] - [0.6, 0, 0], axis=1) <= 0.1 + 1e-6), "the world is the ball, sampled"
    assert [a["heuristic"] for a in t["agents"]] == ["apf", "apf"]
    assert t["rollout_points"] == 26 and t["rollout_stride"] == 8
    assert [x["trial"] for x in t["trials"]] == [0, 1] and [x["variation"] for x in t["trials"]] == [1, 2]
    for tr, res in zip(t["trials"], j["per_trial"]):
        assert tr["result"] == res
        path, agent = arr(tr["path"]), arr(tr["path_agent"])
        assert path.shape == (agent.shape[0], 3)
        c = tr["cycles"]
        ro = arr(c["rollouts"])
        assert ro.shape == (res["cycles"], 2, 26, 3)
        assert arr(c["best"]).shape == (res["cycles"],) and arr(c["cost_total"]).shape == (res["cycles"], 2)
        assert "wall_ms" not in c, "a fixed plan time leaves the wall times out"
        np.testing.assert_allclose(ro[0, :, 0], np.tile(tr["start"], (2, 1)), atol=1e-6)  # rollouts start at the robot
        assert np.all(arr(c["t"])[1:] > arr(c["t"])[:-1])
    one = tmp_path / "one.json"
    run("plan", "--scene", NEAR, "--planner", "apf", "--trials", "3", "--trace", str(one), "--trace-trial", "2", "--quiet")
    assert [x["trial"] for x in json.loads(one.read_text())["trials"]] == [2]


def test_an_unwritable_trace_is_refused_before_the_first_trial():
    t0 = time.monotonic()
    p = run("plan", "--scene", "complex", "--trials", "5", "--trace", "/nonexistent-dir/t.json", check=False)
    assert p.returncode == 2 and "--trace: cannot write /nonexistent-dir/t.json" in p.stderr
    assert "trial" not in p.stdout and time.monotonic() - t0 < 30
    p = run("plan", "--scene", NEAR, "--trials", "2", "--trace-trial", "2", "--trace", "/tmp/x.json", check=False)
    assert p.returncode == 2 and "--trace-trial must be in [0, 1]" in p.stderr


def test_progress_lines_on_stderr_with_the_time_left_unless_quiet():
    p = run("plan", "--scene", NEAR, "--planner", "apf", "--trials", "3", "--json")
    lines = [l for l in p.stderr.splitlines() if l.startswith("gmapp plan: trial")]
    assert len(lines) == 3
    assert lines[0].startswith("gmapp plan: trial 1/3 success (variation 0)") and "elapsed, about" in lines[0]
    assert lines[2].endswith("about 0.0 s left")
    assert "gmapp plan: trial" not in run("plan", "--scene", NEAR, "--planner", "apf", "--json", "--quiet").stderr


def test_more_agents_than_the_default_sixteen_and_the_success_interval():
    # N_k 20 and a fixed plan time: two trials of 32 agents end within a second.
    args = ("plan", "--scene", NEAR, "--agents", "32", "--steps", "20", "--trials", "2", "--plan-time", "fixed:5",
            "--device", "cpu", "--quiet")
    j = json.loads(run(*args, "--json").stdout)
    assert j["agents"] == 32 and len(j["per_trial"]) == 2
    lo, hi = j["success_ci95"]
    assert 0 <= lo <= j["success_rate"] <= hi <= 1
    k = sum(t["success"] for t in j["per_trial"])
    # The Wilson score interval of k of 2 (z = 1.96): the bounds of |k/2 - p| = z sqrt(p(1 - p)/2).
    z2 = 1.96 ** 2
    for p in (lo, hi):
        if 0 < p < 1:
            assert (k / 2 - p) ** 2 == pytest.approx(z2 * p * (1 - p) / 2, rel=1e-9)
    text = run(*args).stdout
    line = [l for l in text.splitlines() if l.startswith("success ")][0]
    assert line.startswith("success %d/2 (%.0f%%, 95%% CI %.0f–%.0f%%)" % (k, 50 * k, 100 * lo, 100 * hi)), line
    assert "planner multi (32 agents)" in text


@pytest.mark.parametrize(
    "command, args, message",
    [
        ("plan", ["--agents", "0"], "--agents must be in [1, 4096] for planner multi, got 0"),
        ("plan", ["--agents", "5000"], "--agents must be in [1, 4096] for planner multi, got 5000"),
        ("plan", ["--planner", "apf", "--agents", "3"], "--agents must be in [1, 2] for planner apf, got 3"),
        ("control", ["--agents", "5000"], "--agents must be in [1, 4096] for planner multi, got 5000"),
        ("control", ["--planner", "mfi", "--agents", "0"], "--agents must be in [1, 2] for planner mfi, got 0"),
    ],
)
def test_agents_outside_the_planners_range_are_refused_naming_it(command, args, message):
    p = run(command, "--scene", "trap", "--device", "cpu", *args, check=False)
    assert p.returncode == 2 and message in p.stderr, p.stderr
    assert "trial" not in p.stdout
