"""gmapp plan with a robot from its URDF (docs/robot.md): --robot FILE.urdf --tip LINK, and scene files
naming one ("robot": {"urdf": ...}). The Panda's URDF runs the same trials as the built-in Panda (a
fixed plan time makes them repeat bit for bit); the usage errors name the option. Run by ctest
(cli.pytest) with GMAPP_CLI=<the gmapp executable>."""

import json
import os

import pytest

from gmapp_cli import run

HERE = os.path.dirname(os.path.abspath(__file__))
ROBOTS = (os.path.join(os.environ["GMAPP_DATA_DIR"], "real", "robots") if os.environ.get("GMAPP_DATA_DIR")
          else os.path.normpath(os.path.join(HERE, "..", "..", "..", "shared", "data", "real", "robots")))
ERD = os.path.join(ROBOTS, "example-robot-data", "robots")
PANDA = os.path.join(ERD, "panda_description", "urdf", "panda_collision.urdf")
UR5 = os.path.join(ERD, "ur_description", "urdf", "ur5_robot.urdf")
SCENE = os.path.join(HERE, "panda_near_goal.json")
READY = [0, -0.785398, 0, -2.356194, 0, 1.570796, 0.785398]
COMMON = ["--planner", "mfi", "--trials", "2", "--plan-time", "fixed:5", "--json", "--quiet"]


def _supported():
    p = run("robot", "--urdf", "/nonexistent.urdf", "--tip", "x", check=False)
    return "without URDF support" not in p.stderr


pytestmark = [
    pytest.mark.skipif(not os.path.isdir(ERD), reason=f"no robot descriptions in {ROBOTS}"),
    pytest.mark.skipif(not _supported(), reason="gmapp built without URDF support"),
]


def plan(*args):
    return json.loads(run("plan", *args).stdout)


def same_trials(a, b):
    keys = ("variation", "success", "collided", "t_m_s", "switches", "cycles", "l_min_m")
    return [{k: t[k] for k in keys} for t in a["per_trial"]] == [{k: t[k] for k in keys} for t in b["per_trial"]]


def test_the_pandas_urdf_runs_the_built_in_pandas_trials():
    builtin = plan("--scene", SCENE, "--robot", "panda", *COMMON)
    # --no-whole-body: the built-in Panda's links are reported, not repelled.
    urdf = plan("--scene", SCENE, "--robot", PANDA, "--tip", "panda_hand_tcp", "--no-whole-body", *COMMON)
    assert builtin["robot"] == "panda" and urdf["robot"] == "urdf"
    assert urdf["urdf"] == PANDA and urdf["tip"] == "panda_hand_tcp" and urdf["joints"] == 7
    assert urdf["whole_body"] is False
    assert urdf["success_rate"] == builtin["success_rate"] == 1.0
    assert same_trials(urdf, builtin)
    # The whole arm's clearance is reported for the URDF arm too (its own spheres: the URDF's covers).
    assert urdf["arm_contacts"] == 0 and urdf["arm_l_min_m"] is not None


def test_a_scene_file_names_the_arm_and_runs_it_by_default(tmp_path):
    scene = json.load(open(SCENE))
    del scene["q_start"]
    # A relative path: against the scene file's folder.
    scene["robot"] = {"urdf": os.path.relpath(PANDA, tmp_path), "tip": "panda_hand_tcp", "q_start": READY}
    path = tmp_path / "urdf_scene.json"
    path.write_text(json.dumps(scene))
    by_default = plan("--scene", str(path), "--no-whole-body", *COMMON)
    builtin = plan("--scene", SCENE, "--robot", "panda", *COMMON)
    assert by_default["robot"] == "urdf" and by_default["joints"] == 7
    assert os.path.samefile(by_default["urdf"], PANDA)
    assert same_trials(by_default, builtin)
    assert same_trials(plan("--scene", str(path), "--robot", "urdf", "--no-whole-body", *COMMON), by_default)
    # Whole-body avoidance is a URDF arm's default; here no link comes near the ball.
    whole = plan("--scene", str(path), *COMMON)
    assert whole["whole_body"] is True and whole["success_rate"] == 1.0 and whole["arm_contacts"] == 0
    # --robot pointmass still runs the point mass from the arm's start.
    assert plan("--scene", str(path), "--robot", "pointmass", *COMMON)["robot"] == "pointmass"


def test_the_ur5_plans_from_its_urdf_with_its_meshes():
    j = plan("--scene", SCENE, "--robot", UR5, "--tip", "tool0", "--package-path", ROBOTS,
             "--q-start", "0,-1.57,1.57,-1.57,-1.57,0", "--planner", "mfi", "--trials", "1", "--plan-time", "fixed:5",
             "--json", "--quiet")
    assert j["robot"] == "urdf" and j["joints"] == 6 and j["tip"] == "tool0"
    assert j["collisions"] == 0 and j["arm_l_min_m"] is not None and len(j["per_trial"]) == 1


@pytest.mark.parametrize("args, message", [
    (["--robot", PANDA], "needs --tip LINK"),
    (["--tip", "panda_hand_tcp"], "name the arm of --robot FILE.urdf"),
    (["--robot", "panda", "--q-start", "0,0,0"], "--q-start sets a URDF arm's start joints"),
    (["--robot", "panda", "--no-whole-body"], "--no-whole-body is an option of a URDF arm"),
    (["--robot", "urdf"], "names no URDF arm"),
    (["--robot", PANDA, "--tip", "panda_hand_tcp", "--q-start", "0,0,0"], "--q-start"),
    (["--robot", PANDA, "--tip", "panda_hand_tcp", "--q-start", "0,0,0,0,0,0,0"], "panda_joint4"),
    (["--robot", PANDA, "--tip", "no_such_link"], "no_such_link"),
    (["--robot", "/nonexistent.urdf", "--tip", "a"], "nonexistent.urdf"),
])
def test_usage_errors_name_the_option(args, message):
    p = run("plan", "--scene", SCENE, *args, check=False)
    assert p.returncode != 0 and message in p.stderr, p.stderr


def test_a_point_mass_scene_is_refused_for_an_arm():
    p = run("plan", "--scene", "trap", "--robot", PANDA, "--tip", "panda_hand_tcp", check=False)
    assert p.returncode != 0 and "set up for the point mass" in p.stderr, p.stderr


@pytest.mark.parametrize("robot, message", [
    ({"urdf": PANDA}, "robot needs \"tip\""),
    ({"urdf": PANDA, "tip": "panda_hand_tcp", "q_start": [0, 0]}, "robot.q_start must be an array of 7"),
    ({"urdf": PANDA, "tip": "panda_hand_tcp", "q_start": [0, 0, 0, 0, 0, 0, 0]}, "robot.q_start: joint 'panda_joint4'"),
    ({"urdf": PANDA, "tip": "panda_hand_tcp", "colour": "red"}, "colour"),
    ({"urdf": "missing.urdf", "tip": "a"}, "missing.urdf"),
])
def test_scene_file_errors_name_the_file_and_the_key(tmp_path, robot, message):
    scene = json.load(open(SCENE))
    del scene["q_start"]
    scene["robot"] = robot
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(scene))
    p = run("plan", "--scene", str(path), check=False)
    assert p.returncode != 0 and message in p.stderr and str(path) in p.stderr, p.stderr
