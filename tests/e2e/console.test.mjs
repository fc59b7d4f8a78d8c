// End-to-end test of the web console in real headless Chromium (Debian's /usr/bin/chromium),
// driven by playwright-core. The server must already run (see .ci/e2e, which starts it).
//
// Environment:
//   GK_URL          base URL of the server (default http://127.0.0.1:8787)
//   GK_ADMIN_KEY    an admin API key the server knows (required)
//   GK_DATA         folder with cmu/subjects/07 (default ../../data)
//   GK_ARTIFACTS    where screenshots go (default a new temp folder)
//   GK_DOC_SHOT     if set, the main screenshot is copied there (the README's docs/console.png)
//   GK_REQUIRE_GENERATE=1  fail (rather than warn) when the server answers 501 to generate

import { chromium } from 'playwright-core';
import assert from 'node:assert/strict';
import { copyFileSync, mkdtempSync, writeFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const base = process.env.GK_URL || 'http://127.0.0.1:8787';
const key = process.env.GK_ADMIN_KEY;
const data = resolve(process.env.GK_DATA || join(here, '../../data'));
const artifacts = process.env.GK_ARTIFACTS || mkdtempSync(join(tmpdir(), 'gk-e2e-'));
const cmu = join(data, 'cmu/subjects/07');
assert.ok(key, 'GK_ADMIN_KEY must name an admin key of the server');

const started = Date.now();
const log = (...args) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s]`, ...args);
const results = [];
async function step(name, body) {
  const t0 = Date.now();
  await body();
  results.push({ name, seconds: (Date.now() - t0) / 1000 });
  log(`ok  ${name}`);
}

const profile = mkdtempSync(join(tmpdir(), 'gk-chromium-'));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: [
    '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
  ],
  viewport: { width: 1280, height: 1000 },
});
const page = context.pages()[0] || (await context.newPage());
const pageErrors = [];
page.on('pageerror', (e) => pageErrors.push(`pageerror: ${e.message}`));
page.on('console', (m) => {
  if (m.type() === 'error' && !/Failed to load resource/.test(m.text())) pageErrors.push(`console: ${m.text()}`);
});
page.on('dialog', (d) => d.accept());
page.setDefaultTimeout(30_000);

const shot = (name) => page.screenshot({ path: join(artifacts, name), fullPage: true });
const text = (sel) => page.locator(sel).innerText();

/** A data URL of a canvas and how many pixels differ from its background colour. */
async function canvasState(id) {
  return page.evaluate((id) => {
    const c = document.getElementById(id);
    const ctx = c.getContext('2d');
    const { data } = ctx.getImageData(0, 0, c.width, c.height);
    let ink = 0;
    for (let i = 0; i < data.length; i += 4) {
      if (Math.abs(data[i] - 0x10) + Math.abs(data[i + 1] - 0x17) + Math.abs(data[i + 2] - 0x22) > 30) ink++;
    }
    return { url: c.toDataURL(), ink, pixels: c.width * c.height };
  }, id);
}

/** Two snapshots of a view some frames apart: the view is drawn and it moves. */
async function assertAnimates(id) {
  const canvas = page.locator(`#${id}`);
  await canvas.focus();
  await page.keyboard.press('Home');
  if ((await page.locator('#play').getAttribute('aria-pressed')) === 'true') await page.keyboard.press('Space');
  await page.waitForTimeout(100);
  const a = await canvasState(id);
  for (let i = 0; i < 30; i++) await page.keyboard.press('.');
  await page.waitForTimeout(100);
  const b = await canvasState(id);
  assert.ok(a.ink > a.pixels * 0.002, `${id} looks blank (${a.ink} of ${a.pixels} pixels drawn)`);
  assert.notEqual(a.url, b.url, `${id} did not change between frames`);
  // And playing moves it too.
  await page.keyboard.press('Space');
  await page.waitForTimeout(400);
  const c = await canvasState(id);
  await page.keyboard.press('Space');
  assert.notEqual(b.url, c.url, `${id} did not change while playing`);
}

try {
  await step('page loads with its CSP and no errors', async () => {
    const response = await page.goto(base + '/');
    assert.equal(response.status(), 200);
    const csp = response.headers()['content-security-policy'] || '';
    assert.match(csp, /default-src 'self'/);
    assert.match(await text('#status'), /API key/);
  });

  await step('keyboard: skip link and key field are first in the tab order', async () => {
    await page.keyboard.press('Tab');
    assert.equal(await page.evaluate(() => document.activeElement.className), 'skip');
    await page.keyboard.press('Tab');
    assert.equal(await page.evaluate(() => document.activeElement.id), 'api-key');
  });

  await step('a wrong key gives a readable problem', async () => {
    await page.fill('#api-key', 'gk_not_a_key');
    await page.keyboard.press('Enter');
    await page.locator('#error').waitFor({ state: 'visible' });
    assert.match(await text('#error'), /Authentication required \(401\)/);
  });

  await step('the admin key is kept in sessionStorage, not in the URL', async () => {
    await page.fill('#api-key', key);
    await page.click('#key-form button[type=submit]');
    await page.waitForFunction(() => /subject/.test(document.getElementById('status').textContent));
    assert.equal(await page.evaluate(() => sessionStorage.getItem('gaitkeeper.api-key')), key);
    assert.ok(!page.url().includes(key));
  });

  await step('enroll subject 07 from three gzip AMC walks and follow training', async () => {
    await page.fill('#enroll-id', '07');
    await page.fill('#enroll-name', 'CMU subject 07');
    await page.setInputFiles('#enroll-files', [
      join(cmu, '07.asf'), join(cmu, '07_01.amc.gz'), join(cmu, '07_02.amc.gz'), join(cmu, '07_03.amc.gz'),
    ]);
    await page.click('#enroll-submit');
    await page.waitForFunction(
      () => /succeeded|failed|cancelled/.test(document.getElementById('train-state').textContent)
        || !document.getElementById('error').hidden,
      null, { timeout: 240_000, polling: 500 },
    );
    assert.ok(await page.locator('#error').isHidden(), `enroll failed: ${await text('#error')}`);
    assert.match(await text('#train-state'), /succeeded 100 %/);
    assert.equal(await page.locator('#upload-results li').count(), 3);
    await page.locator('#subject-list li', { hasText: 'model v1' }).waitFor();
  });

  await step('search filters the subject list', async () => {
    await page.fill('#subject-search', 'nobody-here');
    assert.equal(await page.locator('#subject-list li').count(), 0);
    await page.fill('#subject-search', '07');
    assert.equal(await page.locator('#subject-list li').count(), 1);
  });

  await step('identify an unseen walk of 07: decision and ranked chart', async () => {
    await page.setInputFiles('#identify-files', [join(cmu, '07.asf'), join(cmu, '07_04.amc.gz')]);
    await page.click('#identify-submit');
    await page.waitForFunction(() => document.getElementById('decision').textContent.length > 0
      || !document.getElementById('error').hidden);
    assert.ok(await page.locator('#error').isHidden(), `identify failed: ${await text('#error')}`);
    const decision = await text('#decision');
    log(`    decision: ${decision}`);
    assert.match(decision, /^Match: 07 /);
    assert.ok((await page.locator('#chart rect').count()) >= 1);
    assert.equal(await page.locator('#chart line.threshold').count(), 1);
  });

  await step('the probe plays in the real view (drawn, and changes between frames)', async () => {
    await page.waitForFunction(() => /probe 07_04.*frames/.test(document.getElementById('cap-real').textContent)
      && !/arriving/.test(document.getElementById('cap-real').textContent));
    await assertAnimates('view-real');
    // Orbit with the keyboard changes the picture too.
    const before = (await canvasState('view-real')).url;
    await page.locator('#view-real').focus();
    await page.keyboard.press('ArrowLeft');
    await page.waitForTimeout(100);
    assert.notEqual((await canvasState('view-real')).url, before);
    await page.keyboard.press('0');
  });

  await page.locator('#view-real').focus();
  await page.keyboard.press('Space');
  await page.waitForTimeout(500);
  await page.keyboard.press('Space');
  await shot('identified.png');

  let generated = false;
  await step('generate a walk for 07 and play it (streamed NDJSON)', async () => {
    await page.selectOption('#gen-subject', '07');
    await page.fill('#gen-cycles', '3');
    await page.fill('#gen-seed', '7');
    await page.selectOption('#gen-method', 'default');
    await page.click('#generate-submit');
    const seen = new Set();
    const deadline = Date.now() + 120_000;
    for (;;) {
      const [state, caption, error] = await Promise.all([
        text('#gen-state'), text('#cap-gen'), page.locator('#error').isVisible(),
      ]);
      if (/arriving/.test(caption)) seen.add('partial');
      if (error || /^Generated /.test(state) || Date.now() > deadline) break;
      await page.waitForTimeout(50);
    }
    if (await page.locator('#error').isVisible()) {
      const message = await text('#error');
      if (/\(501\)/.test(message) && process.env.GK_REQUIRE_GENERATE !== '1') {
        log(`    WARNING: the server does not generate yet: ${message.split('\n')[0]}`);
        return;
      }
      assert.fail(`generate failed: ${message}`);
    }
    generated = true;
    log(`    ${await text('#gen-state')}${seen.has('partial') ? ' (frames seen while streaming)' : ''}`);
    await assertAnimates('view-gen');
  });
  if (!generated) results[results.length - 1].name += ' — SKIPPED: server answered 501';

  if (generated) await shot('generated.png');
  const docShot = generated ? 'generated.png' : 'identified.png';
  if (process.env.GK_DOC_SHOT) copyFileSync(join(artifacts, docShot), process.env.GK_DOC_SHOT);

  await step('a bad AMC file shows the problem with its line', async () => {
    const bad = join(artifacts, 'broken.amc');
    writeFileSync(bad, ':FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nnosuchbone 1 2 3\n');
    await page.setInputFiles('#identify-files', [join(cmu, '07.asf'), bad]);
    await page.click('#identify-submit');
    await page.locator('#error').waitFor({ state: 'visible' });
    const message = await text('#error');
    log(`    error: ${message.split('\n')[0]}`);
    assert.match(message, /\(422\)/);
    assert.match(message, /line \d+/);
    await shot('bad-file.png');
  });

  await step('readable at 360 px: no horizontal scrolling', async () => {
    await page.setViewportSize({ width: 360, height: 800 });
    await page.waitForTimeout(200);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert.ok(overflow <= 0, `the page is ${overflow} px wider than 360 px`);
    await shot('narrow-360.png');
    await page.setViewportSize({ width: 1280, height: 1000 });
  });

  await step('delete subject 07', async () => {
    await page.fill('#subject-search', '');
    await page.click('button[aria-label="Delete subject 07"]');
    await page.waitForFunction(() => /Erased 07/.test(document.getElementById('status').textContent));
    assert.equal(await page.locator('#subject-list li').count(), 0);
  });

  assert.deepEqual(pageErrors, [], 'the page logged errors');
} catch (error) {
  await shot('failure.png').catch(() => {});
  console.error(error);
  process.exitCode = 1;
} finally {
  await context.close();
  rmSync(profile, { recursive: true, force: true });
  console.log(`\n${results.length} steps passed in ${((Date.now() - started) / 1000).toFixed(1)} s; screenshots in ${artifacts}`);
  for (const r of results) console.log(`  ${r.seconds.toFixed(1).padStart(6)} s  ${r.name}`);
}
