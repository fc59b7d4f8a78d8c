// The ranked bar chart of identify candidates: one bar per subject, the threshold as a dashed line.

const SVG = 'http://www.w3.org/2000/svg';

function el(name, attrs, text) {
  const node = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, String(v));
  if (text !== undefined) node.textContent = text;
  return node;
}

/**
 * Draws `candidates` (best first, `score` normalised, 0 = as good as training) against
 * `threshold`. Scores far below the threshold are clipped at the left edge and say so.
 */
export function drawChart(svg, candidates, threshold) {
  const width = 400;
  const rowH = 24;
  const left = 96;
  const right = 12;
  const top = 18;
  const height = top + Math.max(1, candidates.length) * rowH + 8;
  svg.setAttribute('viewBox', `0 0 ${width} ${height}`);
  svg.replaceChildren();
  const scores = candidates.map((c) => c.score);
  const floor = Math.min(threshold * 4, -10);
  const lo = Math.max(floor, Math.min(threshold, ...scores)) - 1;
  const hi = Math.max(1, ...scores) + 0.5;
  const x = (v) => left + ((Math.max(lo, Math.min(hi, v)) - lo) / (hi - lo)) * (width - left - right);
  svg.append(el('title', {}, `Candidates against threshold ${threshold.toFixed(2)}`));
  if (!candidates.length) {
    svg.append(el('text', { x: 8, y: top + 14 }, 'No candidates: the gallery is empty.'));
  }
  candidates.forEach((c, i) => {
    const y = top + i * rowH;
    const clipped = c.score < lo;
    const bar = el('rect', { class: i === 0 ? 'bar best' : 'bar', x: left, y: y + 3, width: Math.max(2, x(c.score) - left), height: rowH - 8 });
    bar.append(el('title', {}, `${c.subject_id}: score ${c.score.toFixed(2)}`));
    svg.append(bar);
    svg.append(el('text', { x: 4, y: y + rowH / 2 + 4 }, c.subject_id.length > 12 ? `${c.subject_id.slice(0, 11)}…` : c.subject_id));
    const label = `${clipped ? '< ' : ''}${c.score.toFixed(2)}`;
    svg.append(el('text', { x: Math.min(width - 60, x(c.score) + 4), y: y + rowH / 2 + 4 }, label));
  });
  const tx = x(threshold);
  svg.append(el('line', { class: 'threshold', x1: tx, x2: tx, y1: top - 4, y2: height - 4 }));
  svg.append(el('text', { x: Math.max(left, tx - 40), y: 12 }, `threshold ${threshold.toFixed(2)}`));
  svg.setAttribute('aria-label', `Ranked candidates: ${candidates.map((c) => `${c.subject_id} ${c.score.toFixed(2)}`).join(', ') || 'none'}; threshold ${threshold.toFixed(2)}`);
}
