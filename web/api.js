// The API client: Bearer key from sessionStorage, problem+json errors, NDJSON streams.

const KEY = 'gaitkeeper.api-key';

/** The key of this tab, or ''. */
export function apiKey() {
  return sessionStorage.getItem(KEY) || '';
}

/** Keeps `key` for this tab (empty forgets it). */
export function setApiKey(key) {
  if (key) sessionStorage.setItem(KEY, key);
  else sessionStorage.removeItem(KEY);
}

/** An error answer of the API, carrying its problem document. */
export class ApiError extends Error {
  constructor(problem, status) {
    super(describeProblem(problem));
    this.problem = problem;
    this.status = status;
  }
}

/** One readable sentence for a problem document: title, detail, and where an upload is at fault. */
export function describeProblem(p) {
  if (!p || typeof p !== 'object') return String(p);
  let text = p.title || 'Request failed';
  if (p.status) text += ` (${p.status})`;
  if (p.detail) text += `: ${p.detail}`;
  const where = [];
  if (p.field) where.push(`part “${p.field}”`);
  if (p.line) where.push(`line ${p.line}`);
  if (p.column) where.push(`column ${p.column}`);
  if (where.length) text += ` [${where.join(', ')}]`;
  if (p.code) text += ` (code ${p.code})`;
  if (p.required_scope) text += ` — the key needs the “${p.required_scope}” scope`;
  if (p.retry_after_s) text += ` — retry in ${p.retry_after_s} s`;
  if (p.request_id) text += `\nRequest id: ${p.request_id}`;
  return text;
}

async function problemOf(response) {
  const type = response.headers.get('content-type') || '';
  try {
    if (type.includes('json')) return await response.json();
    const text = await response.text();
    return { title: response.statusText || 'Request failed', status: response.status, detail: text.slice(0, 300) };
  } catch {
    return { title: 'Request failed', status: response.status };
  }
}

/**
 * Calls the API. `json` sends a JSON body; `form` a FormData; returns the Response (ok) or throws
 * ApiError with the problem document.
 */
export async function request(path, { method = 'GET', json, form, accept } = {}) {
  const headers = {};
  const key = apiKey();
  if (key) headers.Authorization = `Bearer ${key}`;
  if (accept) headers.Accept = accept;
  let body;
  if (json !== undefined) {
    headers['Content-Type'] = 'application/json';
    body = JSON.stringify(json);
  } else if (form) {
    body = form;
  }
  let response;
  try {
    response = await fetch(path, { method, headers, body, cache: 'no-store', credentials: 'omit' });
  } catch (error) {
    throw new ApiError({ title: 'Network error', detail: `the server could not be reached (${error.message})` }, 0);
  }
  if (!response.ok) throw new ApiError(await problemOf(response), response.status);
  return response;
}

/** GET/POST returning parsed JSON. */
export async function call(path, options) {
  const response = await request(path, options);
  if (response.status === 204) return null;
  return response.json();
}

/**
 * Reads an NDJSON body as it arrives: calls `onHeader(object)` for the first line and
 * `onFrame(array)` for every later line. A non-array object after the header is an error that
 * travelled inside the stream; it is thrown as ApiError.
 */
export async function readNdjson(response, { onHeader, onFrame }) {
  const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
  let buffer = '';
  let seenHeader = false;
  const take = (line) => {
    line = line.trim();
    if (!line || line.startsWith('#') || line.startsWith(':')) return;
    const value = JSON.parse(line);
    if (!seenHeader) {
      seenHeader = true;
      onHeader(value);
    } else if (Array.isArray(value)) {
      onFrame(value);
    } else {
      throw new ApiError(value.error || value.problem || value, value.status || 500);
    }
  };
  for (;;) {
    const { value, done } = await reader.read();
    if (done) break;
    buffer += value;
    let cut;
    while ((cut = buffer.indexOf('\n')) >= 0) {
      take(buffer.slice(0, cut));
      buffer = buffer.slice(cut + 1);
    }
  }
  take(buffer);
}

/** A walk upload form: the first `.asf` file as `asf`, every AMC as `amc`. */
export function walkForm(files) {
  const form = new FormData();
  const asf = files.filter((f) => /\.asf(\.gz)?$/i.test(f.name));
  const amc = files.filter((f) => !/\.asf(\.gz)?$/i.test(f.name));
  if (asf.length) form.append('asf', asf[0], asf[0].name);
  for (const file of amc) form.append('amc', file, file.name);
  return { form, asf: asf[0], amc };
}
