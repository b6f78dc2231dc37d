// The page's shell: loads the wasm module, starts the App on the canvas
// with the address's settings, runs the frame loop, wires the controls.
// Everything it shows of the run comes from App.status() (JSON), which is
// also written to #status for scripts and tests.
import init, { App, ParticleFile } from './pkg/jostle_web.js';

const $ = (id) => document.getElementById(id);
const canvas = $('view');
const status = $('status');
const message = $('message');

function show(text) {
  message.textContent = text;
  message.hidden = false;
  status.textContent = JSON.stringify({ error: text });
}

function fitCanvas() {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
  const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
  const changed = canvas.width !== w || canvas.height !== h;
  canvas.width = w;
  canvas.height = h;
  return changed;
}

async function main() {
  if (!navigator.gpu) {
    show('WebGPU is missing in this browser (no navigator.gpu). It is in Chrome and Edge 113+, ' +
      'Safari 26 and Firefox 141+ (Windows); on Linux start Chromium with ' +
      '--enable-unsafe-webgpu --enable-features=Vulkan. `jostle view` runs the same simulation natively.');
    return;
  }
  try {
    await init();
  } catch (e) {
    show(`the page's WebAssembly module did not load: ${e}`);
    return;
  }
  fitCanvas();
  let app;
  try {
    app = await App.start(canvas, window.location.search);
  } catch (e) {
    show(String(e));
    return;
  }
  let state = JSON.parse(app.status());
  $('n').value = state.n;
  $('engine').value = state.engine;
  $('mode').value = state.mode;
  if (state.color_by) $('color-by').value = state.color_by;
  $('pause').textContent = state.paused ? 'Run' : 'Pause';
  // The speed control starts as the address (or the default) set it.
  const paced = /^(\d+) steps? a frame/.exec(state.pace);
  $('pace-kind').value = paced ? 'steps' : 'speed';
  $('pace').value = paced ? paced[1] : (/target ([\d.e-]+)/.exec(state.pace) || [0, 0.25])[1];

  const guard = (f) => (...args) => {
    try {
      f(...args);
      message.hidden = true;
    } catch (e) {
      show(String(e));
    }
  };
  $('pause').onclick = guard(() => {
    const paused = !JSON.parse(app.status()).paused;
    app.set_paused(paused);
    $('pause').textContent = paused ? 'Run' : 'Pause';
  });
  $('step').onclick = guard(() => app.step());
  $('reset').onclick = guard(() => app.reset(Number($('n').value), $('engine').value));
  $('engine').onchange = $('reset').onclick;
  $('n').onchange = $('reset').onclick;
  $('mode').onchange = guard(() => app.set_mode($('mode').value));
  const setPace = guard(() => {
    const v = Number($('pace').value);
    if ($('pace-kind').value === 'steps') app.set_pace(Math.round(v), 0);
    else app.set_pace(0, v);
  });
  $('pace').onchange = setPace;
  $('pace-kind').onchange = () => {
    $('pace').value = $('pace-kind').value === 'steps' ? 1 : 0.25;
    setPace();
  };
  $('color-by').onchange = guard(() => app.set_color_by($('color-by').value));
  // The screenshot is drawn offscreen by the app and read back from the
  // GPU (a WebGPU canvas cannot always be read); it arrives in a later frame.
  $('shot').onclick = guard(() => app.request_screenshot());
  const saveShot = (png) => {
    const a = document.createElement('a');
    a.href = URL.createObjectURL(new Blob([png], { type: 'image/png' }));
    a.download = 'jostle.png';
    a.click();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  };

  // Orbit with the left button, pan with the right one or shift; the
  // wheel zooms: as in `jostle view`.
  let drag = null;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.button !== 0 || e.shiftKey };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const h = canvas.clientHeight || 1;
    app.drag((e.clientX - drag.x) / h, (e.clientY - drag.y) / h, drag.pan);
    drag.x = e.clientX;
    drag.y = e.clientY;
  });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    app.zoom(-e.deltaY / (e.deltaMode === 0 ? 40 : 1));
  }, { passive: false });
  new ResizeObserver(() => {
    if (fitCanvas()) app.resize(canvas.width, canvas.height);
  }).observe(canvas);

  // Particle files: opened through the file input or a drop, indexed range
  // by range in the background, one frame read at a time. Calls on the file
  // are chained, one at a time (wasm objects are not re-entrant).
  let file = null;
  let chain = Promise.resolve();
  const serial = (f) => { chain = chain.then(f, f); return chain; };
  let playing = false;
  let loading = false;
  let lastShown = 0;
  // The file's description, refreshed after each call on it: the frame
  // loop must not call into the file while a call of the chain awaits.
  let fileInfo = null;
  const describe = () => { fileInfo = file ? JSON.parse(file.describe()) : null; };
  const fileState = () => fileInfo;
  const fileColour = () => $('file-color').value || undefined;
  const showFrame = (k) => serial(async () => {
    loading = true;
    try {
      const frame = await file.read(k);
      const columns = frame.columns();
      app.show_frame(frame, fileState().name, fileColour());
      frame.free();
      const sel = $('file-color');
      if (sel.options.length !== columns.length + 1) {
        const keep = sel.value;
        // Column names come from the file: set as text, never as markup.
        sel.replaceChildren(...['', ...columns].map((c) => {
          const o = document.createElement('option');
          o.value = c;
          o.textContent = c || 'own';
          return o;
        }));
        sel.value = columns.includes(keep) ? keep : '';
      }
      $('timeline').value = k;
      message.hidden = true;
    } catch (e) {
      playing = false;
      $('play').textContent = 'Play';
      show(String(e));
    } finally {
      loading = false;
    }
  });
  // `entries`: [{ file, path }], one or several files (a folder's, or
  // several picked or dropped; a .pvd series comes with the files it names).
  const openFiles = async (entries) => {
    playing = false;
    $('play').textContent = 'Play';
    await serial(async () => {
      try {
        if (file) file.free();
        file = null;
        describe();
        file = await ParticleFile.open_set(entries.map((e) => e.file), entries.map((e) => e.path));
        describe();
      } catch (e) {
        show(String(e));
      }
    });
    if (!file) return;
    $('file-panel').hidden = false;
    await showFrame(0);
    const opened = file;
    // The rest of the index, a range at a time, while the first frame shows.
    for (;;) {
      let more = false;
      await serial(async () => {
        if (file !== opened) return;
        try {
          more = await file.index_more();
          describe();
        } catch (e) {
          show(String(e));
        }
      });
      if (!more || file !== opened) break;
    }
  };
  const picked = (input) => [...input.files].map((f) => ({ file: f, path: f.webkitRelativePath || f.name }));
  $('file').onchange = () => { if ($('file').files.length) openFiles(picked($('file'))); };
  $('folder').onchange = () => { if ($('folder').files.length) openFiles(picked($('folder'))); };
  // A dropped folder is walked (its entries, with their paths) so a series
  // dropped as a folder finds its files.
  const walk = async (entry, out) => {
    if (entry.isFile) {
      const f = await new Promise((ok, fail) => entry.file(ok, fail));
      out.push({ file: f, path: entry.fullPath.replace(/^\//, '') });
    } else if (entry.isDirectory) {
      const reader = entry.createReader();
      for (;;) {
        const batch = await new Promise((ok, fail) => reader.readEntries(ok, fail));
        if (!batch.length) break;
        for (const e of batch) await walk(e, out);
      }
    }
  };
  const dropped = async (dt) => {
    const roots = [...(dt.items || [])].map((i) => i.webkitGetAsEntry && i.webkitGetAsEntry()).filter(Boolean);
    if (!roots.length) return [...dt.files].map((f) => ({ file: f, path: f.name }));
    const out = [];
    for (const r of roots) await walk(r, out);
    return out;
  };
  canvas.addEventListener('dragover', (e) => { e.preventDefault(); document.querySelector('main').classList.add('drop'); });
  canvas.addEventListener('dragleave', () => document.querySelector('main').classList.remove('drop'));
  canvas.addEventListener('drop', (e) => {
    e.preventDefault();
    document.querySelector('main').classList.remove('drop');
    dropped(e.dataTransfer).then((entries) => { if (entries.length) openFiles(entries); }, (err) => show(String(err)));
  });
  $('timeline').oninput = () => { if (file) showFrame(Number($('timeline').value)); };
  $('file-color').onchange = () => { if (file) showFrame(Number($('timeline').value)); };
  $('play').onclick = () => {
    playing = !playing;
    $('play').textContent = playing ? 'Pause' : 'Play';
  };
  $('close-file').onclick = guard(() => {
    playing = false;
    serial(() => { if (file) file.free(); file = null; describe(); });
    $('file-panel').hidden = true;
    $('file').value = '';
    app.close_file();
  });
  const fileTick = (now) => {
    if (!file) return;
    const f = fileState();
    $('timeline').max = Math.max(0, f.frames - 1);
    const pct = f.size ? Math.round((100 * f.scanned) / f.size) : 100;
    $('file-info').textContent = `${f.name} (${f.format}): ${f.frames} frames` +
      (f.indexed ? '' : ` so far, ${pct} % indexed`) + (f.problem ? ` — ${f.problem}` : '') +
      (state.file ? ` · frame ${state.file.frame}, ${state.file.particles} particles` : '');
    const fps = Math.max(1, Number($('file-fps').value) || 10);
    if (playing && !loading && now - lastShown >= 1000 / fps) {
      lastShown = now;
      const next = state.file ? state.file.frame + 1 : 0;
      if (next < f.frames) {
        showFrame(next);
      } else if (f.indexed) {
        playing = false;
        $('play').textContent = 'Play';
      }
    }
  };
  const legend = () => {
    const on = state.range != null;
    $('legend').hidden = !on;
    if (!on) return;
    $('legend-title').textContent = state.color_by ?? '';
    $('legend-lo').textContent = state.range[0].toPrecision(4);
    $('legend-hi').textContent = state.range[1].toPrecision(4);
  };

  let firstFrameMs = null;
  const tick = (now) => {
    try {
      app.frame(now);
      const png = app.take_screenshot();
      if (png) saveShot(png);
    } catch (e) {
      show(String(e));
      return;
    }
    state = JSON.parse(app.status());
    // Page load (navigation start) to the first frame drawn, ms.
    if (firstFrameMs === null && state.frames > 0) firstFrameMs = Math.round(performance.now());
    // The file being indexed, beside the app's own state.
    status.textContent = JSON.stringify({ ...state, first_frame_ms: firstFrameMs, opened: fileState() });
    const ms = (x) => (x == null ? '–' : x.toFixed(2));
    $('stats').textContent = `${state.fps} fps · ${state.pace} · step ${state.steps} · ${state.colliding ?? '–'} colliding · ` +
      `integrate ${ms(state.integrate_ms)} ms, detect ${ms(state.detect_ms)} ms (${state.timer}) · ${state.adapter}`;
    if (state.error && message.hidden) show(state.error);
    fileTick(now);
    legend();
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}

main();
