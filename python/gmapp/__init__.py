"""gmapp: GPU-accelerated multi-agent reactive motion planning (docs/python.md).

The command line and Python are one surface: every function below has the name of a ``gmapp``
subcommand, takes that command's options as keyword arguments (``--max-spheres`` is
``max_spheres``; a flag is ``True``; a pose or a list of numbers is a sequence; ``params`` is a
dict of ``--param NAME=VALUE``) and returns the dict the command prints with ``--json``, with
numpy arrays where the JSON has long lists. The objects (SphereWorld, ForceEngine, Planner) are for
loops that must not re-parse. Errors in the input raise ValueError with the library's message.
"""

import json as _json

from ._gmapp import ForceEngine, Planner, SphereWorld, __version__, cuda_available
from . import _gmapp

__all__ = ["ForceEngine", "Planner", "SphereWorld", "cuda_available", "forces", "heuristics", "plan", "scenes", "__version__"]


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

    scene: a built-in scene name or a scene file; options: planner, robot, agents, steps, device,
    fast_math, tune, trials, seed, rate, realtime, no_stall, max_spheres.
    """
    options["scene"] = str(scene)
    return _arrays(_json.loads(_gmapp._command("plan", _args(options))))


def heuristics():
    """``gmapp heuristics --json``: every heuristic with its parameters and defaults."""
    return _json.loads(_gmapp._command("heuristics", []))


def scenes():
    """``gmapp scenes --json``: the built-in scenes."""
    return _json.loads(_gmapp._command("scenes", []))
