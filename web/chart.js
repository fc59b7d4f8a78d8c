// The ranked bar chart of identify candidates: one bar per subject from the score 0 (the subject's
// model fits the walk no better than the background model of people in general) to its score, an
// axis with ticks, and the threshold as a dashed line.

const SVG = 'http://www.w3.org/2000/svg';

function el(name, attrs, text) {
  const node = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, String(v));
  if (text !== undefined) node.textContent = text;
  return node;
}

/** A score as text with a true minus sign. */
export function scoreText(v) {
  return v.toFixed(2).replace('-', '−');
}

/** Tick values from `lo` to `hi` at a 1, 2 or 5 × 10^k step, about `count` of them. */
function ticks(lo, hi, count) {
  const raw = (hi - lo) / count;
  const magnitude = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * magnitude).find((s) => s >= raw) || raw;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return { values: out, step };
}

/**
 * Draws `candidates` (best first; `score` the background-model ratio: nats per frame and channel
 * by which the subject's model fits the walk better than the background model) against `threshold`. `decision` is `match` or `unknown`: the best bar is
 * highlighted only for a match. The drawing is in CSS pixels of the figure's own width, so text
 * stays readable on a narrow screen. Scores far below the threshold are cut at the axis's left
 * end, drawn with a break and labelled with their value.
 */
export function drawChart(svg, candidates, threshold, decision) {
  svg.replaceChildren();
  svg.__chart = { candidates, threshold, decision };
  const width = Math.max(280, Math.round(svg.getBoundingClientRect().width) || 400);
  const nameW = Math.min(90, Math.round(width * 0.2));
  const valueW = 62;
  const rowH = 26;
  const top = 24;
  const plotL = nameW + 6;
  const plotR = width - valueW - 4;
  const scores = candidates.map((c) => c.score);
  // The axis spans the threshold, 0, and every score, but not far below the threshold: a stranger
  // at −300 would squeeze everyone else into a sliver.
  const floor = Math.min(threshold * 4, threshold - 8);
  const lowest = Math.min(threshold, ...scores);
  const span = [Math.max(floor, lowest), Math.max(0, ...scores)];
  let { values: tickValues, step } = ticks(...span, width < 420 ? 4 : 6);
  if (tickValues.length < 4) ({ values: tickValues, step } = ticks(...span, 8));
  const lo = Math.min(tickValues[0], Math.max(floor, lowest));
  const hi = Math.max(tickValues[tickValues.length - 1], 0, ...scores) + step * 0.15;
  const x = (v) => plotL + ((Math.max(lo, Math.min(hi, v)) - lo) / (hi - lo)) * (plotR - plotL);
  const rowsH = Math.max(1, candidates.length) * rowH;
  const axisY = top + rowsH + 4;
  const height = axisY + 40;
  svg.setAttribute('viewBox', `0 0 ${width} ${height}`);
  svg.setAttribute('height', String(height));
  svg.append(el('title', {}, `Candidates against threshold ${scoreText(threshold)}`));

  // The match side of the threshold, shaded.
  const tx = x(threshold);
  svg.append(el('rect', { class: 'zone', x: tx, y: top - 4, width: Math.max(0, plotR - tx), height: rowsH + 8 }));

  if (!candidates.length) {
    svg.append(el('text', { x: plotL, y: top + 17 }, 'No candidates: no subject has a model yet.'));
  }
  const origin = x(0);
  candidates.forEach((c, i) => {
    const y = top + i * rowH;
    const clipped = c.score < lo;
    const end = x(c.score);
    const pass = c.score >= threshold;
    const cls = decision === 'match' && i === 0 ? 'bar best' : pass ? 'bar pass' : 'bar';
    const bar = el('rect', { class: cls, x: Math.min(origin, end), y: y + 4, width: Math.max(2, Math.abs(origin - end)), height: rowH - 9 });
    bar.append(el('title', {}, `${c.subject_id}: score ${scoreText(c.score)}`));
    svg.append(bar);
    // The score itself, marked: a bar near 0 stays visible.
    svg.append(el('circle', { class: cls.replace('bar', 'mark'), cx: end, cy: y + rowH / 2 - 0.5, r: 4.5 }));
    if (clipped) {
      // A break near the cut end: the bar goes on beyond the axis.
      const bx = end + 8;
      svg.append(el('path', { class: 'clip', d: `M ${bx} ${y + 3} l -5 ${rowH - 7} M ${bx + 5} ${y + 3} l -5 ${rowH - 7}` }));
    }
    const name = c.subject_id.length > 10 ? `${c.subject_id.slice(0, 9)}…` : c.subject_id;
    svg.append(el('text', { x: nameW, y: y + rowH / 2 + 5, 'text-anchor': 'end' }, name));
    svg.append(el('text', { class: 'value', x: width - 4, y: y + rowH / 2 + 5, 'text-anchor': 'end' },
      `${clipped ? '◂ ' : ''}${scoreText(c.score)}`));
  });

  // The axis: a line, ticks with values, and what the numbers mean.
  const axis = el('g', { class: 'axis' });
  axis.append(el('line', { x1: plotL, x2: plotR, y1: axisY, y2: axisY }));
  for (const v of tickValues) {
    if (v < lo || v > hi) continue;
    const tx2 = x(v);
    axis.append(el('line', { x1: tx2, x2: tx2, y1: axisY, y2: axisY + 5 }));
    axis.append(el('text', { x: tx2, y: axisY + 18, 'text-anchor': 'middle' }, Number(v.toPrecision(6)).toString().replace('-', '−')));
  }
  axis.append(el('text', { x: (plotL + plotR) / 2, y: axisY + 34, 'text-anchor': 'middle' },
    width < 420 ? 'score (0 = fits like anyone)' : 'score: nats per frame and angle better than anyone'));
  svg.append(axis);
  svg.append(el('line', { class: 'origin', x1: origin, x2: origin, y1: top - 4, y2: axisY }));

  svg.append(el('line', { class: 'threshold', x1: tx, x2: tx, y1: top - 8, y2: axisY }));
  const label = `threshold ${scoreText(threshold)}`;
  const labelX = Math.min(Math.max(tx, plotL + 60), plotR - 60);
  svg.append(el('text', { class: 'threshold-label', x: labelX, y: top - 11, 'text-anchor': 'middle' }, label));

  const best = candidates[0];
  const second = candidates[1];
  const summary = best
    ? `${best.subject_id} is closest at ${scoreText(best.score)}${second ? `, ${scoreText(best.score - second.score)} ahead of ${second.subject_id}` : ''}; threshold ${scoreText(threshold)}`
    : 'no candidates';
  svg.setAttribute('aria-label', `Ranked candidates: ${candidates.map((c) => `${c.subject_id} ${scoreText(c.score)}`).join(', ') || 'none'}. ${summary}.`);
}

/** Draws the last chart of `svg` again (after a resize). */
export function redrawChart(svg) {
  const last = svg.__chart;
  if (last) drawChart(svg, last.candidates, last.threshold, last.decision);
}
