// ha2g serve page: talks to the HTTP API, plays streamed gesture frames in a 3D view in sync with the speech.
'use strict';
(function () {
  const $ = (id) => document.getElementById(id);

  // Everything a test (or a curious user in the console) may read: window.ha2g.state.
  const state = {
    phase: 'idle',          // idle | generating | done | error
    renderer: 'none',       // webgl (three.js) | canvas2d (fallback without three.js)
    skeleton: null,         // {joint_names, bones: [[parent, child, length]], levels}
    fps: 15,
    frames: [],             // Float32Array(J*3) per received frame, dataset coordinates (y down)
    expectedFrames: 0,
    done: false,
    resultId: null,
    summary: null,          // the stream's "done" message
    firstFrameMs: null,     // request start → first frames
    currentFrame: 0,
    framesRendered: 0,      // frames drawn since the page loaded (animation heartbeat)
    error: null,
    downloads: [],          // {ext, bytes} of finished downloads
  };
  let view = null;
  let audio = null;           // HTMLAudioElement of the current speech
  let audioUrl = null;
  let clockStart = null;      // wall-clock fallback when audio cannot play
  let playing = false;
  let waiting = false;        // paused because the stream has not delivered the next frames yet
  let abort = null;           // AbortController of the running request

  // ---- HTTP ----------------------------------------------------------------------------------------
  function token() { return $('token').value || localStorage.getItem('ha2g_token') || ''; }
  function headers(extra) {
    const h = Object.assign({}, extra || {});
    const t = token();
    if (t) h['Authorization'] = 'Bearer ' + t;
    return h;
  }
  async function api(path, opts) {
    opts = opts || {};
    const res = await fetch(path, Object.assign({}, opts, { headers: headers(opts.headers) }));
    if (res.status === 401) { $('token-row').hidden = false; }
    if (!res.ok) {
      let msg = res.status + ' ' + res.statusText;
      try { const j = await res.json(); if (j.error) msg = j.error; } catch (e) { /* not JSON */ }
      const err = new Error(msg); err.status = res.status; throw err;
    }
    return res;
  }

  // Newline-delimited JSON, one message per line, handed over as soon as each line is complete.
  async function readNdjson(res, onMessage) {
    const reader = res.body.getReader();
    const dec = new TextDecoder();
    let buf = '';
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buf += dec.decode(value, { stream: true });
      let i;
      while ((i = buf.indexOf('\n')) >= 0) {
        const line = buf.slice(0, i);
        buf = buf.slice(i + 1);
        if (line.trim()) await onMessage(JSON.parse(line));
      }
    }
    if (buf.trim()) await onMessage(JSON.parse(buf));
  }

  // ---- UI helpers ----------------------------------------------------------------------------------
  function setPhase(p) { state.phase = p; $('phase').textContent = p; $('phase').dataset.phase = p; }
  function message(text, isError) { $('message').textContent = text || ''; $('message').className = isError ? 'error' : ''; }
  function setBusy(busy) {
    for (const id of ['say', 'upload', 'record']) if (id !== 'record' || !recorder) $(id).disabled = busy;
  }
  function setDownloads(enabled) { for (const b of $('downloads').querySelectorAll('button')) b.disabled = !enabled; }
  function fmt(x, d) { return Number(x).toFixed(d); }

  // ---- 3D view -------------------------------------------------------------------------------------
  const LEVEL_COLOURS = [0xd0d4dc, 0x5fb0ff, 0x4fd1a5, 0xffc857, 0xff8c5a, 0xff5f8f];

  function boneLevels(sk) {
    // levels are cumulative bone lists; a bone belongs to the first level that contains it
    const lv = new Array(sk.bones.length).fill(0);
    const seen = new Set();
    (sk.levels || []).forEach((bones, k) => bones.forEach((b) => { if (!seen.has(b)) { seen.add(b); lv[b] = k; } }));
    return lv;
  }

  // Dataset coordinates are y down with the camera at -z; the view shows y up.
  function toView(p, i) { return [p[3 * i], -p[3 * i + 1], -p[3 * i + 2]]; }

  function makeThreeView(el, sk) {
    const T = window.THREE;
    const renderer = new T.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    el.appendChild(renderer.domElement);
    const scene = new T.Scene();
    scene.background = new T.Color(0x14161a);
    const camera = new T.PerspectiveCamera(35, 1, 0.01, 100);
    camera.position.set(0.35, 0.3, 1.6);
    scene.add(new T.HemisphereLight(0xffffff, 0x303040, 0.9));
    const sun = new T.DirectionalLight(0xffffff, 0.6);
    sun.position.set(1, 2, 2);
    scene.add(sun);
    const grid = new T.GridHelper(2, 20, 0x3a3f48, 0x262a31);
    grid.position.y = -0.35;
    scene.add(grid);
    const controls = T.OrbitControls ? new T.OrbitControls(camera, renderer.domElement) : null;
    if (controls) { controls.target.set(0, 0.15, 0); controls.enableDamping = true; controls.update(); }
    else camera.lookAt(0, 0.15, 0);

    const lv = boneLevels(sk);
    const nJ = sk.joint_names.length;
    const jointLevel = new Array(nJ).fill(0);
    sk.bones.forEach((b, i) => { jointLevel[b[1]] = lv[i]; });
    const mats = LEVEL_COLOURS.map((c) => new T.MeshStandardMaterial({ color: c, roughness: 0.6, metalness: 0.1 }));
    const joints = [];
    for (let j = 0; j < nJ; ++j) {
      const r = jointLevel[j] >= 3 ? 0.008 : 0.016;
      const m = new T.Mesh(new T.SphereBufferGeometry(r, 12, 8), mats[jointLevel[j] % mats.length]);
      scene.add(m);
      joints.push(m);
    }
    const cyl = new T.CylinderBufferGeometry(1, 1, 1, 8);
    cyl.translate(0, 0.5, 0);  // base at the parent joint, unit length along +y
    const bones = sk.bones.map((b, i) => {
      const m = new T.Mesh(cyl, mats[lv[i] % mats.length]);
      const r = lv[i] >= 3 ? 0.004 : 0.009;
      m.userData.r = r;
      scene.add(m);
      return m;
    });
    const up = new T.Vector3(0, 1, 0), a = new T.Vector3(), b = new T.Vector3(), d = new T.Vector3();

    function resize() {
      const w = el.clientWidth || 640, h = el.clientHeight || 480;
      renderer.setSize(w, h, false);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    }
    window.addEventListener('resize', resize);
    resize();
    return {
      kind: 'webgl',
      setPose(p) {
        for (let j = 0; j < nJ; ++j) { const v = toView(p, j); joints[j].position.set(v[0], v[1], v[2]); }
        sk.bones.forEach((bn, i) => {
          a.copy(joints[bn[0]].position); b.copy(joints[bn[1]].position);
          d.subVectors(b, a);
          const len = d.length();
          const m = bones[i];
          m.position.copy(a);
          if (len > 1e-9) m.quaternion.setFromUnitVectors(up, d.multiplyScalar(1 / len));
          m.scale.set(m.userData.r, Math.max(len, 1e-6), m.userData.r);
        });
      },
      render() { if (controls) controls.update(); renderer.render(scene, camera); },
      jointPositions() { return joints.map((m) => [m.position.x, m.position.y, m.position.z]); },
    };
  }

  // Without three.js (not installed): a 2D canvas projection with drag-to-orbit and wheel zoom.
  function makeCanvasView(el, sk) {
    const c = document.createElement('canvas');
    el.appendChild(c);
    const g = c.getContext('2d');
    let yaw = 0.35, pitch = 0.15, zoom = 1.0, drag = null, pts = [];
    c.addEventListener('mousedown', (e) => { drag = [e.clientX, e.clientY]; });
    window.addEventListener('mouseup', () => { drag = null; });
    window.addEventListener('mousemove', (e) => {
      if (!drag) return;
      yaw += (e.clientX - drag[0]) * 0.01; pitch = Math.max(-1.5, Math.min(1.5, pitch + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
    });
    c.addEventListener('wheel', (e) => { e.preventDefault(); zoom *= Math.exp(-e.deltaY * 0.001); }, { passive: false });
    const lv = boneLevels(sk);
    const colour = (k) => '#' + LEVEL_COLOURS[k % LEVEL_COLOURS.length].toString(16).padStart(6, '0');
    return {
      kind: 'canvas2d',
      setPose(p) { pts = sk.joint_names.map((_, j) => toView(p, j)); },
      render() {
        const w = c.width = el.clientWidth || 640, h = c.height = el.clientHeight || 480;
        g.fillStyle = '#14161a'; g.fillRect(0, 0, w, h);
        const s = Math.min(w, h) * 1.2 * zoom, cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
        const proj = (v) => {
          const x = cy * v[0] + sy * v[2], z = -sy * v[0] + cy * v[2];
          const y = cp * (v[1] - 0.15) - sp * z;
          return [w / 2 + s * x, h / 2 - s * y];
        };
        g.lineCap = 'round';
        sk.bones.forEach((bn, i) => {
          if (!pts.length) return;
          const a = proj(pts[bn[0]]), b = proj(pts[bn[1]]);
          g.strokeStyle = colour(lv[i]); g.lineWidth = lv[i] >= 3 ? 2 : 5;
          g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke();
        });
      },
      jointPositions() { return pts.map((v) => v.slice()); },
    };
  }

  // ---- playback ------------------------------------------------------------------------------------
  // The playback clock: the audio element while it plays, else the wall clock (audio that cannot play),
  // else the position where playback stopped.
  function now() {
    if (clockStart !== null) return (performance.now() - clockStart) / 1000;
    return audio ? audio.currentTime : pausedAt;
  }
  function duration() { return Math.max(state.expectedFrames, state.frames.length) / state.fps; }

  // Runs the clock from `t`: the audio when it plays, the wall clock when it cannot (no audio, autoplay refused).
  function resume(t) {
    if (audio) {
      audio.currentTime = t;
      clockStart = null;
      audio.play().catch(() => { clockStart = performance.now() - t * 1000; });
    } else {
      clockStart = performance.now() - t * 1000;
    }
  }
  function play() {
    if (!state.frames.length) return;
    playing = true;
    $('play').textContent = '❚❚';
    let t = now();
    if (state.done && t >= duration() - 1e-3) t = 0;
    resume(t);
  }
  let pausedAt = 0;
  function pause() {
    const t = now();
    playing = false;
    $('play').textContent = '▶';
    if (audio) { audio.pause(); audio.currentTime = t; }
    clockStart = null;
    pausedAt = t;
  }
  function seek(t) {
    if (audio) audio.currentTime = t;
    if (clockStart !== null) clockStart = performance.now() - t * 1000;
    pausedAt = t;
  }


  function tick() {
    requestAnimationFrame(tick);
    if (!view) return;
    let t = now();
    let f = Math.floor(t * state.fps + 1e-6);
    const have = state.frames.length;
    if (playing && !state.done && f >= have - 1) {
      // the stream is behind the playhead: hold the clock until more frames arrive
      if (!waiting) {
        waiting = true; $('buffering').hidden = false;
        pausedAt = t; clockStart = null;
        if (audio) { audio.pause(); audio.currentTime = t; }
      }
    } else if (waiting && (state.done || have - 1 - f > state.fps / 2)) {
      waiting = false; $('buffering').hidden = true;
      resume(pausedAt);
    }
    if (playing && state.done && (t >= duration() || (audio && audio.ended && clockStart === null))) {
      pause();
      seek(Math.min(t, duration()));
    }
    if (have) {
      f = Math.max(0, Math.min(f, have - 1));
      state.currentFrame = f;
      view.setPose(state.frames[f]);
      $('timeline').value = String(f);
    }
    const exp = Math.max(state.expectedFrames, 1);
    $('received').style.width = (100 * Math.min(1, have / exp)) + '%';
    $('time').textContent = fmt(Math.min(t, duration()), 1) + ' / ' + fmt(duration(), 1) + ' s';
    view.render();
    state.framesRendered++;
  }

  // ---- a generation --------------------------------------------------------------------------------
  function resetResult() {
    if (abort) abort.abort();
    pause();
    state.frames = []; state.expectedFrames = 0; state.done = false; state.summary = null; state.resultId = null;
    state.firstFrameMs = null; state.error = null; state.currentFrame = 0;
    seek(0);
    setDownloads(false);
    $('speed').textContent = '';
    $('timeline').max = '0'; $('timeline').disabled = true; $('play').disabled = true;
    if (audio) { audio.pause(); audio.removeAttribute('src'); audio.load(); }
    if (audioUrl) URL.revokeObjectURL(audioUrl);
    audio = null; audioUrl = null; clockStart = null; waiting = false;
  }

  function useAudio(blob) {
    audioUrl = URL.createObjectURL(blob);
    audio = new Audio(audioUrl);
    audio.preload = 'auto';
  }

  function options() {
    const o = { speaker: $('speaker').value };
    if ($('seed').value !== '') o.seed = $('seed').value;
    return o;
  }

  async function runStream(res, t0, audioFromStart) {
    await readNdjson(res, async (m) => {
      if (m.type === 'start') {
        state.resultId = m.id;
        state.fps = m.fps;
        state.expectedFrames = m.n_frames;
        $('timeline').max = String(Math.max(0, m.n_frames - 1));
        if (audioFromStart && m.audio && m.audio.url) {
          try { useAudio(await (await api(m.audio.url)).blob()); } catch (e) { message('audio: ' + e.message, true); }
        }
      } else if (m.type === 'frames') {
        for (const fr of m.keypoints) {
          const a = new Float32Array(fr.length * 3);
          fr.forEach((p, j) => { a[3 * j] = p[0]; a[3 * j + 1] = p[1]; a[3 * j + 2] = p[2]; });
          state.frames.push(a);
        }
        if (state.firstFrameMs === null) {
          state.firstFrameMs = performance.now() - t0;
          $('timeline').disabled = false; $('play').disabled = false;
          message('first frames after ' + fmt(state.firstFrameMs / 1000, 2) + ' s; playing while the rest is generated…');
          play();
        }
        $('speed').textContent = 'received ' + state.frames.length + ' / ' + state.expectedFrames + ' frames';
      } else if (m.type === 'done') {
        state.done = true;
        state.summary = m;
        state.expectedFrames = state.frames.length;
        $('timeline').max = String(Math.max(0, state.frames.length - 1));
        $('speed').textContent = 'generated ' + fmt(m.audio_seconds, 1) + ' s in ' + fmt(m.compute_seconds, 2) + ' s (' +
          fmt(m.realtime_factor, 1) + '× real time; first frames after ' + fmt((state.firstFrameMs || 0) / 1000, 2) + ' s)';
        setDownloads(true);
        setPhase('done');
        message(m.summary || '');
      } else if (m.type === 'error') {
        throw new Error(m.error);
      }
    });
    if (!state.done) throw new Error('the stream ended before the last frames');
  }

  async function generate(kind) {
    resetResult();
    setPhase('generating');
    setBusy(true);
    abort = new AbortController();
    const t0 = performance.now();
    try {
      if (kind.type === 'say') {
        message('speaking…');
        const body = Object.assign({ text: kind.text, voice: kind.voice }, options());
        if (body.seed !== undefined) body.seed = Number(body.seed);
        const res = await api('/v1/say?stream=1', {
          method: 'POST', body: JSON.stringify(body), headers: { 'Content-Type': 'application/json' }, signal: abort.signal });
        await runStream(res, t0, true);
      } else {
        useAudio(kind.file);
        const fd = new FormData();
        fd.append('audio', kind.file, kind.name || kind.file.name || 'speech.wav');
        if (kind.words) fd.append('words', kind.words, kind.words.name || 'words');
        else if (kind.transcript) fd.append('transcript', kind.transcript);
        const o = options();
        for (const k of Object.keys(o)) fd.append(k, o[k]);
        message('uploading ' + fmt(kind.file.size / 1e6, 2) + ' MB…');
        const res = await api('/v1/gestures?stream=1', { method: 'POST', body: fd, signal: abort.signal });
        await runStream(res, t0, false);
      }
    } catch (e) {
      if (e.name === 'AbortError') return;
      state.error = e.message;
      setPhase('error');
      message(e.message, true);
    } finally {
      setBusy(false);
      abort = null;
    }
  }

  async function download(ext) {
    if (!state.resultId) return;
    const name = 'gestures.' + ext;
    const btn = $('downloads').querySelector('[data-ext="' + ext + '"]');
    btn.disabled = true;
    if (ext === 'mp4') message('rendering the video…');
    try {
      const res = await api('/v1/results/' + state.resultId + '/' + name);
      const blob = await res.blob();
      const a = document.createElement('a');
      a.href = URL.createObjectURL(blob);
      a.download = name;
      document.body.appendChild(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(a.href), 60000);
      state.downloads.push({ ext, bytes: blob.size });
      message('downloaded ' + name + ' (' + fmt(blob.size / 1e3, 1) + ' kB)');
    } catch (e) {
      message(name + ': ' + e.message, true);
    } finally {
      btn.disabled = false;
    }
  }

  // ---- microphone: PCM captured with Web Audio, encoded as a 16-bit WAV (every server decoder reads it)
  let recorder = null;
  function encodeWav(chunks, rate) {
    const n = chunks.reduce((s, c) => s + c.length, 0);
    const buf = new ArrayBuffer(44 + 2 * n), v = new DataView(buf);
    const str = (o, s) => { for (let i = 0; i < s.length; ++i) v.setUint8(o + i, s.charCodeAt(i)); };
    str(0, 'RIFF'); v.setUint32(4, 36 + 2 * n, true); str(8, 'WAVE'); str(12, 'fmt ');
    v.setUint32(16, 16, true); v.setUint16(20, 1, true); v.setUint16(22, 1, true); v.setUint32(24, rate, true);
    v.setUint32(28, rate * 2, true); v.setUint16(32, 2, true); v.setUint16(34, 16, true); str(36, 'data'); v.setUint32(40, 2 * n, true);
    let o = 44;
    for (const c of chunks) for (let i = 0; i < c.length; ++i, o += 2) v.setInt16(o, Math.max(-1, Math.min(1, c[i])) * 32767, true);
    return new Blob([buf], { type: 'audio/wav' });
  }
  async function toggleRecord() {
    if (recorder) {
      const r = recorder; recorder = null;
      r.node.disconnect(); r.src.disconnect(); r.stream.getTracks().forEach((t) => t.stop());
      clearInterval(r.timer);
      await r.ctx.close();
      $('record').textContent = '● Record'; $('record').classList.remove('recording');
      $('rec-time').textContent = '';
      if (!r.chunks.length) { message('nothing was recorded', true); return; }
      const wav = encodeWav(r.chunks, r.ctx.sampleRate);
      generate({ type: 'upload', file: wav, name: 'microphone.wav' });
      return;
    }
    try {
      const stream = await navigator.mediaDevices.getUserMedia({ audio: true });
      const ctx = new (window.AudioContext || window.webkitAudioContext)();
      const src = ctx.createMediaStreamSource(stream);
      const node = ctx.createScriptProcessor(4096, 1, 1);
      const chunks = [];
      node.onaudioprocess = (e) => { chunks.push(new Float32Array(e.inputBuffer.getChannelData(0))); };
      src.connect(node); node.connect(ctx.destination);
      const t0 = performance.now();
      recorder = { stream, ctx, src, node, chunks,
        timer: setInterval(() => { $('rec-time').textContent = fmt((performance.now() - t0) / 1000, 1) + ' s'; }, 100) };
      $('record').textContent = '■ Stop'; $('record').classList.add('recording');
      message('recording… press Stop to generate');
    } catch (e) {
      message('microphone: ' + e.message + (window.isSecureContext ? '' : ' (browsers allow it only on https or localhost)'), true);
    }
  }

  // ---- start-up ------------------------------------------------------------------------------------
  async function init() {
    if (localStorage.getItem('ha2g_token')) $('token').value = localStorage.getItem('ha2g_token');
    $('token').addEventListener('change', () => { localStorage.setItem('ha2g_token', $('token').value); loadModel(); });
    $('say-form').addEventListener('submit', (e) => {
      e.preventDefault();
      const text = $('text').value.trim();
      if (!text) { message('type some text first', true); return; }
      generate({ type: 'say', text, voice: $('voice').value || 'en-us' });
    });
    $('upload-form').addEventListener('submit', (e) => {
      e.preventDefault();
      const f = $('file').files[0];
      if (!f) { message('choose an audio file first', true); return; }
      generate({ type: 'upload', file: f, words: $('words').files[0], transcript: $('transcript').value.trim() });
    });
    $('record').addEventListener('click', toggleRecord);
    $('play').addEventListener('click', () => (playing ? pause() : play()));
    $('timeline').addEventListener('input', () => seek(Number($('timeline').value) / state.fps));
    document.addEventListener('keydown', (e) => {
      if (e.code === 'Space' && e.target === document.body) { e.preventDefault(); playing ? pause() : play(); }
    });
    for (const b of $('downloads').querySelectorAll('button')) b.addEventListener('click', () => download(b.dataset.ext));
    await loadModel();
    requestAnimationFrame(tick);
  }

  async function loadModel() {
    try {
      const m = await (await api('/v1/model')).json();
      state.skeleton = m.skeleton;
      state.fps = m.fps;
      $('model-line').textContent = m.name + ' · ' + m.skeleton.name + ' (' + m.skeleton.joint_names.length + ' joints) · ' +
        (m.hint || '');
      const sel = $('speaker');
      sel.length = 1;
      (m.speakers || []).forEach((s, i) => { if (i > 0) { const o = document.createElement('option'); o.value = String(i); o.textContent = s || ('#' + i); sel.appendChild(o); } });
      if (!view) {
        const el = $('view');
        view = window.THREE && window.THREE.WebGLRenderer ? makeThreeView(el, m.skeleton) : makeCanvasView(el, m.skeleton);
        state.renderer = view.kind;
        if (m.skeleton.rest_pose) view.setPose(Float32Array.from(m.skeleton.rest_pose.flat()));
      }
      if (state.phase === 'error') { setPhase('idle'); message(''); }
    } catch (e) {
      state.error = e.message;
      setPhase('error');
      message(e.status === 401 ? 'this server needs a token: enter it below' : 'model: ' + e.message, true);
    }
  }

  window.ha2g = {
    state,
    jointPositions: () => (view ? view.jointPositions() : []),
    generate, download, play, pause, seek,
    // The playback clock's state (for tests and bug reports).
    clock: () => ({ playing, waiting, t: now(), wallClock: clockStart !== null,
      audio: audio ? { paused: audio.paused, ended: audio.ended, time: audio.currentTime, ready: audio.readyState,
        error: audio.error ? audio.error.message || String(audio.error.code) : null } : null }),
  };
  init();
})();
