// The assembly viewer: part meshes animated along three tracks of poses (ground truth, a
// variant's prediction, its Newton rollout), beside the manual's diagram and text of the
// current step. Data: the JSON in #viewer-data (report/viewer_data.py). Needs the global
// THREE (three.viewer.min.js, vendored). URL hash: frame=<n|last>, step=<1..N>,
// tracks=gt,pred,sim, play=1; window.viewer exposes the state to tests.
(function () {
  'use strict';
  const data = JSON.parse(document.getElementById('viewer-data').textContent);
  const T = data.T;
  const N = data.parts.length;
  const FRAMES = N * T;
  const FPS = 12; // one step a second at 1x
  const $ = (id) => document.getElementById(id);
  const api = { ready: false, frames: FRAMES, T: T, steps: N, frame: 0, tracks: [], playing: false };
  window.viewer = api;

  // ---------------------------------------------------------------- colours and styles
  function stepColor(s) {
    // golden-ratio hues: neighbouring steps get well separated colours
    return new THREE.Color().setHSL((0.08 + s * 0.618034) % 1, 0.62, 0.55);
  }
  const FAILED = new THREE.Color(0xd62728);
  const EDGE = { gt: 0x202020, pred: 0x1f4fd0, sim: 0xe07000 };

  // ---------------------------------------------------------------- meshes
  function bytes(b64) {
    const bin = atob(b64);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out.buffer;
  }
  function geometry(m) {
    const q = new Uint16Array(bytes(m.positions));
    const pos = new Float32Array(q.length);
    for (let i = 0; i < q.length; i++) pos[i] = m.origin[i % 3] + q[i] * m.step[i % 3];
    const idx = m.index_bits === 16 ? new Uint16Array(bytes(m.indices)) : new Uint32Array(bytes(m.indices));
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    g.setIndex(new THREE.BufferAttribute(idx, 1));
    g.computeBoundingSphere();
    return { faces: g, edges: new THREE.EdgesGeometry(g, 25) };
  }

  // ---------------------------------------------------------------- scene
  const view = $('view');
  const canvas = $('canvas');
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: true });
  } catch (e) {
    $('message').textContent = 'This page needs WebGL, which the browser does not offer: ' + e.message;
    console.error('assembly viewer: WebGL unavailable: ' + e.message);
    return;
  }
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xffffff, 1);
  const scene = new THREE.Scene();
  const cam = data.camera;
  const camera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0.0001, 1);
  scene.add(camera);
  scene.add(new THREE.AmbientLight(0xffffff, 1.1));
  const light = new THREE.DirectionalLight(0xffffff, 1.9);
  light.position.set(0.4, 0.8, 1.0); // a headlight a little above and right of the eye
  camera.add(light);
  camera.add(light.target);
  light.target.position.set(0, 0, -1);
  const controls = new THREE.OrbitControls(camera, canvas);

  function manualView() {
    // the manual's camera: same direction and up axis, parallel projection, the true motion framed
    const reach = 10 * Math.max(cam.half, cam.depth);
    const target = new THREE.Vector3().fromArray(cam.target);
    camera.up.fromArray(cam.up);
    camera.position.copy(target).addScaledVector(new THREE.Vector3().fromArray(cam.to_eye), reach);
    camera.far = 2 * reach;
    camera.zoom = 1;
    controls.target.copy(target);
    camera.lookAt(target);
    resize();
    controls.update();
  }

  function resize() {
    const w = Math.max(1, view.clientWidth);
    const h = Math.max(1, view.clientHeight);
    renderer.setSize(w, h, false);
    const a = w / h;
    const half = cam.half;
    const hx = a >= 1 ? half * a : half;
    const hy = a >= 1 ? half : half / a;
    camera.left = -hx; camera.right = hx; camera.top = hy; camera.bottom = -hy;
    camera.updateProjectionMatrix();
    render();
  }

  const geometries = data.meshes.map(geometry);
  // one group (faces + edges) per part per track
  const tracks = data.tracks.map((track) => {
    const byPart = {};
    for (const tp of track.parts) {
      const part = data.parts[tp.part];
      const g = geometries[part.mesh];
      const color = tp.failed ? FAILED : stepColor(part.step);
      const fill = new THREE.MeshLambertMaterial({ color: color, flatShading: true, transparent: true,
        polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 });
      const line = new THREE.LineBasicMaterial({ color: tp.failed ? FAILED : EDGE[track.key] || 0x202020,
        transparent: true });
      const group = new THREE.Group();
      group.add(new THREE.Mesh(g.faces, fill));
      group.add(new THREE.LineSegments(g.edges, line));
      group.visible = false;
      scene.add(group);
      byPart[tp.part] = { tp: tp, group: group, fill: fill, line: line };
    }
    return { track: track, byPart: byPart };
  });
  const shown = {};
  for (const t of data.tracks) shown[t.key] = true;

  // ---------------------------------------------------------------- the timeline
  function setPose(group, p) {
    group.quaternion.set(p[1], p[2], p[3], p[0]); // ours (w, x, y, z), three's (x, y, z, w)
    group.position.set(p[4], p[5], p[6]);
  }
  function poseAt(tp, s, k) {
    if (tp.step < s) return tp.rest;
    if (tp.step > s) return null; // not placed yet
    const n = tp.poses.length; // a track may carry another T: map k onto it
    return tp.poses[Math.round(k * (n - 1) / Math.max(1, T - 1))];
  }
  function applyStyles() {
    const visible = data.tracks.filter((t) => shown[t.key]).length;
    for (const t of tracks) {
      const alone = visible === 1;
      // ground truth solid; the others see-through when overlaid on it
      const opacity = t.track.key === 'gt' || alone ? 1.0 : 0.45;
      for (const id in t.byPart) {
        const o = t.byPart[id];
        o.fill.opacity = opacity;
        o.fill.depthWrite = opacity === 1.0;
        o.line.opacity = opacity === 1.0 ? 1.0 : 0.8;
      }
    }
  }

  let state = { frame: 0 };
  function clampFrame(f) { return Math.min(FRAMES - 1, Math.max(0, f | 0)); }
  function setFrame(f, fromUser) {
    state.frame = clampFrame(f);
    const s = Math.floor(state.frame / T);
    const k = state.frame % T;
    for (const t of tracks) {
      for (const id in t.byPart) {
        const o = t.byPart[id];
        const p = shown[t.track.key] ? poseAt(o.tp, s, k) : null;
        o.group.visible = p !== null;
        if (p) setPose(o.group, p);
      }
    }
    api.frame = state.frame;
    $('frame').value = String(state.frame);
    $('frame-label').textContent = 'step ' + (s + 1) + ' / ' + N + ' \u00b7 frame ' + (k + 1) + ' / ' + T;
    showStep(s);
    render();
    if (fromUser) writeHash();
  }

  // ---------------------------------------------------------------- the manual beside the view
  let shownStep = -1;
  function showStep(s) {
    if (s === shownStep) return;
    shownStep = s;
    const step = data.steps[s];
    const part = data.parts[step.part];
    $('step-title').textContent = 'Step ' + (s + 1) + ' of ' + N + ': ' + part.name + ' (' + part.category + ')';
    const img = $('diagram');
    if (step.diagram) {
      img.src = step.diagram;
      img.alt = 'manual diagram of step ' + (s + 1);
      img.hidden = false;
      $('no-diagram').hidden = true;
    } else {
      img.hidden = true;
      $('no-diagram').hidden = false;
    }
    $('step-text').textContent = step.text || '(the manual has no text for this step)';
    $('step-flag').textContent = step.flag ? 'flag: ' + step.flag : '';
    for (const row of document.querySelectorAll('#parts tbody tr')) {
      row.classList.toggle('current', Number(row.dataset.step) === s);
    }
  }

  function statusCell(track, partIndex) {
    const td = document.createElement('td');
    const t = data.tracks.find((x) => x.key === track);
    if (!t) return td;
    const tp = t.parts.find((x) => x.part === partIndex);
    if (!tp) { td.textContent = '\u2013'; td.title = 'no poses for this part'; return td; }
    const st = tp.status;
    const moved = tp.step !== data.parts[partIndex].step ? ' (at step ' + (tp.step + 1) + ')' : '';
    if (tp.failed) { td.textContent = '\u2715 failed' + moved; td.className = 'bad'; }
    else if (st && st.ok === true) { td.textContent = '\u2713' + moved; td.className = 'good'; }
    else if (st && st.ok === false) { td.textContent = '\u2717' + moved; td.className = 'bad'; }
    else { td.textContent = moved || '\u00b7'; }
    td.title = st && st.text ? st.text : '';
    return td;
  }

  function buildPanel() {
    const a = data.assembly;
    $('title').textContent = a.id + ' \u00b7 ' + a.family + ' \u00b7 ' + a.n_parts + ' parts';
    const m = data.metrics;
    const bits = [];
    const pct = (v) => (100 * v).toFixed(1) + ' %';
    for (const [key, label] of [['pa', 'PA'], ['sr', 'SR'], ['sim_pa', 'sim PA'], ['sim_sr', 'sim SR'],
      ['seated_pa', 'seated PA']]) {
      if (key in m) bits.push(label + ' ' + pct(m[key]));
    }
    $('metrics').textContent = bits.length ? data.variant + ' (' + data.setting + '): ' + bits.join(' \u00b7 ')
      : data.variant + ' (' + data.setting + '): not evaluated';
    const tbody = document.querySelector('#parts tbody');
    data.parts.forEach((part, index) => {
      const tr = document.createElement('tr');
      tr.dataset.step = String(part.step);
      const sw = document.createElement('td');
      const box = document.createElement('span');
      box.className = 'swatch';
      box.style.background = '#' + stepColor(part.step).getHexString();
      sw.appendChild(box);
      tr.appendChild(sw);
      for (const text of [String(part.step + 1), part.name, part.category]) {
        const td = document.createElement('td');
        td.textContent = text;
        tr.appendChild(td);
      }
      tr.appendChild(statusCell('pred', index));
      tr.appendChild(statusCell('sim', index));
      tr.addEventListener('click', () => { pause(); setFrame(part.step * T, true); });
      tbody.appendChild(tr);
    });
    const boxes = $('tracks');
    for (const t of data.tracks) {
      const label = document.createElement('label');
      const input = document.createElement('input');
      input.type = 'checkbox';
      input.checked = true;
      input.id = 'track-' + t.key;
      input.addEventListener('change', () => { shown[t.key] = input.checked; applyStyles(); setFrame(state.frame, true); });
      const sw = document.createElement('span');
      sw.className = 'swatch edge';
      sw.style.borderColor = '#' + new THREE.Color(EDGE[t.key]).getHexString();
      label.append(input, sw, ' ' + t.label);
      label.title = t.note;
      boxes.appendChild(label);
    }
    const notes = $('notes');
    const add = (text) => { const li = document.createElement('li'); li.textContent = text; notes.appendChild(li); };
    for (const t of data.tracks) {
      add(t.label + ': ' + t.note + '.');
      for (const n of t.notes || []) add(t.label + ': ' + n + '.');
    }
    for (const n of data.missing_tracks) add(n + '.');
    const d = data.display;
    add('Meshes decimated for display only (at most ' + d.max_faces + ' faces a part where that stays within ' +
      (100 * d.tolerance_rel).toFixed(1) + ' % of the assembly\u2019s size): largest display error ' +
      (1e3 * d.max_error_m).toFixed(3) + ' mm = ' + (100 * d.max_error_rel).toFixed(3) + ' % of the assembly\u2019s size.');
    add('Camera: ' + (cam.from_manual ? 'the manual\u2019s chosen view ' : 'no manual camera; the default isometric view ') +
      cam.name + ', parallel projection (drag to orbit, wheel to zoom, right-drag to pan).');
    add('Colours: each part by its step in the manual; red: a rollout that failed; edges: ' +
      data.tracks.map((t) => t.label).join(', ') + ' as in the track boxes. three.js r' + THREE.REVISION + '.');
  }

  // ---------------------------------------------------------------- playing, hash, keys
  let last = null;
  let carry = 0;
  function tick(now) {
    if (!api.playing) return;
    if (last !== null) {
      carry += (now - last) / 1000 * FPS * Number($('speed').value);
      const whole = Math.floor(carry);
      if (whole > 0) {
        carry -= whole;
        const next = state.frame + whole;
        setFrame(next >= FRAMES ? 0 : next, false);
      }
    }
    last = now;
    requestAnimationFrame(tick);
  }
  function play() {
    if (api.playing) return;
    api.playing = true; last = null; carry = 0;
    $('play').textContent = '\u25ae\u25ae pause';
    requestAnimationFrame(tick);
  }
  function pause() {
    api.playing = false;
    $('play').textContent = '\u25b6 play';
  }

  function readHash() {
    const h = new URLSearchParams(location.hash.replace(/^#/, ''));
    if (h.has('tracks')) {
      const want = h.get('tracks').split(',');
      for (const t of data.tracks) {
        shown[t.key] = want.includes(t.key);
        const box = $('track-' + t.key);
        if (box) box.checked = shown[t.key];
      }
      applyStyles();
    }
    let f = state.frame;
    if (h.has('step')) f = (Number(h.get('step')) - 1) * T;
    if (h.has('frame')) f = h.get('frame') === 'last' ? FRAMES - 1 : Number(h.get('frame'));
    if (!Number.isFinite(f)) f = 0;
    setFrame(f, false);
    if (h.get('play') === '1') play(); else if (h.has('frame') || h.has('step')) pause();
  }
  function writeHash() {
    const keys = data.tracks.filter((t) => shown[t.key]).map((t) => t.key).join(',');
    history.replaceState(null, '', '#frame=' + state.frame + '&tracks=' + keys);
  }

  function render() {
    renderer.render(scene, camera);
  }

  buildPanel();
  $('frame').max = String(FRAMES - 1);
  $('frame').addEventListener('input', (e) => { pause(); setFrame(Number(e.target.value), true); });
  $('play').addEventListener('click', () => (api.playing ? pause() : play()));
  $('prev').addEventListener('click', () => { pause(); setFrame((Math.ceil(state.frame / T) - 1) * T, true); });
  $('next').addEventListener('click', () => { pause(); setFrame((Math.floor(state.frame / T) + 1) * T, true); });
  $('reset').addEventListener('click', manualView);
  controls.addEventListener('change', render);
  window.addEventListener('hashchange', readHash);
  window.addEventListener('keydown', (e) => {
    if (e.target instanceof HTMLInputElement && e.target.type === 'range') return;
    if (e.key === ' ') { e.preventDefault(); api.playing ? pause() : play(); }
    else if (e.key === 'ArrowRight') { pause(); setFrame(state.frame + 1, true); }
    else if (e.key === 'ArrowLeft') { pause(); setFrame(state.frame - 1, true); }
  });
  new ResizeObserver(resize).observe(view);
  applyStyles();
  manualView();
  readHash();
  api.tracks = data.tracks.map((t) => t.key);
  api.shown = () => data.tracks.filter((t) => shown[t.key]).map((t) => t.key);
  api.setFrame = (f) => setFrame(f, false);
  api.visibleParts = () => {
    const out = {};
    for (const t of tracks) out[t.track.key] = Object.values(t.byPart).filter((o) => o.group.visible).length;
    return out;
  };
  api.ready = true;
  document.documentElement.dataset.ready = '1';
})();
