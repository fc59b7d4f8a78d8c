// The console: API key, subjects, enroll + training job, identify with a ranked chart,
// streamed generation, and the player.

import { ApiError, apiKey, call, describeProblem, readNdjson, request, setApiKey, walkForm } from './api.js';
import { Player, Walk } from './player.js';
import { drawChart } from './chart.js';

const $ = (id) => document.getElementById(id);
const files = { enroll: [], identify: [] };
/** Walk files the console has seen per subject (kept in memory only), for the "real" view. */
const realWalks = new Map();
let subjects = [];

function status(text) {
  $('status').textContent = text;
}

function showError(error) {
  const box = $('error');
  box.textContent = error instanceof ApiError ? error.message : describeProblem({ title: 'Error', detail: String(error.message || error) });
  box.hidden = false;
}

function clearError() {
  $('error').hidden = true;
  $('error').textContent = '';
}

/** Runs `task` with `button` disabled; errors go to the alert region. */
async function busy(button, task) {
  button.disabled = true;
  clearError();
  try {
    await task();
  } catch (error) {
    showError(error);
    status('Failed.');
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
  status(key ? 'Key kept for this tab.' : 'No key.');
  if (key) refreshSubjects();
});

$('key-forget').addEventListener('click', () => {
  setApiKey('');
  $('api-key').placeholder = 'gk_…';
  subjects = [];
  renderSubjects();
  status('Key forgotten.');
});

// --- Subjects ----------------------------------------------------------------------------------

async function refreshSubjects() {
  await busy($('subjects-refresh'), async () => {
    needKey();
    const list = $('subject-list');
    list.setAttribute('aria-busy', 'true');
    const all = [];
    let cursor = null;
    do {
      const query = new URLSearchParams({ limit: '100' });
      if (cursor) query.set('cursor', cursor);
      const page = await call(`/v1/subjects?${query}`);
      all.push(...page.subjects);
      cursor = page.next_cursor;
    } while (cursor && all.length < 2000);
    subjects = all;
    list.setAttribute('aria-busy', 'false');
    renderSubjects();
    status(`${subjects.length} subject${subjects.length === 1 ? '' : 's'}.`);
  });
}

function renderSubjects() {
  const needle = $('subject-search').value.trim().toLowerCase();
  const list = $('subject-list');
  list.replaceChildren();
  const shown = subjects.filter((s) => !needle || s.id.toLowerCase().includes(needle) || s.display_name.toLowerCase().includes(needle));
  for (const s of shown) {
    const li = document.createElement('li');
    const text = document.createElement('span');
    const name = document.createElement('strong');
    name.textContent = s.id;
    const meta = document.createElement('span');
    meta.className = 'meta';
    meta.textContent = ` ${s.display_name} · ${s.samples} sample${s.samples === 1 ? '' : 's'} · ${s.active_version ? `model v${s.active_version}` : 'untrained'}`;
    text.append(name, meta);
    const del = document.createElement('button');
    del.type = 'button';
    del.textContent = 'Delete';
    del.setAttribute('aria-label', `Delete subject ${s.id}`);
    del.addEventListener('click', () => deleteSubject(s.id, del));
    li.append(text, del);
    list.append(li);
  }
  $('subjects-empty').hidden = shown.length > 0;
  const select = $('gen-subject');
  const chosen = select.value;
  select.replaceChildren();
  for (const s of subjects.filter((x) => x.active_version)) {
    const option = document.createElement('option');
    option.value = s.id;
    option.textContent = `${s.id} (v${s.active_version})`;
    select.append(option);
  }
  if ([...select.options].some((o) => o.value === chosen)) select.value = chosen;
}

async function deleteSubject(id, button) {
  if (!window.confirm(`Erase subject ${id}: its samples, every model version and pending jobs?`)) return;
  await busy(button, async () => {
    const erased = await call(`/v1/subjects/${encodeURIComponent(id)}`, { method: 'DELETE' });
    realWalks.delete(id);
    await refreshSubjects();
    status(`Erased ${id}: ${erased.samples} samples, ${erased.model_versions} model versions, ${erased.jobs} jobs.`);
  });
}

$('subject-search').addEventListener('input', renderSubjects);
$('subjects-refresh').addEventListener('click', refreshSubjects);

// --- Drop zones --------------------------------------------------------------------------------

function bindDrop(kind) {
  const input = $(`${kind}-files`);
  const zone = input.closest('.drop');
  const list = $(`${kind}-file-list`);
  const set = (chosen) => {
    files[kind] = [...chosen];
    list.replaceChildren(...files[kind].map((f) => {
      const li = document.createElement('li');
      li.textContent = `${f.name} (${Math.ceil(f.size / 1024)} KiB)`;
      return li;
    }));
  };
  input.addEventListener('change', () => set(input.files));
  zone.addEventListener('dragover', (e) => { e.preventDefault(); zone.classList.add('over'); });
  zone.addEventListener('dragleave', () => zone.classList.remove('over'));
  zone.addEventListener('drop', (e) => {
    e.preventDefault();
    zone.classList.remove('over');
    set(e.dataTransfer.files);
  });
}
bindDrop('enroll');
bindDrop('identify');

// --- Enroll ------------------------------------------------------------------------------------

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

$('enroll-form').addEventListener('submit', (e) => {
  e.preventDefault();
  busy($('enroll-submit'), enroll);
});

async function enroll() {
  needKey();
  const id = $('enroll-id').value.trim();
  const chosen = files.enroll;
  if (!chosen.some((f) => !/\.asf(\.gz)?$/i.test(f.name))) {
    throw new ApiError({ title: 'No walk chosen', detail: 'choose or drop at least one AMC file (and the ASF unless the subject has one)' }, 0);
  }
  status(`Enrolling ${id}…`);
  try {
    await call('/v1/subjects', {
      method: 'POST',
      json: { id, display_name: $('enroll-name').value.trim(), consent_ref: $('enroll-consent').value.trim() },
    });
  } catch (error) {
    if (!(error instanceof ApiError && error.status === 409)) throw error;
    status(`${id} exists; adding samples.`);
  }
  const { form, asf, amc } = walkForm(chosen);
  status(`Uploading ${chosen.length} file${chosen.length === 1 ? '' : 's'}…`);
  const results = $('upload-results');
  results.replaceChildren();
  const upload = await call(`/v1/subjects/${encodeURIComponent(id)}/samples`, { method: 'POST', form });
  for (const s of upload.samples) {
    const li = document.createElement('li');
    li.textContent = `${s.file_name || s.id}: stored, ${s.frames} frames${s.quality.warnings.length ? ` (${s.quality.warnings.join('; ')})` : ''}`;
    results.append(li);
  }
  for (const r of upload.rejected) {
    const li = document.createElement('li');
    li.className = 'bad';
    li.textContent = `${r.file_name}: ${describeProblem(r.problem)}`;
    results.append(li);
  }
  if (asf && amc.length) realWalks.set(id, { asf, amc: amc[0] });
  status('Training…');
  const job = await (await request(`/v1/subjects/${encodeURIComponent(id)}/train`, { method: 'POST' })).json();
  await followJob(job);
  await refreshSubjects();
  if (asf && amc.length) await showPositions('real', asf, amc[0], `${id}: ${amc[0].name}`);
}

async function followJob(first) {
  let job = first;
  const bar = $('train-progress');
  const label = $('train-state');
  for (;;) {
    bar.value = job.progress || 0;
    label.textContent = `${job.state} ${Math.round((job.progress || 0) * 100)} %`;
    if (job.state === 'succeeded') {
      status(`Trained: model v${job.model_version} of ${job.subject_id} is active.`);
      return job;
    }
    if (job.state === 'failed' || job.state === 'cancelled') {
      throw new ApiError({ title: `Training ${job.state}`, detail: job.error || 'no reason given' }, 0);
    }
    await sleep(1000);
    job = await call(`/v1/jobs/${encodeURIComponent(job.id)}`);
  }
}

// --- Identify ----------------------------------------------------------------------------------

$('identify-form').addEventListener('submit', (e) => {
  e.preventDefault();
  busy($('identify-submit'), identify);
});

async function identify() {
  needKey();
  const { form, asf, amc } = walkForm(files.identify);
  if (!asf || amc.length !== 1) {
    throw new ApiError({ title: 'Choose one walk', detail: 'identify needs exactly one ASF and one AMC file' }, 0);
  }
  status('Identifying…');
  const decision = $('decision');
  decision.textContent = '';
  decision.className = 'decision';
  $('chart').replaceChildren();
  $('candidates').replaceChildren();
  const r = await call('/v1/identify?top_k=10', { method: 'POST', form });
  const reason = { below_threshold: 'no subject scored above the threshold', quality: 'the walk failed the quality gate', empty_gallery: 'no subject has a model yet' };
  if (r.decision === 'match') {
    decision.textContent = `Match: ${r.subject_id} (score ${r.candidates[0].score.toFixed(2)}, threshold ${r.threshold.toFixed(2)})`;
    decision.classList.add('match');
  } else {
    decision.textContent = `Unknown: ${reason[r.reason] || r.reason}${r.quality.issues.length ? ` — ${r.quality.issues.join('; ')}` : ''}`;
    decision.classList.add('unknown');
  }
  drawChart($('chart'), r.candidates, r.threshold);
  $('candidates').replaceChildren(...r.candidates.map((c) => {
    const li = document.createElement('li');
    li.textContent = `${c.subject_id} (v${c.model_version}): score ${c.score.toFixed(2)}, ${c.log_likelihood_per_frame.toFixed(2)} nats/frame`;
    return li;
  }));
  status(`Decision: ${r.decision}.`);
  await showPositions('real', asf, amc[0], `probe ${amc[0].name}`);
}

// --- Positions and generation ------------------------------------------------------------------

async function showPositions(label, asf, amc, name) {
  const form = new FormData();
  form.append('asf', asf, asf.name);
  form.append('amc', amc, amc.name);
  const response = await request('/v1/positions', { method: 'POST', form, accept: 'application/x-ndjson' });
  let walk = null;
  await readNdjson(response, {
    onHeader: (h) => { walk = new Walk(h, name); player.show(label, walk); },
    onFrame: (f) => { walk.push(f); player.changed(label); },
  });
  walk.done = true;
  player.changed(label);
}

$('generate-form').addEventListener('submit', (e) => {
  e.preventDefault();
  busy($('generate-submit'), generate);
});

async function generate() {
  needKey();
  const id = $('gen-subject').value;
  if (!id) throw new ApiError({ title: 'No trained subject', detail: 'enroll and train a subject first, then refresh the list' }, 0);
  const body = {
    cycles: Number($('gen-cycles').value),
    seed: Number($('gen-seed').value),
    method: $('gen-method').value,
    format: 'ndjson',
  };
  const state = $('gen-state');
  state.textContent = 'Generating…';
  let response;
  try {
    response = await request(`/v1/subjects/${encodeURIComponent(id)}/generate`, {
      method: 'POST', json: body, accept: 'application/x-ndjson',
    });
  } catch (error) {
    state.textContent = 'Generation failed (see the message above).';
    throw error;
  }
  let walk = null;
  let announced = 0;
  await readNdjson(response, {
    onHeader: (h) => {
      walk = new Walk(h, `${id}, ${body.cycles} cycles, seed ${body.seed}, ${body.method}`);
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
  state.textContent = `Generated ${walk.frames.length} frames (${walk.duration.toFixed(1)} s).`;
  status('Generation finished.');
  const real = realWalks.get(id);
  const showing = player.views.find((v) => v.label === 'real').walk;
  if (real && !showing) await showPositions('real', real.asf, real.amc, `${id}: ${real.amc.name}`);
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

if (apiKey()) {
  $('api-key').placeholder = 'key in use (hidden)';
  refreshSubjects();
} else {
  status('Enter an API key to begin.');
}
