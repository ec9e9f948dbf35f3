/* Adaptive FTNSM: sliding variable (12)-(14), its derivative (16)-(17), law
 * (19)-(22), adaptive term (23), adaptation (24), on the nominal model.
 *
 * z1 = q - q_d, z2 = dq - dq_d, S = a1 sig^Theta(z1) + a2 sigma_d(z1),
 * sigma = z2 + chi S,
 * tau = C0 dq + G0 + M0 (ddq_d - chi_dot S - chi S_dot
 *                        - Omega (alpha3 sig^phi(s) + alpha4 sig^e(s) + alpha5 s) - u_v),
 * dh1 = ell1 (||sigma|| - d1 h1),  dh2 = ell2 (||sigma|| Gm - d2 h2),
 * Gm = ||q|| + ||dq||^2.  The options select the readings of the printed paper;
 * discretization = IMPLICIT replaces the reaching term and (24) by their implicit
 * (consistent) discretisation over loop.period (below). */
#include "ft_math.h"

#define FT_Z_FLOOR 1e-12 /* rad; guards |z1|^(r-1) when sbar_switch = TOL picks the power branch near 0 */

void ft_ftnsm_init(ft_ftnsm_state *state, const ft_ftnsm_options *options) {
    int i;
    state->h[0] = options->h0[0];
    state->h[1] = options->h0[1];
    state->ticks = 0;
    for (i = 0; i < FT_NDOF; ++i) {
        state->j1[i] = 0.0;
        state->j2[i] = 0.0;
        state->jkey_Delta[i] = 0.0; /* Delta > 0: the first step fills the cache */
    }
    state->jkey_r = 0.0;
    state->jkey_code = -1;
}

/* j1, j2 of (13) per joint for the gains' Delta and r = Theta3/Theta4: two pow
 * calls per joint that depend on the gains only, so they are kept in the state */
static inline FT_ALWAYS_INLINE void ftnsm_j_coefficients(const ft_ftnsm_gains *g, int jcode, double r,
                                                         ft_ftnsm_state *state) {
    int i, same = state->jkey_code == jcode && state->jkey_r == r;
    for (i = 0; i < FT_NDOF && same; ++i) same = state->jkey_Delta[i] == g->Delta[i];
    if (same) return;
    for (i = 0; i < FT_NDOF; ++i) {
        const double D = g->Delta[i];
        if (jcode == FT_J_COEFF_DERIVED) {
            state->j1[i] = (2.0 - r) * pow(D, r - 1.0);
            state->j2[i] = (r - 1.0) * pow(D, r - 2.0);
        } else {
            const double T3 = (double)g->Theta3, T4 = (double)g->Theta4;
            state->j1[i] = (2.0 * T4 - T3 / T4) * pow(D, r - 1.0);
            state->j2[i] = (T3 - T4 / T4) * pow(D, r - 2.0);
        }
        state->jkey_Delta[i] = D;
    }
    state->jkey_r = r;
    state->jkey_code = jcode;
}

/* ---- implicit (consistent) discretisation of the reaching law --------------------------
 * At a tick of period h the sample sigma_k gives sigma_{k+1} = s, the solution of
 *     s = sigma_k - h R(s),  R(s) = Omega(||s||) (a3 sig^phi(s) + a4 sig^e(s) + a5 s) + u_v(s; K),
 * and the command uses (sigma_k - s) / h in place of R(sigma_k). Per joint, for a fixed
 * value w of Omega, a + h (w F(a) + U(a)) = |sigma_k,i| is strictly increasing in
 * a = |s_i| >= 0, so its root lies in [0, |sigma_k,i|] and s_i has the sign of sigma_k,i.
 * Omega couples the joints through rho = ||s||: rho - ||s(Omega(rho))|| is strictly
 * increasing on [0, ||sigma_k||]. The functions below are those of the Python package
 * (fixedtime.controllers.ftnsm: _impl_residual, implicit_joint, _impl_sweep,
 * implicit_update, _ftnsm_implicit), with the same caps, tolerances and order of
 * operations. */

#define FT_IMPL_MAXIT 400 /* Newton steps per joint (bisection alone needs ~60 + log2(|sigma| / |s|)) */
#define FT_IMPL_RFIT 200  /* regula falsi steps on rho */
#define FT_IMPL_RTOL (4.0 * 2.220446049250313e-16)

/* the fixed parameters of one joint's equation */
typedef struct {
    double h, w, a3, a4, a5, ph, phi_hi, e2, K, Gam;
    int phi_el, second_phi, uv;
} ftnsm_impl_eq;

/* G(a) = a + h (w F(a) + U(a)) - b on a >= 0, and G'(a) into *dG */
static double ftnsm_impl_residual(double a, double b, const ftnsm_impl_eq *p, double *dG) {
    double ph = p->ph, e2 = p->e2, p1, d1, p2, d2, F, dF, U, dU;
    const double K = p->K, Gam = p->Gam;
    if (p->phi_el) {
        ph = ft_switch_exponent(a, p->phi_hi);
        if (p->second_phi) e2 = ph;
    }
    if (a == 0.0) {
        *dG = HUGE_VAL;
        return -b;
    }
    ft_pow_slope(a, ph, &p1, &d1);
    ft_pow_slope(a, e2, &p2, &d2);
    F = p->a3 * p1 + p->a4 * p2 + p->a5 * a;
    dF = p->a3 * d1 + p->a4 * d2 + p->a5;
    if (p->uv == FT_UV_CORLESS) {
        if (K * a >= Gam) {
            U = K;
            dU = 0.0;
        } else {
            U = a * K * K / Gam;
            dU = K * K / Gam;
        }
    } else if (a >= Gam) {
        U = K;
        dU = 0.0;
    } else if (p->uv == FT_UV_LINEAR) {
        U = a * K / Gam;
        dU = K / Gam;
    } else { /* printed: refused by the step, kept so that the function stays total */
        U = a * K * K / (Gam * Gam);
        dU = K * K / (Gam * Gam);
    }
    *dG = 1.0 + p->h * (p->w * dF + dU);
    return a + p->h * (p->w * F + U) - b;
}

/* the root s of s + h (w f(s) + u_v(s)) = sg for one joint: safeguarded Newton on
 * the bracket [0, |sg|] (bisection whenever a Newton step leaves it or is not
 * finite), to round-off */
static double ftnsm_impl_joint(double sg, const ftnsm_impl_eq *p) {
    double b, lo, hi, x, G, dG, xn, r;
    int it;
    if (sg == 0.0) return 0.0;
    b = fabs(sg);
    lo = 0.0;
    hi = b;
    x = b;
    for (it = 0; it < FT_IMPL_MAXIT; ++it) {
        G = ftnsm_impl_residual(x, b, p, &dG);
        if (G == 0.0) {
            lo = x;
            hi = x;
            break;
        }
        if (G > 0.0 || !isfinite(G))
            hi = x;
        else
            lo = x;
        if (hi - lo <= FT_IMPL_RTOL * hi) break;
        xn = isfinite(G) && isfinite(dG) && dG > 0.0 ? x - G / dG : -1.0;
        if (!(lo < xn && xn < hi)) {
            xn = 0.5 * (lo + hi);
        } else if (fabs(xn - x) <= FT_IMPL_RTOL * x) {
            /* a converged Newton step: one more evaluation tightens the bracket onto it */
            x = xn;
            G = ftnsm_impl_residual(x, b, p, &dG);
            if (G >= 0.0)
                hi = x;
            else
                lo = x;
            break;
        }
        x = xn;
    }
    /* of the bracket ends (within round-off of the root) the one with the smaller residual */
    r = hi;
    if (lo != hi && lo > 0.0) {
        const double Gl = ftnsm_impl_residual(lo, b, p, &dG);
        const double Gh = ftnsm_impl_residual(hi, b, p, &dG);
        if (fabs(Gl) <= fabs(Gh)) r = lo;
    }
    return sg > 0.0 ? r : -r;
}

/* s(Omega(rho)) of every joint into snew; returns ||s|| */
static double ftnsm_impl_sweep(const ft_ftnsm_gains *g, const ft_ftnsm_options *o, double h, double rho,
                               double phi_norm, double K, const double sig[FT_NDOF], double snew[FT_NDOF]) {
    ftnsm_impl_eq p;
    double acc = 0.0;
    int i;
    p.h = h;
    p.w = 1.0 + g->Psi - g->Psi * exp(-g->nu * ft_abspow(rho, g->mu));
    p.a3 = g->alpha3;
    p.a4 = g->alpha4;
    p.a5 = g->alpha5;
    p.ph = phi_norm;
    p.phi_hi = (double)g->phi1 / (double)g->phi2;
    p.phi_el = o->phi_switch == FT_PHI_SWITCH_ELEMENT;
    p.second_phi = o->second_exponent == FT_SECOND_EXPONENT_PHI;
    p.e2 = p.second_phi ? phi_norm : g->varphi;
    p.uv = (int)o->uv;
    p.K = K;
    p.Gam = g->Gamma;
    for (i = 0; i < FT_NDOF; ++i) {
        const double si = ftnsm_impl_joint(sig[i], &p);
        snew[i] = si;
        acc += si * si;
    }
    return sqrt(acc);
}

/* sigma_{k+1} of the implicit step from sigma_k = sig into snew; returns
 * ||sigma_{k+1}||. The scalar fixed point rho = ||s(Omega(rho))|| is bracketed by
 * [0, ||sigma_k||] and found by regula falsi with the Illinois modification
 * (bisection when a step leaves the bracket), to round-off. */
static double ftnsm_impl_update(const ft_ftnsm_gains *g, const ft_ftnsm_options *o, double h, double nsig,
                                double phi_norm, double K, const double sig[FT_NDOF], double snew[FT_NDOF]) {
    double lo, flo, hi, fhi, rho, x, fx;
    int i, it, side;
    if (nsig == 0.0) {
        for (i = 0; i < FT_NDOF; ++i) snew[i] = 0.0;
        return 0.0;
    }
    lo = 0.0;
    flo = -ftnsm_impl_sweep(g, o, h, 0.0, phi_norm, K, sig, snew);
    hi = nsig;
    fhi = nsig - ftnsm_impl_sweep(g, o, h, nsig, phi_norm, K, sig, snew);
    if (fhi <= 0.0) return nsig - fhi;
    side = 0;
    rho = hi;
    for (it = 0; it < FT_IMPL_RFIT; ++it) {
        x = (lo * fhi - hi * flo) / (fhi - flo);
        if (!(lo < x && x < hi)) x = 0.5 * (lo + hi);
        rho = ftnsm_impl_sweep(g, o, h, x, phi_norm, K, sig, snew);
        fx = x - rho;
        if (fx == 0.0 || fabs(fx) <= FT_IMPL_RTOL * x) break;
        if (fx < 0.0) {
            lo = x;
            flo = fx;
            if (side == -1) fhi *= 0.5;
            side = -1;
        } else {
            hi = x;
            fhi = fx;
            if (side == 1) flo *= 0.5;
            side = 1;
        }
        if (hi - lo <= FT_IMPL_RTOL * hi) break;
    }
    return rho;
}

/* ---- the step ------------------------------------------------------------------------ */

/* what both discretisations share: S, S_dot and sigma per joint, chi and chi_dot,
 * ||sigma|| and Gm = ||q|| + ||dq||^2. Always inlined, so that each step keeps its
 * arrays in registers. */
static inline FT_ALWAYS_INLINE void ftnsm_sliding(const ft_ftnsm_gains *g, const ft_ftnsm_options *o,
                                                  const ft_input *in, ft_ftnsm_state *state, double S[FT_NDOF],
                                                  double Sd[FT_NDOF], double sig[FT_NDOF], double *chi_out,
                                                  double *chid_out, double *nsig_out, double *Gm_out) {
    double z1[FT_NDOF], z2[FT_NDOF];
    double acc = 0.0, nrm1, chi, chid, th_norm, hi, r, nsig, Gq, ndq2;
    int i, theta_el = o->theta_switch == FT_THETA_SWITCH_ELEMENT;
    const int surf = o->surface;

    hi = (double)g->Theta1 / (double)g->Theta2;
    r = (double)g->Theta3 / (double)g->Theta4;
    for (i = 0; i < FT_NDOF; ++i) {
        z1[i] = in->q[i] - in->q_d[i];
        z2[i] = in->dq[i] - in->dq_d[i];
        acc += z1[i] * z1[i];
    }
    nrm1 = sqrt(acc);
    /* ---- chi and chi_dot -------------------------------------------------------- */
    if (surf == FT_SURFACE_FTNSM) {
        const double La = g->Lambda_a, Lb = g->Lambda_b, Lc = g->Lambda_c;
        const double x = Lb * ft_abspow(nrm1, Lc);
        chi = 1.0 + 2.0 * La * atan(x) / FT_PI;
        if (nrm1 == 0.0) {
            chid = 0.0;
        } else {
            double dot = 0.0, pw;
            for (i = 0; i < FT_NDOF; ++i) dot += z1[i] * z2[i];
            if (Lc == 3.0)
                pw = nrm1;
            else if (Lc == 2.0)
                pw = 1.0;
            else
                pw = pow(nrm1, Lc - 2.0);
            chid = 2.0 * La * Lb * Lc / FT_PI * pw * dot / (1.0 + x * x);
        }
    } else {
        chi = 1.0;
        chid = 0.0;
        if (surf == FT_SURFACE_NI) theta_el = 1;
    }
    /* ---- S, S_dot, sigma per joint ------------------------------------------------ */
    th_norm = ft_switch_exponent(nrm1, hi);
    ftnsm_j_coefficients(g, (int)o->j_coeff, r, state);
    for (i = 0; i < FT_NDOF; ++i) {
        const double a1 = g->a1[i], a2 = g->a2[i], D = g->Delta[i];
        const double z = z1[i], dz = z2[i], az = fabs(z);
        double th, sT, dT, sd, sdd;
        int power;
        if (surf == FT_SURFACE_HUANG_JIA)
            th = hi;
        else if (theta_el)
            th = ft_switch_exponent(az, hi);
        else
            th = th_norm;
        sT = ft_sigpow(z, th);
        dT = ft_dsigpow(z, th, dz);
        power = az >= D;
        if (!power && o->sbar_switch != FT_SBAR_SWITCH_IGNORE) {
            const double sb = dz + chi * (a1 * sT + a2 * ft_sigpow(z, r));
            if (o->sbar_switch == FT_SBAR_SWITCH_EXACT)
                power = sb == 0.0;
            else
                power = fabs(sb) < g->sbar_tol;
        }
        if (power) {
            const double pz = pow(az, r); /* |z|^(r-1) = |z|^r / |z| */
            sd = z > 0.0 ? pz : -pz;
            if (dz == 0.0)
                sdd = 0.0;
            else if (az >= FT_Z_FLOOR)
                sdd = r * (pz / az) * dz;
            else
                sdd = r * pow(FT_Z_FLOOR, r - 1.0) * dz;
        } else {
            const double j1 = state->j1[i], j2 = state->j2[i];
            sd = j1 * z + j2 * ft_sign(z) * z * z;
            sdd = j1 * dz + 2.0 * j2 * az * dz;
        }
        S[i] = a1 * sT + a2 * sd;
        Sd[i] = a1 * dT + a2 * sdd;
        sig[i] = dz + chi * S[i];
    }
    /* ---- ||sigma|| and Gm ---------------------------------------------------------- */
    nsig = 0.0;
    Gq = 0.0;
    ndq2 = 0.0;
    for (i = 0; i < FT_NDOF; ++i) {
        nsig += sig[i] * sig[i];
        Gq += in->q[i] * in->q[i];
        ndq2 += in->dq[i] * in->dq[i];
    }
    *chi_out = chi;
    *chid_out = chid;
    *nsig_out = sqrt(nsig);
    *Gm_out = sqrt(Gq) + ndq2;
}

/* saturate, check, and advance the state by forward Euler over loop.period */
static inline FT_ALWAYS_INLINE int ftnsm_commit(const ft_loop *loop, double nsig, double h1, double h2,
                                                double dxc[2], ft_ftnsm_state *state, ft_output *out) {
    out->sigma_norm = nsig;
    if (!ft_finish(loop, out, dxc, 2)) return FT_NONFINITE;
    state->h[0] = h1 + loop->period * dxc[0];
    state->h[1] = h2 + loop->period * dxc[1];
    state->ticks += 1;
    return FT_OK;
}

/* the step of the implicit law (loop.period > 0): (sigma_k - sigma_{k+1}) / h in
 * place of the reaching term, and implicit Euler of (24) with the leakage at the
 * new estimate and sigma_{k+1}, written as the derivative that the forward-Euler
 * update turns into the new estimate. Out of line: the explicit step stays as
 * compact and fast as without it. */
static FT_NOINLINE int ftnsm_step_implicit(const ft_ftnsm_gains *g, const ft_ftnsm_options *o,
                                           const ft_loop *loop, const ft_input *in, ft_ftnsm_state *state,
                                           ft_output *out) {
    double S[FT_NDOF], Sd[FT_NDOF], sig[FT_NDOF], snew[FT_NDOF], w[FT_NDOF];
    double chi, chid, nsig, Gm, phi_norm, h1, h2, K, rho, e1, e2, h1n, h2n, dxc[2];
    const double h = loop->period;
    int i;

    ftnsm_sliding(g, o, in, state, S, Sd, sig, &chi, &chid, &nsig, &Gm);
    phi_norm = ft_switch_exponent(nsig, (double)g->phi1 / (double)g->phi2);
    h1 = state->h[0];
    h2 = state->h[1];
    K = h1 + h2 * Gm;
    rho = ftnsm_impl_update(g, o, h, nsig, phi_norm, K, sig, snew);
    for (i = 0; i < FT_NDOF; ++i) w[i] = in->ddq_d[i] - chid * S[i] - chi * Sd[i] - (sig[i] - snew[i]) / h;
    ft_model_torque(in, w, 0, out->command);
    e1 = h * g->ell1;
    e2 = h * g->ell2;
    h1n = (h1 + e1 * rho) / (1.0 + e1 * g->d1);
    h2n = (h2 + e2 * rho * Gm) / (1.0 + e2 * g->d2);
    dxc[0] = (h1n - h1) / h;
    dxc[1] = (h2n - h2) / h;
    return ftnsm_commit(loop, nsig, h1, h2, dxc, state, out);
}

int ft_ftnsm_step(const ft_ftnsm_gains *g, const ft_ftnsm_options *o, const ft_loop *loop,
                  const ft_input *in, ft_ftnsm_state *state, ft_output *out) {
    double S[FT_NDOF], Sd[FT_NDOF], sig[FT_NDOF], w[FT_NDOF];
    double chi, chid, nsig, Gm, phi_hi, phi_norm, Omega, h1, h2, K, Gam, dxc[2];
    int i;

    if (FT_UNLIKELY(o->discretization != FT_DISCRETIZATION_EXPLICIT)) {
        /* what the Python law refuses, before anything is touched */
        if (o->discretization != FT_DISCRETIZATION_IMPLICIT || o->uv == FT_UV_PRINTED) return FT_BAD_OPTION;
        /* a zero period is the implicit law's h -> 0 limit, the explicit law (as in Python) */
        if (loop->period > 0.0) return ftnsm_step_implicit(g, o, loop, in, state, out);
    }
    ftnsm_sliding(g, o, in, state, S, Sd, sig, &chi, &chid, &nsig, &Gm);
    /* ---- reaching law, adaptive term, command ------------------------------------ */
    phi_hi = (double)g->phi1 / (double)g->phi2;
    phi_norm = ft_switch_exponent(nsig, phi_hi);
    Omega = 1.0 + g->Psi - g->Psi * exp(-g->nu * ft_abspow(nsig, g->mu));
    h1 = state->h[0];
    h2 = state->h[1];
    K = h1 + h2 * Gm;
    Gam = g->Gamma;
    for (i = 0; i < FT_NDOF; ++i) {
        const double si = sig[i], asi = fabs(si);
        const double ph = o->phi_switch == FT_PHI_SWITCH_ELEMENT ? ft_switch_exponent(asi, phi_hi) : phi_norm;
        const double e2 = o->second_exponent == FT_SECOND_EXPONENT_PHI ? ph : g->varphi;
        const double reach = Omega * (g->alpha3 * ft_sigpow(si, ph) + g->alpha4 * ft_sigpow(si, e2) + g->alpha5 * si);
        double u_v;
        if (o->uv == FT_UV_CORLESS) {
            if (K * asi >= Gam)
                u_v = ft_sign(si) * K;
            else
                u_v = si * K * K / Gam;
        } else if (asi >= Gam) {
            u_v = ft_sign(si) * K;
        } else if (o->uv == FT_UV_LINEAR) {
            u_v = si * K / Gam;
        } else {
            u_v = si / (Gam * Gam) * K * K;
        }
        w[i] = in->ddq_d[i] - chid * S[i] - chi * Sd[i] - reach - u_v;
    }
    ft_model_torque(in, w, 0, out->command);
    dxc[0] = g->ell1 * (nsig - g->d1 * h1);
    dxc[1] = g->ell2 * (nsig * Gm - g->d2 * h2);
    return ftnsm_commit(loop, nsig, h1, h2, dxc, state, out);
}
