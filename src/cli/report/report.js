/* report.js — the application of gmapp's self-contained HTML report (`gmapp plan --report`, bench).
 * A classic script, run after three.min.js (r111, global THREE) and chart.min.js (3.9, global Chart)
 * in the same page; no network. Reads JSON from <script id="gmapp-data">, renders into
 * <div id="gmapp-report"> and keeps the hidden element #gmapp-state (JSON) up to date for the browser
 * test (tests/report/check_report.py). With #selftest in the URL it moves its own slider once.
 * Everything is built and drawn synchronously, so a headless --dump-dom sees the final state. */
(function () {
  'use strict';
  var T0 = performance.now();
  var CLEAR = '#f4f5f7';  // the 3D view's background, also what the test compares against
  var state = { ready: false, errors: [], warnings: [], kind: null, spheres: 0, obstacles: 0, rollouts: 0,
    path_points: 0, switch_markers: 0, cycle: 0, cycles: 0, rollout_checksum: 0, render_ms: null,
    page_ms: null, timing: {}, tables: 0, table_rows: 0, charts: 0, clear_color: CLEAR, view_rect: null, chart_rects: [] };
  var stateEl = null;
  function writeState() {
    if (!stateEl) {
      stateEl = document.createElement('pre');
      stateEl.id = 'gmapp-state'; stateEl.style.display = 'none';
      document.body.appendChild(stateEl);
    }
    stateEl.textContent = JSON.stringify(state);
  }
  function mark(name) { state.timing[name] = +(performance.now() - T0).toFixed(1); }  // ms since the script started
  function fail(msg) {  // listed in the state for the test, and shown on the page for a reader
    state.errors.push(String(msg).slice(0, 600)); writeState();
    var root = document.getElementById('gmapp-report'), box = document.getElementById('gmapp-errors');
    if (!root) return;
    if (!box) { box = document.createElement('pre'); box.id = 'gmapp-errors'; root.insertBefore(box, root.firstChild); }
    box.textContent = 'The report hit errors:\n' + state.errors.join('\n');
  }
  window.addEventListener('error', function (e) { fail((e.message || 'error') + ' @' + (e.filename || '') + ':' + (e.lineno || 0)); });
  window.addEventListener('unhandledrejection', function (e) { fail('unhandledrejection: ' + (e.reason && (e.reason.stack || e.reason))); });
  var consoleError = console.error, consoleWarn = console.warn;
  console.error = function () { fail('console.error: ' + [].map.call(arguments, String).join(' ')); consoleError.apply(console, arguments); };
  console.warn = function () {
    if (state.warnings.length < 20) state.warnings.push([].map.call(arguments, String).join(' ').slice(0, 300));
    consoleWarn.apply(console, arguments);
  };

  // ---------- data: arrays come as nested JSON lists or {"f32"|"i32": base64 LE, "shape"} ----------
  var decoded = new WeakMap();  // decode each array once, when first used
  var LITTLE = new Uint8Array(new Uint32Array([1]).buffer)[0] === 1;
  function decode(x, off, len) {  // values [off, off + len) of a base64 array, decoding only their characters
    var b0 = 4 * off, g0 = Math.floor(b0 / 3), g1 = Math.ceil(4 * (off + len) / 3);  // 4 characters code 3 bytes
    var bin = atob((x.f32 != null ? x.f32 : x.i32).slice(4 * g0, 4 * g1)), skip = b0 - 3 * g0, bytes = new Uint8Array(4 * len);
    for (var i = 0; i < bytes.length; i++) bytes[i] = bin.charCodeAt(skip + i);
    var isF = x.f32 != null, out = isF ? new Float32Array(len) : new Int32Array(len);
    if (LITTLE) out.set(isF ? new Float32Array(bytes.buffer) : new Int32Array(bytes.buffer));
    else { var dv = new DataView(bytes.buffer); for (var j = 0; j < len; j++) out[j] = isF ? dv.getFloat32(4 * j, true) : dv.getInt32(4 * j, true); }
    return out;
  }
  function encodedLength(x) {
    var s = x.f32 != null ? x.f32 : x.i32, pad = s.slice(-2).split('=').length - 1;
    return (s.length / 4 * 3 - pad) >> 2;
  }
  function arr(x) {  // -> {data: typed array (row-major), shape: [..]} or null
    if (x == null) return null;
    if (decoded.has(x)) return decoded.get(x);
    var r;
    if (Array.isArray(x)) {
      var shape = [], y = x;
      while (Array.isArray(y)) { shape.push(y.length); y = y[0]; }
      var n = shape.reduce(function (a, b) { return a * b; }, 1), out = new Float64Array(n), k = 0;
      (function walk(v, d) {  // JSON has no NaN: a null stands for one
        if (d === shape.length) { out[k++] = v == null ? NaN : v; return; }
        for (var i = 0; i < v.length; i++) walk(v[i], d + 1);
      })(x, 0);
      if (k !== n) throw new Error('ragged array, shape ' + shape);
      r = { data: out, shape: shape };
    } else {
      var len = encodedLength(x);
      r = { data: decode(x, 0, len), shape: shapeOf(x) };
    }
    decoded.set(x, r);
    return r;
  }
  function shapeOf(x) {  // without decoding an encoded array
    if (x == null) return [0];
    if (Array.isArray(x)) return arr(x).shape;
    var len = encodedLength(x), sh = x.shape || [len];
    if (sh.reduce(function (a, b) { return a * b; }, 1) !== len) throw new Error('array of ' + len + ' values, shape ' + sh);
    return sh;
  }
  function range(x, off, len) {  // values [off, off + len): the rollouts are decoded one cycle at a time
    return Array.isArray(x) || decoded.has(x) ? arr(x).data.subarray(off, off + len) : decode(x, off, len);
  }

  // ---------- small DOM and formatting helpers ----------
  function el(tag, attrs, kids) {
    var e = document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) {
      if (k === 'text') e.textContent = attrs[k]; else if (k === 'class') e.className = attrs[k]; else e.setAttribute(k, attrs[k]);
    });
    (kids || []).forEach(function (c) { if (c != null) e.appendChild(typeof c === 'string' ? document.createTextNode(c) : c); });
    return e;
  }
  function fmt(v, p) {
    if (v == null || (typeof v === 'number' && isNaN(v))) return '—';
    if (typeof v === 'boolean') return v ? 'yes' : 'no';
    if (typeof v !== 'number') return String(v);
    if (Number.isInteger(v) || !isFinite(v)) return String(v);
    return String(+v.toPrecision(p || 4));
  }
  // a fixed colour per heuristic name (legend, rollouts, the executed path)
  var HEURISTIC_COLOURS = { apf: '#1f6fd1', mfi: '#8e44ad', goal: '#17a589', obstacle: '#e67e22',
    goal_obstacle: '#a0522d', random: '#d63384', fixed: '#6b8e23' };
  var SPARE = ['#2e86c1', '#b7950b', '#c0392b', '#117864', '#6c3483', '#515a5a'];
  function heuristicColour(h) {
    if (HEURISTIC_COLOURS[h]) return HEURISTIC_COLOURS[h];
    var s = 0; for (var i = 0; i < (h || '').length; i++) s = (s * 31 + h.charCodeAt(i)) >>> 0;
    return SPARE[s % SPARE.length];
  }
  function pixelsDrawn(canvas) {  // a Chart.js canvas with something on it
    var c = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data, n = 0;
    for (var i = 3; i < c.length; i += 4) if (c[i] > 0) n++;
    return n;
  }
  function rectOf(e) { var r = e.getBoundingClientRect(); return [r.left + scrollX, r.top + scrollY, r.width, r.height].map(Math.round); }

  // ---------- Chart.js: shared options; error bars (mean ± sd) and a cursor as small plugins ----------
  function chartOptions(xTitle, yTitle, logX, logY) {
    return { animation: false, responsive: false, parsing: false,
      plugins: { legend: { labels: { boxWidth: 12, font: { size: 11 } } } },
      scales: { x: { type: logX ? 'logarithmic' : 'linear', title: { display: !!xTitle, text: xTitle } },
                y: { type: logY ? 'logarithmic' : 'linear', title: { display: !!yTitle, text: yTitle } } } };
  }
  var errorBars = { id: 'errorBars', afterDatasetsDraw: function (chart) {
    var ctx = chart.ctx, ys = chart.scales.y;
    chart.data.datasets.forEach(function (ds, i) {
      if (!ds.sd || !chart.isDatasetVisible(i)) return;
      var pts = chart.getDatasetMeta(i).data;
      ctx.save(); ctx.strokeStyle = ds.borderColor; ctx.lineWidth = 1.2;
      ds.data.forEach(function (d, j) {
        var s = ds.sd[j]; if (s == null || d.y == null || !pts[j] || !isFinite(s)) return;
        var lo = d.y - s; if (ys.type === 'logarithmic' && lo <= 0) lo = d.y * 0.05;  // log axis: clip the bar
        var x = pts[j].x, y0 = ys.getPixelForValue(lo), y1 = ys.getPixelForValue(d.y + s);
        ctx.beginPath(); ctx.moveTo(x, y0); ctx.lineTo(x, y1);
        ctx.moveTo(x - 4, y0); ctx.lineTo(x + 4, y0); ctx.moveTo(x - 4, y1); ctx.lineTo(x + 4, y1); ctx.stroke();
      });
      ctx.restore();
    });
  } };
  var cursor = { id: 'cursor', afterDatasetsDraw: function (chart) {  // a vertical line at options.cursorX
    var x = chart.options.cursorX; if (x == null) return;
    var px = chart.scales.x.getPixelForValue(x), a = chart.chartArea, ctx = chart.ctx;
    ctx.save(); ctx.strokeStyle = '#d62728'; ctx.lineWidth = 1.5;
    ctx.beginPath(); ctx.moveTo(px, a.top); ctx.lineTo(px, a.bottom); ctx.stroke(); ctx.restore();
  } };
  function countChart(canvas) {
    if (pixelsDrawn(canvas) > 100) state.charts++;
    state.chart_rects.push(rectOf(canvas));
  }

  // ---------- header ----------
  function traceMeta(tr) {
    var sc = tr.scene || {}, bits = sc.name ? ['scene ' + sc.name] : [];
    return bits.concat([(tr.agents || []).length + ' agents', 'rollouts of ' + tr.steps + ' steps × ' + tr.dt + ' s (stride ' + tr.rollout_stride + ')', 'plan time ' + tr.plan_time]).join(' · ');
  }
  function header(data, tr) {
    var bits = [];
    if (data.generated) bits.push('generated ' + data.generated);
    if (data.version) bits.push('gmapp ' + data.version);
    if (tr && data.kind !== 'bench') bits.push(traceMeta(tr));
    return el('header', {}, [el('h1', { text: data.title || 'gmapp report' }), el('p', { class: 'meta', text: bits.join(' · ') })]);
  }

  // ---------- bench: tables and fig. 6 ----------
  function benchSection(root, bench) {
    var sec = el('section', { class: 'bench' });
    root.appendChild(sec);
    var f = bench.fig6;
    if (f && f.series && f.series.length) {
      var cv = el('canvas', { id: 'fig6-chart', width: 720, height: 380 });
      sec.appendChild(el('div', { class: 'card' }, [el('h2', { text: f.title || 'fig. 6' }), cv]));
      var pal = ['#1f6fd1', '#e67e22', '#17a589', '#8e44ad', '#c0392b', '#6b8e23'];
      var sets = f.series.map(function (s, i) {
        return { label: s.label, borderColor: pal[i % pal.length], backgroundColor: pal[i % pal.length], pointRadius: 3,
          borderWidth: 2, sd: s.sd || null, data: s.x.map(function (x, j) { return { x: x, y: s.mean[j] }; }) };
      });
      new Chart(cv.getContext('2d'), { type: 'line', data: { datasets: sets }, plugins: [errorBars],
        options: chartOptions(f.x_label, f.y_label, !!f.log_x, !!f.log_y) });
      countChart(cv);
    }
    (bench.tables || []).forEach(function (t) {
      var head = el('tr', {}, t.columns.map(function (c) { return el('th', { text: c }); }));
      // right-align a column of numbers (or of text starting with one: "0.07 ± 0.02", "30 %"), blanks aside
      var numeric = t.columns.map(function (c, j) {
        var cells = t.rows.map(function (r) { return r[j]; }).filter(function (v) { return v != null && !/^\s*[–—-]?\s*$/.test(String(v)); });
        return cells.length > 0 && cells.every(function (v) { return typeof v === 'number' || /^[-+−]?\.?\d/.test(v); });
      });
      var body = t.rows.map(function (r) {
        return el('tr', {}, r.map(function (v, j) { return el('td', { class: numeric[j] ? 'num' : '', text: fmt(v) }); }));
      });
      sec.appendChild(el('div', { class: 'card' }, [el('h2', { text: t.title || '' }), t.note ? el('p', { class: 'note', text: t.note }) : null,
        el('table', { class: 'data' }, [el('thead', {}, [head]), el('tbody', {}, body)])]));
      state.tables++; state.table_rows += t.rows.length;
    });
  }

  // ---------- the 3D view of one trace: world, obstacles, path, rollouts ----------
  function softwareGL() {  // MSAA is slow on software rasterizers (SwiftShader, llvmpipe): antialias on GPUs only
    try {
      var gl = document.createElement('canvas').getContext('webgl'), ext = gl && gl.getExtension('WEBGL_debug_renderer_info');
      if (!gl) return false;
      state.webgl = String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
      var lose = gl.getExtension('WEBGL_lose_context'); if (lose) lose.loseContext();
      return /swiftshader|llvmpipe|softpipe|software/i.test(state.webgl);
    } catch (e) { return false; }
  }
  function poseOf(o) {  // three.js quaternion from [qw, qx, qy, qz]
    var q = o.orientation || [1, 0, 0, 0];
    return new THREE.Quaternion(q[1], q[2], q[3], q[0]).normalize();
  }
  // Balls (the sphere world, the markers, the path, the chosen rollout) are point sprites shaded as
  // spheres (impostors), sized by radius and distance: one shader, one draw per set. Why: an
  // InstancedMesh of low-poly spheres costs SwiftShader ~30 µs an instance (4-6 s for 112k), and
  // every further shader program ~0.1-0.25 s, so the view uses three: balls, lines, obstacle fills.
  var BALL_VS = 'attribute float radius; attribute vec3 colour; uniform float scale; varying vec3 vColour;\n' +
    'void main() { vec4 mv = modelViewMatrix * vec4(position, 1.0); gl_Position = projectionMatrix * mv;\n' +
    '  vColour = colour; gl_PointSize = max(1.5, 2.0 * radius * scale / -mv.z); }';  // scale: pixels per unit at distance 1
  var BALL_FS = 'uniform float opacity; varying vec3 vColour;\n' +
    'void main() { vec2 p = gl_PointCoord * 2.0 - 1.0; float q = dot(p, p); if (q > 1.0) discard;\n' +
    '  float l = 0.55 + 0.45 * dot(vec3(p.x, -p.y, sqrt(1.0 - q)), vec3(-0.4, 0.5, 0.77));\n' +
    '  gl_FragColor = vec4(vColour * l, opacity); }';
  function View(canvas, tr) {
    var self = this, sc = tr.scene || {};
    var renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: !softwareGL(), preserveDrawingBuffer: true });
    renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    renderer.setClearColor(CLEAR, 1);
    var scene = new THREE.Scene(), camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
    camera.up.set(0, 0, 1);  // the scenes are z-up
    var bounds = new THREE.Box3(), VC = THREE.VertexColors, ballScale = { value: 500 };
    function balls(pos, radius, colour, opacity, order) {  // colour: a THREE.Color or 3 floats a ball
      var n = pos.length / 3, g = new THREE.BufferGeometry(), rad = new Float32Array(n).fill(radius), col = colour;
      if (colour.isColor) { col = new Float32Array(3 * n); for (var i = 0; i < n; i++) colour.toArray(col, 3 * i); }
      g.setAttribute('position', new THREE.BufferAttribute(pos, 3)); g.setAttribute('radius', new THREE.BufferAttribute(rad, 1));
      g.setAttribute('colour', new THREE.BufferAttribute(col, 3));
      var m = new THREE.ShaderMaterial({ transparent: true, depthWrite: false, vertexShader: BALL_VS, fragmentShader: BALL_FS,
        uniforms: { scale: ballScale, opacity: { value: opacity } } });
      var p = new THREE.Points(g, m); p.frustumCulled = false; p.renderOrder = order; scene.add(p);
      return p;
    }

    // The sphere world, as given (the planner's sample at world.t).
    var w = arr(tr.world && tr.world.spheres);
    if ((!w || !w.shape[0]) && sc.spheres && sc.spheres.length) w = arr(sc.spheres);
    var N = w && w.shape.length === 2 && w.shape[1] >= 4 ? w.shape[0] : 0, worldBalls = null;
    if (N) {
      var d = w.data, cols = w.shape[1], pos = new Float32Array(3 * N), lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
      for (var i = 0; i < N; i++) {
        var r = d[i * cols + 3];
        for (var k = 0; k < 3; k++) {
          var v = pos[3 * i + k] = d[i * cols + k];
          if (v - r < lo[k]) lo[k] = v - r;
          if (v + r > hi[k]) hi[k] = v + r;
        }
      }
      worldBalls = balls(pos, 0, new THREE.Color(0x7f8791), N > 50000 ? 0.16 : 0.35, 0);
      var rad = worldBalls.geometry.attributes.radius.array;
      for (i = 0; i < N; i++) rad[i] = d[i * cols + 3];
      bounds.expandByPoint(new THREE.Vector3().fromArray(lo)); bounds.expandByPoint(new THREE.Vector3().fromArray(hi));
    }
    state.spheres = N;

    // The true obstacles: translucent fill + edges, posed at the slider's time (moving ones in red).
    var moving = [], obsBounds = new THREE.Box3(), edgeCache = {}, fills = {};
    var lineMat = new THREE.LineBasicMaterial({ vertexColors: VC, transparent: true });  // edges and rollouts
    function edges(kind, make, colour) {  // one coloured edge geometry per shape and colour
      var key = kind + colour;
      if (!edgeCache[key]) {
        var g = edgeCache[key] = make(), n = g.attributes.position.count, c = new Float32Array(3 * n), cc = new THREE.Color(colour);
        for (var i = 0; i < n; i++) cc.toArray(c, 3 * i);
        g.setAttribute('color', new THREE.BufferAttribute(c, 3));
      }
      return edgeCache[key];
    }
    function addObstacle(o, kind, geo, makeEdges, scale) {
      var mv = !!(o.velocity || o.angular_velocity), colour = mv ? 0xc0392b : 0x4a6078;
      fills[colour] = fills[colour] || new THREE.MeshBasicMaterial({ color: colour, transparent: true, opacity: 0.12, depthWrite: false, side: THREE.DoubleSide });
      var g = new THREE.Group(), fill = new THREE.Mesh(geo, fills[colour]), line = new THREE.LineSegments(edges(kind, makeEdges, colour), lineMat);
      fill.renderOrder = line.renderOrder = 1;
      g.add(fill); g.add(line); g.scale.set(scale[0], scale[1], scale[2]);
      var c = new THREE.Vector3().fromArray(o.centre || [0, 0, 0]), q0 = poseOf(o);
      g.position.copy(c); g.quaternion.copy(q0); scene.add(g);
      g.updateMatrixWorld(); obsBounds.expandByObject(g);
      if (mv) moving.push({ g: g, c: c, q0: q0, v: new THREE.Vector3().fromArray(o.velocity || [0, 0, 0]),
        w: new THREE.Vector3().fromArray(o.angular_velocity || [0, 0, 0]) });
    }
    var unitBox = new THREE.BoxBufferGeometry(1, 1, 1), unitBall = new THREE.SphereBufferGeometry(1, 14, 10);
    var unitCyl = new THREE.CylinderBufferGeometry(1, 1, 1, 20, 1).rotateX(Math.PI / 2);  // three's axis is y; gmapp's z
    var boxEdges = function () { return new THREE.EdgesGeometry(unitBox); }, cylEdges = function () { return new THREE.EdgesGeometry(unitCyl, 30); };
    var ballEdges = function () { return new THREE.WireframeGeometry(new THREE.SphereBufferGeometry(1, 10, 6)); };
    (sc.boxes || []).forEach(function (b) { addObstacle(b, 'box', unitBox, boxEdges, b.size); });
    (sc.balls || []).forEach(function (b) { addObstacle(b, 'ball', unitBall, ballEdges, [b.radius, b.radius, b.radius]); });
    (sc.cylinders || []).forEach(function (c) { addObstacle(c, 'cyl', unitCyl, cylEdges, [c.radius, c.radius, c.height]); });
    state.obstacles = (sc.boxes || []).length + (sc.balls || []).length + (sc.cylinders || []).length;
    if (!N) bounds.union(obsBounds);
    var qa = new THREE.Quaternion(), axis = new THREE.Vector3();
    function poseObstacles(t) {  // centre + v t; q(t) = exp(ω t / 2) ⊗ q0
      moving.forEach(function (o) {
        o.g.position.copy(o.c).addScaledVector(o.v, t);
        var wn = o.w.length();
        if (wn > 0) { qa.setFromAxisAngle(axis.copy(o.w).divideScalar(wn), wn * t); o.g.quaternion.copy(qa).multiply(o.q0); }
      });
    }

    // Overlays (path, rollouts, markers; renderOrder >= 10) come after the translucent world, which cannot hide them.
    (tr.trials || []).forEach(function (t) {
      if (t.start) bounds.expandByPoint(new THREE.Vector3().fromArray(t.start));
      if (t.goal) bounds.expandByPoint(new THREE.Vector3().fromArray(t.goal));
      var p = arr(t.path), q = new THREE.Vector3();  // the path may leave the world's box (over a wall, say)
      for (var i = 0; p && i < p.shape[0]; i++) if (isFinite(p.data[3 * i] + p.data[3 * i + 1] + p.data[3 * i + 2])) bounds.expandByPoint(q.fromArray(p.data, 3 * i));
    });
    [sc.start, sc.goal].forEach(function (p) { if (p && p.position) bounds.expandByPoint(new THREE.Vector3().fromArray(p.position)); });
    if (bounds.isEmpty()) bounds.set(new THREE.Vector3(-1, -1, -1), new THREE.Vector3(1, 1, 1));
    var unit = bounds.getSize(new THREE.Vector3()).length() / 200;
    var rm = Math.max(sc.agent_radius || 0, 2.5 * unit);  // marker radius
    function marker(colour, radius, order) { return balls(new Float32Array(3), radius, new THREE.Color(colour), 1, order); }
    var startMark = marker(0x2fb344, rm, 12), goalMark = marker(0xe03131, rm, 12), robot = marker(0xf1b70f, rm, 13);
    var agents = tr.agents || [], A = agents.length;
    var agentColour = agents.map(function (a) { return new THREE.Color(heuristicColour(a.heuristic)); });
    var bg = new THREE.Color(CLEAR), pale = agentColour.map(function (c) { return c.clone().lerp(bg, 0.4); });
    var grey = new THREE.Color(0x777777);

    // Per trial: the executed path (balls close together: a tube, thicker than the rollouts), the switch
    // markers, the rollouts' LineSegments and the chosen rollout's balls (both updated in place per cycle).
    var trialObjs = [], trial = null, C = 0, S = 0, R = null, P = null, TT = null, BEST = null, rollGeo, bestBalls;
    this.setTrial = function (k) {
      trialObjs.forEach(function (o) { scene.remove(o); o.geometry.dispose(); });
      trialObjs = [];
      trial = tr.trials[k];
      startMark.position.fromArray(trial.start || (sc.start && sc.start.position) || [0, 0, 0]);
      goalMark.position.fromArray(trial.goal || (sc.goal && sc.goal.position) || [0, 0, 0]);
      P = arr(trial.path);
      var PA = arr(trial.path_agent), T = P ? P.shape[0] : 0, col = new Float32Array(3 * T), sw = [];
      for (var i = 0; i < T; i++) {
        var a = PA ? PA.data[i] : -1;
        (a >= 0 && a < A ? agentColour[a] : grey).toArray(col, 3 * i);
        if (i && PA && a !== PA.data[i - 1] && PA.data[i - 1] >= 0) sw.push(i);  // a switch (not the first plan, from -1)
      }
      if (T) {
        var dense = densify(P.data, col, 0.25 * rm);
        trialObjs.push(balls(dense[0], 0.3 * rm, dense[1], 1, 10));
      }
      if (sw.length) {
        var sp = new Float32Array(3 * sw.length);
        sw.forEach(function (k, j) { for (var e = 0; e < 3; e++) sp[3 * j + e] = P.data[3 * k + e]; });
        trialObjs.push(balls(sp, 0.8 * rm, new THREE.Color(0x222222), 1, 11));
      }
      state.path_points = T; state.switch_markers = sw.length;
      var cy = trial.cycles || {};
      TT = arr(cy.t); BEST = arr(cy.best); R = cy.rollouts || null;
      C = TT ? TT.shape[0] : 0;
      var rs = R ? shapeOf(R) : [C, A, 0, 3]; S = rs[2];
      if (rs.length !== 4 || rs[0] !== C || rs[1] !== A || rs[3] !== 3)
        throw new Error('rollouts of shape [' + rs + '], expected [' + C + ', ' + A + ', S, 3]');
      var nv = A * Math.max(S - 1, 0) * 6;
      rollGeo = new THREE.BufferGeometry();
      rollGeo.setAttribute('position', new THREE.BufferAttribute(new Float32Array(nv), 3));
      rollGeo.setAttribute('color', new THREE.BufferAttribute(new Float32Array(nv), 3));
      var lines = new THREE.LineSegments(rollGeo, lineMat);
      lines.renderOrder = 10; lines.frustumCulled = false; scene.add(lines); trialObjs.push(lines);
      bestBalls = balls(new Float32Array(3 * S), 0.45 * rm, new Float32Array(3 * S), 1, 11);
      trialObjs.push(bestBalls);
      state.cycles = C;
      return C;
    };
    function densify(pos, col, step) {  // points along a polyline about `step` apart (at most 50 a segment)
      var n = pos.length / 3, p = [], c = [];
      for (var i = 0; i < n; i++) {
        var m = 1;
        if (i + 1 < n) m = Math.min(50, Math.max(1, Math.ceil(Math.hypot(pos[3 * i + 3] - pos[3 * i], pos[3 * i + 4] - pos[3 * i + 1], pos[3 * i + 5] - pos[3 * i + 2]) / step)));
        for (var j = 0; j < m; j++) {
          for (var k = 0; k < 3; k++) { p.push(i + 1 < n ? pos[3 * i + k] + (pos[3 * i + 3 + k] - pos[3 * i + k]) * j / m : pos[3 * i + k]); c.push(col[3 * i + k]); }
        }
      }
      return [new Float32Array(p), new Float32Array(c)];
    }

    // One planning cycle: every agent's rollout (the chosen one in full colour with balls, the others
    // faded), the robot where the path was at the cycle's time, the moving obstacles posed at that time.
    this.setCycle = function (c) {
      var t = TT.data[c], best = BEST ? BEST.data[c] : -1, rp = rollGeo.attributes.position.array, rc = rollGeo.attributes.color.array;
      var bp = bestBalls.geometry.attributes.position.array, bc = bestBalls.geometry.attributes.colour.array;
      var sum = 0, drawn = 0, d = R && S ? range(R, c * A * S * 3, A * S * 3) : null;  // this cycle's [A, S, 3]
      for (var a = 0; a < A && d; a++) {
        var col = a === best ? agentColour[a] : pale[a], any = false, o = a * S * 3, last = [d[o], d[o + 1], d[o + 2]];
        for (var s = 0; s < S; s++) {
          var p = [d[o + 3 * s], d[o + 3 * s + 1], d[o + 3 * s + 2]];
          if (isFinite(p[0]) && isFinite(p[1]) && isFinite(p[2])) { sum += p[0] + p[1] + p[2]; any = true; last = p; } else p = last;
          if (a === best) { bp.set(p, 3 * s); col.toArray(bc, 3 * s); }
          // point s ends segment s-1 and starts segment s
          if (s > 0) { var v = 6 * (a * (S - 1) + s - 1) + 3; rp.set(p, v); col.toArray(rc, v); }
          if (s < S - 1) { v = 6 * (a * (S - 1) + s); rp.set(p, v); col.toArray(rc, v); }
        }
        if (any) drawn++;
      }
      var ga = bestBalls.geometry.attributes;
      rollGeo.attributes.position.needsUpdate = rollGeo.attributes.color.needsUpdate = ga.position.needsUpdate = ga.colour.needsUpdate = true;
      bestBalls.geometry.setDrawRange(0, best >= 0 && best < A ? S : 0);
      var T = P ? P.shape[0] : 0, dt = trial.control_dt || 0;
      var k = T ? Math.max(0, Math.min(T - 1, dt > 0 ? Math.round(t / dt) : Math.round(c * (T - 1) / Math.max(1, C - 1)))) : 0;
      if (T) robot.position.set(P.data[3 * k], P.data[3 * k + 1], P.data[3 * k + 2]);
      poseObstacles(t);
      state.cycle = c; state.rollouts = drawn; state.rollout_checksum = +sum.toFixed(4);
      return { t: t, best: best };
    };

    // Camera: fit the bounds, looking across the start → goal direction from slightly above.
    var target = bounds.getCenter(new THREE.Vector3()), az, el = 0.5, dist, home;
    var s0 = trialStartGoal(tr), dir = s0 ? new THREE.Vector3(s0[1][0] - s0[0][0], s0[1][1] - s0[0][1], 0) : new THREE.Vector3(0, 1, 0);
    if (dir.lengthSq() < 1e-9) dir.set(0, 1, 0);
    az = Math.atan2(-dir.x, dir.y) - 0.35;  // the perpendicular (dir × z), turned a little towards the start
    function place() {
      camera.position.set(Math.cos(el) * Math.cos(az), Math.cos(el) * Math.sin(az), Math.sin(el)).multiplyScalar(dist).add(target);
      camera.near = dist / 100; camera.far = dist * 10; camera.updateProjectionMatrix(); camera.lookAt(target);
    }
    this.resize = function (wpx, hpx) {
      renderer.setSize(wpx, hpx); camera.aspect = wpx / hpx;
      ballScale.value = renderer.getPixelRatio() * hpx / (2 * Math.tan(20 * Math.PI / 180));
      if (dist == null) {  // fit, then centre the bounds' projection (perspective makes it lopsided), fit again
        var v = new THREE.Vector3(), tv = Math.tan(20 * Math.PI / 180);
        for (var it = 0; it < 3; it++) {
          dist = fitDistance(); place(); camera.updateMatrixWorld();
          var x0 = 1, x1 = -1, y0 = 1, y1 = -1;
          for (var i = 0; i < 8; i++) {
            v.set(i & 1 ? bounds.max.x : bounds.min.x, i & 2 ? bounds.max.y : bounds.min.y, i & 4 ? bounds.max.z : bounds.min.z).project(camera);
            x0 = Math.min(x0, v.x); x1 = Math.max(x1, v.x); y0 = Math.min(y0, v.y); y1 = Math.max(y1, v.y);
          }
          var right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0), up = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
          target.addScaledVector(right, (x0 + x1) / 2 * dist * tv * camera.aspect).addScaledVector(up, (y0 + y1) / 2 * dist * tv);
        }
        dist = fitDistance(); home = [az, el, dist, target.clone()];
      }
      place();
    };
    function fitDistance() {  // the nearest camera (at az, el) that sees all 8 corners of the bounds
      var f = new THREE.Vector3(-Math.cos(el) * Math.cos(az), -Math.cos(el) * Math.sin(az), -Math.sin(el));
      var right = new THREE.Vector3().crossVectors(f, camera.up).normalize(), up = new THREE.Vector3().crossVectors(right, f);
      var tv = Math.tan(20 * Math.PI / 180), th = tv * camera.aspect, need = 0, c = new THREE.Vector3();
      for (var i = 0; i < 8; i++) {
        c.set(i & 1 ? bounds.max.x : bounds.min.x, i & 2 ? bounds.max.y : bounds.min.y, i & 4 ? bounds.max.z : bounds.min.z).sub(target);
        need = Math.max(need, Math.abs(c.dot(right)) / th - c.dot(f), Math.abs(c.dot(up)) / tv - c.dot(f));
      }
      return 1.04 * need;
    }
    this.render = function () { renderer.render(scene, camera); };
    this.gl = renderer.getContext();
    var queued = false;
    this.requestRender = function () { if (!queued) { queued = true; requestAnimationFrame(function () { queued = false; self.render(); }); } };

    // Mouse: drag orbits, shift- or right-drag pans, wheel zooms, double-click goes home.
    var drag = null;
    canvas.addEventListener('mousedown', function (e) { drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey }; e.preventDefault(); });
    canvas.addEventListener('contextmenu', function (e) { e.preventDefault(); });
    window.addEventListener('mouseup', function () { drag = null; });
    window.addEventListener('mousemove', function (e) {
      if (!drag) return;
      var dx = e.clientX - drag.x, dy = e.clientY - drag.y; drag.x = e.clientX; drag.y = e.clientY;
      if (drag.pan) {
        var right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0), up = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
        target.addScaledVector(right, -dx * dist * 0.0015).addScaledVector(up, dy * dist * 0.0015);
      } else { az -= dx * 0.008; el = Math.max(-1.5, Math.min(1.5, el + dy * 0.008)); }
      place(); self.requestRender();
    });
    canvas.addEventListener('wheel', function (e) { e.preventDefault(); dist *= Math.exp(e.deltaY * 0.001); place(); self.requestRender(); }, { passive: false });
    canvas.addEventListener('dblclick', function () { az = home[0]; el = home[1]; dist = home[2]; target.copy(home[3]); place(); self.requestRender(); });
  }
  function trialStartGoal(tr) {
    var t = (tr.trials || [])[0], sc = tr.scene || {};
    var s = (t && t.start) || (sc.start && sc.start.position), g = (t && t.goal) || (sc.goal && sc.goal.position);
    return s && g ? [s, g] : null;
  }

  // ---------- plan: result line, trial selector, 3D view, slider, legend, cost chart ----------
  function planSection(root, tr, heading) {
    var sec = el('section', { class: 'plan' }); root.appendChild(sec);
    if (heading) { sec.appendChild(el('h2', { text: heading })); sec.appendChild(el('p', { class: 'meta', text: traceMeta(tr) })); }
    var trials = tr.trials || [], agents = tr.agents || [];
    if (!trials.length) throw new Error('the trace has no trials');
    var bar = el('div', { class: 'trial-bar' }), result = el('span', { class: 'result' });
    if (trials.length > 1) {
      var sel = el('select', { id: 'trial-select' }, trials.map(function (t, i) {
        return el('option', { value: i, text: 'trial ' + t.trial + ' (variation ' + t.variation + ')' + (t.result && t.result.success ? ' ✓' : ' ✗') });
      }));
      bar.appendChild(sel);
    }
    bar.appendChild(result); sec.appendChild(bar);
    var canvas = el('canvas', { id: 'view3d' });
    var slider = el('input', { id: 'cycle-slider', type: 'range', min: 0, max: 0, value: 0, step: 1 });
    var play = el('button', { id: 'play', type: 'button', text: '▶' }), info = el('span', { id: 'cycle-info' });
    var view3 = el('div', { class: 'view' }, [canvas, el('div', { class: 'controls' }, [play, slider, info]),
      el('p', { class: 'hint', text: 'drag: rotate · shift/right-drag: pan · wheel: zoom · double-click: reset · ←/→ on the slider: step' })]);
    var legend = el('div', { class: 'legend' }), costCanvas = el('canvas', { id: 'cost-chart', width: 340, height: 220 });
    var side = el('div', { class: 'side' }, [legend, el('h3', { text: 'cost of the chosen rollout' }), costCanvas]);
    sec.appendChild(el('div', { class: 'plan-main' }, [view3, side]));

    // legend: one swatch per heuristic (with its agents), then the markers
    var byH = {};
    agents.forEach(function (a) { (byH[a.heuristic] = byH[a.heuristic] || []).push(a.name); });
    function item(swatch, text, cls) { return el('div', { class: 'item' }, [el('span', { class: 'sw ' + (cls || ''), style: 'background:' + swatch }), text]); }
    legend.appendChild(el('h3', { text: 'agents (rollouts by heuristic)' }));
    Object.keys(byH).forEach(function (h) { legend.appendChild(item(heuristicColour(h), h + ': ' + byH[h].join(', '))); });
    var wt = tr.world && tr.world.t != null ? tr.world.t : 0;
    legend.appendChild(el('h3', { text: 'markers' }));
    [['#2fb344', 'start', 'dot'], ['#e03131', 'goal', 'dot'], ['#f1b70f', 'robot at the cycle\'s time', 'dot'],
     ['#222', 'switch of the agent in control', 'dot'], ['linear-gradient(90deg,#1f6fd1,#8e44ad,#e67e22)', 'executed path (by agent in control)'],
     ['#bbb', 'rollouts: faded, not chosen; with balls, the chosen one'], ['#7f8791', 'sphere world (sampled at t = ' + wt + ' s)', 'dot'],
     ['#4a6078', 'obstacles (static)', 'box'], ['#c0392b', 'obstacles (moving, posed at the cycle\'s time)', 'box']]
      .forEach(function (x) { legend.appendChild(item(x[0], x[1], x[2])); });

    // sizes: the view takes what the side panel leaves
    var view = new View(canvas, tr);
    mark('view_built');
    function fit() {
      var wpx = Math.max(320, view3.clientWidth || 800), hpx = Math.max(320, Math.min(640, Math.round(wpx * 0.62)));
      view.resize(wpx, hpx);
    }
    fit();
    var chart = null, cur = 0, C = 0, trial = null;
    function showTrial(k) {
      trial = trials[k]; C = view.setTrial(k);
      var r = trial.result || {};
      result.textContent = '';
      [['success', r.success], ['collided', r.collided], ['T_M', fmt(r.t_m_s) + ' s'], ['l_min', fmt(r.l_min_m) + ' m'],
       ['switches', r.switches], ['cycles', r.cycles]].forEach(function (x) {
        var bad = (x[0] === 'success' && x[1] === false) || (x[0] === 'collided' && x[1] === true);
        result.appendChild(el('span', { class: 'chip' + (bad ? ' bad' : '') }, [el('b', { text: x[0] + ' ' }), fmt(x[1])]));
      });
      slider.max = String(Math.max(0, C - 1));
      if (chart) { chart.destroy(); chart = null; }
      var TT = arr(trial.cycles && trial.cycles.t), B = arr(trial.cycles && trial.cycles.best), CT = arr(trial.cycles && trial.cycles.cost_total);
      if (TT && B && CT && C) {
        var A = CT.shape[1] || 1, pts = [], lo = Infinity, hi = 0;
        for (var c = 0; c < C; c++) {
          var v = B.data[c] >= 0 ? CT.data[c * A + B.data[c]] : NaN;
          pts.push({ x: TT.data[c], y: isFinite(v) ? v : null });
          if (isFinite(v) && v > 0) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
        }
        var opts = chartOptions('t (s)', '', false, hi / lo > 1e3);  // log y when the costs span decades
        opts.plugins.legend.display = false;
        opts.onClick = function (e, els, ch) { setCycle(nearestCycle(ch.scales.x.getValueForPixel(e.x)), true); };
        chart = new Chart(costCanvas.getContext('2d'), { type: 'line', plugins: [cursor], options: opts,
          data: { datasets: [{ data: pts, borderColor: '#555', borderWidth: 1.2, pointRadius: 0, spanGaps: false }] } });
      }
      setCycle(Math.min(cur, Math.max(0, C - 1)), false);
    }
    function nearestCycle(t) {
      var TT = arr(trial.cycles.t), k = 0;
      for (var c = 1; c < C; c++) if (Math.abs(TT.data[c] - t) < Math.abs(TT.data[k] - t)) k = c;
      return k;
    }
    function setCycle(c, draw) {
      cur = c; slider.value = String(c);
      if (!C) { info.textContent = 'no planning cycles'; return; }
      var r = view.setCycle(c), a = (tr.agents || [])[r.best];
      info.textContent = 'cycle ' + (c + 1) + ' / ' + C + ' · t = ' + fmt(r.t, 4) + ' s · chosen: ' + (a ? a.name + ' (' + a.heuristic + ')' : '—');
      if (chart) { chart.options.cursorX = r.t; chart.update('none'); }
      if (draw) { view.render(); writeState(); }
    }
    slider.addEventListener('input', function () { setCycle(+slider.value, true); });
    if (sel) sel.addEventListener('change', function () { showTrial(+sel.value); view.render(); writeState(); });
    var playing = false;
    play.addEventListener('click', function () {  // play the cycles at their own pace (sim time = wall time)
      playing = !playing; play.textContent = playing ? '❚❚' : '▶';
      if (!playing) return;
      var TT = arr(trial.cycles.t), t0 = TT.data[cur >= C - 1 ? 0 : cur] - performance.now() / 1000;
      (function step() {
        if (!playing) return;
        var c = cur >= C - 1 ? 0 : cur; while (c < C - 1 && TT.data[c + 1] <= t0 + performance.now() / 1000) c++;
        setCycle(c, true);
        if (c >= C - 1) { playing = false; play.textContent = '▶'; } else requestAnimationFrame(step);
      })();
    });
    window.addEventListener('resize', function () { fit(); view.requestRender(); });

    showTrial(0);
    mark('trial_shown');
    view.render();
    mark('rendered');
    view.gl.readPixels(0, 0, 1, 1, view.gl.RGBA, view.gl.UNSIGNED_BYTE, new Uint8Array(4));  // wait for the frame itself
    state.render_ms = +(performance.now() - T0).toFixed(1);
    state.page_ms = +performance.now().toFixed(1);
    state.view_rect = rectOf(canvas);
    if (chart) countChart(costCanvas);
    return { selftest: function () {
      var from = cur, to = C > 1 ? (from === Math.floor(C / 2) ? C - 1 : Math.floor(C / 2)) : 0, before = state.rollout_checksum;
      slider.value = String(to);
      slider.dispatchEvent(new Event('input', { bubbles: true }));
      var gl = view.gl, wpx = gl.drawingBufferWidth, hpx = gl.drawingBufferHeight, px = new Uint8Array(wpx * hpx * 4), bgc = new THREE.Color(CLEAR), n = 0;
      gl.readPixels(0, 0, wpx, hpx, gl.RGBA, gl.UNSIGNED_BYTE, px);
      var br = Math.round(bgc.r * 255), bgg = Math.round(bgc.g * 255), bb = Math.round(bgc.b * 255);
      for (var i = 0; i < px.length; i += 4) if (Math.abs(px[i] - br) + Math.abs(px[i + 1] - bgg) + Math.abs(px[i + 2] - bb) > 6) n++;
      state.selftest = { from: from, to: to, cycle_after: state.cycle, checksum_before: before, checksum_after: state.rollout_checksum,
        gl_nonbg_fraction: +(n / (wpx * hpx)).toFixed(4) };
    } };
  }

  // ---------- main ----------
  try {
    var data = JSON.parse(document.getElementById('gmapp-data').textContent);
    mark('parsed');
    var root = document.getElementById('gmapp-report');
    state.kind = data.kind; state.three = THREE.REVISION; state.chartjs = Chart.version;
    var trace = data.trace || (data.bench && data.bench.trace), plan = null;
    root.appendChild(header(data, trace));
    if (data.bench) benchSection(root, data.bench);
    if (trace) plan = planSection(root, trace, data.kind === 'bench' ? 'trace of the first case' + (trace.scene && trace.scene.name ? ' (' + trace.scene.name + ')' : '') : '');
    else { state.render_ms = +(performance.now() - T0).toFixed(1); state.page_ms = +performance.now().toFixed(1); }
    if (/selftest/.test(location.hash)) {
      if (plan) plan.selftest();
      // the test dumps the DOM: drop the text already parsed (data, libraries; 10+ MB take chromium seconds)
      [].forEach.call(document.querySelectorAll('script'), function (e) { e.textContent = ''; });
    }
    state.ready = true;
  } catch (e) {
    fail('report.js: ' + (e && (e.stack || e)));
  }
  writeState();
})();
