// The page's figures (scripts/web-bench.sh; a benchmark, never a test):
// the size of what it ships, page load to first frame, and the frame time
// at 1,048,576 impostor spheres, beside the native renderer's on the same
// machine (`jostle bench render`, offscreen, run by the script). Headless
// Chromium here has only SwiftShader, a CPU adapter: CPU figures.
//
// JOSTLE_WEB_DIST: the built page; OUT: the Markdown report to write.

import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import zlib from 'node:zlib';
import { chromium } from 'playwright-core';

const dist = process.env.JOSTLE_WEB_DIST;
const out = process.env.OUT;
const native = JSON.parse(process.env.NATIVE || 'null');
const TYPES = { '.html': 'text/html', '.js': 'text/javascript', '.css': 'text/css', '.wasm': 'application/wasm' };
const server = http.createServer((req, res) => {
  const url = new URL(req.url, 'http://x');
  const file = path.join(dist, url.pathname === '/' ? 'index.html' : url.pathname);
  if (!fs.existsSync(file)) { res.statusCode = 404; res.end(); return; }
  res.setHeader('content-type', TYPES[path.extname(file)] || 'application/octet-stream');
  res.end(fs.readFileSync(file));
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const base = `http://127.0.0.1:${server.address().port}/`;
const args = ['--no-sandbox', '--headless=new', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync', '--disable-quic', '--enable-unsafe-webgpu',
  '--use-angle=vulkan', '--enable-features=Vulkan,VulkanFromANGLE,DefaultANGLEVulkan'];
// A 1280×720 canvas: the viewport is widened by the panel beside it once
// the page has laid out.
const viewport = { width: 1600, height: 720 };

async function page(address, f) {
  const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', headless: true, args });
  try {
    const p = await browser.newPage({ viewport });
    await p.goto(base + address);
    const panel = await p.evaluate(() => window.innerWidth - document.getElementById('view').clientWidth);
    await p.setViewportSize({ width: 1280 + panel, height: 720 });
    return await f(p);
  } finally {
    await browser.close();
  }
}
const status = async (p) => JSON.parse(await p.textContent('#status'));
async function until(p, ok, timeout = 600_000) {
  const t0 = Date.now();
  for (;;) {
    const s = await status(p);
    if (s.error) throw new Error(s.error);
    if (ok(s)) return s;
    if (Date.now() - t0 > timeout) throw new Error(`timed out: ${JSON.stringify(s)}`);
    await new Promise((r) => setTimeout(r, 200));
  }
}

const size = (f) => fs.statSync(path.join(dist, f)).size;
const gz = (f) => zlib.gzipSync(fs.readFileSync(path.join(dist, f)), { level: 9 }).length;
const shipped = ['pkg/jostle_web_bg.wasm', 'pkg/jostle_web.js', 'main.js', 'index.html', 'style.css'];

const loads = [];
for (let i = 0; i < 3; i++) {
  loads.push(await page('?n=16384', async (p) => (await until(p, (s) => s.first_frame_ms != null)).first_frame_ms));
}
loads.sort((a, b) => a - b);

// Frames are paced (two on the GPU at most), so frames submitted per
// second is what the adapter draws: timed over 3 frames after the first 3.
const big = await page('?n=1048576&engine=gpu-brute&paused=1&mode=impostor', async (p) => {
  const first = await until(p, (s) => s.frames >= 3);
  const t0 = Date.now();
  const last = await until(p, (s) => s.frames >= first.frames + 3, 900_000);
  return { frames: last.frames - first.frames, seconds: (Date.now() - t0) / 1000, adapter: last.adapter, width: await p.evaluate(() => document.getElementById('view').width), height: await p.evaluate(() => document.getElementById('view').height) };
});
server.close();
const pageMs = (1000 * big.seconds) / Math.max(1, big.frames);

const commit = process.env.COMMIT || 'unknown';
const lines = [
  '# The browser page: what it ships, load time, frame time (CPU figures)',
  '',
  `Commit ${commit}; written by \`scripts/web-bench.sh\`. The page ran in Debian's Chromium ` +
    `${process.env.CHROMIUM_VERSION || ''} headless, whose only WebGPU adapter here is SwiftShader ` +
    `(${big.adapter}): a CPU rasterizer, so these are CPU figures, not GPU ones, on ${process.env.CPU || 'this machine'}.`,
  '',
  '## Shipped',
  '',
  '| file | bytes | gzip -9 |',
  '|---|---:|---:|',
  ...shipped.map((f) => `| ${f} | ${size(f)} | ${gz(f)} |`),
  `| **all** | ${shipped.map(size).reduce((a, b) => a + b)} | ${shipped.map(gz).reduce((a, b) => a + b)} |`,
  '',
  '## Page load to first frame',
  '',
  `\`?n=16384\` (the default engine, gpu-grid; random scene), served from localhost, a fresh browser each time: ` +
    `median ${loads[1]} ms of 3 (${loads.join(', ')} ms), from navigation start to the first frame drawn ` +
    '(module download and compile, adapter and device, shader compiles, the scene built).',
  '',
  '## Frame time at 1,048,576 impostor spheres',
  '',
  '| where | adapter | canvas / target | frame time |',
  '|---|---|---|---:|',
  `| the page (\`?n=1048576&engine=gpu-brute&paused=1&mode=impostor\`) | ${big.adapter} | ${big.width}×${big.height} | ${pageMs.toFixed(0)} ms (${big.frames} frames in ${big.seconds.toFixed(1)} s) |`,
  native ? `| native \`jostle bench render\` (offscreen) | ${native.adapter} | ${native.width}×${native.height} | ${Number(native.median_ms).toFixed(0)} ms (median of ${native.frames}) |` : '| native | not measured | | |',
  '',
  native ? `Page / native: ${(pageMs / Number(native.median_ms)).toFixed(2)}× — two different CPU rasterizers ` +
    '(SwiftShader under Chromium, lavapipe natively), so this compares the two software stacks as much as ' +
    'the page against the native viewer; the same figure on a real GPU needs a browser on a machine with one.' : '',
  '',
];
fs.writeFileSync(out, lines.join('\n'));
console.log(lines.join('\n'));
