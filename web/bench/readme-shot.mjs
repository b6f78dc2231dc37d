// The guide's picture of the page, docs/src/images/web-page.png
// (scripts/web-screenshot.sh; shown in docs/src/browser.md): headless
// Chromium's screenshot of the page (its panel; the WebGPU canvas reads
// back blank in headless mode) with the page's own screenshot of the
// canvas — the same view drawn offscreen by the page — laid over it.
//
// JOSTLE_WEB_DIST: the built page; OUT: the PNG to write.

import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

const dist = process.env.JOSTLE_WEB_DIST;
const out = process.env.OUT;
const TYPES = { '.html': 'text/html', '.js': 'text/javascript', '.css': 'text/css', '.wasm': 'application/wasm' };
const server = http.createServer((req, res) => {
  const url = new URL(req.url, 'http://x');
  const file = path.join(dist, url.pathname === '/' ? 'index.html' : decodeURIComponent(url.pathname));
  if (!file.startsWith(path.resolve(dist)) || !fs.existsSync(file) || fs.statSync(file).isDirectory()) {
    res.statusCode = 404;
    res.end();
    return;
  }
  res.setHeader('content-type', TYPES[path.extname(file)] || 'application/octet-stream');
  fs.createReadStream(file).pipe(res);
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--headless=new', '--enable-unsafe-webgpu', '--use-angle=vulkan',
    '--enable-features=Vulkan,VulkanFromANGLE,DefaultANGLEVulkan'],
});
const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'jostle-readme-shot-'));
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
  await page.goto(`http://127.0.0.1:${server.address().port}/?n=4096&scene=random&seed=3&color-by=height&steps=24`);
  for (;;) {
    const s = JSON.parse(await page.textContent('#status'));
    if (s.error) throw new Error(s.error);
    if (s.done && s.frames > 30) break;
    await page.waitForTimeout(200);
  }
  const full = path.join(dir, 'page.png');
  await page.screenshot({ path: full });
  const box = await page.locator('#view').boundingBox();
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#shot')]);
  const canvas = path.join(dir, 'canvas.png');
  await download.saveAs(canvas);
  const tmp = `${out}.tmp.png`;
  execFileSync('convert', [full, canvas, '-geometry', `+${Math.round(box.x)}+${Math.round(box.y)}`, '-composite', tmp]);
  fs.renameSync(tmp, out);
  console.log(`wrote ${out}`);
} finally {
  await browser.close();
  server.close();
  fs.rmSync(dir, { recursive: true, force: true });
}
