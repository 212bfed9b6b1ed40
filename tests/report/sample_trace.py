#!/usr/bin/env python3
"""sample_trace.py — synthetic report data (DATA.json) for developing and testing the HTML report.

  sample_trace.py plan  OUT.json            small plan trace: 5 boxes (one moving), a ball, a cylinder,
                                            a few thousand world spheres, 3 agents, 40 cycles x 25 points
  sample_trace.py big   OUT.json            like `gmapp plan --scene complex`: ~112k spheres, 11 agents,
                                            1500 cycles x 26 points (the 2 s render target)
  sample_trace.py bench OUT.json [--no-trace]  bench tables + fig6 series (+ a small trace)
  options: --plain     write every array as a JSON list (default: a mix of lists and base64 f32/i32)
           --trials=N  plan: N trials (variations), for the trial selector

Only the layout matters (see src/cli/report/report.js); the numbers are made up, not planned.
Standard library only.
"""
import array
import base64
import json
import math
import random
import sys


def enc(kind, flat, shape, plain):
    """An array as the report reads it: a nested list, or {"f32"|"i32": base64 LE, "shape"}."""
    if plain:
        def nest(off, dims):
            if len(dims) == 1:
                return [round(v, 5) if kind == 'f32' else int(v) for v in flat[off:off + dims[0]]]
            step = 1
            for d in dims[1:]:
                step *= d
            return [nest(off + i * step, dims[1:]) for i in range(dims[0])]
        return nest(0, shape) if shape[0] else []
    a = array.array('f' if kind == 'f32' else 'i', flat)
    if sys.byteorder != 'little':
        a.byteswap()
    return {kind: base64.b64encode(a.tobytes()).decode('ascii'), 'shape': list(shape)}


def box(c, s, q=(1, 0, 0, 0), v=None, w=None):
    o = {'centre': list(c), 'size': list(s), 'orientation': list(q)}
    if v: o['velocity'] = list(v)
    if w: o['angular_velocity'] = list(w)
    return o


def quat_rot(q, p):
    """Rotates p by the unit quaternion q = (w, x, y, z)."""
    w, x, y, z = q
    px, py, pz = p
    # t = 2 q_vec x p; p' = p + w t + q_vec x t
    tx, ty, tz = 2 * (y * pz - z * py), 2 * (z * px - x * pz), 2 * (x * py - y * px)
    return (px + w * tx + (y * tz - z * ty), py + w * ty + (z * tx - x * tz), pz + w * tz + (x * ty - y * tx))


def sample_world(scene, r):
    """Fills every primitive with a lattice of spheres of radius r (spacing 2r), at t = 0."""
    out, sp = [], 2 * r
    for b in scene['boxes']:
        n = [max(1, int(round(s / sp))) for s in b['size']]
        for i in range(n[0]):
            for j in range(n[1]):
                for k in range(n[2]):
                    l = [(-0.5 + (ii + 0.5) / nn) * s for ii, nn, s in zip((i, j, k), n, b['size'])]
                    p = quat_rot(b['orientation'], l)
                    out += [b['centre'][0] + p[0], b['centre'][1] + p[1], b['centre'][2] + p[2], r]
    for b in scene['balls']:
        n = int(b['radius'] / sp) + 1
        for i in range(-n, n + 1):
            for j in range(-n, n + 1):
                for k in range(-n, n + 1):
                    if (i * i + j * j + k * k) * sp * sp <= b['radius'] ** 2:
                        out += [b['centre'][0] + i * sp, b['centre'][1] + j * sp, b['centre'][2] + k * sp, r]
    for c in scene['cylinders']:
        n, nz = int(c['radius'] / sp) + 1, max(1, int(round(c['height'] / sp)))
        for i in range(-n, n + 1):
            for j in range(-n, n + 1):
                if (i * i + j * j) * sp * sp > c['radius'] ** 2:
                    continue
                for k in range(nz):
                    p = quat_rot(c['orientation'], (i * sp, j * sp, (-0.5 + (k + 0.5) / nz) * c['height']))
                    out += [c['centre'][0] + p[0], c['centre'][1] + p[1], c['centre'][2] + p[2], r]
    for s in scene.get('spheres', []):
        out += list(s)
    return out


def catmull(pts, n):
    """n points along a Catmull-Rom spline through pts (a smooth executed path)."""
    out, m = [], len(pts) - 1
    for i in range(n):
        u = i / (n - 1) * m
        k = min(int(u), m - 1)
        f = u - k
        p0, p1, p2, p3 = pts[max(k - 1, 0)], pts[k], pts[k + 1], pts[min(k + 2, m)]
        out.append(tuple(0.5 * ((2 * b) + (-a + c) * f + (2 * a - 5 * b + 4 * c - d) * f * f + (-a + 3 * b - 3 * c + d) * f ** 3)
                         for a, b, c, d in zip(p0, p1, p2, p3)))
    return out


def trace(scene, waypoints, heuristics, n_cycles, n_keep, r_o, t_total, plain, seed=1):
    rnd = random.Random(seed)
    A, S, C = len(heuristics), n_keep, n_cycles
    control_dt = 0.01
    T = int(round(t_total / control_dt)) + 1
    path = catmull(waypoints, T)
    world = sample_world(scene, r_o)
    t_cycles = [c * t_total / C for c in range(C)]
    # the chosen agent: piecewise constant with a handful of switches
    n_sw = 3 if C < 100 else 9
    cuts = sorted(rnd.sample(range(2, C - 1), n_sw))
    best, cur, seg = [], 0, 0
    for c in range(C):
        while seg < len(cuts) and c >= cuts[seg]:
            cur = (cur + 1 + rnd.randrange(A - 1)) % A
            seg += 1
        best.append(cur)
    # path_agent: -1 until the first plan (first cycle + 3 ticks), then the agent chosen by the last cycle
    plan_dt = t_total / C
    path_agent = []
    for k in range(T):
        t = k * control_dt
        c = min(C - 1, int(t / plan_dt))
        path_agent.append(-1 if t < 0.03 else best[c])
    switches = sum(1 for k in range(1, T) if path_agent[k] != path_agent[k - 1] and path_agent[k - 1] >= 0)
    goal = waypoints[-1]
    horizon = 1.0
    rollouts, costs = [], []
    for c in range(C):
        k = min(T - 1, int(round(t_cycles[c] / control_dt)))
        p, q = path[k], path[min(T - 1, k + 5)]
        tan = [b - a for a, b in zip(p, q)]
        nt = math.sqrt(sum(v * v for v in tan)) or 1.0
        tan = [v / nt for v in tan]
        row = []
        for a in range(A):
            # each agent bends its rollout its own way: about z for even agents, about x for odd ones
            bend = (a - (A - 1) / 2) * 0.9 / max(1, A - 1) * 2 + 0.15 * math.sin(0.2 * c + a)
            axis = (0, 0, 1) if a % 2 == 0 else (1, 0, 0)
            x, d, end_cost = list(p), list(tan), 0.0
            for s in range(S):
                row += x
                ang = bend * horizon / S
                ca, sa = math.cos(ang), math.sin(ang)
                ax = axis
                cr = (ax[1] * d[2] - ax[2] * d[1], ax[2] * d[0] - ax[0] * d[2], ax[0] * d[1] - ax[1] * d[0])
                d = [d[i] * ca + cr[i] * sa for i in range(3)]
                x = [x[i] + d[i] * horizon / S for i in range(3)]
            end_cost = math.sqrt(sum((x[i] - goal[i]) ** 2 for i in range(3)))
            costs.append(10 * end_cost + 2 * abs(bend) + rnd.random())
        m = min(costs[-A:])
        costs[len(costs) - A + best[c]] = 0.9 * m
        rollouts += row
    trial = {
        'trial': 0, 'variation': 0, 'start': list(waypoints[0]), 'goal': list(goal),
        'result': {'success': True, 'collided': False, 't_m_s': round(t_total, 3), 'l_min_m': 0.042,
                   'switches': switches, 'cycles': C},
        'control_dt': control_dt,
        'path': enc('f32', [v for p in path for v in p], [T, 3], plain),
        'path_agent': enc('i32', path_agent, [T], plain),
        'cycles': {'t': enc('f32', t_cycles, [C], plain), 'best': enc('i32', best, [C], plain),
                   'cost_total': enc('f32', costs, [C, A], plain),
                   'rollouts': enc('f32', rollouts, [C, A, S, 3], plain)},
    }
    counts = {}
    agents = []
    for h in heuristics:
        agents.append({'name': '%s-%d' % (h, counts.get(h, 0)), 'heuristic': h})
        counts[h] = counts.get(h, 0) + 1
    scene = dict(scene, r_o=r_o, agent_radius=0.05,
                 start={'position': list(waypoints[0]), 'orientation': [1, 0, 0, 0]},
                 goal={'position': list(goal), 'orientation': [1, 0, 0, 0]})
    return {'format': 'gmapp-trace', 'version': 2, 'scene': scene,
            'world': {'t': 0.0, 'spheres': enc('f32', world, [len(world) // 4, 4], plain)},
            'agents': agents, 'steps': 200, 'rollout_stride': 8, 'dt': 0.02, 'plan_time': 'fixed:5',
            'trials': [trial]}


def small_scene():
    q45 = (math.cos(math.pi / 8), 0, 0, math.sin(math.pi / 8))  # 45 deg about z
    return {'name': 'sample', 'boxes': [
        box((0, 0, 0), (1.6, 0.1, 1.4)),                                   # a wall across the way
        box((0, 0.9, -0.8), (2.0, 1.0, 0.08)),                             # a low shelf
        box((-0.9, -0.6, 0), (0.3, 0.3, 0.6), q45),                        # a turned block
        box((0.9, -0.7, 0.2), (0.25, 0.25, 0.25), v=(-0.05, 0, 0), w=(0, 0, 0.8)),  # moving, spinning
        box((0.8, 0.6, 0.4), (0.2, 0.6, 0.2))],
        'balls': [{'centre': [-0.5, 0.8, 0.6], 'radius': 0.18, 'velocity': [0, -0.04, 0]}],
        'cylinders': [{'centre': [0.5, -0.4, -0.3], 'radius': 0.12, 'height': 0.7,
                       'orientation': [math.cos(0.3), math.sin(0.3), 0, 0]}],
        'spheres': [[-0.2, -1.0, 0.6, 0.05], [0.2, -1.0, 0.6, 0.05]]}


def complex_scene():
    """The built-in complex scene (src/eval/scene.cpp): four slotted walls, floor, ceiling, sides."""
    boxes, slot = [], [-0.9, 0.6, -0.3, 0.9]
    for i in range(4):
        y, hx, hw, hh = -1.2 + 0.8 * i, slot[i], 0.35, 0.6
        for ax0, ax1, az0, az1 in ((-1.5, hx - hw / 2, -1, 1), (hx + hw / 2, 1.5, -1, 1),
                                   (hx - hw / 2, hx + hw / 2, hh / 2, 1), (hx - hw / 2, hx + hw / 2, -1, -hh / 2)):
            boxes.append(box(((ax0 + ax1) / 2, y, (az0 + az1) / 2), (ax1 - ax0, 0.16, az1 - az0)))
    boxes += [box((0, 0, -1.1), (3.0, 3.2, 0.12)), box((0, 0, 1.1), (3.0, 3.2, 0.12)),
              box((-1.56, 0, 0), (0.08, 3.2, 2.0)), box((1.56, 0, 0), (0.08, 3.2, 2.0)),
              box((0, -0.8, 0.5), (1.2, 0.08, 0.08), w=(0, 1.5, 0)), box((0, 0.8, -0.5), (1.2, 0.08, 0.08), w=(0, -1.5, 0)),
              box((-1.2, -0.4, 0), (0.3, 0.3, 0.3), v=(0.4, 0, 0), w=(0, 0, 0.5)),
              box((1.2, 0.4, 0.2), (0.3, 0.3, 0.3), v=(-0.4, 0, 0), w=(0.5, 0, 0))]
    return {'name': 'complex', 'boxes': boxes, 'balls': [], 'cylinders': []}


def bench():
    t1 = {'title': 'Table I: static scenes, N_k = 200', 'note': 'synthetic numbers (sample_trace.py)',
          'columns': ['scene', 'device', 'N_k', 'success', 'T_C ms', 'T_M s', 'paper T_C ms'], 'rows': []}
    for sc in ('trap', 'opening', 'cluttered', 'passage', 'bookshelf'):
        for dev, f in (('cpu', 1.0), ('cuda', 0.12)):
            t1['rows'].append([sc, dev, 200, '10/10', round(f * (3 + len(sc) * 0.7), 3), round(6 + len(sc) * 0.3, 2),
                               None if dev == 'cpu' else round(0.3 + len(sc) * 0.05, 2)])
    t2 = {'title': 'Table II: dynamic scenes', 'note': '',
          'columns': ['scene', 'planner', 'success', 'collisions', 'T_M s'],
          'rows': [['mobile_trap', 'multi', '9/10', 1, 11.2], ['complex', 'multi', '8/10', 0, 14.9],
                   ['complex', 'apf', '3/10', 4, None]]}
    nk = [50, 100, 200, 400, 800, 1600]
    series = [
        {'label': 'gmapp CPU', 'x': nk, 'mean': [0.4 * n / 50 for n in nk], 'sd': [0.05 * n / 50 for n in nk]},
        {'label': 'gmapp GPU', 'x': nk, 'mean': [0.3 + 0.004 * n for n in nk], 'sd': [0.02 + 0.0005 * n for n in nk]},
        {'label': 'paper GPU (RTX 3070)', 'x': nk[:5], 'mean': [0.5, 0.6, 0.8, 1.3, 2.4], 'sd': None}]
    d = {'tables': [t1, t2], 'fig6': {'title': 'T_C against N_k', 'x_label': 'N_k', 'y_label': 'T_C (ms)',
                                      'log_y': True, 'series': series}}
    return d


def main():
    args = [a for a in sys.argv[1:] if not a.startswith('--')]
    if len(args) != 2 or args[0] not in ('plan', 'big', 'bench'):
        sys.exit(__doc__)
    plain = '--plain' in sys.argv
    kind, out = args
    if kind == 'plan':
        wp = [(0, -1.5, 0), (0.1, -0.7, 0.45), (0.0, 0.0, 0.95), (-0.1, 0.6, 0.5), (0, 1.5, 0.1)]
        tr = trace(small_scene(), wp, ['apf', 'mfi', 'obstacle'], 40, 25, 0.03, 8.0, plain)
        if not plain:  # exercise both encodings: the world and the path as plain lists
            for key, obj in (('spheres', tr['world']), ('path', tr['trials'][0])):
                obj[key] = enc('f32', _flat(obj[key]), obj[key]['shape'], True)
        for k in range(1, int(_opt('--trials', 1))):  # further variations: the start moved, the last one failed
            wk = [(wp[0][0] + 0.3 * k, wp[0][1], wp[0][2] - 0.2 * k)] + wp[1:]
            t = trace(small_scene(), wk, ['apf', 'mfi', 'obstacle'], 30 + 5 * k, 25, 0.03, 6.0 + k, plain, seed=1 + k)['trials'][0]
            t.update(trial=k, variation=k, start=list(wk[0]))
            t['result'].update(success=k % 2 == 0, collided=k % 2 == 1)
            tr['trials'].append(t)
        data = {'kind': 'plan', 'title': 'gmapp plan: sample, multi, N_k 200', 'trace': tr}
    elif kind == 'big':
        wp = [(0, -1.5, 0), (-0.9, -1.2, 0), (0.6, -0.4, 0), (-0.3, 0.4, 0), (0.9, 1.2, 0), (0, 1.5, 0)]
        hs = ['apf', 'apf', 'mfi', 'mfi', 'goal', 'obstacle', 'obstacle', 'goal_obstacle', 'goal_obstacle', 'random', 'fixed']
        tr = trace(complex_scene(), wp, hs, 1500, 26, 0.02, 15.0, plain)
        data = {'kind': 'plan', 'title': 'gmapp plan: complex, multi, N_k 200', 'trace': tr}
    else:
        data = {'kind': 'bench', 'title': 'gmapp bench: tables I-III, fig. 6', 'bench': bench()}
        if '--no-trace' not in sys.argv:
            wp = [(0, -1.5, 0), (0.1, -0.7, 0.45), (0.0, 0.0, 0.95), (-0.1, 0.6, 0.5), (0, 1.5, 0.1)]
            data['trace'] = trace(small_scene(), wp, ['apf', 'mfi', 'obstacle'], 40, 25, 0.03, 8.0, plain)
    data.update(generated='2026-12-22T13:40:00Z', version='0.1.0')
    with open(out, 'w') as f:
        json.dump(data, f, separators=(',', ':'))


def _opt(name, default):
    for a in sys.argv:
        if a.startswith(name + '='):
            return a.split('=', 1)[1]
    return default


def _flat(e):
    a = array.array('f')
    a.frombytes(base64.b64decode(e['f32']))
    return list(a)


if __name__ == '__main__':
    main()
