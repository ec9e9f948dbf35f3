// The explorer page: inputs checked with the rules of data.json (the gains classes' RULES,
// the engine's option tables, the scenario rules), runs in worker.js (engine.wasm), plots
// with uPlot. Nothing here holds a rule, a default or a style of its own: data.json does.
"use strict";

const $ = (id) => document.getElementById(id);
const el = (tag, attrs = {}, ...kids) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v; else if (k === "text") e.textContent = v; else e.setAttribute(k, v);
  }
  for (const c of kids) e.append(c);
  return e;
};

const FT = (window.__ft = { ready: false, drawn: 0, requested: 0, latencies: [], errors: [] });
let D = null;            // data.json
let worker = null;
const state = { controller: null, per: {}, pinned: null, fieldErrors: {}, runSeq: 0, inFlight: null, pending: null };

// ---- numbers ---------------------------------------------------------------------------------
// a number as the command line reads one (float()): decimal, optional exponent; no words, no hex
const NUMBER = /^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$/;
function parseNumber(text) {
  const s = text.trim();
  if (!NUMBER.test(s)) return null;
  return Number(s);
}

// Python's repr of a float (shortest round trip; what the command line and the gains file hold)
function pyRepr(x) {
  if (Number.isNaN(x)) return "nan";
  if (!Number.isFinite(x)) return x > 0 ? "inf" : "-inf";
  if (x === 0) return Object.is(x, -0) ? "-0.0" : "0.0";
  const [mant, expS] = x.toExponential().split("e");
  const exp = parseInt(expS, 10);
  const neg = mant[0] === "-";
  const digits = mant.replace("-", "").replace(".", "");
  let out;
  if (exp >= -5 && exp < 16) {
    if (exp < 0) out = "0." + "0".repeat(-exp - 1) + digits;
    else if (digits.length <= exp + 1) out = digits + "0".repeat(exp + 1 - digits.length) + ".0";
    else out = digits.slice(0, exp + 1) + "." + digits.slice(exp + 1);
    if (exp === -5) out = null;  // Python switches to exponent notation below 1e-4
  }
  if (!out) {
    const m = digits.length > 1 ? digits[0] + "." + digits.slice(1) : digits;
    out = m + "e" + (exp < 0 ? "-" : "+") + String(Math.abs(exp)).padStart(2, "0");
  }
  return (neg ? "-" : "") + out;
}

// the report's number format (fixedtime._report.fmt): spec "e" or "f" with `digits`
function fmt(x, spec, digits) {
  if (x === null || x === undefined || Number.isNaN(x)) return "n/a";
  if (!Number.isFinite(x)) return x > 0 ? "inf" : "-inf";
  if (spec === "f") return x.toFixed(digits);
  const [m, e] = x.toExponential(digits).split("e");
  const ev = parseInt(e, 10);
  return m + "e" + (ev < 0 ? "-" : "+") + String(Math.abs(ev)).padStart(2, "0");
}

// shlex.quote / shlex.join
function shq(s) { return /^[\w@%+=:,./-]+$/.test(s) ? s : "'" + s.replace(/'/g, "'\"'\"'") + "'"; }

// ---- the controllers' inputs -----------------------------------------------------------------
function ctrl(name) { return D.controllers.find((c) => c.name === name); }

function freshState(c) {
  const gains = {}, text = {};
  for (const g of c.gains) { gains[g.key] = g.default; text[g.key] = g.odd ? String(g.default) : pyRepr(g.default); }
  const options = {};
  for (const [k, v] of Object.entries(c.options)) options[k] = v[0];
  return { gains, text, options };
}

function label(text, input, err, extra) {
  const wrap = el("label", { class: "field" }, text);
  if (extra) wrap.append(extra); else wrap.append(input);
  wrap.append(err);
  return wrap;
}

function buildControllerInputs() {
  const c = ctrl(state.controller);
  const st = state.per[c.name];
  const ob = $("options_box");
  ob.replaceChildren();
  for (const [opt, values] of Object.entries(c.options)) {
    const sel = el("select", { id: `option_${opt}`, name: `option_${opt}` });
    for (const v of values) sel.append(el("option", { value: v, text: v }));
    sel.value = st.options[opt];
    const err = el("div", { class: "err", id: `err_option_${opt}` });
    sel.addEventListener("change", () => {
      if (!values.includes(sel.value)) { sel.value = st.options[opt]; return; }  // only its own options
      st.options[opt] = sel.value;
      changed(`option_${opt}`, "full");
    });
    ob.append(label(opt, sel, err));
  }
  const gb = $("gains_box");
  gb.replaceChildren();
  const sliders = el("div"), nums = el("div", { class: "grid2" });
  for (const g of c.gains) {
    const err = el("div", { class: "err", id: `err_gain_${g.key}` });
    if (g.odd) {
      const max = Math.max(31, 3 * g.default);
      const inp = el("input", { type: "range", id: `gain_${g.key}`, name: `gain_${g.key}`, min: 1, max, step: 2, value: st.gains[g.key] });
      const out = el("output", { text: String(st.gains[g.key]) });
      const box = el("div", { class: "slider" }, inp, out);
      const set = (kind) => {
        const v = Number(inp.value);
        out.textContent = String(v);
        st.gains[g.key] = v; st.text[g.key] = String(v);
        changed(`gain_${g.key}`, kind);
      };
      inp.addEventListener("input", () => set("preview"));
      inp.addEventListener("change", () => set("full"));
      sliders.append(label(`${g.key} (odd integer)`, inp, err, box));
    } else {
      const inp = el("input", { type: "text", inputmode: "decimal", id: `gain_${g.key}`, name: `gain_${g.key}`, value: st.text[g.key], autocomplete: "off", spellcheck: "false" });
      inp.addEventListener("input", () => { st.text[g.key] = inp.value; changed(`gain_${g.key}`, "full"); });
      nums.append(label(g.key, inp, err));
    }
  }
  gb.append(sliders, nums);
}

// ---- the scenario inputs -----------------------------------------------------------------------
const scen = { caseKey: null, text: {} };
function buildScenario() {
  const box = $("scenario_box");
  const cases = Object.keys(D.cases);
  const sel = el("select", { id: "case", name: "case" });
  for (const k of cases) {
    const q = D.cases[k].map((v) => v.toPrecision(3)).join(", ");
    sel.append(el("option", { value: k, text: D.robot ? `home posture: q0 = (${q})` : `case ${k}: q0 = (${q})` }));
  }
  sel.append(el("option", { value: "custom", text: "custom initial state" }));
  scen.caseKey = cases[0];
  const q0box = el("div", { class: "grid2" });
  const q0 = D.cases[cases[0]];
  for (let i = 0; i < D.n; i++) {
    const inp = el("input", { type: "text", inputmode: "decimal", id: `q0_${i + 1}`, name: `q0_${i + 1}`, value: pyRepr(q0[i]) });
    inp.disabled = true;
    scen.text[`q0_${i + 1}`] = inp.value;
    inp.addEventListener("input", () => { scen.text[inp.id] = inp.value; changed(inp.id, "full"); });
    q0box.append(label(`q0 joint ${i + 1} [rad]`, inp, el("div", { class: "err", id: `err_q0_${i + 1}` })));
  }
  sel.addEventListener("change", () => {
    if (![...cases, "custom"].includes(sel.value)) { sel.value = scen.caseKey; return; }
    scen.caseKey = sel.value;
    for (let i = 0; i < D.n; i++) {
      const inp = $(`q0_${i + 1}`);
      inp.disabled = sel.value !== "custom";
      if (sel.value !== "custom") { inp.value = pyRepr(D.cases[sel.value][i]); scen.text[inp.id] = inp.value; }
    }
    changed("case", "full");
  });
  box.append(label("initial state", sel, el("div", { class: "err", id: "err_case" })), q0box);
  const two = el("div", { class: "grid2" });
  const text = (id, title, value) => {
    const inp = el("input", { type: "text", inputmode: "decimal", id, name: id, value, placeholder: id === "torque_limit" ? "none" : "" });
    scen.text[id] = value;
    inp.addEventListener("input", () => { scen.text[id] = inp.value; changed(id, "full"); });
    two.append(label(title, inp, el("div", { class: "err", id: `err_${id}` })));
  };
  text("disturbance_scale", D.robot ? "disturbance scale (0 = none)" : "disturbance (26) scale", pyRepr(D.disturbance_scale));
  text("torque_limit", "torque limit [N m] (empty: none)", "");
  text("noise_q", "noise on q, std [rad]", "0.0");
  const per = el("select", { id: "control_period", name: "control_period" });
  per.append(el("option", { value: "continuous", text: "continuous" }));
  for (const p of D.control_periods) per.append(el("option", { value: String(p), text: `${+(p * 1e3).toPrecision(6)} ms` }));
  per.addEventListener("change", () => changed("control_period", "full"));
  two.append(label("control period", per, el("div", { class: "err", id: "err_control_period" })));
  box.append(two);
}

// ---- checking: the rules of data.json --------------------------------------------------------
function numberOk(check, x, rule) {
  if (typeof x !== "number" || !Number.isFinite(x)) return false;
  if (check === "odd") return Number.isInteger(x) && x >= 1 && x <= rule.max && Math.abs(x % 2) === 1;
  if (check === "positive") return x > 0;
  if (check === "nonnegative") return x >= 0;
  return true;
}
const vals = (v) => (Array.isArray(v) ? v : v === undefined ? [] : [v]);

// [field, message] of the first broken rule, or null (fixedtime.explore.rules.first_broken)
function firstBroken(rules, gains, options, sampled) {
  for (const r of rules) {
    const c = r.check;
    if (["odd", "positive", "nonnegative", "finite"].includes(c)) {
      for (const f of r.fields) if (f in gains && !vals(gains[f]).every((x) => numberOk(c, x, r))) return [f, r.message.replace("{name}", f)];
    } else if (["above", "below", "at_least"].includes(c)) {
      for (const x of vals(gains[r.field])) {
        const ok = c === "above" ? x > r.bound : c === "below" ? x < r.bound : x >= r.bound;
        if (!ok) return [r.field, r.message];
      }
    } else if (c === "greater") {
      const a = gains[r.field], b = gains[r.than];
      if (a !== undefined && b !== undefined && !(a > b)) return [r.field, r.message, r.than];
    } else if (c === "excludes") {
      if (Object.entries(r.when).every(([k, v]) => options[k] === v) && options[r.option] === r.value) return [`option:${r.option}`, r.message];
    } else if (c === "needs_sampling") {
      if (Object.entries(r.when).every(([k, v]) => options[k] === v) && !sampled) return ["control_period", r.message];
    } else {
      return ["", `unknown rule ${c}`];
    }
  }
  return null;
}

// the gains of a controller state as the gains dataclass sees them: {field: number | [per joint]}
function gainFields(c, values) {
  const out = {};
  for (const g of c.gains) {
    if (g.joint === null) out[g.field] = values[g.key];
    else (out[g.field] = out[g.field] || [])[g.joint] = values[g.key];
  }
  return out;
}

function scenarioValues(errors) {
  const r = D.scenario_rules;
  const num = (id, rule, emptyOk) => {
    const t = scen.text[id];
    if (emptyOk && t.trim() === "") return null;
    const x = parseNumber(t);
    if (t.trim() === "") { errors[id] = `empty: type a number (${rule.message})`; return undefined; }
    if (x === null || !numberOk(rule.check, x, rule)) { errors[id] = `${rule.message}; got "${t}"`; return undefined; }
    return x;
  };
  const cp = $("control_period").value;
  const out = {
    caseKey: scen.caseKey,
    disturbance_scale: num("disturbance_scale", r.disturbance_scale, false),
    torque_limit: num("torque_limit", r.torque_limit, true),
    noise_q: num("noise_q", r.noise_q, false),
    control_period: cp === "continuous" ? null : Number(cp),
    q0: null,
  };
  if (cp !== "continuous" && !D.control_periods.includes(Number(cp))) errors.control_period = "not one of the offered control periods";
  if (scen.caseKey === "custom") out.q0 = Array.from({ length: D.n }, (_, i) => num(`q0_${i + 1}`, r.q0, false));
  return out;
}

// the page's configuration, checked; {cfg} or {errors: {input id: message}}
function currentConfig(lastId) {
  const errors = {};
  const c = ctrl(state.controller);
  const st = state.per[c.name];
  const values = {};
  for (const g of c.gains) {
    const t = st.text[g.key];
    if (g.odd) { values[g.key] = st.gains[g.key]; continue; }
    const x = parseNumber(t);
    if (t.trim() === "") errors[`gain_${g.key}`] = `${g.key} is empty: type a number`;
    else if (x === null) errors[`gain_${g.key}`] = `${g.key} must be a number; got "${t}"`;
    else values[g.key] = x;
  }
  const sc = scenarioValues(errors);
  if (Object.keys(errors).length === 0) {
    const broken = firstBroken(c.rules, gainFields(c, values), st.options, sc.control_period !== null);
    if (broken) {
      let [field, msg, other] = broken;
      // beside the input the person just changed when the rule names it
      if (other && lastId === keyOfField(c, other)) field = other;
      const id = field.startsWith("option:") ? `option_${field.slice(7)}` : field === "control_period" ? "control_period" : keyOfField(c, field, lastId);
      const typed = id.startsWith("gain_") ? st.text[id.slice(5)] : id.startsWith("option_") ? st.options[id.slice(7)] : $(id) ? $(id).value : "";
      errors[id] = `${msg}; got "${typed}"`;
    }
  }
  if (Object.keys(errors).length) return { errors };
  return { cfg: { controller: c.name, options: { ...st.options }, gains: values, ...sc } };
}

function keyOfField(c, field, lastId) {
  const keys = c.gains.filter((g) => g.field === field).map((g) => `gain_${g.key}`);
  if (lastId && keys.includes(lastId)) return lastId;
  return keys[0] || `gain_${field}`;
}

function showErrors(errors) {
  document.querySelectorAll(".field.invalid").forEach((f) => f.classList.remove("invalid"));
  document.querySelectorAll(".err").forEach((e) => { e.textContent = ""; });
  for (const [id, msg] of Object.entries(errors)) {
    const inp = $(id), err = $(`err_${id}`);
    if (inp) inp.closest(".field").classList.add("invalid");
    if (err) err.textContent = msg;
  }
}

// ---- a configuration as the engine's rows -------------------------------------------------------
function job(cfg, N) {
  const c = ctrl(cfg.controller);
  const n = D.n;
  const fieldsOf = gainFields(c, { ...Object.fromEntries(c.gains.map((g) => [g.key, g.default])), ...cfg.gains });
  const row = [];
  for (const name of c.row) {
    // "K[n]": one entry per joint; "Gamma[6]": a fixed count; else one scalar
    const m = /^(.+)\[(n|[1-9][0-9]*)\]$/.exec(name);
    if (m) {
      const v = fieldsOf[m[1]], count = m[2] === "n" ? n : Number(m[2]);
      for (let i = 0; i < count; i++) row.push(Array.isArray(v) ? v[i] : v);
    } else row.push(fieldsOf[name]);
  }
  const codes = Object.entries(c.options).map(([k, v]) => v.indexOf(cfg.options[k] ?? v[0]));
  const xc0 = "h0" in fieldsOf ? fieldsOf.h0 : c.initial_state;
  const q0 = cfg.q0 || D.cases[cfg.caseKey in D.cases ? cfg.caseKey : Object.keys(D.cases)[0]];
  const every = cfg.control_period === null ? 1 : Math.round(cfg.control_period / D.dt);
  const lim = cfg.torque_limit === null ? Infinity : cfg.torque_limit;
  const spec = [D.plant.code, D.model.code, c.law, n, c.n_state, N, 0, D.dt, cfg.control_period === null ? 0 : 1, every, 0, 0, 0,
    D.run.bound, D.run.seed, D.plant.row.length, D.model.row.length, row.length, codes.length,
    ...Array(n).fill(lim), ...Array(n).fill(cfg.noise_q), ...Array(n).fill(0), ...D.plant.row, ...D.model.row, ...row, ...codes,
    ...q0, ...Array(n).fill(0), ...xc0];
  const dist = { ...D.disturbance, scale: cfg.disturbance_scale };
  return { key: JSON.stringify([spec, dist.scale]), spec: Float64Array.from(spec), N, n, nx: c.n_state, dist };
}

function compareConfig(cfg) {
  const which = $("compare").value;
  const scenario = { caseKey: cfg.caseKey, q0: cfg.q0, disturbance_scale: cfg.disturbance_scale, torque_limit: cfg.torque_limit,
    noise_q: cfg.noise_q, control_period: cfg.control_period };
  if (which === "none") return null;
  if (which === "pinned") return state.pinned ? { ...state.pinned, ...scenario } : null;
  const c = ctrl(which);
  return { controller: which, options: freshState(c).options, gains: {}, ...scenario };
}

// ---- the command line and the gains file (fixedtime.explore.config.to_command, gains_toml) --------
function fmtSetting(v) { return Array.isArray(v) ? v.map(fmtSetting).join(",") : Number.isInteger(v) && v.__odd ? String(v) : pyRepr(v); }

function settings(cfg, withDefaults) {
  const c = ctrl(cfg.controller);
  const out = {};
  for (const [k, v] of Object.entries(c.options)) out[k] = withDefaults ? v[0] : (cfg.options[k] ?? v[0]);
  const values = withDefaults ? {} : cfg.gains;
  const seen = {};
  for (const g of c.gains) {
    const v = g.key in values ? values[g.key] : g.default;
    const x = g.odd ? { odd: Math.round(v) } : v;
    if (g.joint === null) out[g.field] = x;
    else { (seen[g.field] = seen[g.field] || [])[g.joint] = x; out[g.field] = seen[g.field]; }
  }
  return out;
}
const show = (v) => (Array.isArray(v) ? v.map(show).join(",") : typeof v === "object" ? String(v.odd) : typeof v === "number" ? pyRepr(v) : String(v));
const same = (a, b) => show(a) === show(b);

function toCommand(cfg) {
  const parts = ["fixedtime", "simulate", "--controller", cfg.controller];
  if (!D.robot) parts.push("--case", cfg.caseKey === "custom" ? Object.keys(D.cases)[0] : cfg.caseKey);
  else {
    parts.push(...D.robot.flags_head);
    if (cfg.disturbance_scale !== D.robot.default_disturbance) parts.push("--disturbance", pyRepr(cfg.disturbance_scale));
    parts.push(...D.robot.flags_tail);
  }
  if (D.t_final !== D.paper_t_final) parts.push("--t-final", pyRepr(D.t_final));
  const now = settings(cfg, false), base = settings(cfg, true);
  for (const [k, v] of Object.entries(now)) if (!same(v, base[k])) parts.push("--set", `${k}=${show(v)}`);
  if (cfg.torque_limit !== null) parts.push("--torque-limit", pyRepr(cfg.torque_limit));
  if (cfg.noise_q) { parts.push("--noise-q", pyRepr(cfg.noise_q)); if (D.run.seed) parts.push("--seed", String(D.run.seed)); }
  if (cfg.control_period !== null) parts.push("--control-period", pyRepr(cfg.control_period));
  const notes = [];
  if (cfg.q0) notes.push(`initial state q0 = [${cfg.q0.map(pyRepr).join(", ")}] ` + (D.robot ? "(simulate --robot starts at the home posture)" : "(simulate takes only --case)"));
  if (!D.robot && cfg.disturbance_scale !== 1) notes.push(`disturbance scale ${+cfg.disturbance_scale.toPrecision(6)} (simulate applies --disturbance to --robot runs only)`);
  return { command: parts.map(shq).join(" "), notes };
}

function tomlValue(v) {
  if (Array.isArray(v)) return "[" + v.map(tomlValue).join(", ") + "]";
  if (typeof v === "object") return String(v.odd);
  if (typeof v === "number") return pyRepr(v);
  return JSON.stringify(v);
}

function gainsToml(cfg) {
  const name = `gains_${cfg.controller}.toml`;
  const robot = D.robot ? " " + ["--robot", D.robot.robot].map(shq).join(" ") : "";
  const lines = [`# ${cfg.controller} gains from 'fixedtime explore'`,
    `# use: fixedtime simulate --controller ${cfg.controller}${robot} --gains ${name}`, `controller = ${JSON.stringify(cfg.controller)}`];
  for (const [k, v] of Object.entries(settings(cfg, false))) lines.push(`${k} = ${tomlValue(v)}`);
  return { name, text: lines.join("\n") + "\n" };
}

// Theorem 1 (15): per joint T4 / (a1 (T4 - T3)) ln(1 + a1 / a2) + T2 / (a1 (T1 - T2)) (fixedtime.bounds.theorem1_bound)
function theorem1(cfg) {
  const c = ctrl(cfg.controller);
  if (!c.theorem1) return null;
  const g = gainFields(c, { ...Object.fromEntries(c.gains.map((s) => [s.key, s.default])), ...cfg.gains });
  const per = [];
  for (let i = 0; i < D.n; i++) {
    const a1 = Array.isArray(g.a1) ? g.a1[i] : g.a1, a2 = Array.isArray(g.a2) ? g.a2[i] : g.a2;
    per.push(g.Theta4 / (a1 * (g.Theta4 - g.Theta3)) * Math.log1p(a1 / a2) + g.Theta2 / (a1 * (g.Theta1 - g.Theta2)));
  }
  return { per, total: Math.max(...per) };
}

// ---- plots ------------------------------------------------------------------------------------
const plots = {};
const plotLayout = {};
function seriesStyle(k) { return D.style.series[k % D.style.series.length]; }
function cmpDash(name) { const d = D.style.controllers[name].dash; return d.length ? d : [6, 3]; }

const dashed = (s) => !!(s.dash && s.dash.length);

function makePlot(id, layoutKey, series, log, xmax) {
  const host = $(id);
  if (plots[id] && plotLayout[id] === layoutKey) return plots[id];
  if (plots[id]) plots[id].destroy();
  const width = Math.max(240, host.clientWidth);
  const opts = {
    width, height: 210,
    // in the legend a solid line has a filled marker, a dashed one (the comparison; the
    // report's line styles) a hollow, dashed one
    legend: {
      live: false,
      markers: {
        dash: (u, i) => (dashed(u.series[i]) ? "dashed" : "solid"),
        fill: (u, i) => (dashed(u.series[i]) ? "transparent" : u.series[i].stroke(u, i)),
      },
    },
    cursor: { drag: { x: true, y: false } },
    scales: { x: { time: false, range: [0, xmax] }, y: log ? { distr: 3 } : {} },
    axes: [{ label: "t [s]", size: 36 }, log ? { size: 56, values: (u, ticks) => ticks.map((v) => (v == null ? "" : fmt(v, "e", 0))), filter: (u, ticks) => ticks.map((v) => (v != null && Math.abs(Math.log10(v) - Math.round(Math.log10(v))) < 1e-9 ? v : null)) }
      : { size: 56, values: (u, ticks) => ticks.map((v) => (v == null ? "" : Math.abs(v) >= 1e4 || (v !== 0 && Math.abs(v) < 1e-3) ? fmt(v, "e", 0) : String(+v.toPrecision(4)))) }],
    series: [{ label: "t" }, ...series],
  };
  plots[id] = new uPlot(opts, [[0], ...series.map(() => [null])], host);
  plotLayout[id] = layoutKey;
  return plots[id];
}

function drawPlots(msg, cfg, ccfg) {
  const n = D.n, p = msg.plot, log = $("log_scale").checked;
  const xmax = msg.N * D.dt;
  // a line as uPlot reads it: the worker's Float64Array as it is, or, where it has NaN (past
  // a run's end; ||sigma|| where not positive), an array with null there (a gap)
  const nan = (a) => {
    let gaps = false;
    for (let j = 0; j < a.length; j++) if (a[j] !== a[j]) { gaps = true; break; }
    if (!gaps) return a;
    const o = new Array(a.length);
    for (let j = 0; j < a.length; j++) o[j] = a[j] !== a[j] ? null : a[j];
    return o;
  };
  const xs = p.t;
  const who = ccfg ? (ccfg === state.pinned || $("compare").value === "pinned" ? `pinned ${ccfg.controller}` : `${ccfg.controller}`) : "";
  const cdash = ccfg ? cmpDash(ccfg.controller) : [];
  const joints = (prefix, name) => {
    const s = [], d = [];
    for (let i = 0; i < n; i++) {
      const st = seriesStyle(i);
      s.push({ label: `${name} ${i + 1}`, stroke: st.color, width: 1.25 });
      d.push(nan(p.main[`${prefix}${i}`]));
    }
    if (p.compare) for (let i = 0; i < n; i++) {
      const st = seriesStyle(i);
      s.push({ label: `${who}, ${name} ${i + 1}`, stroke: st.color, dash: cdash, width: 1.25 });
      d.push(nan(p.compare[`${prefix}${i}`]));
    }
    return [s, d];
  };
  const key = `${n}|${!!p.compare}|${who}|${xmax}`;
  {
    const [s, d] = joints(log ? "abs_e" : "e", "joint");
    const u = makePlot("plot_error", key + log, s, log, xmax);
    u.setData([xs, ...d]);
  }
  {
    const [s, d] = joints("tau", "tau");
    const u = makePlot("plot_torque", key, s, false, xmax);
    u.setData([xs, ...d]);
  }
  {
    const s = [], d = [];
    const cm = D.style.controllers[cfg.controller];
    if (msg.hasSigma) { s.push({ label: `||sigma||, ${cfg.controller}`, stroke: cm.color, width: 1.25 }); d.push(nan(p.main.sigma)); }
    if (p.compare && msg.cmpHasSigma) {
      s.push({ label: `||sigma||, ${who}`, stroke: D.style.controllers[ccfg.controller].color, dash: cdash, width: 1.25 });
      d.push(nan(p.compare.sigma));
    }
    if (!s.length) { s.push({ label: "no sliding variable (ctc)", stroke: "#999", show: true }); d.push(new Array(xs.length).fill(null)); }
    const u = makePlot("plot_sigma", key + s.map((x) => x.label).join(), s, true, xmax);
    u.setData([xs, ...d]);
  }
  {
    const c = ctrl(cfg.controller), s = [], d = [];
    for (let j = 0; j < c.n_state; j++) { s.push({ label: c.state_labels[j], stroke: seriesStyle(j).color, dash: seriesStyle(j).dash, width: 1.25 }); d.push(nan(p.main[`x${j}`])); }
    if (!s.length) { s.push({ label: `${cfg.controller} has no adaptive gains`, stroke: "#999" }); d.push(new Array(xs.length).fill(null)); }
    const u = makePlot("plot_adaptive", key + cfg.controller, s, false, xmax);
    u.setData([xs, ...d]);
  }
}

window.addEventListener("resize", () => {
  for (const [id, u] of Object.entries(plots)) u.setSize({ width: Math.max(240, $(id).clientWidth), height: 210 });
});

// ---- running ------------------------------------------------------------------------------------
function setStale(on) {
  for (const id of ["command", "bound", "metrics"]) $(id).classList.toggle("stale", on);
  document.querySelectorAll(".plot").forEach((p) => p.classList.toggle("stale", on));
}
function status(kind, text) { const s = $("status"); s.dataset.state = kind; s.textContent = text; }

let lastInput = { id: null, t: 0 };
function changed(id, kind) {
  lastInput = { id, t: performance.now() };
  setStale(true);
  request(kind, id);
}

function request(kind, id) {
  const checked = currentConfig(id);
  showErrors(checked.errors || {});
  if (checked.errors) {
    status("error", "not run: " + Object.values(checked.errors)[0]);
    FT.invalid = (FT.invalid || 0) + 1;
    return;
  }
  const req = { kind, cfg: checked.cfg, t: lastInput.t, id: ++state.runSeq };
  FT.requested = req.id;
  if (state.inFlight) { if (!state.pending || kind === "full" || state.pending.kind !== "full") state.pending = req; return; }
  send(req);
}

function send(req) {
  const id = req.id;
  const N = req.kind === "preview" ? Math.min(D.N, Math.round(D.preview / D.dt)) : D.N;
  const ccfg = compareConfig(req.cfg);
  status("running", req.kind === "preview" ? `running a ${+(N * D.dt).toFixed(3)} s preview...` : `running ${+(N * D.dt).toFixed(3)} s...`);
  state.inFlight = { id, ...req, ccfg, N };
  worker.postMessage({ type: "run", id, main: job(req.cfg, N), compare: ccfg ? job(ccfg, N) : null, full: req.kind === "full",
    dt: D.dt, buckets: D.run.buckets, metrics: D.metrics });
}

// a run drawn and measured: window.__ft.done, and an "ft:done" event for whoever waits on it
// (the browser test waits so, without polling the page)
function markDone(id) {
  FT.done = id;
  window.dispatchEvent(new CustomEvent("ft:done", { detail: id }));
}

function finish() {
  state.inFlight = null;
  if (state.pending) { const p = state.pending; state.pending = null; send(p); }
}

function onPlot(msg) {
  const f = state.inFlight;
  if (!f || f.id !== msg.id) return;
  const recvMs = performance.now() - f.t;
  drawPlots(msg, f.cfg, f.ccfg);
  FT.lastPlot = { id: msg.id, kind: f.kind, N: msg.N, t: Array.from(msg.plot.t), main: msg.plot.main, compare: msg.plot.compare, keep: msg.keep };
  // uPlot draws in a microtask queued by setData: this one runs after the four plots are drawn
  let drawnMs = NaN;
  queueMicrotask(() => { drawnMs = performance.now() - f.t; });
  requestAnimationFrame(() => {
    const ms = performance.now() - f.t;
    // ms: input to the start of the frame that shows the new plots; drawnMs: to the plots drawn
    FT.latencies.push({ id: msg.id, kind: f.kind, ms, drawnMs, recvMs, engineMs: msg.engineMs, workerMs: msg.workerMs, controller: f.cfg.controller });
    const { command, notes } = toCommand(f.cfg);
    $("command").value = command;
    $("command_note").textContent = notes.length ? "not on the command line: " + notes.join("; ") : "";
    const b = theorem1(f.cfg);
    $("bound").innerHTML = "";
    $("bound").append(b
      ? el("span", {}, el("b", { text: "Theorem 1 (15)" }), `: on the sliding surface the error settles within `, el("b", { text: `${b.total.toFixed(3)} s` }),
        ` (${b.per.map((p, i) => (D.n <= 2 ? `joint ${i + 1} ${p.toFixed(3)} s` : p.toFixed(3))).join(", ")}${D.n > 2 ? " s" : ""})`)
      : el("span", {}, el("b", { text: "Theorem 1 (15)" }), ": for the FTNSM only"));
    $("bound").dataset.total = b ? String(b.total) : "";
    FT.current = f.cfg; FT.compare = f.ccfg; FT.toml = gainsToml(f.cfg);
    const ok = msg.status === 0;
    const st = ["ok", "diverged", "non-finite"][msg.status] || `status ${msg.status}`;
    // where a run stopped: its last kept sample, or its first step (nothing kept past the
    // initial state: the simulator's "at the first step")
    const where = msg.keep > 0 ? ` at t = ${((msg.keep - 1) * D.dt).toFixed(3)} s` : " at the first step (t = 0 s)";
    let text = `run #${msg.id}: ${st}` + (ok ? "" : where) + (f.kind === "preview" ? ` (preview, ${(msg.N * D.dt).toFixed(1)} s)` : "");
    if (msg.cmpError) text += ` | comparison not run: ${msg.cmpError}`;
    else if (msg.cmpStatus !== null && msg.cmpStatus !== 0) text += ` | comparison ${["ok", "diverged", "non-finite"][msg.cmpStatus]}`;
    $("timing").textContent = `engine ${msg.engineMs.toFixed(1)} ms (WebAssembly), input to plot ${ms.toFixed(0)} ms`;
    FT.drawn = msg.id;
    status(ok ? "ok" : "warn", text);
    // what is drawn now matches the inputs unless they changed again meanwhile (a pending run);
    // the metrics follow a full run and stay marked until then
    if (!state.pending) {
      for (const id of ["command", "bound"]) $(id).classList.remove("stale");
      document.querySelectorAll(".plot").forEach((p) => p.classList.remove("stale"));
    }
    if (f.kind === "preview") { markDone(msg.id); finish(); }
  });
}

function onMetrics(msg) {
  const f = state.inFlight;
  if (!f || f.id !== msg.id) return;
  requestAnimationFrame(() => {
    const rows = D.metrics.rows, n = D.n;
    const table = el("table", {});
    const head = el("tr", {}, el("th", { text: "metric", style: "text-align:left" }));
    for (let i = 0; i < n; i++) head.append(el("th", { text: `joint ${i + 1}` }));
    if (msg.compare) for (let i = 0; i < n; i++) head.append(el("th", { text: `compare ${i + 1}` }));
    table.append(el("thead", {}, head));
    const body = el("tbody");
    rows.forEach((r, k) => {
      const tr = el("tr", {}, el("td", { text: r.label }));
      const cells = msg.main[k].concat(msg.compare ? msg.compare[k] : []);
      for (const v of cells) tr.append(el("td", { class: "num", text: fmt(v, r.format[0], r.format[1]) }));
      body.append(tr);
    });
    table.append(body);
    $("metrics").replaceChildren(table);
    $("metrics").classList.remove("stale");
    FT.metrics = { id: msg.id, main: msg.main, compare: msg.compare };
    markDone(msg.id);
    finish();
  });
}

// ---- start ---------------------------------------------------------------------------------------
async function start() {
  const t0 = performance.now();
  D = await (await fetch("data.json")).json();
  D.preview = Math.min(5.0, D.t_final);
  $("what").textContent = `${D.title}; ${D.t_final} s, RK4 at ${D.dt * 1e3} ms; every run in this browser (the engine in WebAssembly)`;
  $("provenance").textContent = `fixedtime ${D.version}, commit ${D.commit}`;
  for (const c of D.controllers) state.per[c.name] = freshState(c);
  state.controller = D.default_controller;
  const sel = el("select", { id: "controller", name: "controller" });
  for (const c of D.controllers) sel.append(el("option", { value: c.name, text: `${c.name}: ${c.description}` }));
  sel.value = state.controller;
  sel.addEventListener("change", () => {
    if (!ctrl(sel.value)) { sel.value = state.controller; return; }
    state.controller = sel.value;
    buildControllerInputs();
    changed("controller", "full");
  });
  $("controller_box").append(label("controller", sel, el("div", { class: "err", id: "err_controller" })));
  buildControllerInputs();
  buildScenario();
  const cmp = $("compare");
  cmp.append(el("option", { value: "none", text: "nothing" }));
  for (const c of D.controllers) cmp.append(el("option", { value: c.name, text: `${c.label}, default gains` }));
  const pinOpt = el("option", { value: "pinned", text: "the pinned configuration" });
  pinOpt.disabled = true;
  cmp.append(pinOpt);
  cmp.addEventListener("change", () => changed("compare", "full"));
  $("log_scale").addEventListener("change", () => changed("log_scale", "full"));
  $("pin").addEventListener("click", () => {
    const checked = currentConfig("pin");
    if (checked.errors) { showErrors(checked.errors); return; }
    state.pinned = checked.cfg;
    pinOpt.disabled = false;
    $("pin").textContent = `pinned: ${checked.cfg.controller} (re-pin)`;
    cmp.value = "pinned";
    changed("compare", "full");
  });
  $("copy_command").addEventListener("click", () => {
    const text = $("command").value;
    if (navigator.clipboard && window.isSecureContext) navigator.clipboard.writeText(text).catch(() => {});
    FT.copied = text;
  });
  $("download_gains").addEventListener("click", () => {
    if (!FT.toml) return;
    const a = el("a", { href: URL.createObjectURL(new Blob([FT.toml.text], { type: "application/toml" })), download: FT.toml.name });
    document.body.append(a); a.click(); a.remove();
    FT.downloaded = FT.toml.text;
  });
  worker = new Worker("worker.js");
  worker.onmessage = (ev) => {
    const m = ev.data;
    if (m.type === "ready") { FT.ready = true; FT.wasmBytes = m.bytes; lastInput = { id: "load", t: t0 }; setStale(true); request("full", "load"); }
    else if (m.type === "plot") { onPlot(m); if (FT.firstPlotMs === undefined) requestAnimationFrame(() => { FT.firstPlotMs = performance.now(); }); }
    else if (m.type === "metrics") onMetrics(m);
    else if (m.type === "error") { status("error", `not run: ${m.error}`); FT.errors.push(m.error); finish(); }
  };
  worker.postMessage({ type: "init", wasm: "engine.wasm", grid: D.grid.file, rows: D.grid.rows, n: D.n });
}

window.addEventListener("error", (e) => FT.errors.push(String(e.message)));
start().catch((e) => { status("error", `the page could not start: ${e.message}`); FT.errors.push(String(e)); });
