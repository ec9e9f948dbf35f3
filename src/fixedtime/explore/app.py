"""The explorer's page: Bokeh widgets and plots around :mod:`.config`.

Every input change reruns :func:`fixedtime.simulate` on the server and
replaces the plotted data. The page is built for the joints of its setup:
the paper's two-link arm, or the URDF robot of ``fixedtime explore --robot``
(one line, metrics column and initial-state input per joint). A gain that breaks a rule of its gains dataclass
clears every plot and the metrics and shows the dataclass's message.
"""

from __future__ import annotations

import html
import math
import time

import numpy as np

from .. import metrics, paper
from ..bounds import theorem1_bound
from ..controllers import registry
from ..controllers.factory import controller_names
from .._extension import engine as _engine
from ..controllers.ftnsm import FTNSMGains
from ..interop import state_labels
from .config import CONTROL_PERIODS, N_DOF, ExploreConfig, gains_toml, run_config, to_command


def n_state_lines(n: int) -> int:
    """Controller-state lines of an ``n``-joint page: the most any registered controller has at
    ``n`` joints (of the built-in ones, ANFTSMC: 3 n), as its law reports it."""
    return max(_engine.law_info(c.load_law(), n)[1] for c in registry.families())


def columns(n: int) -> list:
    """Columns of the plotted-data source (main run and comparison) for ``n`` joints."""
    return (["t"] + [f"e{i + 1}" for i in range(n)] + [f"abs_e{i + 1}" for i in range(n)]
            + [f"tau{i + 1}" for i in range(n)] + ["sigma"] + [f"x{j}" for j in range(n_state_lines(n))])


#: the paper arm's columns
N_STATE_LINES = n_state_lines(N_DOF)
COLUMNS = columns(N_DOF)
#: one colour per joint (cycled past 10 joints); the paper arm uses the first two
JOINT_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                "#bcbd22", "#17becf")
STATE_COLORS = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#1f77b4", "#d62728",
                "#ff7f0e", "#17becf", "#aec7e8", "#ff9896", "#98df8a", "#c5b0d5", "#c49c94", "#f7b6d2",
                "#dbdb8d", "#9edae5", "#ffbb78", "#c7c7c7")
#: the comparison's colours on the paper arm (a robot page draws it dashed in the joint colours)
CMP_COLORS = ("#17becf", "#ff7f0e")
#: rows of the metrics table: (label, key of metrics.summarize or a convergence tolerance)
METRIC_ROWS = (("RMS error, 5-30 s [rad]", "rms_error"), ("max |e|, 5-30 s [rad]", "max_error"),
               ("settles within 0.01 rad [s]", 0.01), ("settles within 0.001 rad [s]", 0.001),
               ("peak |tau| [N m]", "peak_tau"), ("effort, integral tau^2 [N^2 m^2 s]", "effort"),
               ("TV of tau, 5-30 s [N m/s]", "tv_rate"), ("RMS of tau above 20 Hz [N m]", "hf_rms"))
CASE_LABELS = {"1": "case 1: q0 = (0.5, 0.2)", "2": "case 2: q0 = (1.0, -0.5)", "3": "case 3: q0 = (-0.2, 0.6)",
               "custom": "custom initial state"}


def case_labels(cfg: ExploreConfig) -> dict:
    """The "initial state" choices: Table 1's cases on the paper's arm; a robot's home posture
    (where ``simulate --robot`` starts) or a custom state."""
    if cfg.robot is None:
        return CASE_LABELS
    home = cfg.robot_setup()[0].q0
    return {"home": "home posture: q0 = (" + ", ".join(f"{v:.3g}" for v in home) + ")",
            "custom": "custom initial state"}
def compare_choices() -> list:
    """(value, label) of the comparison menu: nothing, each registered controller at its default
    gains, the pinned configuration."""
    return ([("none", "nothing")] + [(c.name, f"{c.LABEL}, default gains") for c in registry.families()]
            + [("pinned", "the pinned configuration")])


COMPARE_CHOICES = compare_choices()


#: the plots show at most about this many buckets per run (min/max envelope per bucket)
PLOT_BUCKETS = 600


def empty_data(n: int = N_DOF):
    return {c: np.zeros(0) for c in ["k"] + columns(n)}


def envelope_indices(series, buckets=PLOT_BUCKETS) -> np.ndarray:
    """Sample indices that keep, in each of ``buckets`` equal stretches of the run, the first
    sample and the minimum and maximum of every array in ``series`` (plus the last sample):
    the drawn line has the same envelope as the full one, with a few thousand points instead
    of 30,001."""
    N = series[0].size
    if N <= 4 * buckets:
        return np.arange(N)
    b = -(-N // buckets)
    M = (N // b) * b
    picks = [np.arange(0, N, b), np.array([N - 1])]
    base = np.arange(0, M, b)
    for y in series:
        y = np.nan_to_num(np.asarray(y, dtype=float), nan=0.0)
        blocks = y[:M].reshape(-1, b)
        picks += [base + blocks.argmin(axis=1), base + blocks.argmax(axis=1)]
        if M < N:
            tail = y[M:]
            picks += [np.array([M + tail.argmin(), M + tail.argmax()])]
    return np.unique(np.concatenate(picks))


def plot_data(res) -> dict:
    """The plotted columns of one run: every column at the samples ``k`` of the min/max envelope
    of the errors (and their magnitudes), torques, ||sigma|| and the controller state."""
    e = np.asarray(res.error)
    n = e.shape[1]
    cols = columns(n)
    full = {"t": np.asarray(res.t, dtype=float)}
    for i in range(n):
        full[f"e{i + 1}"] = e[:, i]
        full[f"abs_e{i + 1}"] = np.abs(e[:, i])
        full[f"tau{i + 1}"] = np.asarray(res.tau[:, i], dtype=float)
    sig = np.asarray(res.sigma_norm, dtype=float) if res.sigma_norm is not None else np.full(res.t.size, -1.0)
    full["sigma"] = np.where(sig > 0, sig, np.nan)
    xc = np.asarray(res.controller_state, dtype=float)
    for j in range(n_state_lines(n)):
        full[f"x{j}"] = xc[:, j] if j < xc.shape[1] else np.full(res.t.size, np.nan)
    keyed = [full[c] for c in cols[1:] if not np.isnan(full[c]).all()]
    k = envelope_indices(keyed)
    d = {"k": k}
    d.update({c: np.ascontiguousarray(full[c][k]) for c in cols})
    return d


#: the fixedtime.metrics function of each summarize key the table shows, and whether it takes
#: summarize's window (5-30 s, clipped to the run)
_METRIC_FUNCS = {"rms_error": (metrics.rms_error, True), "max_error": (metrics.max_error, True),
                 "peak_tau": (metrics.peak_torque, False), "effort": (metrics.control_effort, False),
                 "tv_rate": (metrics.total_variation_rate, True), "hf_rms": (metrics.high_frequency_rms, True)}


def metric_values(res) -> list:
    """Per METRIC_ROWS row: [joint 1, ..., joint n], the values fixedtime.metrics.summarize
    gives, computed for the table's rows only (summarize's other keys, among them a second
    FFT, would double the time)."""
    n = res.q.shape[1]
    w = metrics.clip_window(res, metrics.DEFAULT_WINDOW)
    tols = [key for _, key in METRIC_ROWS if isinstance(key, float)]
    conv = dict(zip(tols, metrics.convergence_time(res, tols)))
    out = []
    for _, key in METRIC_ROWS:
        if isinstance(key, float):
            vals = conv[key]
        else:
            fn, windowed = _METRIC_FUNCS[key]
            if not windowed:
                vals = fn(res)
            elif w is None:
                vals = [float("nan")] * n
            elif fn is metrics.high_frequency_rms:
                vals = fn(res, metrics.DEFAULT_CUTOFF, w)
            else:
                vals = fn(res, w)
        out.append([float(v) for v in vals])
    return out


def _fmt_num(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, float) and math.isinf(v):
        return "never" if v > 0 else "-inf"
    return f"{v:.4g}"


def on_choice(select, handler):
    """Call ``handler(attr, old, new)`` when ``select`` takes one of its own options.

    The page sends a Select's value as any string (Bokeh checks only its type), so a value
    that is not among the options, which no click can make, is input to refuse: the select
    goes back to its previous value and nothing else runs."""
    def checked(attr, old, new):
        allowed = {o[0] if isinstance(o, (tuple, list)) else o for o in select.options}
        if new not in allowed:
            select.value = old if old in allowed else next(iter(allowed))
            return
        handler(attr, old, new)

    select.on_change("value", checked)


def make_document(doc, base: ExploreConfig | None = None):
    """Build the page in ``doc``. ``base``: the first configuration, which also fixes the setup
    (the paper's arm, or ``base.robot``) and the horizon; default: the paper's arm."""
    from bokeh.layouts import column, row
    from bokeh.models import (Button, ColumnDataSource, CustomJS, Div, LegendItem, NumericInput, Select, Slider,
                              Spinner, TextAreaInput, Toggle)
    from bokeh.plotting import figure

    base = ExploreConfig() if base is None else base
    robot = base.robot
    n = base.n_dof
    n_lines = n_state_lines(n)
    jcols = [f"j{i + 1}" for i in range(n)]   # metrics table columns: this run, per joint ...
    ccols = [f"c{i + 1}" for i in range(n)]   # ... and the comparison
    blank = [""] * len(METRIC_ROWS)

    state = {"gains": {c: base.with_(controller=c).default_gains() for c in controller_names()},
             "options": {c: {} for c in controller_names()}, "pinned": None, "pending": False, "runs": 0,
             "compared": None,  # (configuration, result, plotted data, metrics) of the last comparison
             "cmp_on_page": None,  # the comparison's plotted data on the page (None: empty)
             "main_on_page": None, "log_main_on_page": None, "log_cmp_on_page": None}
    state["gains"][base.controller].update(base.gains)
    state["options"][base.controller].update(base.options)

    src = ColumnDataSource(empty_data(n), name="main_data")
    cmp_src = ColumnDataSource(empty_data(n), name="compare_data")
    # the log-scale plot has its own copies of t and |e|, filled only while it is shown: a
    # hidden plot fed on every run would still lay itself out and redraw its legend
    log_cols = ["t"] + [f"abs_e{i + 1}" for i in range(n)]
    log_src = ColumnDataSource({c: np.zeros(0) for c in log_cols}, name="log_data")
    cmp_log_src = ColumnDataSource({c: np.zeros(0) for c in log_cols}, name="compare_log_data")
    msrc = ColumnDataSource({"metric": [r[0] for r in METRIC_ROWS], **{c: blank for c in jcols + ccols}},
                            name="metrics_table")
    mraw = ColumnDataSource({c: [] for c in jcols + ccols}, name="metrics_values")
    toml_src = ColumnDataSource({"text": [""], "name": ["gains_ftnsm.toml"]}, name="gains_toml")

    # ---- plots ---------------------------------------------------------------------------------
    tools = "pan,wheel_zoom,box_zoom,reset,save"
    W, H = 560, 250
    f_err = figure(width=W, height=H, title="tracking error e = q - q_d", x_axis_label="t [s]",
                   y_axis_label="e [rad]", tools=tools, name="plot_error")
    f_log = figure(width=W, height=H, title="tracking error |e| (log scale)", x_axis_label="t [s]",
                   y_axis_label="|e| [rad]", y_axis_type="log", tools=tools, x_range=f_err.x_range,
                   visible=False, name="plot_error_log")
    f_tau = figure(width=W, height=H, title="torque reaching the plant", x_axis_label="t [s]",
                   y_axis_label="tau [N m]", tools=tools, x_range=f_err.x_range, name="plot_torque")
    f_sig = figure(width=W, height=H, title="sliding variable ||sigma||", x_axis_label="t [s]",
                   y_axis_label="||sigma||", y_axis_type="log", tools=tools, x_range=f_err.x_range,
                   name="plot_sigma")
    f_ad = figure(width=W, height=H, title="adaptive gains", x_axis_label="t [s]", y_axis_label="estimate",
                  tools=tools, x_range=f_err.x_range, name="plot_adaptive")
    def jcolor(i):
        return JOINT_COLORS[i % len(JOINT_COLORS)]

    for i in range(n):
        f_err.line("t", f"e{i + 1}", source=src, color=jcolor(i), legend_label=f"joint {i + 1}")
        f_log.line("t", f"abs_e{i + 1}", source=log_src, color=jcolor(i), legend_label=f"joint {i + 1}")
        f_tau.line("t", f"tau{i + 1}", source=src, color=jcolor(i), legend_label=f"tau{i + 1}")
    cmp_renderers = []
    cmp_joint = {}
    if n <= 2:  # one legend entry per joint, in the comparison's own colours
        for i in range(n):
            for fig, col in ((f_err, f"e{i + 1}"), (f_log, f"abs_e{i + 1}"), (f_tau, f"tau{i + 1}")):
                cmp_joint[len(cmp_renderers)] = i + 1
                cmp_renderers.append(fig.line("t", col, source=cmp_log_src if fig is f_log else cmp_src,
                                              color=CMP_COLORS[i], line_dash="dashed",
                                              line_width=1.5, legend_label=f"compare, joint {i + 1}"))
    else:  # dashed in each joint's colour, one legend entry for all joints
        for fig, prefix in ((f_err, "e"), (f_log, "abs_e"), (f_tau, "tau")):
            rs = [fig.line("t", f"{prefix}{i + 1}", source=cmp_log_src if fig is f_log else cmp_src,
                           color=jcolor(i), line_dash="dashed",
                           line_width=1.5) for i in range(n)]
            cmp_renderers += rs
            fig.legend.items.append(LegendItem(label="compare (dashed)", renderers=rs))
    f_sig.line("t", "sigma", source=src, color="#2ca02c", legend_label="this run")
    cmp_renderers.append(f_sig.line("t", "sigma", source=cmp_src, color=CMP_COLORS[1], line_dash="dashed",
                                    legend_label="compare"))
    state_lines = [f_ad.line("t", f"x{j}", source=src, color=STATE_COLORS[j % len(STATE_COLORS)], line_width=1.5)
                   for j in range(n_lines)]
    from bokeh.models import Legend

    ad_legend = Legend(items=[LegendItem(label=f"x{j}", renderers=[state_lines[j]]) for j in range(n_lines)],
                       location="top_left")
    f_ad.add_layout(ad_legend)
    for fig in (f_err, f_log, f_tau, f_sig, f_ad):
        fig.legend.click_policy = "hide"
        fig.legend.label_text_font_size = "8pt"
        fig.legend.background_fill_alpha = 0.6
        fig.toolbar.logo = None
        if n > 2:  # a legend row per few joints, not one line each
            fig.legend.ncols = min(n, 4) if fig is not f_ad else n
    for r in cmp_renderers:
        r.visible = False
    cmp_items = [(it, cmp_joint.get(cmp_renderers.index(it.renderers[0])))
                 for fig in (f_err, f_log, f_tau, f_sig) for it in fig.legend.items
                 if it.renderers and it.renderers[0] in cmp_renderers]
    for it, _ in cmp_items:
        it.visible = False

    # ---- inputs --------------------------------------------------------------------------------
    def header(text):
        return Div(text=f"<div style='font-weight:600;margin:6px 0 0 0;color:#334'>{text}</div>", width=300)

    ctrl_sel = Select(title="controller", value=base.controller, name="controller", width=300,
                      options=[(c.name, f"{c.name}: {c.DESCRIPTION or c.LABEL}") for c in registry.families()])
    opts_col = column(width=300, name="options_box")
    gains_col = column(width=305, name="gains_box", height=330, styles={"overflow-y": "auto", "overflow-x": "hidden"})
    cases = case_labels(base)
    if robot is None:
        first_case = "custom" if base.q0 is not None else str(base.case)
        q0_start = paper.CASES[base.case] if base.q0 is None else base.q0
    else:
        first_case = "custom" if base.q0 is not None else "home"
        q0_start = base.robot_setup()[0].q0 if base.q0 is None else base.q0
    case_sel = Select(title="initial state", value=first_case, options=list(cases.items()), name="case", width=300)
    q0_in = [NumericInput(title=f"q0 joint {i + 1} [rad]", value=float(v), mode="float", name=f"q0_{i + 1}",
                          width=145, disabled=first_case != "custom") for i, v in enumerate(q0_start)]
    dist_in = Spinner(title="disturbance (26) scale" if robot is None else "disturbance scale (0 = none)",
                      value=float(base.disturbance_scale), step=0.25, low=0.0, name="disturbance_scale", width=145)
    lim_in = NumericInput(title="torque limit [N m] (empty: none)", value=base.torque_limit, mode="float",
                          name="torque_limit", width=145, placeholder="none")
    noise_in = Spinner(title="noise on q, std [rad]", value=float(base.noise_q), step=1e-4, low=0.0,
                       format="0.[00000]", name="noise_q", width=145)
    periods = ["continuous"] + [f"{p * 1e3:g} ms" for p in CONTROL_PERIODS if p]
    first_period = "continuous" if base.control_period is None else f"{base.control_period * 1e3:g} ms"
    period_sel = Select(title="control period", value=first_period if first_period in periods else "continuous",
                        name="control_period", width=145, options=periods)
    log_toggle = Toggle(label="log scale |e|", active=False, name="log_scale", width=120)
    cmp_sel = Select(title="compare with", value="none", options=COMPARE_CHOICES, name="compare", width=190)
    pin_btn = Button(label="pin this configuration", name="pin", width=190)
    cmd_box = TextAreaInput(title="equivalent command", value="", rows=3, name="command", width=560)
    copy_btn = Button(label="Copy as command", button_type="primary", name="copy_command", width=150)
    dl_btn = Button(label="Download gains (.toml)", button_type="success", name="download_gains", width=170)
    status = Div(text="", name="status", width=1140)
    error = Div(text="", name="error", width=1140)
    bound = Div(text="", name="bound", width=540)
    cmd_note = Div(text="", name="command_note", width=560)
    timing = Div(text="", name="timing", width=540)

    table = Div(text="", name="metrics", width=540)

    copy_btn.js_on_click(CustomJS(args=dict(box=cmd_box), code="""
        const text = box.value;
        if (navigator.clipboard && window.isSecureContext) { navigator.clipboard.writeText(text).catch(() => {}); }
        window.__fixedtime_copied = text;
    """))
    dl_btn.js_on_click(CustomJS(args=dict(src=toml_src), code="""
        const text = src.data.text[0];
        if (!text) { alert('The gains break a rule (see the message above): nothing to download.'); return; }
        const blob = new Blob([text], {type: 'application/toml'});
        const a = document.createElement('a');
        a.href = URL.createObjectURL(blob);
        a.download = src.data.name[0];
        document.body.appendChild(a); a.click(); a.remove();
        window.__fixedtime_downloaded = text;
    """))

    # ---- dynamic controller inputs -------------------------------------------------------------
    def gain_widget(spec, value):
        if spec.odd:
            w = Slider(title=f"{spec.key} (odd)", start=1, end=max(31, int(spec.default) * 3), step=2, value=value,
                       name=f"gain_{spec.key}", width=270)
        else:
            step = 10 ** math.floor(math.log10(abs(spec.default))) / 10 if spec.default else 0.1
            w = Spinner(title=spec.key, value=value, step=step, name=f"gain_{spec.key}", width=140,
                        format="0.[000000]")
        w.on_change("value", lambda attr, old, new, key=spec.key: on_gain(key, new))
        return w

    def option_widget(opt, allowed, value):
        w = Select(title=opt, value=value, options=list(allowed), name=f"option_{opt}", width=145)
        on_choice(w, lambda attr, old, new, opt=opt: on_option(opt, new))
        return w

    built = {}

    def build_controller_inputs(name):
        """Show the option and gain inputs of ``name`` (made once per controller and kept, so that
        switching back shows the values left there)."""
        if name not in built:
            cls = registry.lookup(name)
            opts = state["options"][name]
            opt_rows = [row(*ws) for ws in _pairs([option_widget(o, a, opts.get(o, a[0]))
                                                   for o, a in cls.OPTIONS.items()])]
            vals = state["gains"][name]
            widgets = [gain_widget(s, vals[s.key]) for s in base.with_(controller=name, gains={}, options={}).gain_specs()]
            sliders = [w for w in widgets if isinstance(w, Slider)]
            spins = [w for w in widgets if not isinstance(w, Slider)]
            built[name] = (opt_rows, sliders + [row(*ws) for ws in _pairs(spins)])
        opts_col.children, gains_col.children = built[name]

    # ---- state -> run ----------------------------------------------------------------------------
    def scenario_kw():
        q0 = None
        if case_sel.value == "custom":
            q0 = tuple(float(w.value) if w.value is not None else float("nan") for w in q0_in)
        period = None if period_sel.value == "continuous" else float(period_sel.value.split()[0]) * 1e-3
        case = int(case_sel.value) if case_sel.value.isdigit() else base.case
        return dict(case=case, q0=q0, robot=robot, t_final=base.t_final, seed=base.seed,
                    disturbance_scale=float(dist_in.value if dist_in.value is not None else base.disturbance_scale),
                    torque_limit=None if lim_in.value is None else float(lim_in.value),
                    noise_q=float(noise_in.value or 0.0), control_period=period)

    def current_cfg():
        name = ctrl_sel.value
        return ExploreConfig(controller=name, options=dict(state["options"][name]),
                             gains=dict(state["gains"][name]), **scenario_kw())

    def compare_cfg(cfg):
        which = cmp_sel.value
        if which == "none":
            return None
        if which == "pinned":
            p = state["pinned"]
            return None if p is None else p.with_(**scenario_kw())
        return ExploreConfig(controller=which, **scenario_kw())

    def show_main(data):
        """Plot this run's data (None: none)."""
        src.data = empty_data(n) if data is None else data
        state["main_on_page"] = data
        sync_log()

    def show_compare(data):
        """Plot the comparison's data (None: none); only a change goes to the page, where each
        new data source redraws the plots."""
        if data is not state["cmp_on_page"]:
            cmp_src.data = empty_data(n) if data is None else data
            state["cmp_on_page"] = data
        sync_log()

    def sync_log():
        """While the log-scale plot is shown, give it |e| of the data on the page (a change only)."""
        if not log_toggle.active:
            return
        for key, source in (("main_on_page", log_src), ("cmp_on_page", cmp_log_src)):
            data = state[key]
            if state["log_" + key] is not data:
                source.data = {c: np.zeros(0) if data is None else data[c] for c in log_cols}
                state["log_" + key] = data

    def clear(msg):
        show_main(None)
        show_compare(None)
        msrc.data = {**msrc.data, **{c: blank for c in jcols + ccols}}
        mraw.data = {c: np.zeros(0) for c in jcols + ccols}
        table.text = _metrics_html(msrc.data, False)
        toml_src.data = {"text": [""], "name": toml_src.data["name"]}
        bound.text = ""
        cmd_box.value = ""
        cmd_note.text = ""
        error.text = (f"<div style='background:#fde8e8;border-left:5px solid #c62828;padding:8px 12px;"
                      f"color:#8a1c1c'><b>invalid input - plots and metrics cleared:</b> {html.escape(msg)}</div>")

    def update():
        state["pending"] = False
        t_start = time.perf_counter()
        state["runs"] += 1
        k = state["runs"]
        try:
            cfg = current_cfg()
            res, ctrl = run_config(cfg)
        except (ValueError, TypeError) as exc:
            clear(str(exc))
            status.text = _banner("error", f"run #{k}: not simulated", k)
            return
        t_sim = time.perf_counter() - t_start
        ccfg = compare_cfg(cfg)
        cres = None
        cmsg = ""
        if ccfg is not None:
            last = state["compared"]
            if last is not None and last[0] == ccfg:  # the same comparison as the last run: reuse it
                cres, cplot, cvals = last[1:]
            else:
                try:
                    cres, _ = run_config(ccfg)
                    cplot, cvals = plot_data(cres), metric_values(cres)
                    state["compared"] = (ccfg, cres, cplot, cvals)
                except (ValueError, TypeError) as exc:
                    cmsg = f"comparison not run: {exc}"
        t_both = time.perf_counter() - t_start
        error.text = ""
        show_main(plot_data(res))
        show_compare(cplot if cres is not None else None)
        for r in cmp_renderers:
            r.visible = cres is not None
        for item, joint in cmp_items:
            item.visible = cres is not None
            if cres is not None:
                who = _compare_name(cmp_sel.value, ccfg)
                item.label = {"value": f"{who}, joint {joint}" if joint else who}
        labels = state_labels(cfg.controller, n, ctrl.n_state)
        for j, item in enumerate(ad_legend.items):
            on = j < len(labels)
            state_lines[j].visible = on
            item.label = {"value": labels[j] if on else ""}
            item.visible = on
        f_ad.title.text = "adaptive gains" if ctrl.n_state else "adaptive gains (ctc has none)"
        vals = metric_values(res)
        if cres is None:
            cvals = [[float("nan")] * n for _ in METRIC_ROWS]
        msrc.data = {"metric": [r[0] for r in METRIC_ROWS],
                     **{c: [_fmt_num(v[i]) for v in vals] for i, c in enumerate(jcols)},
                     **{c: [_fmt_num(v[i]) for v in cvals] for i, c in enumerate(ccols)}}
        table.text = _metrics_html(msrc.data, cres is not None)
        mraw.data = {**{c: np.array([v[i] for v in vals]) for i, c in enumerate(jcols)},
                     **{c: np.array([v[i] for v in cvals]) for i, c in enumerate(ccols)}}
        if isinstance(ctrl.gains, FTNSMGains):  # the theorem's gains
            per, total = theorem1_bound(ctrl.gains, n)
            bound.text = (f"<b>Theorem 1 (15)</b>: on the sliding surface the error settles within "
                          f"<b>{total:.3f} s</b> ("
                          + (", ".join(f"joint {i + 1} {p:.3f} s" for i, p in enumerate(per)) if n <= 2
                             else "joints 1-" + str(n) + ": " + ", ".join(f"{p:.3f}" for p in per) + " s")
                          + ")")
        else:
            bound.text = "<b>Theorem 1 (15)</b>: for the FTNSM only"
        command, notes = to_command(cfg)
        cmd_box.value = command
        cmd_note.text = ("" if not notes else "<span style='color:#a35c00'>not on the command line: "
                         + html.escape("; ".join(notes)) + "</span>")
        toml_src.data = {"text": [gains_toml(cfg)], "name": [f"gains_{cfg.controller}.toml"]}
        if res.ok:
            msg = f"run #{k}: ok"
            kind = "ok"
        else:
            msg = f"run #{k}: {res.status} - {res.message}"
            kind = "warn"
        if cres is not None and not cres.ok:
            msg += f" | comparison {cres.status}: {cres.message}"
        if cmsg:
            msg += " | " + cmsg
        status.text = _banner(kind, msg, k)
        timing.text = (f"simulate {res.wall_time * 1e3:.0f} ms (kernel) / {t_sim * 1e3:.0f} ms (build + run)"
                       + (f", with comparison {t_both * 1e3:.0f} ms" if ccfg is not None else "")
                       + f"; server update {(time.perf_counter() - t_start) * 1e3:.0f} ms")

    def schedule():
        if not state["pending"]:
            state["pending"] = True
            doc.add_next_tick_callback(update)

    def on_gain(key, value):
        state["gains"][ctrl_sel.value][key] = value
        schedule()

    def on_option(opt, value):
        state["options"][ctrl_sel.value][opt] = value
        schedule()

    def on_controller(attr, old, new):
        build_controller_inputs(new)
        schedule()

    def on_case(attr, old, new):
        custom = new == "custom"
        for w in q0_in:
            w.disabled = not custom
        if not custom:
            start = paper.CASES[int(new)] if robot is None else base.robot_setup()[0].q0
            for w, v in zip(q0_in, start):
                w.value = float(v)
        schedule()

    def on_log(attr, old, new):
        f_err.visible = not new
        f_log.visible = bool(new)
        sync_log()

    def on_pin():
        cfg = current_cfg()
        try:
            run_config(cfg.with_(t_final=0.001))
        except (ValueError, TypeError) as exc:
            error.text = _banner("error", f"cannot pin: {exc}", state["runs"])
            return
        state["pinned"] = cfg
        pin_btn.label = f"pinned: {cfg.controller} (re-pin)"
        cmp_sel.value = "pinned"
        schedule()

    on_choice(ctrl_sel, on_controller)
    on_choice(case_sel, on_case)

    def on_input(attr, old, new):
        schedule()

    for w in (*q0_in, dist_in, lim_in, noise_in):
        w.on_change("value", on_input)
    for w in (period_sel, cmp_sel):
        on_choice(w, on_input)
    log_toggle.on_change("active", on_log)
    pin_btn.on_click(on_pin)

    build_controller_inputs(base.controller)

    if robot is None:
        what = "the paper's two-link arm, reference (27), disturbance (26)"
    else:
        plant = base.robot_setup()[0].plant
        kappa = base.robot_setup()[1]
        what = (f"robot {html.escape(robot.robot)}: {n} joints ({html.escape(', '.join(plant.joint_names))}); "
                f"model masses x {1 - robot.mass_error:g}; reference: sinusoid {robot.amplitude:g} rad at "
                f"{robot.omega:g} rad/s around the home posture"
                + (f"; robust gains scaled by kappa = {kappa:.3g}" if kappa is not None else ""))
    title = Div(text="<div style='font-size:20px;font-weight:700;color:#1a2a44'>fixedtime explore</div>"
                     f"<div style='color:#556;font-size:12px'>{what}; {base.t_final:g} s, RK4 at 1 ms, "
                     "rerun on every change</div>", width=300, name="title")
    left = column(title, header("controller"), ctrl_sel, opts_col, header("gains"), gains_col,
                  header("scenario"), case_sel, *[row(*ws) for ws in _pairs(q0_in)], row(dist_in, lim_in),
                  row(noise_in, period_sel), width=310, name="inputs")
    actions = row(cmp_sel, column(Div(text="&nbsp;", height=14), pin_btn),
                  column(Div(text="&nbsp;", height=14), log_toggle))
    # Each part of the page is a root of its own, placed by PAGE_TEMPLATE: BokehJS lays out
    # each root by itself, so a new text in the status line or the metrics table, or a plot
    # whose axis labels change width, re-measures that part alone, not the whole page.
    for part in (left, status, error, table, timing,
                 bound, column(actions, cmd_box, cmd_note, row(copy_btn, dl_btn), name="actions"),
                 f_err, f_log, f_tau, f_sig, f_ad):
        doc.add_root(part)
    doc.template = _page_template()
    doc.add_root(mraw)  # the metrics as numbers, for scripts and tests (not drawn)
    doc.add_root(msrc)  # the same as shown (strings)
    doc.title = "fixedtime explore"
    update()


#: where each root of the page goes (the default Bokeh page with its contents block replaced)
PAGE_LAYOUT = """{% extends base %}
{% block contents %}
<div style="display:flex;flex-direction:row;align-items:flex-start">
  <div>{{ embed(roots.inputs) }}</div>
  <div style="display:flex;flex-direction:column">
    {{ embed(roots.status) }}
    {{ embed(roots.error) }}
    <div style="display:flex;flex-direction:row;align-items:flex-start">
      <div style="display:flex;flex-direction:column">{{ embed(roots.metrics) }}{{ embed(roots.timing) }}</div>
      <div style="display:flex;flex-direction:column">{{ embed(roots.bound) }}{{ embed(roots.actions) }}</div>
    </div>
    <div style="display:flex;flex-direction:row;align-items:flex-start">
      <div style="display:flex;flex-direction:column">{{ embed(roots.plot_error) }}{{ embed(roots.plot_error_log) }}</div>
      {{ embed(roots.plot_torque) }}
    </div>
    <div style="display:flex;flex-direction:row;align-items:flex-start">
      {{ embed(roots.plot_sigma) }}{{ embed(roots.plot_adaptive) }}
    </div>
  </div>
</div>
{{ embed(roots.metrics_values) }}{{ embed(roots.metrics_table) }}
{% endblock %}
"""


def _page_template():
    from jinja2 import Template

    return Template(PAGE_LAYOUT)


def _compare_name(which, cfg):
    if which == "pinned":
        return f"pinned {cfg.controller}"
    return which


def _metrics_html(data, compare):
    n = sum(1 for c in data if c.startswith("j"))
    head = "<th style='text-align:left'>metric</th>" + "".join(f"<th>joint {i + 1}</th>" for i in range(n))
    if compare:
        head += "".join(f"<th style='color:#0e7c86'>compare {i + 1}</th>" for i in range(n))
    cols = [f"j{i + 1}" for i in range(n)] + ([f"c{i + 1}" for i in range(n)] if compare else [])
    rows = []
    for r, label in enumerate(data["metric"]):
        cells = [data[c][r] for c in cols]
        bg = "#f4f6fa" if r % 2 else "#ffffff"
        rows.append(f"<tr style='background:{bg}'><td style='padding:3px 8px'>{html.escape(label)}</td>"
                    + "".join(f"<td style='padding:3px 8px;text-align:right;font-variant-numeric:tabular-nums'>"
                              f"{html.escape(c)}</td>" for c in cells) + "</tr>")
    text = ("<table style='border-collapse:collapse;font-size:13px;width:100%;border:1px solid #dde'>"
            f"<thead style='background:#e8ecf4'><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>")
    if n > 2:  # many joints: one line per metric, and the table scrolls sideways inside its box
        text = text.replace("<table style='", "<table style='white-space:nowrap;", 1)
        text = f"<div style='overflow-x:auto;max-width:540px'>{text}</div>"
    return text


def _pairs(items):
    return [items[i:i + 2] for i in range(0, len(items), 2)]


def _banner(kind, text, k):
    color = {"ok": ("#e8f5e9", "#2e7d32", "#1b5e20"), "warn": ("#fff4e5", "#ef6c00", "#8a4b00"),
             "error": ("#fde8e8", "#c62828", "#8a1c1c")}[kind]
    return (f"<div data-run='{k}' data-kind='{kind}' style='background:{color[0]};border-left:5px solid "
            f"{color[1]};padding:6px 12px;color:{color[2]}'>{html.escape(text)}</div>")
