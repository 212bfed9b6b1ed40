"""gmapp robot on the real robot descriptions (../shared/data/real/robots, or $GMAPP_DATA_DIR/real/robots):
the JSON's exact layout, the Panda from its URDF against the built-in model's hand-checked poses, package
paths from --package-path and ROS_PACKAGE_PATH, a sphere file, and the usage errors. Run by ctest
(cli.pytest) with GMAPP_CLI=<the gmapp executable>."""

import json
import math
import os
import subprocess

import pytest

from gmapp_cli import CLI, run

HERE = os.path.dirname(os.path.abspath(__file__))
ROBOTS = (os.path.join(os.environ["GMAPP_DATA_DIR"], "real", "robots") if os.environ.get("GMAPP_DATA_DIR")
          else os.path.normpath(os.path.join(HERE, "..", "..", "..", "shared", "data", "real", "robots")))
ERD = os.path.join(ROBOTS, "example-robot-data", "robots")
PANDA = os.path.join(ERD, "panda_description", "urdf", "panda_collision.urdf")
UR5 = os.path.join(ERD, "ur_description", "urdf", "ur5_robot.urdf")
READY = "0,-0.7853981633974483,0,-2.356194490192345,0,1.5707963267948966,0.7853981633974483"


def _supported():
    p = run("robot", "--urdf", "/nonexistent.urdf", "--tip", "x", check=False)
    return "without URDF support" not in p.stderr


pytestmark = [
    pytest.mark.skipif(not os.path.isdir(ERD), reason=f"no robot descriptions in {ROBOTS}"),
    pytest.mark.skipif(not _supported(), reason="gmapp built without URDF support"),
]


def robot_json(*args, env=None):
    p = subprocess.run([CLI, "robot", *args, "--json"], capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_the_json_has_exactly_the_documented_layout():
    j = robot_json("--urdf", PANDA, "--tip", "panda_hand_tcp")
    assert set(j) == {"name", "base", "tip", "joints", "frames", "spheres"}
    assert (j["name"], j["base"], j["tip"]) == ("panda", "panda_link0", "panda_hand_tcp")
    assert [x["name"] for x in j["joints"]] == [f"panda_joint{i}" for i in range(1, 8)]
    for x in j["joints"]:
        assert set(x) == {"name", "type", "lower", "upper", "velocity"} and x["type"] == "revolute"
    assert j["joints"][3]["lower"] == -3.0718 and j["joints"][3]["upper"] == -0.0698 and j["joints"][6]["velocity"] == 2.61
    assert list(sorted(j["frames"])) == sorted(
        [f"panda_link{i}" for i in range(9)] + ["panda_hand", "panda_hand_tcp"])
    for f in j["frames"].values():
        assert set(f) == {"position", "orientation"} and len(f["position"]) == 3 and len(f["orientation"]) == 4
    assert j["frames"]["panda_link0"] == {"position": [0, 0, 0], "orientation": [1, 0, 0, 0]}
    assert len(j["spheres"]) > 20
    for s in j["spheres"]:
        assert set(s) == {"link", "centre", "radius"} and s["link"] in j["frames"] and s["radius"] > 0


def test_the_panda_from_its_urdf_is_the_built_in_one():
    # docs/robot.md's hand-checked TCP at the ready pose: (0.30689, 0, 0.48688), pointing down (π about x).
    tcp = robot_json("--urdf", PANDA, "--tip", "panda_hand_tcp", "--joints", READY)["frames"]["panda_hand_tcp"]
    assert tcp["position"] == pytest.approx([0.30689, 0, 0.48688], abs=1e-5)
    w, x, y, z = tcp["orientation"]
    assert abs(w) < 1e-9 and abs(abs(x) - 1) < 1e-9  # the rotation by π about x
    # The default configuration is zeros clamped into the limits: joint 4's range ends at −0.0698.
    default = robot_json("--urdf", PANDA, "--tip", "panda_hand_tcp")
    clamped = robot_json("--urdf", PANDA, "--tip", "panda_hand_tcp", "--joints", "0,0,0,-0.0698,0,0,0")
    assert default == clamped


def test_spheres_move_with_the_joints():
    a = robot_json("--urdf", PANDA, "--tip", "panda_hand_tcp", "--joints", READY)
    b = robot_json("--urdf", PANDA, "--tip", "panda_hand_tcp", "--joints", READY.replace("0,", "0.5,", 1))
    base = [s for s in a["spheres"] if s["link"] == "panda_link0"]
    assert base and base == [s for s in b["spheres"] if s["link"] == "panda_link0"]  # the base does not move
    hand_a = [s["centre"] for s in a["spheres"] if s["link"] == "panda_hand"]
    hand_b = [s["centre"] for s in b["spheres"] if s["link"] == "panda_hand"]
    # Joint 1 turns everything about z by 0.5 rad: |centre| in xy stays, the angle moves by 0.5.
    for p, q in zip(hand_a, hand_b):
        assert math.hypot(p[0], p[1]) == pytest.approx(math.hypot(q[0], q[1]), abs=1e-12)
        assert p[2] == pytest.approx(q[2], abs=1e-12)
        d = math.atan2(q[1], q[0]) - math.atan2(p[1], p[0])
        assert math.remainder(d - 0.5, 2 * math.pi) == pytest.approx(0, abs=1e-9)


def test_ur5_meshes_through_package_paths():
    j = robot_json("--urdf", UR5, "--base", "base_link", "--tip", "tool0", "--package-path", ROBOTS)
    assert [x["name"] for x in j["joints"]][0] == "shoulder_pan_joint" and len(j["joints"]) == 6
    assert {s["link"] for s in j["spheres"]} >= {"base_link", "upper_arm_link", "forearm_link", "wrist_3_link"}
    env = dict(os.environ, ROS_PACKAGE_PATH="/nonexistent:" + ROBOTS)
    assert robot_json("--urdf", UR5, "--base", "base_link", "--tip", "tool0", env=env) == j
    env = {k: v for k, v in os.environ.items() if k != "ROS_PACKAGE_PATH"}
    p = subprocess.run([CLI, "robot", "--urdf", UR5, "--tip", "tool0"], capture_output=True, text=True, env=env)
    assert p.returncode == 2 and "package://example-robot-data" in p.stderr and "--package-path" in p.stderr


def test_a_sphere_file(tmp_path):
    f = tmp_path / "spheres.yml"
    f.write_text("collision_spheres:\n  panda_link0:\n    - {center: [0.0, 0.0, 0.05], radius: 0.08}\n"
                 "  panda_hand:\n    - center: [0.0, 0.0, 0.05]\n      radius: 0.07\n")
    j = robot_json("--urdf", PANDA, "--tip", "panda_hand_tcp", "--spheres", str(f), "--joints", READY)
    assert [s["link"] for s in j["spheres"]] == ["panda_link0", "panda_hand"]
    assert j["spheres"][0] == {"link": "panda_link0", "centre": [0.0, 0.0, 0.05], "radius": 0.08}


def test_the_summary_lists_joints_spheres_and_notes():
    out = run("robot", "--urdf", PANDA, "--tip", "panda_hand_tcp").stdout
    assert "panda_joint4" in out and "revolute" in out and "-3.0718" in out
    assert "spheres:" in out and "from primitives" in out and "beyond its shape" in out
    assert "notes:" in out and "panda_finger_joint1" in out


@pytest.mark.parametrize("joints, message", [
    ("0,0,0", "--joints: expected 7 comma-separated numbers, got 3"),
    ("0,0,0,x,0,0,0", "--joints: 'x' is not a number"),
    ("0,0,0,0,0,0,0", "--joints: joint 4 ('panda_joint4') = 0 is outside its limits [-3.0718, -0.0698]"),
])
def test_bad_joints_are_usage_errors(joints, message):
    p = run("robot", "--urdf", PANDA, "--tip", "panda_hand_tcp", "--joints", joints, check=False)
    assert p.returncode == 2 and message in p.stderr, p.stderr


@pytest.mark.parametrize("args, message", [
    (["--urdf", "/nonexistent.urdf", "--tip", "a"], "cannot open the URDF file '/nonexistent.urdf'"),
    (["--urdf", PANDA, "--tip", "nope"], "no link 'nope' (the tip)"),
    (["--urdf", PANDA, "--base", "panda_hand", "--tip", "panda_link3"], "is not below the base link 'panda_hand'"),
    (["--urdf", PANDA, "--tip", "panda_hand_tcp", "--max-bulge", "0"], "--max-bulge"),
    (["--urdf", PANDA], "--tip is required"),
])
def test_bad_input_is_a_usage_error(args, message):
    p = run("robot", *args, check=False)
    assert p.returncode == 2 and message in p.stderr, p.stderr
