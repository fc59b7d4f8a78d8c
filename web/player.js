// The 3D player: skeletons as lines in perspective on a 2D canvas, a ground grid, an orbit camera
// shared by every view, one clock for play/pause/scrub/speed, a head marker, and foot contacts
// highlighted.

const CONTACT_M = 0.05;
const FOV = (50 * Math.PI) / 180;
/** Radius of the head marker, metres. */
const HEAD_M = 0.1;

/** A walk being shown: joint positions per frame (metres, Y up), possibly still arriving. */
export class Walk {
  constructor(header, name) {
    this.name = name;
    this.fps = header.fps || 120;
    this.joints = header.joints || [];
    this.parents = header.parents || [];
    this.frames = [];
    this.expected = header.frame_count || 0;
    this.done = false;
    this.floor = Infinity;
    const find = (re) => this.joints.map((n, i) => (re.test(n) ? i : -1)).filter((i) => i >= 0);
    this.feet = { l: find(/^l(foot|toes)$/), r: find(/^r(foot|toes)$/) };
    if (!this.feet.l.length && !this.feet.r.length) {
      // Not a CMU skeleton: the lowest leaves stand in for feet.
      const leaves = this.joints.map((_, i) => i).filter((i) => !this.parents.includes(i));
      this.feet = { l: leaves, r: [] };
    }
    this.head = this.joints.findIndex((n) => /^head$/i.test(n));
    this.side = this.joints.map((n) => (/^l[a-z]/.test(n) ? 'l' : /^r[a-z]/.test(n) && n !== 'root' ? 'r' : 'c'));
  }

  /** Adds a frame: `[[x, y, z] per joint]`. */
  push(frame) {
    this.frames.push(frame);
    for (const j of [...this.feet.l, ...this.feet.r]) {
      if (frame[j] && frame[j][1] < this.floor) this.floor = frame[j][1];
    }
  }

  get duration() {
    return this.frames.length / this.fps;
  }

  /** Whether a foot (`l` or `r`) is under 5 cm at `frame`. */
  contact(frame, side) {
    return this.feet[side].some((j) => frame[j] && frame[j][1] - this.floor < CONTACT_M);
  }
}

function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function norm(a) { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }

/** An orbit camera: yaw and pitch around a target, at a distance. */
export class Camera {
  constructor() { this.reset(); }
  // At 2.6 m a standing figure fills about three quarters of the view's height.
  reset() { this.yaw = 0.9; this.pitch = 0.2; this.distance = 2.6; }
  orbit(dYaw, dPitch) {
    this.yaw += dYaw;
    this.pitch = Math.max(-0.2, Math.min(1.45, this.pitch + dPitch));
  }
  zoom(factor) { this.distance = Math.max(1.2, Math.min(25, this.distance * factor)); }

  /** A projector for a canvas of `w` by `h` pixels looking at `target`. */
  projector(target, w, h) {
    const cp = Math.cos(this.pitch);
    const eye = [
      target[0] + this.distance * cp * Math.sin(this.yaw),
      target[1] + this.distance * Math.sin(this.pitch),
      target[2] + this.distance * cp * Math.cos(this.yaw),
    ];
    const f = norm(sub(target, eye));
    const r = norm(cross(f, [0, 1, 0]));
    const u = cross(r, f);
    const focal = h / (2 * Math.tan(FOV / 2));
    return (p) => {
      const v = sub(p, eye);
      const z = dot(v, f);
      if (z < 0.05) return null;
      return [w / 2 + (focal * dot(v, r)) / z, h / 2 - (focal * dot(v, u)) / z];
    };
  }
}

/** One canvas showing one walk. */
class View {
  constructor(canvas, caption, label) {
    this.canvas = canvas;
    this.caption = caption;
    this.label = label;
    this.walk = null;
  }

  fit() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(200, Math.round(this.canvas.clientWidth * dpr));
    const h = Math.round((w * 3) / 4);
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
  }

  draw(camera, t) {
    const ctx = this.canvas.getContext('2d');
    const { width: w, height: h } = this.canvas;
    ctx.fillStyle = '#101722';
    ctx.fillRect(0, 0, w, h);
    const walk = this.walk;
    const frame = walk && walk.frames.length ? walk.frames[Math.floor(t * walk.fps) % walk.frames.length] : null;
    const floor = walk && Number.isFinite(walk.floor) ? walk.floor : 0;
    const root = frame ? frame[0] : [0, 0.9, 0];
    const project = camera.projector([root[0], floor + 0.9, root[2]], w, h);
    const line = (a, b) => {
      const pa = project(a);
      const pb = project(b);
      if (!pa || !pb) return;
      ctx.moveTo(pa[0], pa[1]);
      ctx.lineTo(pb[0], pb[1]);
    };
    // Ground grid: 0.5 m squares around the walker, snapped to the grid so it moves under the feet.
    const step = 0.5;
    const cx = Math.round(root[0] / step) * step;
    const cz = Math.round(root[2] / step) * step;
    ctx.lineWidth = Math.max(1, w / 640);
    ctx.strokeStyle = '#2c3a4f';
    ctx.beginPath();
    for (let i = -8; i <= 8; i++) {
      line([cx + i * step, floor, cz - 8 * step], [cx + i * step, floor, cz + 8 * step]);
      line([cx - 8 * step, floor, cz + i * step], [cx + 8 * step, floor, cz + i * step]);
    }
    ctx.stroke();
    if (!frame) {
      ctx.fillStyle = '#8a96a8';
      ctx.font = `${Math.round(h / 18)}px system-ui, sans-serif`;
      ctx.fillText(this.label === 'gen' ? 'No generated walk yet' : 'No walk loaded', w * 0.05, h * 0.1);
      return;
    }
    const colours = { l: '#5ab0ff', r: '#ff9f43', c: '#e8ecf2' };
    const contact = { l: walk.contact(frame, 'l'), r: walk.contact(frame, 'r') };
    ctx.lineWidth = Math.max(2, w / 200);
    ctx.lineCap = 'round';
    for (const side of ['c', 'l', 'r']) {
      ctx.strokeStyle = colours[side];
      ctx.beginPath();
      walk.parents.forEach((p, j) => {
        if (p >= 0 && walk.side[j] === side && frame[p] && frame[j]) line(frame[p], frame[j]);
      });
      ctx.stroke();
    }
    // Contacts: feet in green, with a dot on the ground beneath them.
    ctx.strokeStyle = '#3ddc84';
    ctx.fillStyle = '#3ddc84';
    for (const side of ['l', 'r']) {
      if (!contact[side]) continue;
      ctx.beginPath();
      for (const j of walk.feet[side]) {
        const p = walk.parents[j];
        if (p >= 0) line(frame[p], frame[j]);
      }
      ctx.stroke();
      for (const j of walk.feet[side]) {
        const g = project([frame[j][0], floor, frame[j][2]]);
        if (!g) continue;
        ctx.beginPath();
        ctx.arc(g[0], g[1], Math.max(3, w / 120), 0, 2 * Math.PI);
        ctx.fill();
      }
    }
    // The head: a round marker at the head joint, so the facing and the top are plain to see.
    if (walk.head >= 0 && frame[walk.head]) {
      const centre = project(frame[walk.head]);
      const rim = project([frame[walk.head][0], frame[walk.head][1] + HEAD_M, frame[walk.head][2]]);
      if (centre && rim) {
        ctx.beginPath();
        ctx.arc(centre[0], centre[1], Math.max(4, Math.hypot(rim[0] - centre[0], rim[1] - centre[1])), 0, 2 * Math.PI);
        ctx.fillStyle = '#e8ecf2';
        ctx.fill();
      }
    }
    ctx.fillStyle = '#c9d2de';
    ctx.font = `${Math.round(h / 22)}px system-ui, sans-serif`;
    const index = Math.floor(t * walk.fps) % walk.frames.length;
    const arriving = walk.done ? '' : ' (streaming…)';
    ctx.fillText(`frame ${index + 1}/${walk.frames.length}${arriving}`, w * 0.03, h * 0.07);
    ctx.fillText(`contact L ${contact.l ? '●' : '○'}  R ${contact.r ? '●' : '○'}`, w * 0.03, h * 0.14);
  }
}

/** The player: views, the shared camera and the clock, wired to the transport controls. */
export class Player {
  constructor({ views, play, scrub, time, speed, reset }) {
    this.camera = new Camera();
    this.views = views.map(({ canvas, caption, label }) => new View(canvas, caption, label));
    this.controls = { play, scrub, time, speed };
    this.t = 0;
    this.playing = false;
    this.speed = 1;
    this.last = 0;
    this.dirty = true;

    play.addEventListener('click', () => this.toggle());
    scrub.addEventListener('input', () => {
      this.t = (Number(scrub.value) / 1000) * this.duration();
      this.dirty = true;
    });
    speed.addEventListener('change', () => { this.speed = Number(speed.value) || 1; });
    reset.addEventListener('click', () => { this.camera.reset(); this.dirty = true; });
    for (const view of this.views) this.bindView(view.canvas);
    window.addEventListener('resize', () => { this.dirty = true; });
    requestAnimationFrame((now) => this.tick(now));
  }

  bindView(canvas) {
    let drag = null;
    canvas.addEventListener('pointerdown', (e) => {
      drag = { x: e.clientX, y: e.clientY };
      canvas.setPointerCapture(e.pointerId);
      canvas.focus();
    });
    canvas.addEventListener('pointermove', (e) => {
      if (!drag) return;
      this.camera.orbit(-(e.clientX - drag.x) * 0.01, (e.clientY - drag.y) * 0.01);
      drag = { x: e.clientX, y: e.clientY };
      this.dirty = true;
    });
    const end = () => { drag = null; };
    canvas.addEventListener('pointerup', end);
    canvas.addEventListener('pointercancel', end);
    canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.camera.zoom(e.deltaY > 0 ? 1.1 : 1 / 1.1);
      this.dirty = true;
    }, { passive: false });
    canvas.addEventListener('keydown', (e) => this.key(e));
  }

  key(e) {
    const fps = this.fps();
    const actions = {
      ' ': () => this.toggle(),
      Enter: () => this.toggle(),
      ArrowLeft: () => this.camera.orbit(0.15, 0),
      ArrowRight: () => this.camera.orbit(-0.15, 0),
      ArrowUp: () => this.camera.orbit(0, 0.1),
      ArrowDown: () => this.camera.orbit(0, -0.1),
      '+': () => this.camera.zoom(1 / 1.15),
      '=': () => this.camera.zoom(1 / 1.15),
      '-': () => this.camera.zoom(1.15),
      ',': () => { this.pause(); this.t = Math.max(0, this.t - 1 / fps); },
      '.': () => { this.pause(); this.t += 1 / fps; },
      Home: () => { this.t = 0; },
      0: () => this.camera.reset(),
    };
    const action = actions[e.key];
    if (!action) return;
    e.preventDefault();
    action();
    this.dirty = true;
  }

  fps() {
    const walk = this.views.map((v) => v.walk).find((w) => w);
    return walk ? walk.fps : 120;
  }

  duration() {
    return Math.max(0, ...this.views.map((v) => (v.walk ? v.walk.duration : 0)));
  }

  /** Shows `walk` in the view labelled `label` (`real` or `gen`). */
  show(label, walk) {
    const view = this.views.find((v) => v.label === label);
    view.walk = walk;
    this.caption(label);
    this.dirty = true;
  }

  /** Marks the view's walk as changed (frames arrived). */
  changed(label) {
    this.caption(label);
    this.dirty = true;
  }

  caption(label) {
    const view = this.views.find((v) => v.label === label);
    const walk = view.walk;
    const kind = label === 'gen' ? 'Generated walk' : 'Real walk';
    view.caption.textContent = walk
      ? `${kind}: ${walk.name} — ${walk.frames.length} frames at ${walk.fps} fps${walk.done ? '' : ', arriving'}`
      : `${kind}: none`;
    view.canvas.setAttribute('aria-label', `${kind}${walk ? `: ${walk.name}` : ''}, 3D view`);
  }

  toggle() { if (this.playing) this.pause(); else this.play(); }

  play() {
    this.playing = true;
    this.controls.play.textContent = 'Pause';
    this.controls.play.setAttribute('aria-pressed', 'true');
  }

  pause() {
    this.playing = false;
    this.controls.play.textContent = 'Play';
    this.controls.play.setAttribute('aria-pressed', 'false');
  }

  tick(now) {
    const dt = this.last ? Math.min(0.1, (now - this.last) / 1000) : 0;
    this.last = now;
    const duration = this.duration();
    if (this.playing && duration > 0) {
      this.t = (this.t + dt * this.speed) % duration;
      this.dirty = true;
    }
    if (this.dirty) {
      this.dirty = false;
      for (const view of this.views) {
        view.fit();
        view.draw(this.camera, this.t);
      }
      const { scrub, time } = this.controls;
      const value = duration > 0 ? Math.round((this.t / duration) * 1000) : 0;
      if (document.activeElement !== scrub) scrub.value = String(value);
      const text = `${this.t.toFixed(2)} s`;
      if (time.textContent !== text) time.textContent = text;
      scrub.setAttribute('aria-valuetext', `${text} of ${duration.toFixed(2)} s`);
    }
    requestAnimationFrame((n) => this.tick(n));
  }
}
