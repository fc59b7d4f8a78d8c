// End-to-end test of the web console in real headless Chromium (Debian's /usr/bin/chromium),
// driven by playwright-core. The server must already run (see .ci/e2e, which starts it).
//
// Environment:
//   GK_URL          base URL of the server (default http://127.0.0.1:8787)
//   GK_ADMIN_KEY    an admin API key the server knows (required)
//   GK_DATA         folder with cmu/subjects/07 (default ../../data)
//   GK_ARTIFACTS    where screenshots go (default a new temp folder)
//   GK_DOC_SHOT     if set, the main screenshot is copied there (the README's docs/console.png)
//   GK_DOC_IMAGES   if set, a folder for the README's close-ups: chart.png and player.png
//   GK_REQUIRE_GENERATE=1  fail (rather than warn) when the server answers 501 to generate

import { chromium } from 'playwright-core';
import assert from 'node:assert/strict';
import { copyFileSync, mkdirSync, mkdtempSync, readFileSync, writeFileSync, rmSync } from 'node:fs';
import { gunzipSync } from 'node:zlib';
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
const responses = [];
page.on('response', (r) => responses.push({ method: r.request().method(), url: r.url(), status: r.status() }));
page.setDefaultTimeout(30_000);

const shot = (name) => page.screenshot({ path: join(artifacts, name), fullPage: true });
const text = (sel) => page.locator(sel).innerText();
const content = (sel) => page.locator(sel).textContent();

/** Whether the element is entirely inside the window. */
async function inView(sel) {
  return page.evaluate((sel) => {
    const r = document.querySelector(sel).getBoundingClientRect();
    return r.height > 0 && r.top >= 0 && r.bottom <= window.innerHeight && r.left >= 0 && r.right <= window.innerWidth;
  }, sel);
}

/** Waits until the card message `sel` is visible and no longer says work is under way. */
async function settled(sel, timeout = 60_000) {
  await page.waitForFunction((sel) => {
    const box = document.querySelector(sel);
    return !box.hidden && /\b(ok|result|bad)\b/.test(box.className);
  }, sel, { timeout, polling: 200 });
  return { text: await text(sel), bad: /\bbad\b/.test(await page.locator(sel).getAttribute('class')) };
}

/** Clicks `button` after emptying the card message `box`, so that `settled` sees the new one. */
async function act(button, box) {
  await page.evaluate((sel) => {
    const node = document.querySelector(sel);
    node.hidden = true;
    node.className = 'msg';
  }, box);
  await page.click(button);
}

/** Drops `paths` on the drop zone of input `sel` as a person dragging files would. */
async function dropFiles(sel, paths) {
  const payload = paths.map((p) => ({ name: p.split('/').pop(), bytes: [...readFileSync(p)] }));
  await page.evaluate(({ sel, payload }) => {
    const transfer = new DataTransfer();
    for (const f of payload) transfer.items.add(new File([new Uint8Array(f.bytes)], f.name));
    const zone = document.querySelector(sel).closest('.drop');
    zone.dispatchEvent(new DragEvent('dragover', { dataTransfer: transfer, bubbles: true, cancelable: true }));
    zone.dispatchEvent(new DragEvent('drop', { dataTransfer: transfer, bubbles: true, cancelable: true }));
  }, { sel, payload });
}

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
    assert.match(await text('#key-msg'), /API key/);
    assert.match(await content('#status'), /API key/, 'the page-level live region says it too');
  });

  await step('keyboard: skip link and key field are first in the tab order', async () => {
    await page.keyboard.press('Tab');
    assert.equal(await page.evaluate(() => document.activeElement.className), 'skip');
    await page.keyboard.press('Tab');
    assert.equal(await page.evaluate(() => document.activeElement.id), 'api-key');
  });

  await step('a wrong key gives a readable problem beside the key field', async () => {
    await page.fill('#api-key', 'gk_not_a_key');
    await page.keyboard.press('Enter');
    const { text: message, bad } = await settled('#key-msg');
    assert.ok(bad);
    assert.match(message, /Authentication required \(401\)/);
    assert.match(await content('#error'), /Authentication required/, 'the alert region repeats it');
  });

  await step('the admin key is kept in sessionStorage, not in the URL', async () => {
    await page.fill('#api-key', key);
    // The wrong key's message is still shown: empty it first, so that the new one is awaited.
    await act('#key-form button[type=submit]', '#key-msg');
    const { text: message, bad } = await settled('#key-msg');
    assert.ok(!bad, message);
    assert.match(message, /0 subjects/);
    assert.equal(await page.evaluate(() => sessionStorage.getItem('gaitkeeper.api-key')), key);
    assert.ok(!page.url().includes(key));
  });

  await step('with nobody trained, Generate says to train someone first', async () => {
    assert.ok(await page.locator('#gen-hint').isVisible());
    assert.match(await text('#gen-hint'), /train/);
  });

  await step('dropped files show as chosen; the consent reference starts empty', async () => {
    assert.equal(await page.inputValue('#enroll-consent'), '');
    await dropFiles('#enroll-files', [
      join(cmu, '07.asf'), join(cmu, '07_01.amc.gz'), join(cmu, '07_02.amc.gz'), join(cmu, '07_03.amc.gz'),
    ]);
    assert.equal(await page.evaluate(() => document.getElementById('enroll-files').files.length), 4);
    assert.equal(await page.locator('#enroll-file-list li').count(), 4);
  });

  const enrollFiles = [join(cmu, '07.asf'), join(cmu, '07_01.amc.gz'), join(cmu, '07_02.amc.gz'), join(cmu, '07_03.amc.gz')];
  await step('enroll subject 07 from three gzip AMC walks; the outcome and the fit stay', async () => {
    await page.fill('#enroll-id', '07');
    await page.fill('#enroll-name', 'CMU subject 07');
    await page.fill('#enroll-consent', 'e2e consent 1');
    await act('#enroll-submit', '#enroll-msg');
    const { text: message, bad } = await settled('#enroll-msg', 240_000);
    assert.ok(!bad, `enroll failed: ${message}`);
    assert.match(message, /Trained: model v1 of 07 is active/);
    assert.ok(await inView('#enroll-msg'), 'the outcome is in view');
    assert.match(await text('#train-state'), /succeeded 100 %/);
    const steps = await text('#train-steps');
    log(`    ${steps}`);
    assert.match(steps, /queued|running/);
    assert.match(steps, /→ succeeded 100 %/);
    assert.equal(await page.locator('#upload-results li').count(), 3);
    const outcome = await text('#train-outcome');
    log(`    ${outcome.replace(/\n/g, ' | ')}`);
    assert.match(outcome, /Fit: \d+ EM iterations? in \d+\.\d+ s/);
    assert.equal((outcome.match(/Fit:/g) || []).length, 1, 'the fit is shown once');
    await page.locator('#subject-list li', { hasText: 'model v1' }).waitFor();
    // Still there after the subject list refreshed.
    await page.waitForTimeout(1500);
    assert.match(await text('#enroll-msg'), /Trained: model v1/);
    // The form is cleared: pressing the button again cannot store the same walks.
    assert.equal(await page.evaluate(() => document.getElementById('enroll-files').files.length), 0);
    assert.equal(await page.locator('#enroll-file-list li').count(), 0);
    assert.equal(await page.inputValue('#enroll-id'), '');
  });

  await step('the same walks again are reported as held, not stored twice', async () => {
    await page.fill('#enroll-id', '07');
    await page.setInputFiles('#enroll-files', enrollFiles);
    await act('#enroll-submit', '#enroll-msg');
    const { text: message, bad } = await settled('#enroll-msg');
    log(`    ${message.split('\n')[0]}`);
    assert.ok(bad);
    assert.match(message, /already holds/);
    assert.match(message, /\(409\)/);
    await page.locator('#subject-list li', { hasText: '3 samples · model v1' }).waitFor();
  });

  await step('a new walk with a held one: one stored, one reported, no subject re-created', async () => {
    await page.fill('#enroll-id', '07');
    await page.setInputFiles('#enroll-files', [join(cmu, '07_01.amc.gz'), join(cmu, '07_05.amc.gz')]);
    await act('#enroll-submit', '#enroll-msg');
    const { text: message, bad } = await settled('#enroll-msg', 240_000);
    assert.ok(!bad, message);
    assert.match(message, /Trained: model v2 of 07/);
    const results = await text('#upload-results');
    assert.match(results, /07_05\.amc\.gz: stored/);
    assert.match(results, /07_01\.amc\.gz: .*already holds/);
    await page.locator('#subject-list li', { hasText: '4 samples · model v2' }).waitFor();
    const creates = responses.filter((r) => r.method === 'POST' && new URL(r.url).pathname === '/v1/subjects');
    assert.deepEqual(creates.map((r) => r.status), [201], 'the subject was created once, never refused');
  });

  await step('a second subject, 39, from two walks (the chart ranks two)', async () => {
    const d39 = join(data, 'cmu/subjects/39');
    await page.fill('#enroll-id', '39');
    await page.fill('#enroll-name', 'CMU subject 39');
    await page.fill('#enroll-consent', 'e2e consent 2');
    await page.setInputFiles('#enroll-files', [join(d39, '39.asf'), join(d39, '39_01.amc.gz'), join(d39, '39_02.amc.gz')]);
    await act('#enroll-submit', '#enroll-msg');
    const { text: message, bad } = await settled('#enroll-msg', 240_000);
    assert.ok(!bad, message);
    assert.match(message, /Trained: model v1 of 39/);
  });

  await step('search filters the subject list', async () => {
    await page.fill('#subject-search', 'nobody-here');
    assert.equal(await page.locator('#subject-list li').count(), 0);
    await page.fill('#subject-search', '07');
    assert.equal(await page.locator('#subject-list > li').count(), 1);
  });

  await step('identify an unseen walk of 07: decision and ranked chart', async () => {
    await page.setInputFiles('#identify-files', [join(cmu, '07.asf'), join(cmu, '07_04.amc.gz')]);
    await act('#identify-submit', '#identify-msg');
    const { text: message, bad } = await settled('#identify-msg');
    assert.ok(!bad, `identify failed: ${message}`);
    const decision = await text('#decision');
    log(`    decision: ${decision}`);
    assert.match(decision, /^Match: 07 /);
    assert.ok((await page.locator('#chart rect.bar').count()) >= 1);
    assert.equal(await page.locator('#chart rect.bar.best').count(), 1, 'a match highlights the best bar');
    assert.equal(await page.locator('#chart line.threshold').count(), 1);
    assert.match(await content('#chart .threshold-label'), /^threshold −?\d+\.\d\d$/);
    assert.ok((await page.locator('#chart .axis text').count()) >= 4, 'an axis with tick values and a title');
    assert.match(await content('#chart .axis'), /score.*(0 = fits like anyone|better than anyone)/);
    assert.match(await text('#chart-cap'), /no better than a model of people in general/);
    assert.match(await text('#chart-cap'), /log-likelihood units \(nats\) per frame/);
    // Bars start at 0, and no label is drawn over a bar.
    const overlaps = await page.evaluate(() => {
      const origin = document.querySelector('#chart .origin').getBoundingClientRect();
      const bars = [...document.querySelectorAll('#chart rect.bar')].map((b) => b.getBoundingClientRect());
      const starts = bars.every((b) => Math.abs(b.right - origin.left) < 2 || Math.abs(b.left - origin.left) < 2);
      const texts = [...document.querySelectorAll('#chart text')].map((t) => t.getBoundingClientRect());
      const hit = (a, b) => a.left < b.right && b.left < a.right && a.top < b.bottom && b.top < a.bottom;
      return { starts, overlaps: texts.filter((t) => bars.some((b) => hit(t, b))).length };
    });
    assert.ok(overlaps.starts, 'every bar starts at the score 0');
    log(`    chart: ${await page.locator('#chart').getAttribute('aria-label')}`);
    assert.equal(overlaps.overlaps, 0, 'a label overlaps a bar');
    assert.ok(await inView('#identify-msg'));
  });

  await step('the probe plays in the real view (drawn, and changes between frames)', async () => {
    await page.waitForFunction(() => /probe 07_04.*identified as 07.*frames/.test(document.getElementById('cap-real').textContent)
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
    await act('#generate-submit', '#gen-msg');
    const seen = new Set();
    const deadline = Date.now() + 120_000;
    for (;;) {
      const [state, caption, error] = await Promise.all([
        text('#gen-state'), text('#cap-gen'), page.locator('#gen-msg.bad').isVisible(),
      ]);
      if (/arriving/.test(caption)) seen.add('partial');
      if (error || /^Generated /.test(state) || Date.now() > deadline) break;
      await page.waitForTimeout(50);
    }
    if (await page.locator('#gen-msg.bad').isVisible()) {
      const message = await text('#gen-msg');
      if (/\(501\)/.test(message) && process.env.GK_REQUIRE_GENERATE !== '1') {
        log(`    WARNING: the server does not generate yet: ${message.split('\n')[0]}`);
        return;
      }
      assert.fail(`generate failed: ${message}`);
    }
    generated = true;
    await settled('#gen-msg');
    log(`    ${await text('#gen-state')}${seen.has('partial') ? ' (frames seen while streaming)' : ''}`);
    await assertAnimates('view-gen');
  });
  if (!generated) results[results.length - 1].name += ' — SKIPPED: server answered 501';

  if (generated) await shot('generated.png');
  const docShot = generated ? 'generated.png' : 'identified.png';
  if (process.env.GK_DOC_SHOT) copyFileSync(join(artifacts, docShot), process.env.GK_DOC_SHOT);

  await step('a stranger is Unknown: no bar highlighted, the threshold drawn', async () => {
    await page.setInputFiles('#identify-files', [join(data, 'cmu/subjects/02/02.asf'), join(data, 'cmu/subjects/02/02_01.amc.gz')]);
    await act('#identify-submit', '#identify-msg');
    const { text: message, bad } = await settled('#identify-msg');
    assert.ok(!bad, message);
    log(`    decision: ${await text('#decision')}`);
    assert.match(await text('#decision'), /^Unknown/);
    assert.equal(await page.locator('#chart rect.bar.best').count(), 0);
    assert.equal(await page.locator('#chart line.threshold').count(), 1);
    await page.waitForFunction(() => /probe 02_01.*not identified/.test(document.getElementById('cap-real').textContent));
  });

  await step('generating for 07 shows 07\'s own stored walk as Real, labelled, with the player in view', async () => {
    await page.setViewportSize({ width: 1280, height: 900 });
    await page.selectOption('#gen-subject', '07');
    await act('#generate-submit', '#gen-msg');
    const { text: message, bad } = await settled('#gen-msg', 120_000);
    if (bad && /\(501\)/.test(message) && process.env.GK_REQUIRE_GENERATE !== '1') {
      log(`    WARNING: the server does not generate yet: ${message.split('\n')[0]}`);
      return;
    }
    assert.ok(!bad, message);
    await page.waitForFunction(() => /07's enrolled walk \(sample \w+\).*frames/.test(document.getElementById('cap-real').textContent)
      && !/arriving/.test(document.getElementById('cap-real').textContent));
    assert.match(await text('#cap-gen'), /^Generated walk: in 07's style /);
    assert.match(await text('#cap-real'), /^Real walk: 07's enrolled walk/);
    assert.doesNotMatch(await text('#cap-real'), /02_01|probe/);
    assert.ok(await inView('#view-real') && await inView('#view-gen'), 'both views are in the window at 1280x900');
    await assertAnimates('view-real');
    if (process.env.GK_DOC_IMAGES) {
      mkdirSync(process.env.GK_DOC_IMAGES, { recursive: true });
      await page.locator('#player-card').screenshot({ path: join(process.env.GK_DOC_IMAGES, 'player.png') });
    }
    await page.setViewportSize({ width: 1280, height: 1000 });
  });

  await step('after a reload, a stored walk of 07 can be replayed', async () => {
    await page.reload();
    await settled('#key-msg');
    await page.click('button[aria-label="Stored walks of 07"]');
    const play = page.locator('#subject-list .samples button').first();
    await play.click();
    await page.waitForFunction(() => /07's enrolled walk \(sample \w+\).*frames/.test(document.getElementById('cap-real').textContent)
      && !/arriving/.test(document.getElementById('cap-real').textContent));
    await assertAnimates('view-real');
  });

  await step('the chart reads at 360 px: 11 px text or larger', async () => {
    await page.setInputFiles('#identify-files', [join(cmu, '07.asf'), join(cmu, '07_04.amc.gz')]);
    await act('#identify-submit', '#identify-msg');
    await settled('#identify-msg');
    if (process.env.GK_DOC_IMAGES) {
      await page.locator('#identify-card').screenshot({ path: join(process.env.GK_DOC_IMAGES, 'chart.png') });
    }
    await page.setViewportSize({ width: 360, height: 800 });
    await page.waitForTimeout(300);
    const smallest = await page.evaluate(() => {
      const svg = document.getElementById('chart');
      const scale = svg.getBoundingClientRect().width / svg.viewBox.baseVal.width;
      return Math.min(...[...svg.querySelectorAll('text')].map((t) => parseFloat(getComputedStyle(t).fontSize) * scale));
    });
    assert.ok(smallest >= 11, `chart text is ${smallest.toFixed(1)} px at 360 px`);
    assert.equal(await page.locator('#chart line.threshold').count(), 1);
    await shot('chart-360.png');
    await page.setViewportSize({ width: 1280, height: 1000 });
  });

  await step('a bad AMC file shows the problem with its line', async () => {
    const bad = join(artifacts, 'broken.amc');
    writeFileSync(bad, ':FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nnosuchbone 1 2 3\n');
    await page.setInputFiles('#identify-files', [join(cmu, '07.asf'), bad]);
    await act('#identify-submit', '#identify-msg');
    const { text: message, bad: failed } = await settled('#identify-msg');
    log(`    error: ${message.split('\n')[0]}`);
    assert.ok(failed);
    assert.match(message, /\(422\)/);
    assert.match(message, /line 5/);
    assert.equal((message.match(/line \d+/g) || []).length, 1, 'the location is printed once');
    await shot('bad-file.png');
  });

  await step('at 360 px, a frame number spelt as a word: the error is in the Identify card, in view', async () => {
    await page.setViewportSize({ width: 360, height: 800 });
    const lines = gunzipSync(readFileSync(join(cmu, '07_04.amc.gz'))).toString('latin1').split('\n');
    const at = lines.findIndex((l, i) => i > 40 && /^\d+\s*$/.test(l));
    lines[at] = 'hundred';
    const bad = join(artifacts, 'word-for-frame.amc');
    writeFileSync(bad, lines.join('\n'));
    await page.setInputFiles('#identify-files', [join(cmu, '07.asf'), bad]);
    await page.locator('#identify-submit').scrollIntoViewIfNeeded();
    await act('#identify-submit', '#identify-msg');
    const { text: message, bad: failed } = await settled('#identify-msg');
    log(`    error: ${message.split('\n')[0]}`);
    assert.ok(failed);
    assert.match(message, /expected a frame number or a bone line/);
    assert.match(message, new RegExp(`line ${at + 1}\\b`));
    assert.equal((message.match(/line \d+/g) || []).length, 1, 'the location is printed once');
    assert.ok(await inView('#identify-msg'), 'the error is in the window');
    assert.ok(await page.evaluate(() => document.getElementById('identify-card').contains(document.getElementById('identify-msg'))));
    await shot('bad-file-360.png');
    await page.setViewportSize({ width: 1280, height: 1000 });
  });

  await step('readable at 360 px: no horizontal scrolling', async () => {
    await page.setViewportSize({ width: 360, height: 800 });
    await page.waitForTimeout(200);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert.ok(overflow <= 0, `the page is ${overflow} px wider than 360 px`);
    await shot('narrow-360.png');
    await page.setViewportSize({ width: 1280, height: 1000 });
  });

  await step('delete subjects 07 and 39', async () => {
    await page.fill('#subject-search', '');
    await page.click('button[aria-label="Delete subject 07"]');
    const { text: message } = await settled('#subjects-msg');
    assert.match(message, /Erased 07/);
    await page.click('button[aria-label="Delete subject 39"]');
    await page.waitForFunction(() => /Erased 39/.test(document.getElementById('subjects-msg').textContent));
    assert.equal(await page.locator('#subject-list > li').count(), 0);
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
