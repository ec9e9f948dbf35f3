// The explorer's engine: a dedicated Web Worker around engine.wasm (the fixedtime engine's
// C files compiled to WebAssembly, single-threaded, no imports).
//
// The page posts {type: "run", id, main, compare, full}; main and compare are jobs that
// the page built from its checked inputs: {key, spec (the engine's rows, ft_wasm.c's
// layout), N, n, nx, dist: {kind, scale, diag, m11}}. The worker lays the time grid of
// the page (grid.bin: the reference on the half-step grid and the two columns of (26),
// evaluated by fixedtime.simulate's own code) under the job, runs it, and posts back
// the plotted samples (a min/max envelope of every line, on one time axis for both
// runs), then the metrics. A run of the same key as the last comparison reuses it: a
// prefix of a longer run is the shorter run (the loop is causal), so a preview of a shorter
// horizon reads the full comparison's first samples.
"use strict";

let E = null;         // the module's exports
let GRID = null;      // Float64Array of grid.bin
let META = null;      // {rows, n}
let LAID = null;      // the time grid in the module's memory: {ptr, dist (the key of its disturbance)}
const cache = new Map();  // key -> run (the last few: the comparison, the pinned run)

function f64(ptr, len) { return new Float64Array(E.memory.buffer, ptr, len); }

// The time grid of the page in the module's memory, laid once (the reference: q_d, dq_d,
// ddq_d, each R x n, from grid.bin) and kept below the arena's floor; its fourth array, the
// disturbance, is written again only when the disturbance changes. Every run, a preview
// included, reads its first 2N + 1 rows.
function layGrid(dist) {
  const R = META.rows, n = META.n;
  if (!LAID) {
    E.ftw_reset();
    const ptr = E.ftw_alloc(4 * R * n * 8);
    if (!ptr) return null;
    E.ftw_keep();
    f64(ptr, 3 * R * n).set(GRID.subarray(0, 3 * R * n));
    LAID = { ptr, dist: null };
  }
  if (dist === null) return LAID.ptr;
  const key = JSON.stringify(dist);
  if (LAID.dist !== key) {
    // disturbance, as fixedtime.simulate forms it: the paper's (26) times its scale; a robot's
    // joint i: ((scale x M_ii(home)) / M11) x column i mod 2; none at scale 0 on a robot
    const shape = GRID.subarray(3 * R * n, 3 * R * n + 2 * R);
    const d = f64(LAID.ptr + 3 * R * n * 8, R * n);
    if (dist.kind === "scaled") {
      for (let k = 0; k < R; k++) { d[2 * k] = dist.scale * shape[2 * k]; d[2 * k + 1] = dist.scale * shape[2 * k + 1]; }
    } else if (dist.scale > 0) {
      const amp = dist.diag.map((m) => (dist.scale * m) / dist.m11);
      for (let k = 0; k < R; k++) for (let i = 0; i < n; i++) d[k * n + i] = amp[i] * shape[2 * k + (i % 2)];
    } else {
      d.fill(0);
    }
    LAID.dist = key;
  }
  return LAID.ptr;
}

// Run a job in the module, or take it from the cache. A fresh run is "live": its arrays are
// views of the module's memory (made by bind once every buffer of the message is allocated, as
// a growing memory moves its buffer), read in place for the plot and copied by persist only
// after the plot is posted. The arena is reset once per message, so the comparison's run does
// not overwrite the main one.
function runJob(job) {
  const hit = cache.get(job.key);
  if (hit && hit.N >= job.N) return hit;
  const { n, nx, N } = job;
  const S = N + 1;
  const pg = layGrid(job.dist);
  const ps = E.ftw_alloc(job.spec.length * 8);
  const outLen = 3 * S * n + S * nx + S + 1;
  const po = E.ftw_alloc(outLen * 8);
  const pe = E.ftw_alloc(S * n * 8);
  if (!pg || !ps || !po || !pe) return { error: "the WebAssembly engine ran out of memory" };
  f64(ps, job.spec.length).set(job.spec);
  const t0 = performance.now();
  const status = E.ftw_run(ps, pg, META.rows, po);
  const ms = performance.now() - t0;
  if (status < 0) return { error: ENGINE_ERRORS[-status] || `engine error ${status}` };
  const klast = f64(po, outLen)[outLen - 1];
  return { key: job.key, N, n, nx, status, klast, keep: klast + 1, ms, live: { po, pe, S } };
}

// the arrays of a live run as views of the module's memory; e = q - q_d at the samples t_k
// (rows 2k of the grid), written beside the run's outputs
function bind(run) {
  if (!run.live) return;
  const { po, pe, S } = run.live, { n, nx, keep } = run;
  const q = f64(po, S * n), e = f64(pe, S * n);
  for (let k = 0; k < keep; k++) for (let i = 0; i < n; i++) e[k * n + i] = q[k * n + i] - GRID[(2 * k) * n + i];
  run.e = e;
  run.tau = f64(po + 2 * S * n * 8, S * n);
  run.xc = f64(po + 3 * S * n * 8, S * nx);
  run.sig = f64(po + (3 * S * n + S * nx) * 8, S);
  let hasSigma = false;
  for (let k = 0; k < keep; k++) if (run.sig[k] > 0) { hasSigma = true; break; }
  run.hasSigma = hasSigma;
}

// a live run's arrays copied out of the module's memory (the next message reuses it), and the
// run kept in the cache. The copies reuse the arrays of runs the cache let go (at the start of
// the message after: nothing holds them then), so that a run does not hand the garbage
// collector megabytes of fresh arrays.
const POOL = new Map();  // length -> arrays free for reuse
let RETIRED = [];        // runs the cache let go during the last message
function recycle() {
  for (const run of RETIRED) {
    for (const k of ["e", "tau", "xc", "sig"]) {
      const a = run[k];
      if (!POOL.has(a.length)) POOL.set(a.length, []);
      if (POOL.get(a.length).length < 8) POOL.get(a.length).push(a);
    }
  }
  RETIRED = [];
}
function persist(run) {
  if (!run.live) return;
  for (const k of ["e", "tau", "xc", "sig"]) {
    const free = POOL.get(run[k].length);
    const c = free && free.length ? free.pop() : new Float64Array(run[k].length);
    c.set(run[k]);
    run[k] = c;
  }
  delete run.live;
  if (run.key) {
    cache.set(run.key, run);
    while (cache.size > 4) {
      const old = cache.keys().next().value;
      RETIRED.push(cache.get(old));
      cache.delete(old);
    }
  }
}

const ENGINE_ERRORS = {
  1: "the engine does not know this plant, model or law", 2: "joints, states or a row length do not fit the law",
  3: "the plant or model parameters are refused by their family", 4: "an option code is outside the law's table",
  5: "the law cannot prepare these gains", 6: "the WebAssembly engine ran out of memory", 7: "a run setting is out of range",
};

// The lines of a run, each read in place from the run's arrays: [name, array, stride, offset,
// kind] (kind: "e" the error, whose |e| is a line too; "sigma" drawn where positive; else plain)
function lineSpecs(run) {
  const { n, nx } = run, L = [];
  for (let i = 0; i < n; i++) L.push([`e${i}`, run.e, n, i, "e"], [`tau${i}`, run.tau, n, i, ""]);
  L.push(["sigma", run.sig, 1, 0, "sigma"]);
  for (let j = 0; j < nx; j++) L.push([`x${j}`, run.xc, nx, j, ""]);
  return L;
}

// Mark, in every stretch of b samples of the first `keep`, the samples of each line's minimum
// and maximum (of |e| too for an error line; of the positive values of ||sigma||): the
// envelope of the plotted lines (marks[k] = 1)
let MARKS = new Uint8Array(0);
function markLines(run, keep, b, marks) {
  for (const [, a, st, off, kind] of lineSpecs(run)) {
    for (let s = 0; s < keep; s += b) {
      const end = Math.min(s + b, keep);
      let lo = -1, hi = -1, lv = Infinity, hv = -Infinity, alo = -1, ahi = -1, alv = Infinity, ahv = -Infinity;
      for (let k = s; k < end; k++) {
        const v = a[k * st + off];
        if (kind === "sigma" && !(v > 0)) continue;
        if (v < lv) { lv = v; lo = k; }
        if (v > hv) { hv = v; hi = k; }
        if (kind === "e") {
          const w = Math.abs(v);
          if (w < alv) { alv = w; alo = k; }
          if (w > ahv) { ahv = w; ahi = k; }
        }
      }
      if (lo >= 0) marks[lo] = 1;
      if (hi >= 0) marks[hi] = 1;
      if (alo >= 0) marks[alo] = 1;
      if (ahi >= 0) marks[ahi] = 1;
    }
  }
}

// The sample indices drawn for the runs (the first `span` samples): every stretch's first
// sample, the last sample, and each line's min and max in every stretch; every sample when
// the runs are short
function envelope(runs, span, buckets) {
  if (span <= 4 * buckets) return Int32Array.from({ length: span }, (_, i) => i);
  const b = Math.ceil(span / buckets);
  if (MARKS.length < span) MARKS = new Uint8Array(span);
  const marks = MARKS;
  marks.fill(0, 0, span);
  for (let k = 0; k < span; k += b) marks[k] = 1;
  marks[span - 1] = 1;
  for (const [run, keep] of runs) markLines(run, keep, b, marks);
  let c = 0;
  for (let k = 0; k < span; k++) c += marks[k];
  const idx = new Int32Array(c);
  for (let k = 0, j = 0; k < span; k++) if (marks[k]) idx[j++] = k;
  return idx;
}

// the plotted samples of one run at idx, by line name (NaN past the run's end; ||sigma||
// NaN where not positive, a gap on its log axis)
function pickLines(run, keep, idx) {
  const P = {};
  for (const [name, a, st, off, kind] of lineSpecs(run)) {
    const o = new Float64Array(idx.length);
    const ab = kind === "e" ? new Float64Array(idx.length) : null;
    for (let j = 0; j < idx.length; j++) {
      const k = idx[j];
      const v = k < keep ? a[k * st + off] : NaN;
      o[j] = kind === "sigma" && !(v > 0) ? NaN : v;
      if (ab) ab[j] = Math.abs(v);
    }
    P[name] = o;
    if (ab) P[`abs_${name}`] = ab;
  }
  return P;
}

// ---- metrics: fixedtime.metrics' definitions ---------------------------------------------
function windowIdx(keep, dt, w) {
  const tEnd = (keep - 1) * dt;
  const a = w[0], b = Math.min(w[1], tEnd);
  if (a > b + 1e-9 * dt) return null;
  let i0 = -1, i1 = -1;
  for (let k = 0; k < keep; k++) {
    const t = k * dt;
    if (t >= a - 1e-9 * dt && t <= b + 1e-9 * dt) { if (i0 < 0) i0 = k; i1 = k; }
  }
  return i0 < 0 ? null : [i0, i1];
}

// in-place iterative radix-2 complex FFT of length a power of two
function fft(re, im, inverse) {
  const N = re.length;
  for (let i = 1, j = 0; i < N; i++) {
    let bit = N >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) { let t = re[i]; re[i] = re[j]; re[j] = t; t = im[i]; im[i] = im[j]; im[j] = t; }
  }
  for (let len = 2; len <= N; len <<= 1) {
    const ang = (inverse ? 2 : -2) * Math.PI / len;
    const wr = Math.cos(ang), wi = Math.sin(ang);
    for (let i = 0; i < N; i += len) {
      let cr = 1, ci = 0;
      for (let j = 0; j < len / 2; j++) {
        const a = i + j, b = a + len / 2;
        const xr = re[b] * cr - im[b] * ci, xi = re[b] * ci + im[b] * cr;
        re[b] = re[a] - xr; im[b] = im[a] - xi; re[a] += xr; im[a] += xi;
        const t = cr * wr - ci * wi; ci = cr * wi + ci * wr; cr = t;
      }
    }
  }
}

// What the spectra of one window length N share, computed once per N and kept (every full run
// of the page has the same metrics window): the Bluestein chirp w, the FFT of its conjugate
// filter b, the Hann window and the working arrays. A fresh set of large arrays per call would
// hand the worker's garbage collector megabytes per run, and its pauses fall into later runs.
let BLUE = null;
function bluestein(N) {
  if (BLUE && BLUE.N === N) return BLUE;
  let M = 1;
  while (M < 2 * N - 1) M <<= 1;
  const wr = new Float64Array(N), wi = new Float64Array(N), hann = new Float64Array(N);
  for (let k = 0; k < N; k++) {
    const ang = Math.PI * ((k * k) % (2 * N)) / N;
    wr[k] = Math.cos(ang); wi[k] = -Math.sin(ang);
    hann[k] = 0.5 - 0.5 * Math.cos(2 * Math.PI * k / (N - 1));
  }
  const br = new Float64Array(M), bi = new Float64Array(M);
  br[0] = wr[0]; bi[0] = -wi[0];
  for (let k = 1; k < N; k++) { br[k] = br[M - k] = wr[k]; bi[k] = bi[M - k] = -wi[k]; }
  fft(br, bi, false);
  BLUE = { N, M, wr, wi, br, bi, hann, ar: new Float64Array(M), ai: new Float64Array(M), x: new Float64Array(N),
           P: new Float64Array(Math.floor(N / 2) + 1) };
  return BLUE;
}

// |X_k|^2 of the DFT of real x (B.x, length B.N), k = 0 .. floor(N/2), into B.P (Bluestein
// for any N)
function powerSpectrum(B) {
  const { N, M, wr, wi, br, bi, ar, ai, x, P } = B;
  ar.fill(0); ai.fill(0);
  for (let k = 0; k < N; k++) { ar[k] = x[k] * wr[k]; ai[k] = x[k] * wi[k]; }
  fft(ar, ai, false);
  for (let k = 0; k < M; k++) { const r = ar[k] * br[k] - ai[k] * bi[k]; ai[k] = ar[k] * bi[k] + ai[k] * br[k]; ar[k] = r; }
  fft(ar, ai, true);
  for (let k = 0; k < P.length; k++) {
    const r = (ar[k] * wr[k] - ai[k] * wi[k]) / M, i = (ar[k] * wi[k] + ai[k] * wr[k]) / M;
    P[k] = r * r + i * i;
  }
  return P;
}

function hfRms(tau, n, i0, i1, i, dt, cutoff) {
  const N = i1 - i0 + 1;
  if (N < 3) return 0;
  const B = bluestein(N), x = B.x, hann = B.hann;
  const first = tau[i0 * n + i], last = tau[i1 * n + i];
  let ww = 0;
  for (let k = 0; k < N; k++) {
    const ramp = k / (N - 1);
    const w = hann[k];
    ww += w * w;
    x[k] = (tau[(i0 + k) * n + i] - (first + (last - first) * ramp)) * w;
  }
  const P = powerSpectrum(B);
  let power = 0;
  for (let k = 0; k < P.length; k++) {
    const f = k / (N * dt);
    if (!(f > cutoff)) continue;
    const c = k === 0 || (N % 2 === 0 && k === P.length - 1) ? 1 : 2;
    power += c * P[k];
  }
  return Math.sqrt(power / (N * ww));
}

function metrics(run, rows, dt, win, cutoff) {
  const { n, keep, status } = run;
  const ok = status === 0;
  const w = windowIdx(keep, dt, win);
  const out = [];
  for (const r of rows) {
    const v = new Array(n).fill(NaN);
    for (let i = 0; i < n; i++) {
      if (typeof r.key === "number") {  // settling time for tolerance r.key
        let last = -1;
        for (let k = 0; k < keep; k++) if (Math.abs(run.e[k * n + i]) > r.key) last = k;
        v[i] = !ok || last === keep - 1 ? Infinity : last < 0 ? 0 : (last + 1) * dt;
        continue;
      }
      if (r.key === "peak_tau") {  // a run that failed at its first step has no torque: NaN, as simulate's
        let m = keep > 0 ? 0 : NaN;
        for (let k = 0; k < keep; k++) m = Math.max(m, Math.abs(run.tau[k * n + i]));
        v[i] = m; continue;
      }
      if (r.key === "effort") {
        let s = 0;
        for (let k = 0; k + 1 < keep; k++) { const a = run.tau[k * n + i], b = run.tau[(k + 1) * n + i]; s += dt * (a * a + b * b) / 2; }
        v[i] = s; continue;
      }
      if (!w) continue;
      const [i0, i1] = w;
      if (r.key === "rms_error" || r.key === "max_error") {
        if (!ok) { v[i] = Infinity; continue; }
        let s = 0, m = 0;
        for (let k = i0; k <= i1; k++) { const e = run.e[k * n + i]; s += e * e; m = Math.max(m, Math.abs(e)); }
        v[i] = r.key === "rms_error" ? Math.sqrt(s / (i1 - i0 + 1)) : m;
      } else if (r.key === "tv_rate") {
        let s = 0;
        for (let k = i0 + 1; k <= i1; k++) s += Math.abs(run.tau[k * n + i] - run.tau[(k - 1) * n + i]);
        v[i] = i1 > i0 ? s / ((i1 - i0) * dt) : 0;
      } else if (r.key === "hf_rms") {
        v[i] = hfRms(run.tau, n, i0, i1, i, dt, cutoff);
      }
    }
    out.push(v);
  }
  return out;
}

self.onmessage = async (ev) => {
  const m = ev.data;
  try {
    if (m.type === "init") {
      const [wasm, grid] = await Promise.all([fetch(m.wasm).then((r) => r.arrayBuffer()), fetch(m.grid).then((r) => r.arrayBuffer())]);
      const { instance } = await WebAssembly.instantiate(wasm, {});
      E = instance.exports;
      GRID = new Float64Array(grid);
      META = { rows: m.rows, n: m.n };
      if (!layGrid(null)) throw new Error("the WebAssembly engine ran out of memory");
      self.postMessage({ type: "ready", bytes: wasm.byteLength });
      return;
    }
    if (m.type !== "run") return;
    const t0 = performance.now();
    recycle();
    E.ftw_reset();
    const main = runJob(m.main);
    if (main.error) { self.postMessage({ type: "error", id: m.id, error: main.error }); return; }
    let cmp = null, cmpError = null;
    if (m.compare) {
      cmp = runJob(m.compare);
      if (cmp.error) { cmpError = cmp.error; cmp = null; }
    }
    bind(main);
    if (cmp) bind(cmp);
    const N = m.main.N + 1;
    const keepMain = Math.min(main.keep, N), keepCmp = cmp ? Math.min(cmp.keep, N) : 0;
    const span = Math.max(keepMain, keepCmp);
    const idx = envelope(cmp ? [[main, keepMain], [cmp, keepCmp]] : [[main, keepMain]], span, m.buckets);
    const plot = { t: new Float64Array(idx.length), main: pickLines(main, keepMain, idx), compare: cmp ? pickLines(cmp, keepCmp, idx) : null };
    for (let j = 0; j < idx.length; j++) plot.t[j] = idx[j] * m.dt;
    const tPlot = performance.now() - t0;
    const buffers = [idx.buffer, plot.t.buffer, ...Object.values(plot.main).map((a) => a.buffer),
                     ...(plot.compare ? Object.values(plot.compare).map((a) => a.buffer) : [])];
    self.postMessage({ type: "plot", id: m.id, idx, plot, status: main.status, keep: keepMain, N: m.main.N,
                       hasSigma: main.hasSigma, cmpHasSigma: cmp ? cmp.hasSigma : false,
                       cmpStatus: cmp ? cmp.status : null, cmpKeep: keepCmp, cmpError,
                       engineMs: main.ms, workerMs: tPlot }, buffers);
    persist(main);
    if (cmp) persist(cmp);
    if (m.full) {
      const view = (run) => ({ ...run, keep: Math.min(run.keep, N) });
      const mm = metrics(view(main), m.metrics.rows, m.dt, m.metrics.window, m.metrics.cutoff);
      const cm = cmp ? metrics(view(cmp), m.metrics.rows, m.dt, m.metrics.window, m.metrics.cutoff) : null;
      self.postMessage({ type: "metrics", id: m.id, main: mm, compare: cm });
    }
  } catch (err) {
    self.postMessage({ type: "error", id: m.id, error: String(err && err.message || err) });
  }
};
