/* Adaptive FTNSM: sliding variable (12)-(14), its derivative (16)-(17), law
 * (19)-(22), adaptive term (23), adaptation (24), on the nominal model.
 *
 * z1 = q - q_d, z2 = dq - dq_d, S = a1 sig^Theta(z1) + a2 sigma_d(z1),
 * sigma = z2 + chi S,
 * tau = C0 dq + G0 + M0 (ddq_d - chi_dot S - chi S_dot
 *                        - Omega (alpha3 sig^phi(s) + alpha4 sig^e(s) + alpha5 s) - u_v),
 * dh1 = ell1 (||sigma|| - d1 h1),  dh2 = ell2 (||sigma|| Gm - d2 h2),
 * Gm = ||q|| + ||dq||^2.  The options select the readings of the printed paper. */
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
static void ftnsm_j_coefficients(const ft_ftnsm_gains *g, int jcode, double r, ft_ftnsm_state *state) {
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

int ft_ftnsm_step(const ft_ftnsm_gains *g, const ft_ftnsm_options *o, const ft_loop *loop,
                  const ft_input *in, ft_ftnsm_state *state, ft_output *out) {
    double z1[FT_NDOF], z2[FT_NDOF], S[FT_NDOF], Sd[FT_NDOF], sig[FT_NDOF], w[FT_NDOF];
    double acc = 0.0, nrm1, chi, chid, th_norm, hi, r;
    double nsig, Gq, ndq2, Gm, phi_hi, phi_norm, Omega, h1, h2, K, Gam, dxc[2];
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
    /* ---- reaching law, adaptive term, command ------------------------------------ */
    nsig = 0.0;
    Gq = 0.0;
    ndq2 = 0.0;
    for (i = 0; i < FT_NDOF; ++i) {
        nsig += sig[i] * sig[i];
        Gq += in->q[i] * in->q[i];
        ndq2 += in->dq[i] * in->dq[i];
    }
    nsig = sqrt(nsig);
    Gm = sqrt(Gq) + ndq2;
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
    out->sigma_norm = nsig;
    if (!ft_finish(loop, out, dxc, 2)) return FT_NONFINITE;
    state->h[0] = h1 + loop->period * dxc[0];
    state->h[1] = h2 + loop->period * dxc[1];
    state->ticks += 1;
    return FT_OK;
}
