// The explorer as a researcher meets it: the real `larvamech serve` on a free port, driven in
// headless Chromium (Debian's /usr/bin/chromium) by playwright-core. Screenshots go to
// target/e2e-screenshots/ for review.
//
//   LARVAMECH=target/debug/larvamech node --test tests/e2e/explorer.test.mjs

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdirSync } from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const binary = path.resolve(root, process.env.LARVAMECH || 'target/debug/larvamech');
const shots = path.join(root, 'target', 'e2e-screenshots');
mkdirSync(shots, { recursive: true });

let server;
let url;
let browser;

before(async () => {
  server = spawn(binary, ['serve', '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
  url = await new Promise((resolve, reject) => {
    let out = '';
    const timer = setTimeout(() => reject(new Error(`no URL from the server: ${out}`)), 30000);
    server.stdout.on('data', (chunk) => {
      out += chunk;
      const m = out.match(/listening on (http:\/\/\S+)/);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    server.on('exit', (code) => reject(new Error(`the server exited with ${code}`)));
  });
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    // The machine has no network but loopback: Chromium must not try to reach anything else.
    // (playwright gives every launch a fresh, empty user data directory of its own.)
    args: [
      '--no-sandbox', '--disable-gpu', '--disable-quic', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run',
    ],
  });
});

after(async () => {
  if (browser) await browser.close();
  if (server) server.kill();
});

async function openPage() {
  const page = await browser.newPage({ viewport: { width: 1440, height: 1000 } });
  const problems = [];
  page.on('pageerror', (e) => problems.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') problems.push(m.text()); });
  // Nothing but the server itself may be asked for anything.
  page.on('request', (r) => { if (!r.url().startsWith(url)) problems.push(`request to ${r.url()}`); });
  await page.goto(url);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 60000 });
  return { page, problems };
}

test('a run: parameter changed, animation advancing, plots equal to the API', async () => {
  const { page, problems } = await openPage();
  await page.selectOption('#preset', 'fig6');
  await page.waitForFunction(() => window.explorer.lastConfig?.control?.kind === 'feedback');
  // Change a parameter and run.
  await page.fill('input[name="friction.gamma_fb"]', '0.4');
  await page.fill('input[name="run.t_end"]', '20');
  await page.click('#run-button');
  await page.waitForFunction(() => window.explorer.lastConfig?.friction?.gamma_fb === 0.4
    && window.explorer.lastConfig?.run?.t_end === 20);
  await page.waitForFunction(() => window.explorer.lastRun?.summary?.config?.friction?.gamma_fb === 0.4);

  // The animation advances by itself.
  const f0 = Number(await page.getAttribute('#larva', 'data-frame'));
  await page.waitForTimeout(1200);
  const f1 = Number(await page.getAttribute('#larva', 'data-frame'));
  assert.ok(f1 !== f0, `the frame did not move (${f0} -> ${f1})`);
  const t1 = await page.textContent('#time');
  assert.match(t1, /^t = \d+\.\d\d \/ 20\.00$/);

  // The same config straight from the API: the plots hold exactly its numbers.
  const config = await page.evaluate(() => window.explorer.lastConfig);
  const api = await (await fetch(`${url}api/run`, {
    method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(config),
  })).json();
  const plotted = await page.evaluate(() => ({
    com: window.explorer.plots.com.data.map((s) => Array.from(s)),
    energy: window.explorer.plots.energy.data.map((s) => Array.from(s)),
    summary: Object.fromEntries([...document.querySelectorAll('#summary td')].map((td) => [td.dataset.key, td.textContent])),
  }));
  const n = api.samples.x[0].length;
  assert.deepEqual(plotted.com[0], api.samples.t);
  assert.deepEqual(plotted.com[1], api.samples.x.map((row) => row.reduce((a, b) => a + b, 0) / n));
  assert.deepEqual(plotted.energy[1], api.energy.kinetic);
  assert.deepEqual(plotted.energy[4], api.energy.friction);
  assert.deepEqual(plotted.energy[5], api.energy.muscle_work);
  assert.deepEqual(plotted.energy[7], api.energy.balance_error);
  assert.equal(plotted.summary['movements'], String(api.summary.movements));
  assert.equal(plotted.summary['centre of mass moved'], api.summary.centre_of_mass_displacement.toPrecision(6));
  // The end of the centre-of-mass curve is the summary's displacement.
  const com = plotted.com[1];
  assert.ok(Math.abs((com[com.length - 1] - com[0]) - api.summary.centre_of_mass_displacement) < 1e-9);

  // Scrubbing pauses and shows the chosen time.
  await page.click('#play');
  await page.locator('#scrub').fill('100');
  assert.equal(await page.getAttribute('#larva', 'data-frame'), '100');
  assert.equal(await page.textContent('#time'), `t = ${api.samples.t[100].toFixed(2)} / 20.00`);
  await page.screenshot({ path: path.join(shots, 'run.png'), fullPage: true });
  assert.deepEqual(problems, []);
  await page.close();
});

test('a bad value: the server\'s message next to its control', async () => {
  const { page, problems } = await openPage();
  await page.fill('input[name="friction.gamma"]', '-1');
  await page.click('#run-button');
  const slot = page.locator('.err[data-field="friction.gamma"]');
  await slot.waitFor({ state: 'visible' });
  const message = await slot.textContent();
  assert.match(message, /friction\.gamma = -1 is not allowed/);
  // The same message as the API's (which is the CLI's).
  const config = await page.evaluate(() => {
    const c = window.explorer.lastConfig;
    return { ...c, friction: { ...c.friction, gamma: -1 } };
  });
  const resp = await fetch(`${url}api/run`, {
    method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(config),
  });
  assert.equal(resp.status, 400);
  assert.equal((await resp.json()).error, message);
  assert.ok(await page.locator('input[name="friction.gamma"].invalid').count() === 1);
  await page.screenshot({ path: path.join(shots, 'validation-error.png') });
  // A value the controls cannot parse is named too.
  await page.fill('input[name="friction.gamma"]', '0.9');
  await page.fill('input[name="run.dt"]', 'fast');
  await page.click('#run-button');
  await page.locator('.err[data-field="run.dt"]').waitFor({ state: 'visible' });
  assert.match(await page.textContent('.err[data-field="run.dt"]'), /invalid type/);
  assert.equal(await page.textContent('.err[data-field="friction.gamma"]'), '');
  // The browser logs each refused request (the two 400s asked for); nothing else went wrong.
  assert.deepEqual(problems.filter((p) => !p.includes('status of 400')), []);
  await page.close();
});

test('a small sweep: progress, heat map, and a cell opened as a run', async () => {
  const { page, problems } = await openPage();
  await page.fill('input[name="run.t_end"]', '10');
  await page.click('#tab-sweep');
  const axis = (i, name) => `#sweep-form .axis[data-axis="${i}"] [name="${name}"]`;
  await page.selectOption(axis(0, 'path'), 'friction.gamma_fb');
  await page.fill(axis(0, 'start'), '0.2');
  await page.fill(axis(0, 'stop'), '1');
  await page.fill(axis(0, 'num'), '5');
  await page.selectOption(axis(1, 'path'), 'damping.zeta');
  await page.fill(axis(1, 'start'), '0');
  await page.fill(axis(1, 'stop'), '0.6');
  await page.fill(axis(1, 'num'), '4');
  await page.click('#sweep-button');
  await page.waitForFunction(() => window.explorer.sweep?.status === 'completed', null, { timeout: 120000 });
  assert.equal(await page.getAttribute('#sweep-heat', 'data-cells'), '20');
  assert.equal(await page.isVisible('#sweep-heat'), true);
  assert.equal(await page.evaluate(() => document.querySelector('#sweep-progress').value), 20);
  assert.match(await page.textContent('#sweep-status'), /completed: 20 \/ 20 runs/);
  // The heat map's cells are the API's rows: the brightest cell is the largest displacement.
  const rows = await page.evaluate(() => window.explorer.sweep.rows);
  const best = rows.reduce((a, b) => (b.centre_of_mass_displacement > a.centre_of_mass_displacement ? b : a));
  const gfb = [...new Set(rows.map((r) => r['friction.gamma_fb']))].sort((a, b) => a - b);
  const zeta = [...new Set(rows.map((r) => r['damping.zeta']))].sort((a, b) => a - b);
  const colour = await page.evaluate(([i, j]) => {
    const cv = document.querySelector('#sweep-heat');
    const L = { left: 70, right: 110, top: 12, bottom: 48 };
    const pw = cv.width - L.left - L.right;
    const ph = cv.height - L.top - L.bottom;
    const x = L.left + (i + 0.5) * (pw / 5);
    const y = L.top + ph - (j + 0.5) * (ph / 4);
    return Array.from(cv.getContext('2d').getImageData(x, y, 1, 1).data);
  }, [gfb.indexOf(best['friction.gamma_fb']), zeta.indexOf(best['damping.zeta'])]);
  assert.deepEqual(colour, [253, 231, 37, 255], 'the largest value is drawn at the top of the colour scale');
  await page.screenshot({ path: path.join(shots, 'sweep.png'), fullPage: true });

  // Clicking that cell opens its run in the Run tab.
  const box = await page.locator('#sweep-heat').boundingBox();
  const scale = box.width / 900;
  const cx = box.x + (70 + (gfb.indexOf(best['friction.gamma_fb']) + 0.5) * (720 / 5)) * scale;
  const cy = box.y + (12 + 380 - (zeta.indexOf(best['damping.zeta']) + 0.5) * (380 / 4)) * scale;
  // The run shown before the click (the page's first run) may share the cell's ζ: wait for a new
  // run, of the cell's ζ and γ_fb both.
  await page.evaluate(() => { window.runBeforeClick = window.explorer.lastRun; });
  await page.mouse.click(cx, cy);
  await page.waitForFunction(
    ([z, g]) => {
      const run = window.explorer.lastRun;
      const config = run?.summary?.config;
      return run !== window.runBeforeClick && config?.damping?.zeta === z && config?.friction?.gamma_fb === g;
    },
    [best['damping.zeta'], best['friction.gamma_fb']],
  );
  const summary = await page.evaluate(() => window.explorer.lastRun.summary);
  assert.equal(summary.centre_of_mass_displacement, best.centre_of_mass_displacement);
  assert.equal(summary.movements, best.movements);
  assert.deepEqual(problems, []);
  await page.close();
});

test('the explorer screenshot for the README', async () => {
  const { page, problems } = await openPage();
  await page.selectOption('#preset', 'fig6');
  await page.waitForFunction(() => window.explorer.lastConfig?.control?.kind === 'feedback');
  await page.click('#play');
  await page.locator('#scrub').fill('1500');
  await page.screenshot({ path: path.join(shots, 'explorer.png'), fullPage: false });
  assert.deepEqual(problems, []);
  await page.close();
});
