"""gmapp from Python in three steps: the force of a wall, a plan through Trap, and a depth image
turned into a sphere world that is then planned in (docs/python.md).

    PYTHONPATH=<build>/python python3 examples/python/quickstart.py [DEPTH.png fx fy cx cy]

Without arguments the depth image is made here: a wall 1.5 m in front of the camera.
"""

import os
import sys
import tempfile

import numpy as np

import gmapp

# 1. Forces: a wall of spheres at x = 1, an agent 0.2 m in front of it.
ys, zs = np.meshgrid(np.linspace(-0.5, 0.5, 26), np.linspace(-0.5, 0.5, 26))
wall = np.column_stack([np.ones(ys.size), ys.ravel(), zs.ravel(), np.full(ys.size, 0.02)])
f = gmapp.forces(world=wall, heuristic="apf", pose=(0.8, 0.0, 0.0), params={"r_d": 0.5})
print("APF force 0.2 m before the wall: (%.3f, %.3f, %.3f), %d spheres contribute" % (*f["force"], f["contributing"]))
assert f["force"][0] < 0, "the wall pushes the agent back"

# The same for 1000 agents at once, without re-parsing.
engine = gmapp.ForceEngine("grid").set_world(wall)
agents = np.column_stack([np.linspace(0.5, 0.95, 1000), np.zeros(1000), np.zeros(1000)])
batch = engine.reduce(agents, heuristic="apf", params={"r_d": 0.5})
print("1000 agents: the force grows towards the wall, |F| %.3f -> %.3f" % tuple(np.linalg.norm(batch["force"][[0, -1]], axis=1)))

# 2. Plan: one closed-loop trial in the Trap scene.
r = gmapp.plan("trap", planner="multi", device="cpu", trials=1, seed=1)
print("Trap: success %.0f %%, T_M %.2f s, L_min %.3f m, T_C %.2f ms" %
      (100 * r["success_rate"], r["t_m_s"]["mean"], r["l_min_m"], r["t_c_ms"]["mean"]))
assert r["success_rate"] == 1.0

# 3. Perceive a depth image, then plan in what the camera saw.
if len(sys.argv) == 6:
    depth, k = gmapp.read_depth(sys.argv[1]), tuple(float(v) for v in sys.argv[2:6])
else:
    depth, k = np.full((240, 320), 1500, np.uint16), (300.0, 300.0, 160.0, 120.0)  # millimetres
with tempfile.TemporaryDirectory() as tmp:
    scene_file = os.path.join(tmp, "seen.json")
    p = gmapp.perceive(depth=depth, intrinsics=k, depth_scale=0.001, voxel=0.05, crop=(-1, -1, 0.1, 1, 1, 3),
                       out=scene_file, start=(0.0, 0.0, 0.2), goal=(0.0, 0.0, 0.7), device="cpu")
    print("perceived %d px -> %d spheres in %.1f ms" % (p["points_in"], p["spheres"].shape[0], p["timings_ms"]["total"]))
    assert p["spheres"].shape[0] > 0
    r = gmapp.plan(scene_file, planner="multi", device="cpu", trials=1)
    print("in the perceived world: success %.0f %%, L_min %.3f m" % (100 * r["success_rate"], r["l_min_m"]))
    assert r["success_rate"] == 1.0
