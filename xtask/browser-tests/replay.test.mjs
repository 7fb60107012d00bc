// The replay page of `cargo xtask replay` in headless Chromium (docs/replay.md). Run by
// scripts/test-browser.sh, which builds the pages and the expected head positions first and
// passes them in the environment:
//   REPLAY_PAGE      a replay page (theta_after, 12,900 steps)
//   REPLAY_HEADS     JSON lines {"step", "head_x", "head_y"} printed by the Rust rollout
//   CURVES_PAGE      a learning-curve page of a short run
//   CHROMIUM         the browser (default /usr/bin/chromium)
//   BROWSER_TMP      a fresh folder for the browser's profile and pid file
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';
import { PNG } from 'pngjs';

const env = (name) => {
  const v = process.env[name];
  if (!v) throw new Error(`${name} is not set (run scripts/test-browser.sh)`);
  return v;
};

// The quantisation of a stored position is 0.25 mm, so a decoded one is within 0.125 mm of
// the simulator's; the page prints it to 0.1 mm, which adds at most 0.05 mm.
const HEAD_TOLERANCE = 0.125e-3 + 0.05e-3;
const BODY = [31, 111, 209];

let proc;
let browser;
const tmp = env('BROWSER_TMP');
const heads = new Map(
  fs.readFileSync(env('REPLAY_HEADS'), 'utf8').trim().split('\n')
    .map((l) => JSON.parse(l)).map((h) => [h.step, h]),
);

before(async () => {
  const profile = fs.mkdtempSync(path.join(tmp, 'profile-'));
  proc = spawn(process.env.CHROMIUM || '/usr/bin/chromium', [
    '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    `--user-data-dir=${profile}`, '--remote-debugging-address=127.0.0.1',
    '--remote-debugging-port=0', '--window-size=1300,1800', 'about:blank',
  ], { stdio: ['ignore', 'ignore', 'pipe'] });
  // The shell script stops the browser by this pid should this process die first.
  fs.writeFileSync(path.join(tmp, 'chromium.pid'), String(proc.pid));
  const port = await new Promise((resolve, reject) => {
    let err = '';
    const timer = setTimeout(() => reject(new Error('Chromium did not start:\n' + err)), 30000);
    proc.stderr.on('data', (d) => {
      err += d;
      const m = /DevTools listening on ws:\/\/127\.0\.0\.1:(\d+)\//.exec(err);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    proc.on('exit', (code) => reject(new Error(`Chromium exited with ${code}:\n${err}`)));
  });
  browser = await chromium.connectOverCDP(`http://127.0.0.1:${port}`);
});

after(async () => {
  if (browser) await browser.close().catch(() => {});
  if (proc && proc.exitCode === null) proc.kill('SIGKILL');
});

// A page that records every request, script error and console error.
async function open(url) {
  const context = browser.contexts()[0] || (await browser.newContext());
  const page = await context.newPage();
  await page.setViewportSize({ width: 1300, height: 1800 });
  const log = { requests: [], errors: [] };
  page.on('request', (r) => log.requests.push(r.url()));
  page.on('websocket', (w) => log.requests.push(w.url()));
  page.on('pageerror', (e) => log.errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') log.errors.push(m.text()); });
  await page.goto(url);
  return { page, log };
}

async function ready(page) {
  await page.waitForFunction(
    () => document.body.dataset.ready === 'true' || document.body.dataset.error, null,
    { timeout: 20000 });
  const error = await page.evaluate(() => document.body.dataset.error || null);
  assert.equal(error, null);
}

const text = (page, sel) => page.locator(sel).innerText();
const step = async (page) => parseInt(await text(page, '#step-value'), 10);

// Requests that left the page's own file: anything but file:, data: and blob: URLs.
const external = (log) => log.requests.filter((u) => !/^(file|data|blob):/.test(u));

async function expectHead(page, at) {
  const want = heads.get(at);
  assert.ok(want, `no Rust head for step ${at}`);
  assert.equal(await step(page), at);
  const x = parseFloat(await text(page, '#head-x'));
  const y = parseFloat(await text(page, '#head-y'));
  assert.ok(Math.abs(x - want.head_x) <= HEAD_TOLERANCE, `head x ${x} vs ${want.head_x}`);
  assert.ok(Math.abs(y - want.head_y) <= HEAD_TOLERANCE, `head y ${y} vs ${want.head_y}`);
}

test('playing to a step shows the head of the Rust rollout there', async () => {
  const target = 3412;
  const { page, log } = await open(pathToFileURL(env('REPLAY_PAGE')).href);
  await ready(page);
  assert.equal(await step(page), 0);
  await page.selectOption('#speed', { label: '8\u00d7' });
  await page.click('#btn-play');
  await page.waitForFunction((t) => parseInt(document.getElementById('step-value').textContent, 10) >= t,
    target, { timeout: 20000, polling: 10 });
  await page.keyboard.press('Space');
  assert.equal(await text(page, '#btn-play'), 'play');
  // Back to the step with the keyboard: Shift+Left is 100 steps, Left one.
  for (let s = await step(page), n = 0; s !== target && n < 200; s = await step(page), n++) {
    await page.keyboard.press(s - target >= 100 ? 'Shift+ArrowLeft' : s > target ? 'ArrowLeft' : 'ArrowRight');
  }
  await expectHead(page, target);
  // The permalink of the moment.
  assert.equal(new URL(page.url()).hash, `#step=${target}`);
  await page.keyboard.press('ArrowRight');
  await expectHead(page, target + 1);
  assert.deepEqual(log.errors, []);
  assert.deepEqual(external(log), []);
  await page.close();
});

test('a permalink opens at its step, and a click on the signals jumps there', async () => {
  const url = pathToFileURL(env('REPLAY_PAGE')).href + '#step=12000';
  const { page, log } = await open(url);
  await ready(page);
  await expectHead(page, 12000);
  const last = parseInt(await text(page, '#step-count'), 10);
  // The middle of the plotting area of the last chart (d) is about step last / 2.
  const over = page.locator('#series .u-over').last();
  await over.scrollIntoViewIfNeeded();
  const box = await over.boundingBox();
  await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
  const s = await step(page);
  assert.ok(Math.abs(s - last / 2) <= last / 100, `clicked the middle, got step ${s} of ${last}`);
  assert.equal(new URL(page.url()).hash, `#step=${s}`);
  assert.deepEqual(log.errors, []);
  assert.deepEqual(external(log), []);
  await page.close();
});

test('the screenshot shows the body inside the course', async () => {
  const { page, log } = await open(pathToFileURL(env('REPLAY_PAGE')).href + '#step=6000');
  await ready(page);
  const png = PNG.sync.read(await page.locator('#course').screenshot());
  const at = (x, y) => {
    const i = 4 * (y * png.width + x);
    return [png.data[i], png.data[i + 1], png.data[i + 2]];
  };
  const isBody = (p) => p.every((v, k) => Math.abs(v - BODY[k]) <= 4);
  const isWall = (x, y) => at(x, y).every((v) => v < 60);
  // A pixel lies inside the course outline when a wall is met going left and going right
  // along its row and going up or down its column (the exit at the top is open).
  const wallAlong = (x, y, dx, dy) => {
    for (let u = x + dx, v = y + dy; u >= 0 && v >= 0 && u < png.width && v < png.height; u += dx, v += dy) {
      if (isWall(u, v)) return true;
    }
    return false;
  };
  let body = 0;
  let inside = 0;
  let walls = 0;
  for (let y = 0; y < png.height; y++) {
    for (let x = 0; x < png.width; x++) {
      if (isWall(x, y)) walls++;
      if (!isBody(at(x, y))) continue;
      body++;
      if (wallAlong(x, y, -1, 0) && wallAlong(x, y, 1, 0) && (wallAlong(x, y, 0, -1) || wallAlong(x, y, 0, 1))) inside++;
    }
  }
  assert.ok(walls > 1000, `only ${walls} wall pixels: the course is not drawn`);
  assert.ok(body >= 60, `only ${body} pixels of the body colour`);
  assert.equal(inside, body, `${body - inside} of ${body} body pixels outside the course`);
  // The same check must fail on a point outside the course: the top left corner.
  assert.ok(!(wallAlong(2, 2, -1, 0) && wallAlong(2, 2, 1, 0)), 'the inside test accepts a corner');
  assert.deepEqual(log.errors, []);
  assert.deepEqual(external(log), []);
  await page.close();
});

test('the request log sees a page that does load from the network', async () => {
  // The control for the checks above: a request the page makes must show up in the log.
  const probe = path.join(tmp, 'probe.html');
  fs.writeFileSync(probe, '<!DOCTYPE html><img src="http://127.0.0.1:9/probe.png">');
  const { page, log } = await open(pathToFileURL(probe).href);
  await page.waitForLoadState('load');
  assert.deepEqual(external(log), ['http://127.0.0.1:9/probe.png']);
  await page.close();
});

test('a click on the learning curves opens the replay of the nearest episode', async () => {
  const { page, log } = await open(pathToFileURL(env('CURVES_PAGE')).href);
  await ready(page);
  const buttons = await page.locator('#episode-buttons button').allInnerTexts();
  assert.ok(buttons.length >= 2, `replays of ${buttons}`);
  // The left edge of chart (a) is episode 0, which always has a replay.
  const over = page.locator('#curve-charts .u-over').first();
  await over.scrollIntoViewIfNeeded();
  const box = await over.boundingBox();
  await page.mouse.click(box.x + 2, box.y + box.height / 2);
  await page.waitForFunction(() => /after episode 0;/.test(document.getElementById('replay-title').textContent));
  assert.match(new URL(page.url()).hash, /^#episode=0&step=\d+$/);
  const shown = await step(page);
  assert.equal(shown, 0);
  assert.deepEqual(log.errors, []);
  assert.deepEqual(external(log), []);
  await page.close();
});
