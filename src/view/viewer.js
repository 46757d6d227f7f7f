// sdfbake view: the page's program. Reads the embedded configuration and samples, uploads them
// as 3D textures, draws one frame whenever the state changes (camera, view, slice), and keeps
// the state in the URL hash: view=shaded|normals|steps|error|slice, axis=x|y|z, pos=0..1,
// contours=0|1, range=R, cstep=S, smax=N, emax=E, ui=0|1, eye=x,y,z, target=x,y,z.
'use strict';
(function () {
  const cfg = JSON.parse(document.getElementById('sdfbake-config').textContent);
  const canvas = document.getElementById('view');
  const MODES = ['shaded', 'normals', 'steps', 'error', 'slice'];
  const AXES = ['x', 'y', 'z'];

  function fail(msg) {
    const e = document.getElementById('err');
    e.textContent = msg;
    e.style.display = 'block';
    throw new Error(msg);
  }

  // ---- vectors ----
  const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const len = (a) => Math.sqrt(dot(a, a));
  const norm = (a) => { const l = len(a); return l > 0 ? mul(a, 1 / l) : a; };
  // Rodrigues rotation of v about unit axis k by angle a.
  function rotate(v, k, a) {
    const c = Math.cos(a), s = Math.sin(a);
    return add(add(mul(v, c), mul(cross(k, v), s)), mul(k, dot(k, v) * (1 - c)));
  }

  // ---- samples ----
  function bytesOf(id) {
    const s = document.getElementById(id).textContent.trim();
    const bin = atob(s);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  function halfToFloat(h) {
    const s = (h & 0x8000) ? -1 : 1, e = (h >> 10) & 0x1f, f = h & 0x3ff;
    if (e === 0) return s * f * Math.pow(2, -24);
    if (e === 31) return f ? NaN : s * Infinity;
    return s * (1 + f / 1024) * Math.pow(2, e - 15);
  }
  const [nx, ny, nz] = cfg.dims;
  const count = nx * ny * nz;
  const gridBytes = bytesOf('sdfbake-grid');
  const f16 = cfg.precision === 'f16';
  const raw = f16 ? new Uint16Array(gridBytes.buffer) : new Float32Array(gridBytes.buffer);
  if (raw.length !== count) fail('embedded grid has ' + raw.length + ' samples, expected ' + count);
  // Values in voxel units, as floats, for the readout's CPU sampling.
  const vals = new Float32Array(count);
  for (let i = 0; i < count; i++) vals[i] = f16 ? halfToFloat(raw[i]) : raw[i];
  const hasError = cfg.error_reference != null;
  const errBytes = hasError ? bytesOf('sdfbake-error') : null;

  const h = cfg.voxel_size;
  // The grid's interpolant at index-space x (clamped to the box), in mesh units.
  function sampleIdx(x) {
    const c = [0, 1, 2].map((a) => Math.min(Math.max(x[a], 0), cfg.dims[a] - 1));
    const b = [0, 1, 2].map((a) => Math.min(Math.floor(c[a]), Math.max(cfg.dims[a] - 2, 0)));
    const t = [0, 1, 2].map((a) => c[a] - b[a]);
    let v = 0;
    for (let n = 0; n < 8; n++) {
      const o = [n & 1, (n >> 1) & 1, (n >> 2) & 1];
      const i = Math.min(b[0] + o[0], nx - 1), j = Math.min(b[1] + o[1], ny - 1), k = Math.min(b[2] + o[2], nz - 1);
      const w = (o[0] ? t[0] : 1 - t[0]) * (o[1] ? t[1] : 1 - t[1]) * (o[2] ? t[2] : 1 - t[2]);
      v += w * vals[i + nx * (j + ny * k)];
    }
    return v * h;
  }
  const toIdx = (p) => mul(sub(p, cfg.origin), 1 / h);
  const toWorld = (x) => add(cfg.origin, mul(x, h));

  // ---- WebGL ----
  const gl = canvas.getContext('webgl2', { preserveDrawingBuffer: true, antialias: false });
  if (!gl) fail('this browser has no WebGL2');
  const maxTex = gl.getParameter(gl.MAX_3D_TEXTURE_SIZE);
  if (Math.max(nx, ny, nz) > maxTex) {
    fail('the grid is ' + nx + 'x' + ny + 'x' + nz + ' but this GPU takes 3D textures of at most ' + maxTex + ' a side; bake at a lower --res');
  }
  const floatLinear = !!gl.getExtension('OES_texture_float_linear');

  function compile(type, src) {
    const s = gl.createShader(type);
    gl.shaderSource(s, src.trim());
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) fail('shader: ' + gl.getShaderInfoLog(s));
    return s;
  }
  const VS = '#version 300 es\nvoid main() { vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));' +
    ' gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0); }';
  function program(fsId) {
    const p = gl.createProgram();
    gl.attachShader(p, compile(gl.VERTEX_SHADER, VS));
    gl.attachShader(p, compile(gl.FRAGMENT_SHADER, document.getElementById(fsId).textContent));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) fail('link: ' + gl.getProgramInfoLog(p));
    const u = {};
    const n = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    for (let i = 0; i < n; i++) {
      const name = gl.getActiveUniform(p, i).name;
      u[name] = gl.getUniformLocation(p, name);
    }
    return { p, u };
  }
  const march = program('march-fs');
  const slice = program('slice-fs');
  gl.bindVertexArray(gl.createVertexArray());

  function texture3d(unit, data, isHalf, [nx, ny, nz]) {
    const t = gl.createTexture();
    gl.activeTexture(gl.TEXTURE0 + unit);
    gl.bindTexture(gl.TEXTURE_3D, t);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    if (isHalf) {
      gl.texImage3D(gl.TEXTURE_3D, 0, gl.R16F, nx, ny, nz, 0, gl.RED, gl.HALF_FLOAT, data);
    } else if (floatLinear) {
      gl.texImage3D(gl.TEXTURE_3D, 0, gl.R32F, nx, ny, nz, 0, gl.RED, gl.FLOAT, data);
    } else {
      // R16F filters natively; WebGL2 converts the floats on upload.
      gl.texImage3D(gl.TEXTURE_3D, 0, gl.R16F, nx, ny, nz, 0, gl.RED, gl.FLOAT, data);
    }
    for (const [k, v] of [[gl.TEXTURE_MIN_FILTER, gl.LINEAR], [gl.TEXTURE_MAG_FILTER, gl.LINEAR],
      [gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE], [gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE], [gl.TEXTURE_WRAP_R, gl.CLAMP_TO_EDGE]]) {
      gl.texParameteri(gl.TEXTURE_3D, k, v);
    }
    return t;
  }
  texture3d(0, raw, f16, cfg.dims);
  // The error lattice: one value per cell, at index positions i + 0.5 (view::error_samples).
  const ed = hasError ? cfg.error_dims : [1, 1, 1];
  texture3d(1, hasError ? new Uint16Array(errBytes.buffer) : new Uint16Array(1), true, ed);
  // The colour map: LUT_SIZE x 1 RGBA8, fetched by index (no filtering).
  const lutData = new Uint8Array(cfg.lut.length * 4);
  cfg.lut.forEach((c, i) => { lutData.set([c[0], c[1], c[2], 255], 4 * i); });
  gl.activeTexture(gl.TEXTURE2);
  gl.bindTexture(gl.TEXTURE_2D, gl.createTexture());
  gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, cfg.lut.length, 1, 0, gl.RGBA, gl.UNSIGNED_BYTE, lutData);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);

  // ---- state ----
  const home = { eye: cfg.camera.eye.slice(), target: cfg.camera.target.slice(), up: norm(cfg.camera.up) };
  const maxAbs = Math.max(Math.abs(cfg.value_min), Math.abs(cfg.value_max));
  const state = {
    eye: home.eye.slice(), target: home.target.slice(), up: home.up.slice(),
    mode: 'shaded', axis: 2, pos: 0.5, contours: true, range: maxAbs > 0 ? maxAbs : 1,
    cstep: 0, smax: 64, emax: cfg.error_p99 || cfg.error_max || 0, ui: true,
  };
  function readHash() {
    const q = new URLSearchParams(location.search.slice(1) + '&' + location.hash.slice(1));
    const num = (k, d) => (q.has(k) && isFinite(parseFloat(q.get(k))) ? parseFloat(q.get(k)) : d);
    const vec = (k, d) => {
      if (!q.has(k)) return d;
      const v = q.get(k).split(',').map(parseFloat);
      return v.length === 3 && v.every(isFinite) ? v : d;
    };
    if (q.has('view')) {
      const m = q.get('view') === 'normal' ? 'normals' : q.get('view');
      if (MODES.includes(m)) state.mode = m;
    }
    if (q.has('axis') && AXES.includes(q.get('axis'))) state.axis = AXES.indexOf(q.get('axis'));
    state.pos = Math.min(Math.max(num('pos', state.pos), 0), 1);
    if (q.has('contours')) state.contours = q.get('contours') !== '0';
    if (q.has('ui')) state.ui = q.get('ui') !== '0';
    state.range = num('range', state.range);
    state.cstep = num('cstep', state.cstep);
    state.smax = num('smax', state.smax);
    state.emax = num('emax', state.emax);
    state.eye = vec('eye', state.eye);
    state.target = vec('target', state.target);
  }
  function writeHash() {
    const r = (v) => v.map((x) => +x.toPrecision(6)).join(',');
    const s = 'view=' + state.mode + '&axis=' + AXES[state.axis] + '&pos=' + (+state.pos.toFixed(4)) +
      '&contours=' + (state.contours ? 1 : 0) + '&eye=' + r(state.eye) + '&target=' + r(state.target) +
      (state.ui ? '' : '&ui=0');
    history.replaceState(null, '', '#' + s);
  }

  // The camera frame (Camera::pinhole): right = forward x up, up' = right x forward.
  function frame() {
    const f = norm(sub(state.target, state.eye));
    let r = cross(f, state.up);
    if (len(r) < 1e-9) r = cross(f, Math.abs(f[1]) < 0.9 ? [0, 1, 0] : [1, 0, 0]);
    r = norm(r);
    return { f, r, u: cross(r, f) };
  }
  const tanHalf = Math.tan(cfg.camera.fov_degrees * Math.PI / 360);
  // `far` as Field::march_config: past the farthest corner of the box.
  function farFrom(eye) {
    let s = 0;
    for (let a = 0; a < 3; a++) {
      const m = Math.max(Math.abs(eye[a] - cfg.box_min[a]), Math.abs(eye[a] - cfg.box_max[a]));
      s += m * m;
    }
    return Math.max(Math.sqrt(s) * 1.01, 1e-3);
  }

  // ---- drawing ----
  let frames = 0;
  let pending = false;
  function resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
    const hh = Math.max(1, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== hh) { canvas.width = w; canvas.height = hh; }
  }
  function draw() {
    pending = false;
    resize();
    const W = canvas.width, H = canvas.height;
    gl.viewport(0, 0, W, H);
    if (state.mode === 'slice') {
      const u = slice.u;
      gl.useProgram(slice.p);
      gl.uniform1i(u.uVol, 0);
      gl.uniform1i(u.uLut, 2);
      gl.uniform3f(u.uDims, nx, ny, nz);
      gl.uniform1f(u.uH, h);
      gl.uniform2f(u.uRes, W, H);
      gl.uniform1i(u.uAxis, state.axis);
      gl.uniform1f(u.uPos, state.pos);
      gl.uniform1f(u.uRange, state.range);
      gl.uniform1f(u.uCStep, state.cstep > 0 ? state.cstep : state.range / 8);
      gl.uniform1i(u.uContours, state.contours ? 1 : 0);
    } else {
      const u = march.u;
      const fr = frame();
      gl.useProgram(march.p);
      gl.uniform1i(u.uVol, 0);
      gl.uniform1i(u.uErr, 1);
      gl.uniform3f(u.uDims, nx, ny, nz);
      gl.uniform3fv(u.uOrigin, cfg.origin);
      gl.uniform1f(u.uH, h);
      gl.uniform3fv(u.uBoxMin, cfg.box_min);
      gl.uniform3fv(u.uBoxMax, cfg.box_max);
      gl.uniform3fv(u.uEye, state.eye);
      gl.uniform3fv(u.uFwd, fr.f);
      gl.uniform3fv(u.uRight, fr.r);
      gl.uniform3fv(u.uUp, fr.u);
      gl.uniform1f(u.uTanHalf, tanHalf);
      gl.uniform2f(u.uRes, W, H);
      gl.uniform1f(u.uEps, cfg.eps);
      gl.uniform1f(u.uFar, farFrom(state.eye));
      gl.uniform1i(u.uMaxSteps, cfg.max_steps);
      gl.uniform1i(u.uMode, MODES.indexOf(state.mode));
      gl.uniform1f(u.uFloor, cfg.outside_floor);
      gl.uniform1f(u.uScale, cfg.scale);
      gl.uniform1f(u.uNormalH, cfg.normal_h);
      gl.uniform1f(u.uStepsMax, state.smax);
      gl.uniform1f(u.uErrMax, state.emax > 0 ? state.emax : 1);
      gl.uniform3f(u.uErrDims, ed[0], ed[1], ed[2]);
    }
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    const glErr = gl.getError();
    if (glErr !== gl.NO_ERROR) fail('WebGL error ' + glErr);
    hud();
    frames++;
    document.body.dataset.frames = String(frames);
    if (frames === 1) {
      document.body.dataset.ready = '1';
      document.title = 'ready: ' + document.title;
      console.log('sdfbake-view: ready errors=' + window.__sdfbakeErrors.length + ' mode=' + state.mode +
        ' size=' + W + 'x' + H + ' float_linear=' + floatLinear);
    }
  }
  function redraw() {
    if (!pending) { pending = true; requestAnimationFrame(draw); }
  }

  // ---- heads-up display ----
  let cursor = null;
  function hud() {
    document.body.classList.toggle('ui-off', !state.ui);
    if (!state.ui) return;
    document.getElementById('name').textContent = cfg.title;
    document.getElementById('what').textContent = cfg.kind + ', ' + nx + 'x' + ny + 'x' + nz + ', voxel ' +
      h.toPrecision(4) + ', ' + cfg.precision + (floatLinear ? '' : ' (no float linear filtering)');
    let m = 'view: ' + state.mode;
    if (state.mode === 'slice') {
      m += ' ' + AXES[state.axis] + ' at ' + state.pos.toFixed(3) + ', colours -' + state.range.toPrecision(3) +
        ' (blue, inside) .. +' + state.range.toPrecision(3) + ' (red), contours every ' +
        (state.cstep > 0 ? state.cstep : state.range / 8).toPrecision(3) + ', zero set bold';
    } else if (state.mode === 'error') {
      m += hasError ? ' |grid - ' + cfg.error_reference + '| at cell centres, from 0 (black) to ' +
        state.emax.toPrecision(3) + ' (white; max ' + cfg.error_max.toPrecision(3) + ')'
        : ' (no --reference given: nothing to show)';
    } else if (state.mode === 'steps') {
      m += ', black 0 to white ' + state.smax + ' steps';
    }
    document.getElementById('mode').textContent = m;
    const lg = document.getElementById('legend').getContext('2d');
    for (let i = 0; i < 256; i++) {
      let c;
      if (state.mode === 'slice') c = cfg.lut[Math.round(i * (cfg.lut.length - 1) / 255)];
      else c = heatRgb(i / 255);
      lg.fillStyle = 'rgb(' + c[0] + ',' + c[1] + ',' + c[2] + ')';
      lg.fillRect(i, 0, 1, 10);
    }
    document.getElementById('readout').textContent = readout();
  }
  function heatRgb(s) {
    const st = [[0, [0, 0, 0.02]], [0.2, [0.26, 0.04, 0.41]], [0.45, [0.64, 0.17, 0.36]],
      [0.65, [0.92, 0.36, 0.16]], [0.85, [0.99, 0.68, 0.08]], [1, [0.99, 0.99, 0.65]]];
    for (let i = 1; i < st.length; i++) {
      if (s <= st[i][0]) {
        const u = (s - st[i - 1][0]) / (st[i][0] - st[i - 1][0]);
        return [0, 1, 2].map((c) => Math.round(255 * (st[i - 1][1][c] + (st[i][1][c] - st[i - 1][1][c]) * u)));
      }
    }
    return [252, 252, 166];
  }
  const fmt = (v) => v.map((x) => x.toPrecision(5)).join(', ');
  function readout() {
    if (!cursor) return 'move the mouse over the view for values';
    const W = canvas.width, H = canvas.height;
    const px = cursor[0], py = cursor[1];
    if (state.mode === 'slice') {
      const ua = state.axis === 0 ? 1 : 0, va = state.axis === 2 ? 1 : 2;
      const ext = cfg.dims.map((d) => d - 1);
      const du = Math.max(ext[ua], 1e-6), dv = Math.max(ext[va], 1e-6);
      const sc = Math.min(W / du, H / dv);
      const u = (px + 0.5 - 0.5 * W) / sc + 0.5 * du, v = (H - py - 0.5 - 0.5 * H) / sc + 0.5 * dv;
      if (u < 0 || u > ext[ua] || v < 0 || v > ext[va]) return 'outside the slice';
      const x = [0, 0, 0];
      x[ua] = u; x[va] = v; x[state.axis] = state.pos * ext[state.axis];
      return 'position ' + fmt(toWorld(x)) + '\nvalue    ' + sampleIdx(x).toPrecision(5);
    }
    // One ray on the CPU, the same march as the shader.
    const fr = frame();
    const uu = (2 * (px + 0.5) - W) / H, vv = (H - 2 * (py + 0.5)) / H;
    const d = norm(add(fr.f, mul(add(mul(fr.r, uu), mul(fr.u, vv)), tanHalf)));
    const tb = rayBoxJs(state.eye, d);
    if (!tb) return 'no hit (misses the grid box)';
    let t = Math.max(tb[0], 0);
    const t1 = Math.min(tb[1], farFrom(state.eye));
    for (let i = 0; i < cfg.max_steps && t <= t1; i++) {
      const p = add(state.eye, mul(d, t));
      const dd = sampleIdx(toIdx(p)) / Math.sqrt(3);
      if (dd < cfg.eps) {
        let s = 'hit at   ' + fmt(p) + '\nvalue    ' + sampleIdx(toIdx(p)).toPrecision(4) + ' after ' + i + ' steps';
        if (hasError) s += '\nerror    ' + errorAt(toIdx(p)).toPrecision(4);
        return s;
      }
      t += dd;
    }
    return 'no hit';
  }
  const errVals = hasError ? new Uint16Array(errBytes.buffer) : null;
  // The error of the cell holding index-space x.
  function errorAt(x) {
    const c = [0, 1, 2].map((a) => Math.min(Math.max(Math.floor(x[a]), 0), ed[a] - 1));
    return halfToFloat(errVals[c[0] + ed[0] * (c[1] + ed[1] * c[2])]) * h;
  }
  function rayBoxJs(o, d) {
    let t0 = -Infinity, t1 = Infinity;
    for (let a = 0; a < 3; a++) {
      if (d[a] === 0) { if (o[a] < cfg.box_min[a] || o[a] > cfg.box_max[a]) return null; continue; }
      let n = (cfg.box_min[a] - o[a]) / d[a], f = (cfg.box_max[a] - o[a]) / d[a];
      if (n > f) [n, f] = [f, n];
      t0 = Math.max(t0, n); t1 = Math.min(t1, f);
    }
    return t0 <= t1 ? [t0, t1] : null;
  }

  // ---- input ----
  let drag = null;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener('pointerup', () => { drag = null; writeHash(); });
  canvas.addEventListener('pointermove', (e) => {
    const r = canvas.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    cursor = [(e.clientX - r.left) * dpr, (e.clientY - r.top) * dpr];
    if (drag && state.mode !== 'slice') {
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      const fr = frame();
      if (drag.pan) {
        const dist = len(sub(state.eye, state.target));
        const s = 2 * dist * tanHalf / canvas.clientHeight;
        const m = add(mul(fr.r, -dx * s), mul(fr.u, dy * s));
        state.eye = add(state.eye, m);
        state.target = add(state.target, m);
      } else {
        let off = sub(state.eye, state.target);
        off = rotate(off, state.up, -dx * 0.01);
        const right = norm(cross(norm(mul(off, -1)), state.up));
        const tilted = rotate(off, right, -dy * 0.01);
        // Stop short of the poles, where the frame would flip.
        if (Math.abs(dot(norm(tilted), state.up)) < 0.995) off = tilted;
        state.eye = add(state.target, off);
      }
    }
    redraw();
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    const off = sub(state.eye, state.target);
    state.eye = add(state.target, mul(off, Math.exp(e.deltaY * 0.001)));
    writeHash();
    redraw();
  }, { passive: false });
  window.addEventListener('keydown', (e) => {
    const k = e.key.toLowerCase();
    if (k === 'f') { state.eye = home.eye.slice(); state.target = home.target.slice(); state.up = home.up.slice(); }
    else if (k >= '1' && k <= '5') state.mode = MODES[+k - 1];
    else if (k === 'x' || k === 'y' || k === 'z') { state.axis = AXES.indexOf(k); state.mode = 'slice'; }
    else if (k === '[') state.pos = Math.max(0, state.pos - 1 / Math.max(cfg.dims[state.axis] - 1, 1));
    else if (k === ']') state.pos = Math.min(1, state.pos + 1 / Math.max(cfg.dims[state.axis] - 1, 1));
    else if (k === 'c') state.contours = !state.contours;
    else if (k === 'h') state.ui = !state.ui;
    else return;
    writeHash();
    redraw();
  });
  window.addEventListener('hashchange', () => { readHash(); redraw(); });
  window.addEventListener('resize', redraw);

  readHash();
  redraw();
})();
