#!/usr/bin/env python3
"""check_report.py REPORT.html [--screenshot OUT.png] [--expect plan|bench] [--chromium PATH]
                  [--window W,H] [--max-render-ms MS]

The browser test of gmapp's HTML report: runs headless Chromium (SwiftShader WebGL) once on
REPORT.html#selftest, taking a screenshot and dumping the DOM; reads the page's own state from
<pre id="gmapp-state"> (see src/cli/report/report.js) and the screenshot's pixels (a zlib-only PNG
decoder), and checks that the page got ready without script errors, drew its spheres, obstacles,
path and rollouts (plan) or its tables and charts (bench), that the 3D view is not blank, and that
moving the slider (the page's self-test) changed the cycle and the rollouts drawn.

Exit 0: every check passed; 1: a check failed (each is listed); 77: no Chromium (a ctest skip).
Standard library only.
"""
import argparse
import html
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zlib


def find_chromium(given):
    if given:
        return given if os.path.exists(given) or shutil.which(given) else None
    for name in (os.environ.get('CHROMIUM'), 'chromium', 'chromium-browser', 'google-chrome', 'google-chrome-stable',
                 'chrome', 'headless_shell'):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def read_png(path):
    """Decodes an 8-bit RGB or RGBA, non-interlaced PNG -> (width, height, bytes per pixel, rows)."""
    d = open(path, 'rb').read()
    if d[:8] != b'\x89PNG\r\n\x1a\n':
        raise ValueError('%s is not a PNG' % path)
    i, idat, w = 8, [], None
    while i < len(d):
        n, t = struct.unpack('>I4s', d[i:i + 8])
        c = d[i + 8:i + 8 + n]
        i += 12 + n
        if t == b'IHDR':
            w, h, depth, ctype, _, _, interlace = struct.unpack('>IIBBBBB', c)
            if depth != 8 or ctype not in (2, 6) or interlace:
                raise ValueError('unsupported PNG: depth %d, colour type %d, interlace %d' % (depth, ctype, interlace))
        elif t == b'IDAT':
            idat.append(c)
        elif t == b'IEND':
            break
    bpp = 3 if ctype == 2 else 4
    raw, stride = zlib.decompress(b''.join(idat)), w * bpp
    rows, prev, p = [], bytes(stride), 0
    for _ in range(h):
        f, line = raw[p], bytearray(raw[p + 1:p + 1 + stride])
        p += 1 + stride
        if f == 1:  # Sub
            for x in range(bpp, stride):
                line[x] = (line[x] + line[x - bpp]) & 255
        elif f == 2:  # Up
            line = bytearray((a + b) & 255 for a, b in zip(line, prev))
        elif f == 3:  # Average
            for x in range(stride):
                line[x] = (line[x] + (((line[x - bpp] if x >= bpp else 0) + prev[x]) >> 1)) & 255
        elif f == 4:  # Paeth
            for x in range(stride):
                a = line[x - bpp] if x >= bpp else 0
                b = prev[x]
                c = prev[x - bpp] if x >= bpp else 0
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = rows[-1]
    return w, h, bpp, rows


def nonbg_fraction(png, rect, bg, tol=6):
    """Fraction of the pixels in rect = [x, y, w, h] differing from bg (r, g, b) by more than tol."""
    w, h, bpp, rows = png
    x0, y0 = max(0, int(rect[0])), max(0, int(rect[1]))
    x1, y1 = min(w, int(rect[0] + rect[2])), min(h, int(rect[1] + rect[3]))
    if x1 <= x0 or y1 <= y0:
        return 0.0, 0
    n = 0
    for y in range(y0, y1):
        r = rows[y]
        for x in range(x0 * bpp, x1 * bpp, bpp):
            if abs(r[x] - bg[0]) + abs(r[x + 1] - bg[1]) + abs(r[x + 2] - bg[2]) > tol:
                n += 1
    tot = (x1 - x0) * (y1 - y0)
    return n / tot, tot


def hex_rgb(s):
    s = s.lstrip('#')
    return tuple(int(s[i:i + 2], 16) for i in (0, 2, 4))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('report')
    ap.add_argument('--screenshot', help='keep the screenshot here (default: a temporary file)')
    ap.add_argument('--expect', choices=('plan', 'bench'))
    ap.add_argument('--chromium', help='the browser (default: $CHROMIUM, chromium, chromium-browser, google-chrome)')
    ap.add_argument('--window', default='1280,1000', help='window size W,H (default 1280,1000)')
    ap.add_argument('--max-render-ms', type=float, help='fail where the first frame took longer')
    ap.add_argument('--timeout', type=float, default=240)
    a = ap.parse_args()

    chromium = find_chromium(a.chromium)
    if not chromium:
        print('check_report: SKIP: no Chromium %s (apt-get install chromium, or --chromium PATH / $CHROMIUM)'
              % ('at ' + a.chromium if a.chromium else 'found'))
        return 77
    if not os.path.exists(a.report):
        print('check_report: FAIL: %s does not exist' % a.report)
        return 1
    tmp = tempfile.mkdtemp(prefix='gmapp-report-check-')
    try:
        return run(a, chromium, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run(a, chromium, tmp):
    shot = os.path.abspath(a.screenshot) if a.screenshot else os.path.join(tmp, 'shot.png')
    if os.path.exists(shot):
        os.remove(shot)
    url = 'file://' + os.path.abspath(a.report) + '#selftest'
    cmd = [chromium, '--headless=new', '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader',
           '--enable-unsafe-swiftshader', '--window-size=' + a.window, '--virtual-time-budget=5000',
           '--hide-scrollbars', '--no-first-run', '--disable-extensions', '--disable-dev-shm-usage',
           '--user-data-dir=' + os.path.join(tmp, 'profile'),  # own profile: parallel runs do not collide
           '--screenshot=' + shot, '--dump-dom', url]
    t0 = time.monotonic()
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=a.timeout)
    except subprocess.TimeoutExpired:
        print('check_report: FAIL: chromium ran past %g s' % a.timeout)
        return 1
    wall = time.monotonic() - t0
    dom = p.stdout.decode('utf-8', 'replace')
    fails = []

    def check(ok, what):
        if not ok:
            fails.append(what)
        return ok

    # the last match: the page's scripts (also in the dump) mention the element too
    ms = re.findall(r'<pre id="gmapp-state"[^>]*>([^<]*)</pre>', dom)
    if not ms:
        tail = p.stderr.decode('utf-8', 'replace').strip().splitlines()[-8:]
        print('check_report: FAIL: no <pre id="gmapp-state"> in the DOM (chromium rc %d, %.1f s)\n  %s'
              % (p.returncode, wall, '\n  '.join(tail)))
        return 1
    st = json.loads(html.unescape(ms[-1]))
    kind = st.get('kind')
    check(st.get('ready') is True, 'the page did not report ready')
    check(not st.get('errors'), 'script errors: %s' % st.get('errors'))
    if a.expect:
        check(kind == a.expect, 'kind is %r, expected %r' % (kind, a.expect))
    check(isinstance(st.get('render_ms'), (int, float)) and st['render_ms'] > 0, 'no render time reported')
    if a.max_render_ms and isinstance(st.get('render_ms'), (int, float)):
        check(st['render_ms'] <= a.max_render_ms, 'render took %.0f ms > %.0f ms' % (st['render_ms'], a.max_render_ms))
    has_view = bool(st.get('view_rect'))
    if kind == 'plan':
        check(has_view, 'plan report without a 3D view')
    if has_view:
        check(st.get('spheres', 0) > 0, 'no spheres drawn (instanced count %s)' % st.get('spheres'))
        check(st.get('path_points', 0) > 0, 'no path drawn (%s line vertices)' % st.get('path_points'))
        check(st.get('cycles', 0) > 0, 'no planning cycles')
        check(st.get('rollouts', 0) > 0, 'no rollouts drawn for the current cycle')
        se = st.get('selftest')
        if check(isinstance(se, dict), 'the self-test did not run (no "selftest" in the state)'):
            if st.get('cycles', 0) > 1:
                check(se['to'] != se['from'], 'the self-test did not move the slider (%s)' % se)
                check(st.get('cycle') == se['to'] == se.get('cycle_after'),
                      'the cycle did not follow the slider: cycle %s, slider %s' % (st.get('cycle'), se['to']))
                check(se['checksum_after'] != se['checksum_before'], 'the rollouts drawn did not change with the cycle (%s)' % se)
    if kind == 'bench':
        check(st.get('tables', 0) > 0 and st.get('table_rows', 0) > 0,
              'no tables (%s tables, %s rows)' % (st.get('tables'), st.get('table_rows')))
        check(st.get('charts', 0) > 0, 'no chart drawn')

    # the screenshot: the 3D view (plan; bench where it is on screen) and the chart (bench) must not be blank
    fracs = {}
    if has_view and isinstance(st.get('selftest'), dict):  # the page's own read-back of the WebGL canvas
        g = st['selftest'].get('gl_nonbg_fraction', 0)
        check(g >= 0.05, 'the WebGL canvas read back blank: %.1f%% non-background pixels' % (100 * g))
    if check(os.path.exists(shot), 'no screenshot written (chromium rc %d)' % p.returncode):
        png = read_png(shot)
        ww, wh = (int(v) for v in a.window.split(','))
        sx = png[0] / ww if ww else 1.0  # device pixels per CSS pixel
        regions = []
        if has_view and (kind == 'plan' or st['view_rect'][1] + st['view_rect'][3] <= wh):
            regions.append(('view', st['view_rect'], hex_rgb(st.get('clear_color', '#ffffff')), 0.05))
        if kind == 'bench' and st.get('chart_rects'):
            regions.append(('chart', st['chart_rects'][0], (255, 255, 255), 0.01))
        if not regions:
            regions.append(('page', [0, 0, ww, wh], (255, 255, 255), 0.01))
        for name, rect, bg, need in regions:
            frac, tot = nonbg_fraction(png, [v * sx for v in rect], bg)
            fracs[name] = frac
            if check(tot > 0, 'the %s region %s lies outside the %dx%d screenshot' % (name, rect, png[0], png[1])):
                check(frac >= need, 'the %s region of the screenshot is blank: %.1f%% of its pixels differ from the '
                      'background (need %.0f%%)' % (name, 100 * frac, 100 * need))

    nums = ['kind=%s' % kind]
    if has_view:
        se = st.get('selftest') or {}
        nums += ['spheres=%s' % st.get('spheres'), 'obstacles=%s' % st.get('obstacles'), 'rollouts=%s' % st.get('rollouts'),
                 'path_points=%s' % st.get('path_points'), 'switches=%s' % st.get('switch_markers'),
                 'cycle=%s->%s/%s' % (se.get('from'), se.get('to'), st.get('cycles'))]
    if kind == 'bench':
        nums += ['tables=%s' % st.get('tables'), 'rows=%s' % st.get('table_rows')]
    nums += ['charts=%s' % st.get('charts'), 'render_ms=%s' % st.get('render_ms'), 'page_ms=%s' % st.get('page_ms'),
             'chromium_s=%.1f' % wall]
    nums += ['nonbg_%s=%.3f' % kv for kv in sorted(fracs.items())]
    if st.get('warnings'):
        nums.append('warnings=%d' % len(st['warnings']))
    print('check_report: %s: %s' % ('OK' if not fails else 'FAIL', ' '.join(nums)))
    for f in fails:
        print('  failed: ' + f)
    return 0 if not fails else 1


if __name__ == '__main__':
    sys.exit(main())
