// The console: API key, subjects and their stored walks, enroll + training job, identify with a
// ranked chart, streamed generation, and the player. Every result and error is shown in the card
// that caused it; the page-level live regions repeat them for screen readers.

import { ApiError, apiKey, call, describeProblem, readNdjson, request, setApiKey, walkForm } from './api.js';
import { Player, Walk } from './player.js';
import { drawChart, redrawChart, scoreText } from './chart.js';

const $ = (id) => document.getElementById(id);
const files = { enroll: [], identify: [] };
let subjects = [];

const plural = (n, word) => `${n} ${word}${n === 1 ? '' : 's'}`;

/** Shows `text` in the message box `box` (`info` while working, then `ok`, `result` or `bad`),
 * scrolled into view, and
 * repeats it in the page-level live region. */
function say(box, text, kind = 'info') {
  const node = $(box);
  node.textContent = text;
  node.className = `msg ${kind}`;
  node.hidden = false;
  if (kind === 'bad') {
    $('error').textContent = text;
  } else {
    $('status').textContent = text;
  }
  reveal(node);
}

function unsay(box) {
  $(box).hidden = true;
  $(box).textContent = '';
}

/** Scrolls `node` into view when any of it is outside the window. */
function reveal(node) {
  const r = node.getBoundingClientRect();
  if (r.top < 0 || r.bottom > window.innerHeight) node.scrollIntoView({ block: 'nearest', behavior: 'instant' });
}

function errorText(error) {
  return error instanceof ApiError ? error.message : describeProblem({ title: 'Error', detail: String(error.message || error) });
}

/** Runs `task` with `button` disabled; an error goes to the message box `box`. */
async function busy(button, box, task) {
  button.disabled = true;
  $('error').textContent = '';
  try {
    await task();
  } catch (error) {
    say(box, errorText(error), 'bad');
  } finally {
    button.disabled = false;
  }
}

function needKey() {
  if (!apiKey()) throw new ApiError({ title: 'No API key', detail: 'enter an API key at the top of the page first' }, 0);
}

// --- API key -----------------------------------------------------------------------------------

$('key-form').addEventListener('submit', (e) => {
  e.preventDefault();
  const key = $('api-key').value.trim();
  setApiKey(key);
  $('api-key').value = '';
  $('api-key').placeholder = key ? 'key in use (hidden)' : 'gk_…';
  if (key) {
    checkKey();
  } else {
    say('key-msg', 'No key.', 'info');
  }
});

/** Loads the subjects with the new key: the key's own message says whether it works. */
async function checkKey() {
  await busy($('key-form').querySelector('button[type=submit]'), 'key-msg', async () => {
    await loadSubjects();
    say('key-msg', `Key in use for this tab. ${plural(subjects.length, 'subject')}.`, 'ok');
  });
}

$('key-forget').addEventListener('click', () => {
  setApiKey('');
  $('api-key').placeholder = 'gk_…';
  subjects = [];
  renderSubjects();
  say('key-msg', 'Key forgotten.', 'info');
});

// --- Subjects ----------------------------------------------------------------------------------

async function loadSubjects() {
  needKey();
  const list = $('subject-list');
  list.setAttribute('aria-busy', 'true');
  const all = [];
  let cursor = null;
  try {
    do {
      const query = new URLSearchParams({ limit: '100' });
      if (cursor) query.set('cursor', cursor);
      const page = await call(`/v1/subjects?${query}`);
      all.push(...page.subjects);
      cursor = page.next_cursor;
    } while (cursor && all.length < 2000);
  } finally {
    list.setAttribute('aria-busy', 'false');
  }
  subjects = all;
  renderSubjects();
}

async function refreshSubjects() {
  await busy($('subjects-refresh'), 'subjects-msg', async () => {
    await loadSubjects();
    say('subjects-msg', `${plural(subjects.length, 'subject')}.`, 'info');
  });
}

function renderSubjects() {
  const needle = $('subject-search').value.trim().toLowerCase();
  const list = $('subject-list');
  list.replaceChildren();
  const shown = subjects.filter((s) => !needle || s.id.toLowerCase().includes(needle) || s.display_name.toLowerCase().includes(needle));
  for (const s of shown) {
    const li = document.createElement('li');
    li.dataset.subject = s.id;
    const text = document.createElement('span');
    const name = document.createElement('strong');
    name.textContent = s.id;
    const meta = document.createElement('span');
    meta.className = 'meta';
    meta.textContent = ` ${s.display_name} · ${plural(s.samples, 'sample')} · ${s.active_version ? `model v${s.active_version}` : 'untrained'}`;
    text.append(name, meta);
    const actions = document.createElement('span');
    actions.className = 'actions';
    const walks = document.createElement('button');
    walks.type = 'button';
    walks.textContent = 'Walks';
    walks.setAttribute('aria-label', `Stored walks of ${s.id}`);
    walks.setAttribute('aria-expanded', 'false');
    walks.addEventListener('click', () => toggleSamples(s.id, li, walks));
    const del = document.createElement('button');
    del.type = 'button';
    del.textContent = 'Delete';
    del.setAttribute('aria-label', `Delete subject ${s.id}`);
    del.addEventListener('click', () => deleteSubject(s.id, del));
    actions.append(walks, del);
    li.append(text, actions);
    list.append(li);
  }
  $('subjects-empty').hidden = shown.length > 0;
  const select = $('gen-subject');
  const chosen = select.value;
  select.replaceChildren();
  const trained = subjects.filter((x) => x.active_version);
  for (const s of trained) {
    const option = document.createElement('option');
    option.value = s.id;
    option.textContent = `${s.id} (v${s.active_version})`;
    select.append(option);
  }
  if (!trained.length) {
    const option = document.createElement('option');
    option.value = '';
    option.textContent = 'none trained yet';
    select.append(option);
  }
  $('gen-hint').hidden = trained.length > 0;
  if ([...select.options].some((o) => o.value === chosen)) select.value = chosen;
}

/** Shows or hides the stored samples of a subject, each with a Play button. */
async function toggleSamples(id, li, button) {
  const open = li.querySelector('.samples');
  if (open) {
    open.remove();
    button.setAttribute('aria-expanded', 'false');
    return;
  }
  await busy(button, 'subjects-msg', async () => {
    const { samples } = await call(`/v1/subjects/${encodeURIComponent(id)}/samples`);
    const list = document.createElement('ul');
    list.className = 'samples';
    for (const sample of samples) {
      const item = document.createElement('li');
      const play = document.createElement('button');
      play.type = 'button';
      play.textContent = 'Play';
      play.setAttribute('aria-label', `Play stored walk ${sample.id} of ${id}`);
      play.addEventListener('click', () => busy(play, 'subjects-msg', async () => {
        await showStored(id, sample);
        $('player-card').scrollIntoView({ block: 'start', behavior: 'instant' });
      }));
      item.append(`sample ${sample.id} · ${sample.frames} frames `, play);
      list.append(item);
    }
    if (!samples.length) list.append(Object.assign(document.createElement('li'), { textContent: 'No stored walks.' }));
    li.append(list);
    button.setAttribute('aria-expanded', 'true');
  });
}

async function deleteSubject(id, button) {
  if (!window.confirm(`Erase subject ${id}: its samples, every model version and pending jobs?`)) return;
  await busy(button, 'subjects-msg', async () => {
    const erased = await call(`/v1/subjects/${encodeURIComponent(id)}`, { method: 'DELETE' });
    await loadSubjects();
    say('subjects-msg', `Erased ${id}: ${plural(erased.samples, 'sample')}, ${plural(erased.model_versions, 'model version')}, ${plural(erased.jobs, 'job')}.`, 'ok');
  });
}

$('subject-search').addEventListener('input', renderSubjects);
$('subjects-refresh').addEventListener('click', refreshSubjects);

// --- Drop zones --------------------------------------------------------------------------------

function bindDrop(kind) {
  const input = $(`${kind}-files`);
  const zone = input.closest('.drop');
  const list = $(`${kind}-file-list`);
  const show = () => {
    files[kind] = [...input.files];
    list.replaceChildren(...files[kind].map((f) => {
      const li = document.createElement('li');
      li.textContent = `${f.name} (${Math.ceil(f.size / 1024)} KiB)`;
      return li;
    }));
  };
  input.addEventListener('change', show);
  zone.addEventListener('dragover', (e) => { e.preventDefault(); zone.classList.add('over'); });
  zone.addEventListener('dragleave', () => zone.classList.remove('over'));
  zone.addEventListener('drop', (e) => {
    e.preventDefault();
    zone.classList.remove('over');
    // The dropped files become the input's own, so it shows them as chosen.
    input.files = e.dataTransfer.files;
    show();
  });
  return () => {
    input.value = '';
    show();
  };
}
const clearEnrollFiles = bindDrop('enroll');
bindDrop('identify');

// --- Enroll ------------------------------------------------------------------------------------

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

$('enroll-form').addEventListener('submit', (e) => {
  e.preventDefault();
  busy($('enroll-submit'), 'enroll-msg', enroll);
});

async function enroll() {
  needKey();
  const id = $('enroll-id').value.trim();
  const chosen = files.enroll;
  if (!chosen.some((f) => !/\.asf(\.gz)?$/i.test(f.name))) {
    throw new ApiError({ title: 'No walk chosen', detail: 'choose or drop at least one AMC file (and the ASF unless the subject has one)' }, 0);
  }
  unsay('enroll-msg');
  $('upload-results').replaceChildren();
  // A subject the page knows is not created again (that would only be refused).
  if (!subjects.some((s) => s.id === id)) {
    const displayName = $('enroll-name').value.trim();
    const consentRef = $('enroll-consent').value.trim();
    if (!displayName || !consentRef) {
      throw new ApiError({ title: `${id} is a new subject`, detail: 'enter its display name and consent reference to create it' }, 0);
    }
    say('enroll-msg', `Creating subject ${id}…`);
    try {
      await call('/v1/subjects', {
        method: 'POST',
        json: { id, display_name: displayName, consent_ref: consentRef },
      });
    } catch (error) {
      if (!(error instanceof ApiError && error.status === 409)) throw error;
    }
  }
  const { form } = walkForm(chosen);
  say('enroll-msg', `Uploading ${plural(chosen.length, 'file')} for ${id}…`);
  const results = $('upload-results');
  let upload;
  try {
    upload = await call(`/v1/subjects/${encodeURIComponent(id)}/samples`, { method: 'POST', form });
  } catch (error) {
    if (error instanceof ApiError && error.problem && error.problem.code === 'duplicate-walk') {
      clearEnrollFiles();
      await loadSubjects();
      throw new ApiError({ ...error.problem, title: `Nothing stored: ${id} already holds ${chosen.length > 2 ? 'these walks' : 'this walk'}` }, error.status);
    }
    throw error;
  }
  for (const s of upload.samples) {
    const li = document.createElement('li');
    li.textContent = `${s.file_name || s.id}: stored as sample ${s.id}, ${s.frames} frames${s.quality.warnings.length ? ` (${s.quality.warnings.join('; ')})` : ''}`;
    results.append(li);
  }
  for (const r of upload.rejected) {
    const li = document.createElement('li');
    li.className = 'bad';
    li.textContent = `${r.file_name}: ${describeProblem(r.problem)}`;
    results.append(li);
  }
  // The files are stored: the form is cleared so that a second press cannot store them again.
  $('enroll-form').reset();
  clearEnrollFiles();
  const duplicates = upload.rejected.filter((r) => r.problem && r.problem.code === 'duplicate-walk').length;
  say('enroll-msg', `Stored ${plural(upload.samples.length, 'walk')} for ${id}${duplicates ? ` (${plural(duplicates, 'walk')} it already held not stored again)` : ''}. Training…`);
  const job = await (await request(`/v1/subjects/${encodeURIComponent(id)}/train`, { method: 'POST' })).json();
  const done = await followJob(job);
  await loadSubjects();
  await showOutcome(done);
  say('enroll-msg', `Trained: model v${done.model_version} of ${done.subject_id} is active (${plural(upload.samples.length, 'new walk')}).`, 'ok');
}

/** Follows a training job, listing the steps it went through as they are seen. */
async function followJob(first) {
  let job = first;
  const bar = $('train-progress');
  const label = $('train-state');
  const steps = [];
  const started = Date.now();
  $('train-outcome').hidden = true;
  for (;;) {
    const percent = Math.round((job.progress || 0) * 100);
    bar.value = job.progress || 0;
    label.textContent = `${job.state} ${percent} %`;
    const step = `${job.state} ${percent} %`;
    if (steps[steps.length - 1] !== step) steps.push(step);
    $('train-steps').textContent = `Steps seen: ${steps.join(' → ')} (${((Date.now() - started) / 1000).toFixed(1)} s)`;
    if (job.state === 'succeeded') return job;
    if (job.state === 'failed' || job.state === 'cancelled') {
      throw new ApiError({ title: `Training ${job.state}`, detail: job.error || 'no reason given' }, 0);
    }
    await sleep(200);
    job = await call(`/v1/jobs/${encodeURIComponent(job.id)}`);
  }
}

/** The outcome of a training, kept in the Enroll card: the version, its fit, any warnings. */
async function showOutcome(job) {
  const model = await call(`/v1/subjects/${encodeURIComponent(job.subject_id)}/models/${job.model_version}`);
  const box = $('train-outcome');
  box.replaceChildren();
  const head = document.createElement('strong');
  head.textContent = `Model v${model.version} of ${model.subject_id}, trained on ${plural(model.sample_ids.length, 'walk')}.`;
  box.append(head);
  const fit = model.fit_report || {};
  const lines = [];
  if (Number.isFinite(fit.iterations)) {
    const restarts = Array.isArray(fit.restarts) ? `, best of ${plural(fit.restarts.length, 'restart')}` : '';
    const time = Number.isFinite(fit.elapsed_ms) ? ` in ${(fit.elapsed_ms / 1000).toFixed(2)} s` : '';
    lines.push(`Fit: ${plural(fit.iterations, 'EM iteration')}${time}${restarts}${fit.converged === false ? ' (stopped before converging)' : ', converged'}.`);
  }
  const enrollment = model.enrollment || job.enrollment;
  const warnings = (enrollment && Array.isArray(enrollment.warnings)) ? enrollment.warnings : [];
  const list = document.createElement('ul');
  for (const text of lines) list.append(Object.assign(document.createElement('li'), { textContent: text }));
  for (const w of warnings) {
    const li = document.createElement('li');
    li.className = 'warn';
    li.textContent = `Warning${w.code ? ` (${w.code})` : ''}: ${w.message}${w.sample ? ` [sample ${w.sample}]` : ''}`;
    list.append(li);
  }
  if (list.children.length) box.append(list);
  box.hidden = false;
}

// --- Identify ----------------------------------------------------------------------------------

$('identify-form').addEventListener('submit', (e) => {
  e.preventDefault();
  busy($('identify-submit'), 'identify-msg', identify);
});

async function identify() {
  needKey();
  const { form, asf, amc } = walkForm(files.identify);
  if (!asf || amc.length !== 1) {
    throw new ApiError({ title: 'Choose one walk', detail: 'identify needs exactly one ASF and one AMC file' }, 0);
  }
  const decision = $('decision');
  decision.textContent = '';
  decision.className = 'decision';
  $('chart').replaceChildren();
  delete $('chart').__chart;
  $('candidates').replaceChildren();
  say('identify-msg', `Identifying ${amc[0].name}…`);
  // The background-model ratio (the service's default), asked by name so that the chart's words
  // always describe the numbers.
  const r = await call('/v1/identify?top_k=10&normalisation=ubm', { method: 'POST', form });
  const reason = { below_threshold: 'no subject scored above the threshold', quality: 'the walk failed the quality gate', empty_gallery: 'no subject has a model yet' };
  let verdict;
  if (r.decision === 'match') {
    verdict = `Match: ${r.subject_id} (score ${scoreText(r.candidates[0].score)}, threshold ${scoreText(r.threshold)})`;
    decision.classList.add('match');
  } else {
    verdict = `Unknown: ${reason[r.reason] || r.reason}${r.quality.issues.length ? ` — ${r.quality.issues.join('; ')}` : ''}`;
    decision.classList.add('unknown');
  }
  decision.textContent = verdict;
  drawChart($('chart'), r.candidates, r.threshold, r.decision);
  $('candidates').replaceChildren(...r.candidates.map((c) => {
    const li = document.createElement('li');
    const gap = c.score - r.threshold;
    li.textContent = `${c.subject_id} (model v${c.model_version}): score ${scoreText(c.score)}, ${Math.abs(gap).toFixed(2)} ${gap >= 0 ? 'above' : 'below'} the threshold; `
      + `raw fit ${scoreText(c.log_likelihood_per_frame)} nats per frame (a log-likelihood, comparable only within this walk)`;
    return li;
  }));
  // An unknown walk is a finished answer too, in neutral colours (`result`).
  const scored = `${amc[0].name} scored against ${plural(r.candidates.length, 'subject')}: ${verdict}`;
  say('identify-msg', scored, r.decision === 'match' ? 'ok' : 'result');
  const who = r.decision === 'match' ? `identified as ${r.subject_id}` : 'not identified';
  await showUploaded(asf, amc[0], `probe ${amc[0].name}, ${who}`);
}

window.addEventListener('resize', () => redrawChart($('chart')));

// --- Positions and generation ------------------------------------------------------------------

/** Streams a positions answer into the real view, as walk `name`. */
async function showPositions(response, name) {
  let walk = null;
  await readNdjson(response, {
    onHeader: (h) => { walk = new Walk(h, name); player.show('real', walk); },
    onFrame: (f) => { walk.push(f); player.changed('real'); },
  });
  walk.done = true;
  player.changed('real');
}

/** An uploaded walk in the real view (nothing stored). */
async function showUploaded(asf, amc, name) {
  const form = new FormData();
  form.append('asf', asf, asf.name);
  form.append('amc', amc, amc.name);
  const response = await request('/v1/positions', { method: 'POST', form, accept: 'application/x-ndjson' });
  await showPositions(response, name);
}

/** A stored sample of subject `id` in the real view. */
async function showStored(id, sample) {
  const path = `/v1/subjects/${encodeURIComponent(id)}/samples/${encodeURIComponent(sample.id)}/positions`;
  const response = await request(path, { accept: 'application/x-ndjson' });
  await showPositions(response, `${id}'s enrolled walk (sample ${sample.id})`);
}

$('generate-form').addEventListener('submit', (e) => {
  e.preventDefault();
  busy($('generate-submit'), 'gen-msg', generate);
});

async function generate() {
  needKey();
  const id = $('gen-subject').value;
  if (!id) throw new ApiError({ title: 'No trained subject', detail: 'enroll and train a subject first (Enroll card)' }, 0);
  const body = {
    cycles: Number($('gen-cycles').value),
    seed: Number($('gen-seed').value),
    method: $('gen-method').value,
    format: 'ndjson',
  };
  const state = $('gen-state');
  unsay('gen-msg');
  state.textContent = 'Generating…';
  let response;
  try {
    response = await request(`/v1/subjects/${encodeURIComponent(id)}/generate`, {
      method: 'POST', json: body, accept: 'application/x-ndjson',
    });
  } catch (error) {
    state.textContent = '';
    throw error;
  }
  $('player-card').scrollIntoView({ block: 'start', behavior: 'instant' });
  let walk = null;
  let announced = 0;
  await readNdjson(response, {
    onHeader: (h) => {
      walk = new Walk(h, `in ${id}'s style (${body.cycles} cycles, seed ${body.seed}, ${body.method})`);
      player.show('gen', walk);
      player.play();
    },
    onFrame: (f) => {
      walk.push(f);
      player.changed('gen');
      if (walk.frames.length - announced >= 120) {
        announced = walk.frames.length;
        state.textContent = `Streaming: ${walk.frames.length} frames so far…`;
      }
    },
  });
  walk.done = true;
  player.changed('gen');
  state.textContent = `Generated ${walk.frames.length} frames (${walk.duration.toFixed(1)} s) for ${id}.`;
  // Beside it, the subject's own enrolled walk: never someone else's.
  const { samples } = await call(`/v1/subjects/${encodeURIComponent(id)}/samples`);
  if (samples.length) await showStored(id, samples[0]);
  say('gen-msg', `Generated for ${id}; the player shows it beside ${samples.length ? `${id}'s enrolled walk` : 'no real walk (none stored)'}.`, 'ok');
  $('player-card').scrollIntoView({ block: 'start', behavior: 'instant' });
}

// --- Start -------------------------------------------------------------------------------------

const player = new Player({
  views: [
    { canvas: $('view-real'), caption: $('cap-real'), label: 'real' },
    { canvas: $('view-gen'), caption: $('cap-gen'), label: 'gen' },
  ],
  play: $('play'),
  scrub: $('scrub'),
  time: $('time'),
  speed: $('speed'),
  reset: $('view-reset'),
});
window.gaitkeeperPlayer = player;
renderSubjects();

if (apiKey()) {
  $('api-key').placeholder = 'key in use (hidden)';
  checkKey();
} else {
  say('key-msg', 'Enter an API key to begin (a first start of the service prints one).');
}
