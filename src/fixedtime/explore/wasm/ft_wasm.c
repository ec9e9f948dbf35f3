/* The fixedtime engine's entry points for the browser: the engine's own C files
 * (src/fixedtime/c, the same list the native build compiles) linked with this file
 * into one WebAssembly module, engine.wasm, with no imports (the libm is linked into
 * the module, wasi-libc's; no allocation from libc: a bump allocator over the
 * module's memory, reset before every run).
 *
 * The page's worker writes the rows of a run (the same rows fixedtime.simulate
 * hands the native engine: plant and model parameter rows, the law's gains row and
 * option codes, the initial state, the reference and disturbance on the half-step
 * grid) into buffers it asks for with ftw_alloc, calls ftw_run, and reads the
 * outputs back. The time grid is laid once per page (it is the same for every run
 * of the page's horizon, and for every shorter preview: rows 0 .. 2N of it) and kept
 * below the arena's floor (ftw_keep), so that a run writes only its own rows. Every
 * check the Python extension makes before a run (families, joint and state counts,
 * row lengths, the plant rows' own check, the option codes against the law's table,
 * the law's prepare) is made here too: a row the page could craft never reaches the
 * loop unchecked. */
#include <stddef.h>
#include <stdint.h>

#include "ft_engine.h"
#include "ft_loop.h"

extern unsigned char __heap_base;
static uintptr_t heap_top = 0;
static uintptr_t heap_floor = 0; /* what ftw_reset keeps: buffers allocated before ftw_keep */

#define FTW_PAGE 65536u

/* a fresh arena: every buffer allocated since the last ftw_keep is released */
__attribute__((export_name("ftw_reset"))) void ftw_reset(void) {
    heap_top = heap_floor ? heap_floor : (uintptr_t)&__heap_base;
}

/* keep every buffer allocated so far across later resets (the page's time grid) */
__attribute__((export_name("ftw_keep"))) void ftw_keep(void) {
    if (heap_top == 0) ftw_reset();
    heap_floor = heap_top;
}

/* `bytes` of memory aligned to 16 bytes; 0 when the memory cannot grow */
__attribute__((export_name("ftw_alloc"))) uintptr_t ftw_alloc(uint32_t bytes) {
    uintptr_t p, end, have;
    if (heap_top == 0) ftw_reset();
    p = (heap_top + 15u) & ~(uintptr_t)15u;
    end = p + bytes;
    have = (uintptr_t)__builtin_wasm_memory_size(0) * FTW_PAGE;
    if (end > have) {
        uintptr_t pages = (end - have + FTW_PAGE - 1) / FTW_PAGE;
        if (__builtin_wasm_memory_grow(0, pages) == (uintptr_t)-1) return 0;
    }
    heap_top = end;
    return p;
}

/* error codes of ftw_run (negative; >= 0 is the run's FT_STATUS_*) */
#define FTW_E_FAMILY -1  /* unknown plant, model or law code */
#define FTW_E_SHAPE -2   /* joints, states or a row length that do not fit the families */
#define FTW_E_PARAMS -3  /* a plant or model row its family refuses */
#define FTW_E_OPTIONS -4 /* an option code outside the law's table */
#define FTW_E_PREPARE -5 /* gains the law cannot prepare */
#define FTW_E_MEMORY -6  /* the memory cannot grow */
#define FTW_E_SETTINGS -7

/* The run settings and rows, as one array of doubles `spec` (integers held exactly):
 *  [0] plant code, [1] model code, [2] law code, [3] n, [4] nx, [5] N, [6] t0, [7] dt,
 *  [8] hold, [9] every, [10] delay, [11] anti_windup, [12] quantization, [13] bound,
 *  [14] seed, [15] plant row length, [16] model row length, [17] gains row length,
 *  [18] option codes
 * then, in order: torque_limit (n), noise_q (n), noise_dq (n), plant row, model row,
 * gains row, option codes, q0 (n), dq0 (n), xc0 (nx).
 * grid: q_d, dq_d, ddq_d, d, each grid_rows x n (grid_rows >= 2N + 1: the rows of the
 * half-step grid from t0; a run of N steps reads the first 2N + 1 of each).
 * out: q, dq, tau ((N + 1) x n each), xc ((N + 1) x nx), sig (N + 1), then klast (1).
 * Returns the status or an FTW_E_*. */
__attribute__((export_name("ftw_run"))) int ftw_run(const double *spec, const double *grid, uint32_t grid_rows, double *out) {
    const ft_plant_family *plant, *model;
    const ft_law_family *law;
    ft_run_settings s;
    ft_run_model m;
    ft_run_rows r;
    ft_grid g;
    ft_int *ocodes, *iwork, klast = -1;
    double *work, *params;
    const double *p;
    int n, nx, k, status;
    long plen, mlen, glen, olen;
    size_t S, G;

    plant = ft_plant_family_of((int)spec[0]);
    model = ft_plant_family_of((int)spec[1]);
    law = ft_law_family_of((int)spec[2]);
    if (!plant || !model || !law) return FTW_E_FAMILY;
    n = (int)spec[3];
    nx = (int)spec[4];
    if (n < 1 || n > 64 || nx < 0 || nx != law->n_state(n)) return FTW_E_SHAPE;
    plen = (long)spec[15];
    mlen = (long)spec[16];
    glen = (long)spec[17];
    olen = (long)spec[18];
    if (plen != plant->param_size(n, 0) || mlen != model->param_size(n, 1) || glen != law->gains_size(n) ||
        olen != law->n_options)
        return FTW_E_SHAPE;
    if (!(spec[5] >= 1 && spec[5] <= 1e8) || !(spec[7] > 0) || !(spec[9] >= 1) || !(spec[13] > 0) ||
        (double)grid_rows < 2.0 * spec[5] + 1.0)
        return FTW_E_SETTINGS;
    s.n = n;
    s.nx = nx;
    s.N = (ft_int)spec[5];
    s.t0 = spec[6];
    s.dt = spec[7];
    s.hold = (int)spec[8];
    s.every = (ft_int)spec[9];
    s.delay = (int)spec[10];
    s.anti_windup = (int)spec[11];
    s.quantization = spec[12];
    s.bound = spec[13];
    if ((s.hold != FT_HOLD_STAGE && s.hold != FT_HOLD_ZOH) || (s.delay != 0 && s.delay != 1) ||
        (s.anti_windup != FT_ANTI_WINDUP_OFF && s.anti_windup != FT_ANTI_WINDUP_ON) || !(s.quantization >= 0))
        return FTW_E_SETTINGS;
    p = spec + 19;
    s.torque_limit = p;
    s.noise_q = p + n;
    s.noise_dq = p + 2 * n;
    s.noisy = 0;
    for (k = 0; k < 3 * n; ++k) {
        if (k >= n && p[k] != 0.0) s.noisy = 1;
        if (!(p[k] >= 0.0)) return FTW_E_SETTINGS;
    }
    p += 3 * n;
    s.save_every = 1;
    s.metrics = 0;
    s.w0 = s.w1 = 0.0;
    s.tols = NULL;
    s.n_tols = 0;
    s.sigma_band = 0.0;

    m.plant = plant;
    m.model = model;
    m.law = law;
    m.plant_p = p;
    p += plen;
    m.model_p = p;
    p += mlen;
    if ((plant->check_params && !plant->check_params(m.plant_p, n)) ||
        (model->check_params && !model->check_params(m.model_p, n)))
        return FTW_E_PARAMS;
    ocodes = (ft_int *)ftw_alloc((uint32_t)((olen > 0 ? olen : 1) * sizeof(ft_int)));
    params = (double *)ftw_alloc((uint32_t)((law->params_size(n) > 0 ? law->params_size(n) : 1) * sizeof(double)));
    work = (double *)ftw_alloc((uint32_t)(ft_run_work_size(&m, n, nx) * sizeof(double)));
    iwork = (ft_int *)ftw_alloc((uint32_t)(ft_run_iwork_size(n, 0) * sizeof(ft_int)));
    if (!ocodes || !params || !work || !iwork) return FTW_E_MEMORY;
    for (k = 0; k < olen; ++k) {
        double c = p[glen + k];
        if (c != (double)(ft_int)c || c < 0 || (law->option_values && c >= law->option_values[k]))
            return FTW_E_OPTIONS;
        ocodes[k] = (ft_int)c;
    }
    if (!law->prepare(n, p, ocodes, params)) return FTW_E_PREPARE;
    m.law_params = params;
    p += glen + olen;
    r.q0 = p;
    r.dq0 = p + n;
    r.xc0 = p + 2 * n;
    r.seed = (ft_int)spec[14];
    S = (size_t)s.N + 1;
    G = (size_t)grid_rows * (size_t)n;
    g.q_d = grid;
    g.dq_d = grid + G;
    g.ddq_d = grid + 2 * G;
    g.d = grid + 3 * G;
    r.q = out;
    r.dq = out + S * n;
    r.tau = out + 2 * S * n;
    r.xc = nx > 0 ? out + 3 * S * n : NULL;
    r.sig = out + 3 * S * n + S * nx;
    r.metrics = NULL;
    status = ft_run(&m, &g, &s, &r, work, iwork, &klast);
    out[3 * S * n + S * nx + S] = (double)klast;
    return status;
}
