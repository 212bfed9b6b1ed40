"""What the Python layer costs (docs/benchmarks.md, "Python"): ForceEngine.reduce of 1,000 agents
on 100k spheres and Planner.plan, each against the same call timed in C++ inside the same process
(_gmapp._cpp_*_seconds: the inputs converted once, the library call timed alone).

    PYTHONPATH=build/python python3 python/benchmarks/overhead.py [--repeats 50] [--policy grid]

Calls alternate between the two sides in rounds, so that both see the same machine; the
overhead is the ratio of the medians."""

import argparse
import statistics
import time

import numpy as np

import gmapp
from gmapp import _gmapp


def wall_world(n):
    """n spheres of 2 cm on a 1 m x 1 m wall at x = 1 (a 2 cm lattice, several layers deep)."""
    side = int(np.ceil(np.sqrt(n / 4)))
    ys, zs, xs = np.meshgrid(np.linspace(-0.5, 0.5, side), np.linspace(-0.5, 0.5, side), 1.0 + 0.02 * np.arange(4))
    s = np.column_stack([xs.ravel(), ys.ravel(), zs.ravel(), np.full(xs.size, 0.02)])[:n]
    return s.astype(np.float32)


def rounds(py_call, cpp_call, repeats, per_round=5):
    py, cpp = [], []
    for _ in range(max(1, repeats // per_round)):
        for _ in range(per_round):
            t0 = time.perf_counter()
            py_call()
            py.append(time.perf_counter() - t0)
        cpp += cpp_call(per_round)
    return statistics.median(py), statistics.median(cpp)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--policy", default="grid")
    ap.add_argument("--agents", type=int, default=1000)
    ap.add_argument("--spheres", type=int, default=100000)
    a = ap.parse_args()

    spheres = wall_world(a.spheres)
    eng = gmapp.ForceEngine(a.policy).set_world(spheres)
    rng = np.random.default_rng(0)
    pos = np.column_stack([rng.uniform(0.7, 0.98, a.agents), rng.uniform(-0.5, 0.5, a.agents), rng.uniform(-0.5, 0.5, a.agents)])
    pos = pos.astype(np.float32)
    eng.reduce(pos)  # warm-up
    py, cpp = rounds(lambda: eng.reduce(pos, heuristic="apf"), lambda n: _gmapp._cpp_reduce_seconds(eng, pos, "apf", n), a.repeats)
    print(f"ForceEngine.reduce {a.agents} agents, {len(spheres)} spheres, {a.policy}: python {py * 1e3:.3f} ms, "
          f"C++ {cpp * 1e3:.3f} ms, overhead {100 * (py / cpp - 1):+.2f} %")

    p = gmapp.Planner("multi", steps=200, policy=a.policy).set_world(gmapp.SphereWorld.from_scene("trap"))
    start, goal = (0.0, -2.0, 0.0), (0.0, 2.0, 0.0)
    p.plan(position=start, goal=goal)
    py, cpp = rounds(lambda: p.plan(position=start, goal=goal), lambda n: _gmapp._cpp_plan_seconds(p, start, goal, n), a.repeats)
    print(f"Planner.plan multi {p.agents} agents x 200 steps, trap, {a.policy}: python {py * 1e3:.3f} ms, "
          f"C++ {cpp * 1e3:.3f} ms, overhead {100 * (py / cpp - 1):+.2f} %")


if __name__ == "__main__":
    main()
