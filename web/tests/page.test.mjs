// The browser test of jostle's page (run by scripts/web-test.sh): headless
// Chromium with WebGPU on its software adapter (SwiftShader), driven by
// playwright-core, against the page built by scripts/web.sh and served from
// a local static server started here.
//
// JOSTLE_WEB_DIST: the built page; JOSTLE_BIN: the native `jostle` binary,
// whose `run --engine cpu-seq` gives the reference the page must match.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

const dist = process.env.JOSTLE_WEB_DIST;
const jostle = process.env.JOSTLE_BIN;
const browserPath = process.env.CHROMIUM || '/usr/bin/chromium';
assert.ok(dist && fs.existsSync(path.join(dist, 'index.html')), `JOSTLE_WEB_DIST=${dist} holds no built page`);
assert.ok(jostle && fs.existsSync(jostle), `JOSTLE_BIN=${jostle} is not the native jostle binary`);

const TYPES = {
  '.html': 'text/html', '.js': 'text/javascript', '.css': 'text/css',
  '.wasm': 'application/wasm', '.json': 'application/json',
};
// Chromium's background services reach for the network, which this
// machine refuses; they are switched off.
const QUIET = ['--no-sandbox', '--headless=new', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync', '--disable-quic'];
// WebGPU on SwiftShader; the canvas (its swap chain's shared images) needs
// ANGLE on Vulkan, or the device is destroyed at the first present.
const WEBGPU = ['--enable-unsafe-webgpu', '--use-angle=vulkan',
  '--enable-features=Vulkan,VulkanFromANGLE,DefaultANGLEVulkan'];

let server;
let base;

before(async () => {
  server = http.createServer((req, res) => {
    const url = new URL(req.url, 'http://x');
    const file = path.join(dist, url.pathname === '/' ? 'index.html' : decodeURIComponent(url.pathname));
    if (!file.startsWith(path.resolve(dist)) || !fs.existsSync(file) || fs.statSync(file).isDirectory()) {
      res.statusCode = 404;
      res.end('not found');
      return;
    }
    res.setHeader('content-type', TYPES[path.extname(file)] || 'application/octet-stream');
    fs.createReadStream(file).pipe(res);
  });
  await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
  base = `http://127.0.0.1:${server.address().port}/`;
});

after(() => server.close());

async function withPage(args, address, f) {
  const browser = await chromium.launch({ executablePath: browserPath, headless: true, args: [...QUIET, ...args] });
  const logs = [];
  try {
    const page = await browser.newPage({ viewport: { width: 900, height: 600 } });
    page.on('console', (m) => logs.push(`${m.type()}: ${m.text()}`));
    page.on('pageerror', (e) => logs.push(`pageerror: ${e}`));
    await page.goto(base + address);
    return await f(page);
  } catch (e) {
    e.message += `\npage console:\n${logs.join('\n')}`;
    throw e;
  } finally {
    await browser.close();
  }
}

const status = async (page) => JSON.parse(await page.textContent('#status'));

async function waitFor(page, what, ok, timeout = 180_000) {
  const t0 = Date.now();
  for (;;) {
    const s = await status(page);
    if (s.error) throw new Error(`the page reports an error while waiting for ${what}: ${s.error}`);
    if (ok(s)) return s;
    if (Date.now() - t0 > timeout) throw new Error(`timed out waiting for ${what}; #status: ${JSON.stringify(s)}`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

// Colliding spheres after each step, as native cpu-seq counts them.
function nativeColliding(args) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'jostle-web-test-'));
  try {
    const log = path.join(dir, 'steps.csv');
    execFileSync(jostle, ['run', ...args, '--engine', 'cpu-seq', '--step-log', log], { stdio: 'pipe', cwd: dir });
    return fs.readFileSync(log, 'utf8').trim().split('\n').slice(1).map((l) => Number(l.split(',')[1]));
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
}

// gpu-brute at 2048 spheres: its N² pairs on the browser's software
// WebGPU (SwiftShader, 2 cores) took 130–175 s for 20 steps at 4096, near
// the 180 s wait.
for (const [engine, n] of [['gpu-brute', 2048], ['gpu-grid', 4096]]) {
  test(`${engine} in the page counts the same colliding spheres as native cpu-seq after 20 steps`, async () => {
    const reference = nativeColliding(['-n', String(n), '--scene', 'random', '--seed', '3', '-s', '20']);
    assert.equal(reference.length, 20);
    assert.ok(reference[19] > 0, 'the scene must have collisions for the comparison to mean anything');
    const s = await withPage(WEBGPU, `?n=${n}&scene=random&engine=${engine}&steps=20&seed=3`, (page) =>
      waitFor(page, '20 steps', (s) => s.done));
    assert.equal(s.engine, engine);
    assert.equal(s.n, n);
    assert.equal(s.steps, 20);
    assert.equal(s.colliding, reference[19], `page ${JSON.stringify(s)} vs cpu-seq ${reference[19]}`);
    assert.ok(s.frames > 0 && s.fps > 0, `frames drawn: ${JSON.stringify(s)}`);
  });
}

test('pause stops the steps, step runs one frame of them, reset starts again', async () => {
  await withPage(WEBGPU, '?n=2048&engine=gpu-brute&steps-per-frame=2', async (page) => {
    await waitFor(page, 'a few steps', (s) => s.steps >= 4);
    await page.click('#pause');
    const paused = await waitFor(page, 'the pause', (s) => s.paused);
    await page.waitForTimeout(500);
    const still = await status(page);
    // A read in flight when pausing may still land: at most one frame's steps.
    assert.ok(still.steps <= paused.steps + 2, `paused at ${paused.steps}, then ${still.steps}`);
    await page.click('#step');
    await waitFor(page, 'one frame of steps', (s) => s.steps === still.steps + 2);
    await page.fill('#n', '1000');
    await page.click('#reset');
    const reset = await waitFor(page, 'the reset', (s) => s.n === 1000);
    assert.ok(reset.steps <= 2, `steps after reset: ${reset.steps}`);
  });
});

// Under dem the engines sum contact forces in different orders (gpu-grid
// places spheres within a bucket with atomics), so after 20 steps a pair
// within rounding of touching may be counted either way: within 1%.
test('gpu-grid under dem in the page stays with native cpu-seq over 20 steps', async () => {
  const args = ['-n', '4096', '--scene', 'random', '--response', 'dem', '--seed', '5', '-s', '20'];
  const reference = nativeColliding(args);
  assert.ok(reference[19] > 100, `the scene must be in contact: ${reference[19]}`);
  const s = await withPage(WEBGPU, '?n=4096&scene=random&response=dem&engine=gpu-grid&steps=20&seed=5', (page) =>
    waitFor(page, '20 steps', (s) => s.done));
  assert.equal(s.steps, 20);
  assert.ok(Math.abs(s.colliding - reference[19]) <= Math.max(2, reference[19] / 100),
    `page ${s.colliding} vs cpu-seq ${reference[19]}`);
});

test('an N over the adapter\'s storage-binding limit is refused before the scene is built', async () => {
  await withPage(WEBGPU, '?n=300000000&engine=gpu-grid', async (page) => {
    await page.waitForSelector('#message:not([hidden])', { timeout: 60_000 });
    const text = await page.textContent('#message');
    assert.match(text, /N = 300000000 spheres needs \d+ bytes per state buffer, over this adapter's limits/);
    assert.match(text, /use a smaller -n/);
  });
});

// The page's screenshot saved as `name` in `dir`.
async function shot(page, dir, name) {
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#shot')]);
  const file = path.join(dir, name);
  await download.saveAs(file);
  return file;
}

// Pixels of the colormap (never grey) in a PNG.
const saturatedPixels = (file) => Number(execFileSync('convert', [file, '-colorspace', 'HSL', '-channel', 'G',
  '-separate', '-threshold', '25%', '-format', '%[fx:mean*w*h]', 'info:'], { encoding: 'utf8' }));

test('per-draw draws from the state read back what instanced draws from the GPU buffers', async () => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'jostle-per-draw-'));
  try {
    await withPage(WEBGPU, '?n=300&engine=gpu-grid&steps=5&mode=instanced&color-by=height', async (page) => {
      await waitFor(page, '5 steps', (s) => s.done && s.drawn_mode === 'instanced');
      const instanced = await shot(page, dir, 'instanced.png');
      await page.selectOption('#mode', 'per-draw');
      await waitFor(page, 'a per-draw frame', (s) => s.drawn_mode === 'per-draw');
      await page.waitForTimeout(300);
      const perDraw = await shot(page, dir, 'per-draw.png');
      assert.equal((await status(page)).drawn_mode, 'per-draw');
      assert.ok(saturatedPixels(perDraw) > 500, 'per-draw drew no spheres');
      // ImageMagick's count of differing pixels, on stderr (it exits 1
      // when any differ).
      const out = spawnSync('compare', ['-metric', 'AE', '-fuzz', '2%', instanced, perDraw, 'null:'],
        { encoding: 'utf8' }).stderr;
      const differing = Number.parseFloat(out);
      const [w, h] = execFileSync('identify', ['-format', '%w %h', perDraw], { encoding: 'utf8' }).trim().split(' ').map(Number);
      assert.ok(Number.isFinite(differing) && differing < 0.01 * w * h, `${out} of ${w * h} pixels differ`);
    });
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test('per-draw past its limit is refused with the count and what to use', async () => {
  await withPage(WEBGPU, '?n=300000&mode=per-draw', async (page) => {
    await page.waitForSelector('#message:not([hidden])', { timeout: 60_000 });
    const text = await page.textContent('#message');
    assert.match(text, /per-draw draws one sphere per draw call, up to 262144 in the page, and there are 300000/);
    assert.match(text, /use points, instanced or impostor/);
  });
});

// A pour inserts from the state read back at each insertion step; the
// page waits for it over frames. Native cpu-grid inserts the same count.
test('a pour in the page grows as natively, with its steps all counted', async () => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'jostle-pour-'));
  try {
    execFileSync(jostle, ['run', '--scene', 'pour', '--response', 'dem', '-n', '500', '-s', '4000', '--seed', '2',
      '--engine', 'cpu-grid', '--out', 'final.csv'], { cwd: dir, stdio: 'pipe' });
    const native = fs.readFileSync(path.join(dir, 'final.csv'), 'utf8').trim().split('\n').length - 1;
    assert.ok(native > 200 && native < 500, `native pour: ${native}`);
    const s = await withPage(WEBGPU, '?scene=pour&response=dem&n=500&steps=4000&steps-per-frame=64&engine=gpu-grid&seed=2',
      (page) => waitFor(page, '4000 steps', (t) => t.done));
    assert.equal(s.steps, 4000);
    assert.equal(s.n, native, `page ${JSON.stringify(s)} vs native ${native}`);
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test('the screenshot button saves a PNG of the canvas with the spheres in it', async () => {
  await withPage(WEBGPU, '?n=2000&engine=gpu-brute&paused=1&color-by=height', async (page) => {
    await waitFor(page, 'the first frames', (s) => s.frames >= 3);
    // The panel shows the address's settings.
    assert.equal(await page.inputValue('#color-by'), 'height');
    assert.equal(await page.inputValue('#engine'), 'gpu-brute');
    const [download] = await Promise.all([page.waitForEvent('download'), page.click('#shot')]);
    assert.equal(download.suggestedFilename(), 'jostle.png');
    const file = path.join(fs.mkdtempSync(path.join(os.tmpdir(), 'jostle-shot-')), 'shot.png');
    await download.saveAs(file);
    const size = await page.evaluate(() => [document.getElementById('view').width, document.getElementById('view').height]);
    // ImageMagick (installed by setup.sh --test): the size, and how many
    // pixels are the colormap's (height colouring: viridis, never grey)
    // rather than background or ground, which are grey.
    const [w, h] = execFileSync('identify', ['-format', '%w %h', file], { encoding: 'utf8' })
      .trim().split(' ').map(Number);
    assert.deepEqual([w, h], size);
    const saturated = Number(execFileSync('convert', [file, '-colorspace', 'HSL', '-channel', 'G', '-separate',
      '-threshold', '25%', '-format', '%[fx:mean*w*h]', 'info:'], { encoding: 'utf8' }));
    assert.ok(saturated > 500, `only ${saturated} coloured pixels: no spheres drawn`);
    fs.rmSync(path.dirname(file), { recursive: true, force: true });
  });
});

// What `jostle info` says of a file: frames, and particles in frame 0.
function nativeInfo(file) {
  const out = execFileSync(jostle, ['info', file], { encoding: 'utf8' });
  return {
    frames: Number(out.match(/^\s*frames\s+(\d+)/m)[1]),
    particles: Number(out.match(/^\s*particles\s+(\d+) in frame 0/m)[1]),
  };
}

async function openInPage(page, file) {
  await page.setInputFiles('#file', file);
  return waitFor(page, `${path.basename(file)} indexed`, (s) => s.opened && s.opened.indexed && s.file);
}

test('a LAMMPS dump opened through the file input: frames and particles as jostle info says, drawn', async () => {
  const dump = path.resolve('tests/fixtures/granular.dump');
  const info = nativeInfo(dump);
  await withPage(WEBGPU, '?n=500&engine=gpu-brute&paused=1', async (page) => {
    await waitFor(page, 'the first frames', (s) => s.frames >= 2);
    const s = await openInPage(page, dump);
    assert.equal(s.opened.frames, info.frames);
    assert.equal(s.file.particles, info.particles);
    assert.equal(s.file.frame, 0);
    // Colour by a column: its range in the legend, its pixels in the picture.
    await page.selectOption('#file-color', 'z');
    const coloured = await waitFor(page, 'colour by z', (t) => t.color_by === 'z' && t.range);
    assert.ok(coloured.range[1] > coloured.range[0]);
    const [download] = await Promise.all([page.waitForEvent('download'), page.click('#shot')]);
    const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'jostle-shot-'));
    const shot = path.join(dir, 'shot.png');
    await download.saveAs(shot);
    const saturated = Number(execFileSync('convert', [shot, '-colorspace', 'HSL', '-channel', 'G', '-separate',
      '-threshold', '25%', '-format', '%[fx:mean*w*h]', 'info:'], { encoding: 'utf8' }));
    assert.ok(saturated > 200, `only ${saturated} coloured pixels: the file's spheres are not drawn`);
    fs.rmSync(dir, { recursive: true, force: true });
    // The timeline reaches the last frame.
    await page.fill('#timeline', String(info.frames - 1));
    await waitFor(page, 'the last frame', (t) => t.file.frame === info.frames - 1);
  });
});

test('a dump of several chunks is indexed piece by piece to the frame count jostle info gives', async () => {
  // About 20 MB: three of the page's 8 MB ranges, frames cut across them.
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'jostle-big-'));
  const dump = path.join(dir, 'big.dump');
  const atoms = 50000;
  const out = fs.openSync(dump, 'w');
  for (let f = 0; f < 10; f++) {
    let s = `ITEM: TIMESTEP\n${f * 100}\nITEM: NUMBER OF ATOMS\n${atoms}\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\n` +
      'ITEM: ATOMS id type x y z radius\n';
    for (let a = 0; a < atoms; a++) {
      const x = (a % 100) * 0.1 + f * 1e-3;
      const y = (Math.floor(a / 100) % 100) * 0.1;
      const z = Math.floor(a / 10000) * 0.1;
      s += `${a + 1} 1 ${x.toFixed(6)} ${y.toFixed(6)} ${z.toFixed(6)} 0.050000\n`;
    }
    fs.writeSync(out, s);
  }
  fs.closeSync(out);
  try {
    const info = nativeInfo(dump);
    assert.ok(fs.statSync(dump).size > 16 << 20);
    await withPage(WEBGPU, '?n=100&engine=gpu-brute&paused=1', async (page) => {
      const s = await openInPage(page, dump);
      assert.equal(s.opened.frames, info.frames);
      assert.equal(s.file.particles, info.particles);
      await page.fill('#timeline', '9');
      await waitFor(page, 'the last frame', (t) => t.file.frame === 9);
    });
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test('single-frame files (PLY, VTU, legacy VTK, CSV) open with the particle counts jostle info gives', async () => {
  await withPage(WEBGPU, '?n=100&engine=gpu-brute&paused=1', async (page) => {
    await waitFor(page, 'the first frames', (s) => s.frames >= 2);
    for (const name of ['plyfile.ply', 'vtk_binary_zlib.vtu', 'vtk_legacy_binary.vtk', 'small.csv']) {
      const file = path.resolve('tests/fixtures', name);
      const info = nativeInfo(file);
      await page.setInputFiles('#file', file);
      const s = await waitFor(page, name, (t) => t.opened && t.opened.name === name && t.file);
      assert.equal(s.opened.frames, 1, name);
      assert.equal(s.file.particles, info.particles, name);
    }
  });
});

// A .pvd series names its datasets (here in a folder beside it), a .pvtp
// its pieces: the page reaches them only when given them too.
test('a .pvd series opens from its folder and from its files picked together, a .pvtp with its pieces, and a missing dataset is named', async () => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'jostle-series-'));
  const run = (...args) => execFileSync(jostle, ['run', '--engine', 'cpu-grid', ...args], { cwd: dir, stdio: 'pipe' });
  try {
    fs.mkdirSync(path.join(dir, 'series'));
    run('-n', '300', '-s', '10', '--save-every', '5', '--out', 'series/s.pvd');
    run('-n', '200', '-s', '2', '--seed', '1', '--out', 'a.vtp');
    run('-n', '150', '-s', '2', '--seed', '2', '--out', 'b.vtp');
    fs.writeFileSync(path.join(dir, 'both.pvtp'), '<?xml version="1.0"?>\n<VTKFile type="PPolyData" version="1.0" '
      + 'byte_order="LittleEndian" header_type="UInt64">\n<PPolyData GhostLevel="0">\n<PPoints>'
      + '<PDataArray type="Float64" Name="Points" NumberOfComponents="3"/></PPoints>\n'
      + '<Piece Source="a.vtp"/>\n<Piece Source="b.vtp"/>\n</PPolyData>\n</VTKFile>\n');
    const pvd = path.join(dir, 'series', 's.pvd');
    const series = nativeInfo(pvd);
    const pieces = nativeInfo(path.join(dir, 'both.pvtp'));
    assert.equal(series.frames, 3);
    assert.equal(pieces.particles, 350);
    const datasets = fs.readdirSync(path.join(dir, 'series', 's')).sort().map((f) => path.join(dir, 'series', 's', f));
    assert.equal(datasets.length, 3);
    await withPage(WEBGPU, '?n=100&engine=gpu-brute&paused=1', async (page) => {
      await waitFor(page, 'the first frames', (s) => s.frames >= 2);
      // Opened, and its frame shown (the status's `opened` comes first,
      // `file` once the page draws the frame: until then `file` is the
      // previous file's).
      const opened = (name) => (t) => t.opened && t.opened.name.endsWith(name)
        && t.file && t.file.name.endsWith(name);
      // The folder (its files come with paths relative to it).
      await page.setInputFiles('#folder', path.join(dir, 'series'));
      let s = await waitFor(page, 'the folder', opened('s.pvd'));
      assert.equal(s.opened.frames, series.frames);
      assert.equal(s.file.particles, series.particles);
      await page.fill('#timeline', '2');
      await waitFor(page, 'the last dataset', (t) => t.file.frame === 2 && t.file.particles === series.particles);
      // The .pvd and its datasets picked together (names only).
      await page.setInputFiles('#file', [pvd, ...datasets]);
      s = await waitFor(page, 'the picked series', (t) => opened('s.pvd')(t) && t.file.frame === 0);
      assert.equal(s.opened.frames, series.frames);
      // A parallel file with its pieces: one frame of both.
      await page.setInputFiles('#file', [path.join(dir, 'both.pvtp'), path.join(dir, 'a.vtp'), path.join(dir, 'b.vtp')]);
      s = await waitFor(page, 'the pieces', opened('both.pvtp'));
      assert.equal(s.opened.frames, 1);
      assert.equal(s.file.particles, pieces.particles);
      // A dataset left out: named, with what to do.
      await page.setInputFiles('#file', [pvd, datasets[0], datasets[1]]);
      await page.waitForFunction(() => document.getElementById('message').textContent.includes('s_000002.vtp'));
      const text = await page.textContent('#message');
      assert.match(text, /s\.pvd names s\/s_000002\.vtp, which is not among the 3 files given/);
      assert.match(text, /folder/);
    });
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test('a malformed file is refused in the page with its name and the problem', async () => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'jostle-bad-'));
  const bad = path.join(dir, 'bad.dump');
  fs.writeFileSync(bad, 'ITEM: TIMESTEP\nnot a number\nITEM: NUMBER OF ATOMS\n2\n');
  const notParticles = path.join(dir, 'notes.txt');
  fs.writeFileSync(notParticles, 'hello\n');
  try {
    await withPage(WEBGPU, '?n=100&engine=gpu-brute&paused=1', async (page) => {
      await waitFor(page, 'the first frames', (s) => s.frames >= 2);
      await page.setInputFiles('#file', bad);
      await page.waitForSelector('#message:not([hidden])', { timeout: 60_000 });
      assert.match(await page.textContent('#message'), /bad\.dump/);
      await page.setInputFiles('#file', notParticles);
      await page.waitForFunction(() => document.getElementById('message').textContent.includes('notes.txt'));
      assert.match(await page.textContent('#message'), /not a particle file/);
    });
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test('a page opened without WebGPU says so and what to do', async () => {
  // Without --enable-unsafe-webgpu this Chromium gives no adapter.
  await withPage([], '?n=1000', async (page) => {
    await page.waitForSelector('#message:not([hidden])', { timeout: 60_000 });
    const text = await page.textContent('#message');
    assert.match(text, /WebGPU/);
    assert.match(text, /enable-unsafe-webgpu/);
    assert.match((await status(page)).error, /WebGPU/);
  });
});

test('a bad address is refused in the page with the keys it knows', async () => {
  await withPage(WEBGPU, '?n=1000&nn=5', async (page) => {
    await page.waitForSelector('#message:not([hidden])', { timeout: 60_000 });
    const text = await page.textContent('#message');
    assert.match(text, /unknown setting `nn`/);
    assert.match(text, /steps-per-frame/);
  });
});
