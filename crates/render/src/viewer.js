// gtd-render viewer: WebGL points in a single draw call, canvas-2D fallback.
// Test hooks: body.dataset.visiblePoints / #visible-count (points shown at the current
// threshold), body.dataset.renderer, body.dataset.errors (uncaught), body.dataset.consoleErrors, body.dataset.drawnPixels (?probe).
// URL options: ?threshold=0.8&mode=height|curvature&frame=terrain&renderer=2d&probe
(function () {
  'use strict';
  var body = document.body;
  var errorCount = 0;
  body.dataset.errors = '0';
  window.addEventListener('error', function () {
    errorCount += 1;
    body.dataset.errors = String(errorCount);
  });
  // Count console.error calls (still forwarded) so a test can assert there are none.
  var consoleErrors = 0;
  body.dataset.consoleErrors = '0';
  var originalError = console.error;
  console.error = function () {
    consoleErrors += 1;
    body.dataset.consoleErrors = String(consoleErrors);
    return originalError.apply(console, arguments);
  };

  function decode(id) {
    var text = document.getElementById(id).textContent.trim();
    var bin = atob(text);
    var out = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }

  var meta = JSON.parse(document.getElementById('gtd-meta').textContent);
  var N = meta.count;
  var STEPS = 65535;
  var HALF_STEP = 0.5;
  var posQ = new Uint16Array(decode('gtd-pos').buffer, 0, N * 3);
  var gpQ = new Uint16Array(decode('gtd-gp').buffer, 0, N);
  var flags = decode('gtd-flags');

  // Positions in metres relative to the bounding-box centre (keeps float32 precise).
  var centre0 = [0, 1, 2].map(function (k) { return meta.min[k] + meta.extent[k] / 2; });
  var pos = new Float32Array(N * 3);
  for (var i = 0; i < N; i++) {
    for (var k = 0; k < 3; k++) {
      pos[3 * i + k] = meta.min[k] + (posQ[3 * i + k] / STEPS) * meta.extent[k] - centre0[k];
    }
  }
  var gpNorm = new Float32Array(N);
  var ground = new Float32Array(N);
  for (i = 0; i < N; i++) {
    gpNorm[i] = gpQ[i] / STEPS;
    ground[i] = flags[i] & 1;
  }
  var diag = Math.max(1e-6, Math.hypot(meta.extent[0], meta.extent[1], meta.extent[2]));

  var params = new URLSearchParams(location.search);
  var state = {
    yaw: -Math.PI / 6,
    pitch: (55 * Math.PI) / 180,
    scale: 1,
    panX: 0,
    panY: 0,
    centre: [0, 0, 0],
    threshold: 0,
    mode: 'graspability',
    showGround: true,
    sizeMult: 1.5,
    selected: -1,
  };

  // A point is shown when it is ground (and ground is shown) or its G_P reaches the
  // threshold; compared in quantised units with half a step of tolerance, the same rule as
  // gtd_render::viewer_visible_count.
  function isVisible(i) {
    if (ground[i]) return state.showGround;
    return gpQ[i] >= state.threshold * STEPS - HALF_STEP;
  }
  function gpClass(i) {
    var cls = 0;
    for (var c = 0; c < meta.classes.length; c++) {
      if (gpQ[i] >= meta.classes[c].lower * STEPS - HALF_STEP) cls = c;
    }
    return cls;
  }
  var RAMP = [[48, 18, 59], [40, 130, 230], [40, 200, 120], [240, 220, 50], [200, 40, 20]];
  function ramp(t) {
    t = Math.min(1, Math.max(0, t)) * (RAMP.length - 1);
    var k = Math.min(RAMP.length - 2, Math.floor(t));
    var f = t - k;
    return [0, 1, 2].map(function (c) { return Math.round(RAMP[k][c] * (1 - f) + RAMP[k + 1][c] * f); });
  }

  var colours = new Uint8Array(N * 3);
  function buildColours() {
    var zMin = meta.min[2] - centre0[2];
    var zExt = Math.max(1e-9, meta.extent[2]);
    for (var i = 0; i < N; i++) {
      var c;
      if (state.mode === 'height') {
        c = ramp((pos[3 * i + 2] - zMin) / zExt);
      } else if (state.mode === 'curvature') {
        c = meta.curvatureColours[(flags[i] >> 1) & 3] || meta.curvatureColours[0];
      } else {
        c = ground[i] ? meta.groundColour : meta.classes[gpClass(i)].colour;
      }
      colours[3 * i] = c[0];
      colours[3 * i + 1] = c[1];
      colours[3 * i + 2] = c[2];
    }
  }

  // ---- DOM ----
  var stage = document.getElementById('stage');
  var canvas = document.getElementById('view');
  var overlay = document.getElementById('overlay');
  var octx = overlay.getContext('2d');
  var slider = document.getElementById('threshold');
  var thresholdValue = document.getElementById('threshold-value');
  var countEl = document.getElementById('visible-count');
  var modeSel = document.getElementById('colour-mode');
  var groundBox = document.getElementById('show-ground');
  var sizeSlider = document.getElementById('point-size');
  var W = 1;
  var H = 1;

  function updateCount() {
    var n = 0;
    for (var i = 0; i < N; i++) if (isVisible(i)) n++;
    countEl.textContent = String(n);
    body.dataset.visiblePoints = String(n);
    thresholdValue.textContent = state.threshold.toFixed(2);
  }

  function rotation() {
    var cy = Math.cos(state.yaw), sy = Math.sin(state.yaw);
    var cp = Math.cos(state.pitch), sp = Math.sin(state.pitch);
    return [cy, sy, 0, -sy * cp, cy * cp, sp, sy * sp, -cy * sp, cp];
  }
  function project(m, x, y, z) {
    x -= state.centre[0];
    y -= state.centre[1];
    z -= state.centre[2];
    var rx = m[0] * x + m[1] * y + m[2] * z;
    var ry = m[3] * x + m[4] * y + m[5] * z;
    var rz = m[6] * x + m[7] * y + m[8] * z;
    return [W / 2 + state.panX + rx * state.scale, H / 2 + state.panY - ry * state.scale, rz];
  }
  function pointSizePx(limit) {
    return Math.min(limit, Math.max(1, meta.spacing * state.scale * state.sizeMult));
  }

  // ---- WebGL renderer ----
  var VS = [
    'attribute vec3 a_pos; attribute vec3 a_col; attribute float a_gp; attribute float a_ground;',
    'uniform mat3 u_rot; uniform vec3 u_centre; uniform vec2 u_scale; uniform vec2 u_pan;',
    'uniform float u_depth; uniform float u_threshold; uniform float u_showGround; uniform float u_size;',
    'varying vec3 v_col;',
    'void main() {',
    '  bool vis = a_ground > 0.5 ? u_showGround > 0.5 : a_gp >= u_threshold;',
    '  if (!vis) { gl_Position = vec4(2.0, 2.0, 2.0, 1.0); gl_PointSize = 1.0; v_col = vec3(0.0); return; }',
    '  vec3 r = u_rot * (a_pos - u_centre);',
    '  gl_Position = vec4(r.x * u_scale.x + u_pan.x, r.y * u_scale.y + u_pan.y, -r.z * u_depth, 1.0);',
    '  gl_PointSize = u_size;',
    '  v_col = a_col * (0.8 + 0.2 * clamp(r.z * u_depth, -1.0, 1.0));',
    '}',
  ].join('\n');
  var FS = [
    'precision mediump float; varying vec3 v_col;',
    'void main() {',
    '  vec2 c = gl_PointCoord - vec2(0.5);',
    '  if (dot(c, c) > 0.25) discard;',
    '  gl_FragColor = vec4(v_col, 1.0);',
    '}',
  ].join('\n');

  function initWebGL() {
    if (params.get('renderer') === '2d') return null;
    var gl = null;
    try {
      gl = canvas.getContext('webgl', { antialias: false, preserveDrawingBuffer: params.has('probe') });
    } catch (e) {
      gl = null;
    }
    if (!gl) return null;
    function shader(type, src) {
      var s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      return gl.getShaderParameter(s, gl.COMPILE_STATUS) ? s : null;
    }
    var vs = shader(gl.VERTEX_SHADER, VS);
    var fs = shader(gl.FRAGMENT_SHADER, FS);
    if (!vs || !fs) return null;
    var prog = gl.createProgram();
    gl.attachShader(prog, vs);
    gl.attachShader(prog, fs);
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) return null;
    gl.useProgram(prog);
    function attribute(name, data, size, type, normalized) {
      var loc = gl.getAttribLocation(prog, name);
      var buf = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, buf);
      gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, type, normalized, 0, 0);
      return buf;
    }
    attribute('a_pos', pos, 3, gl.FLOAT, false);
    var colourBuf = attribute('a_col', colours, 3, gl.UNSIGNED_BYTE, true);
    attribute('a_gp', gpNorm, 1, gl.FLOAT, false);
    attribute('a_ground', ground, 1, gl.FLOAT, false);
    var u = {};
    ['u_rot', 'u_centre', 'u_scale', 'u_pan', 'u_depth', 'u_threshold', 'u_showGround', 'u_size'].forEach(function (n) {
      u[n] = gl.getUniformLocation(prog, n);
    });
    var sizeRange = gl.getParameter(gl.ALIASED_POINT_SIZE_RANGE);
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LEQUAL);
    return {
      name: 'webgl',
      uploadColours: function () {
        gl.bindBuffer(gl.ARRAY_BUFFER, colourBuf);
        gl.bufferSubData(gl.ARRAY_BUFFER, 0, colours);
      },
      draw: function () {
        gl.viewport(0, 0, canvas.width, canvas.height);
        gl.clearColor(0.13, 0.14, 0.16, 1);
        gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
        var m = rotation();
        // GLSL mat3 is column-major: pass the transpose of the row-major rotation.
        gl.uniformMatrix3fv(u.u_rot, false, [m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]]);
        gl.uniform3fv(u.u_centre, state.centre);
        gl.uniform2f(u.u_scale, (2 * state.scale) / W, (2 * state.scale) / H);
        gl.uniform2f(u.u_pan, (2 * state.panX) / W, (-2 * state.panY) / H);
        gl.uniform1f(u.u_depth, 1 / diag);
        gl.uniform1f(u.u_threshold, state.threshold - HALF_STEP / STEPS);
        gl.uniform1f(u.u_showGround, state.showGround ? 1 : 0);
        gl.uniform1f(u.u_size, pointSizePx(sizeRange ? sizeRange[1] : 64) * (canvas.width / W));
        gl.drawArrays(gl.POINTS, 0, N);
        if (params.has('probe')) {
          var px = new Uint8Array(canvas.width * canvas.height * 4);
          gl.readPixels(0, 0, canvas.width, canvas.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
          var n = 0;
          for (var i = 0; i < px.length; i += 4) if (px[i] !== 33 || px[i + 1] !== 36 || px[i + 2] !== 41) n++;
          body.dataset.drawnPixels = String(n);
        }
      },
    };
  }

  // ---- canvas-2D renderer: CPU projection into a z-buffered ImageData ----
  function init2D() {
    var ctx = canvas.getContext('2d');
    if (!ctx) return null;
    return {
      name: 'canvas2d',
      uploadColours: function () {},
      draw: function () {
        var w = canvas.width, h = canvas.height;
        var img = ctx.createImageData(w, h);
        var data = img.data;
        for (var p = 0; p < data.length; p += 4) {
          data[p] = 33; data[p + 1] = 36; data[p + 2] = 41; data[p + 3] = 255;
        }
        var zbuf = new Float32Array(w * h).fill(-Infinity);
        var m = rotation();
        var size = Math.round(pointSizePx(8));
        var half = Math.floor(size / 2);
        var drawn = 0;
        for (var i = 0; i < N; i++) {
          if (!isVisible(i)) continue;
          var s = project(m, pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
          var x0 = Math.round(s[0]) - half, y0 = Math.round(s[1]) - half;
          var shade = 0.8 + 0.2 * Math.max(-1, Math.min(1, s[2] / diag));
          for (var dy = 0; dy < size; dy++) {
            var y = y0 + dy;
            if (y < 0 || y >= h) continue;
            for (var dx = 0; dx < size; dx++) {
              var x = x0 + dx;
              if (x < 0 || x >= w) continue;
              var k = y * w + x;
              if (s[2] > zbuf[k]) {
                if (zbuf[k] === -Infinity) drawn++;
                zbuf[k] = s[2];
                data[4 * k] = colours[3 * i] * shade;
                data[4 * k + 1] = colours[3 * i + 1] * shade;
                data[4 * k + 2] = colours[3 * i + 2] * shade;
              }
            }
          }
        }
        ctx.putImageData(img, 0, 0);
        if (params.has('probe')) body.dataset.drawnPixels = String(drawn);
      },
    };
  }

  // The approach arrow: from 12 cm out along the approach direction down onto the target
  // (the gripper moves along -approach to close), white outline, black or magenta core.
  function drawArrow(m, target, tip, selected) {
    var a = target.approach, len = 0.12;
    var tail = project(m, target.x + len * a[0] - centre0[0], target.y + len * a[1] - centre0[1],
      target.z + len * a[2] - centre0[2]);
    var dx = tip[0] - tail[0], dy = tip[1] - tail[1], l = Math.sqrt(dx * dx + dy * dy);
    if (!(l >= 2)) return;
    var ux = dx / l, uy = dy / l, ex = tip[0] - ux * 9, ey = tip[1] - uy * 9, h = 6;
    var passes = [[5, '#fff'], [2, selected ? '#e0218a' : '#000']];
    for (var p = 0; p < passes.length; p++) {
      octx.lineWidth = passes[p][0];
      octx.strokeStyle = passes[p][1];
      octx.beginPath();
      octx.moveTo(tail[0], tail[1]);
      octx.lineTo(ex, ey);
      octx.moveTo(ex - ux * h * 1.5 - uy * h, ey - uy * h * 1.5 + ux * h);
      octx.lineTo(ex, ey);
      octx.lineTo(ex - ux * h * 1.5 + uy * h, ey - uy * h * 1.5 - ux * h);
      octx.stroke();
    }
  }

  function drawOverlay() {
    octx.clearRect(0, 0, overlay.width, overlay.height);
    var m = rotation();
    octx.font = 'bold 13px sans-serif';
    octx.textBaseline = 'middle';
    for (var t = meta.targets.length - 1; t >= 0; t--) {
      var target = meta.targets[t];
      var s = project(m, target.x - centre0[0], target.y - centre0[1], target.z - centre0[2]);
      var selected = t === state.selected;
      if (target.approach) drawArrow(m, target, s, selected);
      octx.lineWidth = selected ? 4 : 2;
      octx.strokeStyle = '#fff';
      octx.beginPath();
      octx.arc(s[0], s[1], selected ? 12 : 9, 0, 2 * Math.PI);
      octx.stroke();
      octx.lineWidth = selected ? 2 : 1;
      octx.strokeStyle = selected ? '#e0218a' : '#000';
      octx.stroke();
      var label = String(target.rank);
      var tw = octx.measureText(label).width;
      octx.fillStyle = '#fff';
      octx.fillRect(s[0] + 12, s[1] - 20, tw + 8, 16);
      octx.fillStyle = '#000';
      octx.fillText(label, s[0] + 16, s[1] - 12);
    }
  }

  var renderer = initWebGL();
  if (!renderer) {
    // A canvas that holds a (failed) WebGL context cannot give a 2-D one: use a fresh canvas.
    var fresh = document.createElement('canvas');
    fresh.id = 'view';
    stage.replaceChild(fresh, canvas);
    canvas = fresh;
    renderer = init2D();
  }
  body.dataset.renderer = renderer ? renderer.name : 'none';
  document.getElementById('renderer').textContent = 'renderer: ' + body.dataset.renderer;

  var dirty = true;
  function draw() {
    if (renderer) renderer.draw();
    drawOverlay();
  }
  function requestDraw() {
    if (!dirty) {
      dirty = true;
      requestAnimationFrame(function () {
        dirty = false;
        draw();
      });
    }
  }

  function fitScale() {
    return (0.9 * Math.min(W, H)) / diag;
  }
  function resetView() {
    state.yaw = -Math.PI / 6;
    state.pitch = (55 * Math.PI) / 180;
    state.centre = [0, 0, 0];
    state.panX = 0;
    state.panY = 0;
    state.scale = fitScale();
  }
  function resize() {
    var rect = stage.getBoundingClientRect();
    W = Math.max(1, Math.round(rect.width));
    H = Math.max(1, Math.round(rect.height));
    var dpr = renderer && renderer.name === 'webgl' ? Math.min(2, window.devicePixelRatio || 1) : 1;
    canvas.width = Math.round(W * dpr);
    canvas.height = Math.round(H * dpr);
    overlay.width = W;
    overlay.height = H;
  }

  // ---- legend and target list ----
  function buildLegend() {
    var legend = document.getElementById('legend');
    var rows = [];
    function css(c) { return 'rgb(' + c[0] + ',' + c[1] + ',' + c[2] + ')'; }
    if (state.mode === 'graspability') {
      for (var c = meta.classes.length - 1; c >= 0; c--) rows.push([css(meta.classes[c].colour), meta.classes[c].label]);
      rows.push([css(meta.groundColour), 'ground']);
    } else if (state.mode === 'curvature') {
      meta.curvatureColours.forEach(function (col, k) { rows.push([css(col), meta.curvatureLabels[k]]); });
    } else {
      function metres(v) { return (Math.abs(v) < 5e-4 ? 0 : v).toFixed(3); }
      var zTop = metres(meta.min[2] + meta.extent[2]), zLow = metres(meta.min[2]);
      rows.push([css(ramp(1)), 'z ' + zTop + ' m']);
      rows.push([css(ramp(0.5)), '']);
      rows.push([css(ramp(0)), 'z ' + zLow + ' m']);
    }
    legend.textContent = '';
    rows.forEach(function (r) {
      var row = document.createElement('div');
      var sw = document.createElement('span');
      sw.className = 'swatch';
      sw.style.background = r[0];
      row.appendChild(sw);
      row.appendChild(document.createTextNode(r[1]));
      legend.appendChild(row);
    });
  }
  function buildTargets() {
    var list = document.getElementById('targets');
    list.textContent = '';
    if (meta.targets.length === 0) {
      var none = document.createElement('li');
      none.textContent = 'no targets';
      list.appendChild(none);
    }
    meta.targets.forEach(function (target, t) {
      var item = document.createElement('li');
      var button = document.createElement('button');
      button.type = 'button';
      button.className = 'target';
      // Listed in the chosen frame (input, as stdout and targets.csv, or terrain); the view
      // itself is drawn in the terrain frame.
      var p = state.listFrame === 'input' && target.input ? target.input : [target.x, target.y, target.z];
      button.textContent = '#' + target.rank + '  G_P ' + target.score.toFixed(3) + '  (' +
        p[0].toFixed(3) + ', ' + p[1].toFixed(3) + ', ' + p[2].toFixed(3) + ')';
      button.addEventListener('click', function () {
        state.selected = t;
        state.centre = [target.x - centre0[0], target.y - centre0[1], target.z - centre0[2]];
        state.panX = 0;
        state.panY = 0;
        state.scale = Math.max(state.scale, 3 * fitScale());
        Array.prototype.forEach.call(list.querySelectorAll('button'), function (b) { b.classList.remove('active'); });
        button.classList.add('active');
        requestDraw();
      });
      item.appendChild(button);
      list.appendChild(item);
    });
  }

  // ---- controls ----
  var initialThreshold = parseFloat(params.get('threshold'));
  if (isFinite(initialThreshold)) slider.value = String(Math.min(1, Math.max(0, initialThreshold)));
  // The target list's frame: input when the map knows it (default), terrain on request.
  var frameSel = document.getElementById('target-frame');
  if (!meta.inputFrame) {
    frameSel.querySelector('option[value=input]').remove();
  } else if (params.get('frame') === 'terrain') {
    frameSel.value = 'terrain';
  }
  state.listFrame = frameSel.value;
  body.dataset.targetFrame = state.listFrame;
  frameSel.addEventListener('change', function () {
    state.listFrame = frameSel.value;
    body.dataset.targetFrame = state.listFrame;
    buildTargets();
  });
  var initialMode = params.get('mode');
  if (initialMode === 'height' || initialMode === 'curvature') modeSel.value = initialMode;
  state.threshold = parseFloat(slider.value) || 0;
  state.mode = modeSel.value;
  state.sizeMult = parseFloat(sizeSlider.value) || 1.5;

  slider.addEventListener('input', function () {
    state.threshold = parseFloat(slider.value) || 0;
    updateCount();
    requestDraw();
  });
  modeSel.addEventListener('change', function () {
    state.mode = modeSel.value;
    buildColours();
    if (renderer) renderer.uploadColours();
    buildLegend();
    requestDraw();
  });
  groundBox.addEventListener('change', function () {
    state.showGround = groundBox.checked;
    updateCount();
    requestDraw();
  });
  sizeSlider.addEventListener('input', function () {
    state.sizeMult = parseFloat(sizeSlider.value) || 1.5;
    requestDraw();
  });

  var drag = null;
  canvas.addEventListener('contextmenu', function (e) { e.preventDefault(); });
  canvas.addEventListener('mousedown', function (e) {
    drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 || e.button === 1 };
    e.preventDefault();
  });
  window.addEventListener('mouseup', function () { drag = null; });
  window.addEventListener('mousemove', function (e) {
    if (!drag) return;
    var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    if (drag.pan) {
      state.panX += dx;
      state.panY += dy;
    } else {
      state.yaw += dx * 0.01;
      state.pitch = Math.min(Math.PI * 0.75, Math.max(0, state.pitch - dy * 0.01));
    }
    requestDraw();
  });
  canvas.addEventListener('wheel', function (e) {
    e.preventDefault();
    var rect = canvas.getBoundingClientRect();
    var mx = e.clientX - rect.left - W / 2, my = e.clientY - rect.top - H / 2;
    var f = Math.exp(-e.deltaY * 0.0015);
    // Zoom about the cursor: keep the point under it fixed.
    state.panX = mx + (state.panX - mx) * f;
    state.panY = my + (state.panY - my) * f;
    state.scale *= f;
    requestDraw();
  }, { passive: false });
  canvas.addEventListener('dblclick', function () {
    resetView();
    requestDraw();
  });
  window.addEventListener('resize', function () {
    resize();
    requestDraw();
  });

  resize();
  resetView();
  buildColours();
  if (renderer) renderer.uploadColours();
  buildLegend();
  buildTargets();
  updateCount();
  draw();
  dirty = false;
  body.dataset.ready = '1';
})();
