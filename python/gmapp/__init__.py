"""gmapp: GPU-accelerated multi-agent reactive motion planning (docs/python.md).

The command line and Python are one surface: every function below has the name of a ``gmapp``
subcommand, takes that command's options as keyword arguments (``--max-spheres`` is
``max_spheres``; a flag is ``True``; a pose or a list of numbers is a sequence; ``params`` is a
dict of ``--param NAME=VALUE``) and returns the dict the command prints with ``--json``, with
numpy arrays where the JSON has long lists. The objects (SphereWorld, ForceEngine, Planner, Pipeline, Scene and
simulate) are for loops that must not re-parse. Errors in the input raise ValueError with the library's message.
"""

import json as _json

from ._gmapp import (
    ForceEngine,
    Pipeline,
    Planner,
    Scene,
    SphereWorld,
    __version__,
    cuda_available,
    read_cloud,
    read_depth,
    simulate,
)
from . import _gmapp

__all__ = [
    "ForceEngine",
    "Pipeline",
    "Planner",
    "Scene",
    "SphereWorld",
    "bench",
    "control",
    "cuda_available",
    "forces",
    "heuristics",
    "perceive",
    "plan",
    "read_cloud",
    "read_depth",
    "robot",
    "scene",
    "scenes",
    "simulate",
    "version",
    "__version__",
]


def _np():
    """numpy, imported where arrays are involved: `import gmapp` and the listings need none."""
    import numpy

    return numpy


def _option(key, value):
    """One keyword argument as the command line's words."""
    flag = "--" + key.replace("_", "-")
    if value is None or value is False:
        return []
    if value is True:
        return [flag]
    if key == "params":
        if not isinstance(value, dict):
            raise ValueError("params: expected a dict of NAME: VALUE")
        out = []
        for name, v in value.items():
            out += ["--param", "%s=%r" % (name, float(v))]
        return out
    if isinstance(value, (list, tuple)):
        return [flag, ",".join(repr(float(v)) for v in value)]
    if type(value).__name__ == "ndarray":
        return [flag, ",".join(repr(float(v)) for v in _np().asarray(value, dtype=float).ravel())]
    if isinstance(value, float):
        return [flag, repr(value)]
    return [flag, str(value)]


def _args(options):
    out = []
    for key, value in options.items():
        out += _option(key, value)
    return out


def _arrays(d):
    """Long lists of numbers in a command's JSON as numpy arrays."""
    if isinstance(d, dict):
        return {k: _arrays(v) for k, v in d.items()}
    if isinstance(d, list):
        if len(d) > 16 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in d):
            return _np().asarray(d)
        return [_arrays(v) for v in d]
    return d


def forces(world, heuristic, pose, **options):
    """``gmapp forces``: the repulsive force on one agent.

    world: an (N, 4) array of spheres, a SphereWorld, a world or scene file, or a built-in scene
    name; heuristic: a name from heuristics(); pose: (x, y, z) or (x, y, z, qw, qx, qy, qz);
    options: twist, goal, backend, params, max_spheres.
    """
    spheres = None
    if isinstance(world, (SphereWorld, list, tuple)) or type(world).__name__ == "ndarray":
        spheres = world
    else:
        options["world"] = str(world)
    options.update(heuristic=heuristic, pose=pose)
    return _arrays(_json.loads(_gmapp._command("forces", _args(options), spheres)))


def plan(scene, **options):
    """``gmapp plan``: closed-loop planning trials in a scene.

    scene: a built-in scene name or a scene file; options: planner, robot ("pointmass", "panda",
    "urdf" or a URDF file, with tip, base_link, spheres, package_path and q_start: docs/robot.md),
    agents, steps, device, fast_math, tune, trials, seed, rate, plan_time, realtime, no_stall,
    no_memory, far_field, max_spheres.
    """
    options["scene"] = str(scene)
    return _arrays(_json.loads(_gmapp._command("plan", _args(options))))


def heuristics():
    """``gmapp heuristics --json``: every heuristic with its parameters and defaults."""
    return _json.loads(_gmapp._command("heuristics", []))


def scenes():
    """``gmapp scenes --json``: the built-in scenes."""
    return _json.loads(_gmapp._command("scenes", []))


def _many(value):
    """One input or a list of them as a list (a 2-D array is one image, not a list of rows)."""
    if value is None:
        return []
    if isinstance(value, (list, tuple)):
        return list(value)
    return [value]


def _poses(value, name):
    """One pose (a flat sequence of numbers) or a list of them as the command line's words."""
    if value is None:
        return []
    items = list(value) if not type(value).__name__ == "ndarray" else list(_np().asarray(value, dtype=float))
    if items and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items):
        items = [items]
    out = []
    for p in items:
        out += _option(name, p)
    return out


def perceive(depth=None, cloud=None, intrinsics=None, depth_scale=None, extrinsics=None, **options):
    """``gmapp perceive``: depth images and point clouds to the sphere world.

    depth: an (H, W) integer array of raw depth (e.g. uint16) or a 16-bit PNG/TIFF path, or a list
    of them; cloud: an (M, 3) or (H, W, 3) array (NaN = invalid point) or a .ply/.pcd path, or a
    list; intrinsics: (fx, fy, cx, cy), one for all depth images or a list with one each;
    depth_scale: metres per raw unit (default 0.001), one or a list; extrinsics: a pose (x, y, z[,
    qw, qx, qy, qz]) per input, depth images first, then clouds. options: crop, voxel, min_points,
    threads, self_margin, robot ("none" | "panda"), joints, device, out, start, goal.
    Returns the command's JSON with ``spheres`` as an (N, 4) array (x, y, z, r) and ``world`` the
    same spheres as a SphereWorld.
    """
    depths, clouds = _many(depth), _many(cloud)
    args = _poses(intrinsics, "intrinsics")
    if depth_scale is not None:
        for v in _many(depth_scale):
            args += _option("depth_scale", float(v))
    args += _poses(extrinsics, "extrinsics")
    args += _args(options)
    text, world = _gmapp._perceive(args, depths, clouds)
    out = _arrays(_json.loads(text))
    out["spheres"] = world.spheres()
    out["world"] = world
    return out


def control(scene, **options):
    """``gmapp control``: the planning and control threads in real time, with tick statistics.

    options: planner, agents, rate, ticks, steps, device, fast_math, tune, cpu, spin_us, no_fifo,
    max_plan_age, plan_budget, max_world_age, max_spheres.
    """
    options["scene"] = str(scene)
    return _arrays(_json.loads(_gmapp._command("control", _args(options))))


def scene(action, name, out=None):
    """``gmapp scene export NAME [--out FILE]``: a built-in scene as its JSON (a dict), also
    written to ``out`` when given."""
    if action != "export":
        raise ValueError("scene: the only action is 'export'")
    if name not in [s["name"] for s in scenes()]:
        raise ValueError("scene export: '%s' is not a built-in scene" % name)
    text = Scene(name).to_json()
    if out is not None:
        with open(out, "w") as f:
            f.write(text)
    return _json.loads(text)


def robot(urdf, tip, package_path=(), **options):
    """``gmapp robot --json``: a robot from its URDF as gmapp sees it (docs/robot.md): its joints,
    every chain link's frame and the collision spheres at ``joints``.

    urdf: the URDF file; tip: the chain's last link; package_path: a folder or a list of folders
    that ``package://NAME/...`` resolves in (ROS_PACKAGE_PATH is not read here; pass it); options:
    base, spheres (a cuRobo sphere file), joints (a sequence), max_bulge.
    """
    args = ["--urdf", str(urdf), "--tip", str(tip)]
    for d in [package_path] if isinstance(package_path, str) else package_path:
        args += ["--package-path", str(d)]
    return _json.loads(_gmapp._command("robot", args + _args(options)))


def version():
    """``gmapp version``: the library's version."""
    return __version__


def bench(what, **options):
    """``gmapp bench WHAT``: the paper's Table I, Table II or Fig. 6 (``what``: table1, table2, fig6
    or all) beside gmapp's; prints the tables like the command line and returns its JSON (the
    tables, every trial's result).

    options: scenes, devices, steps, planners (lists or comma-separated strings), agents, trials,
    seed, plan_time, jobs, json (a file, as the command line), report, quiet.
    """
    for key in ("scenes", "devices", "planners", "steps"):
        if isinstance(options.get(key), (list, tuple)):
            options[key] = ",".join(str(v) for v in options[key])
    import sys

    sys.stdout.flush()
    return _json.loads(_gmapp._bench([str(what)] + _args(options)))
