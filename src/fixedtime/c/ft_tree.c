/* Rigid-body dynamics of a fixed-base kinematic tree (layout in ft_tree.h) and
 * the engine's plant families FT_PLANT_TREE and FT_PLANT_TREE_SHARED.
 *
 *   - kinematics: every joint frame in its parent's frame at q;
 *   - the bias C(q, dq) dq + G(q) by the recursive Newton-Euler algorithm (RNEA,
 *     Featherstone, "Rigid Body Dynamics Algorithms", 2008, Sec. 5.3) at zero
 *     acceleration, gravity as a fictitious base acceleration: Pinocchio's
 *     rnea(model, data, q, dq, 0);
 *   - the mass matrix by the composite-rigid-body algorithm (CRBA, Featherstone
 *     Sec. 6.2), plus the armature on the diagonal: Pinocchio's crba with the
 *     model's armature;
 *   - the forward dynamics by a Cholesky solve of M ddq = tau - bias (what
 *     Pinocchio's aba gives, by another algorithm);
 *   - the Coriolis matrix from world-frame Jacobians, the C of Pinocchio's
 *     computeCoriolisMatrix (C dq = the RNEA's velocity terms, dM/dt - 2 C
 *     skew-symmetric).
 * tests/plants/test_tree.py and test_tree_coriolis.py check each against
 * Pinocchio. */
#include <math.h>
#include <stddef.h>

#include "ft_engine.h"
#include "ft_tree.h"

/* ---- scratch layout ---------------------------------------------------------------- */
/* per joint, 43 doubles: R (9) and t (3) of the joint frame in its parent's
 * frame, body velocity v (6), acceleration a (6), force f (6), composite
 * inertia (m, h (3), I (3 x 3)) */
#define W_JOINT 43
#define W_R 0
#define W_T 9
#define W_V 12
#define W_A 18
#define W_F 24
#define W_I 30
/* composite inertia: positions after W_I */
#define CI_M 0
#define CI_H 1
#define CI_I 4
/* the memo after the joints: flag (1.0 when it holds an evaluation), q (n),
 * dq (n), M0 (n x n), b0 (n) */
#define MEMO_FLAG(n) ((size_t)W_JOINT * (size_t)(n))
#define MEMO_Q(n) (MEMO_FLAG(n) + 1)
#define MEMO_DQ(n) (MEMO_Q(n) + (size_t)(n))
#define MEMO_M(n) (MEMO_DQ(n) + (size_t)(n))
#define MEMO_B(n) (MEMO_M(n) + (size_t)(n) * (size_t)(n))

/* the start of joint i's parameters, the start of its scratch */
#define JB(i) (FT_TREE_HEADER + FT_TREE_STRIDE * (size_t)(i))
#define JW(i) (W_JOINT * (size_t)(i))
#define IS_REVOLUTE(p, b) ((p)[(b) + FT_TREE_TYPE] == 0.0)
#define PARENT(p, i) ((int)(p)[JB(i) + FT_TREE_PARENT])

size_t ft_tree_param_size(int n) { return FT_TREE_HEADER + FT_TREE_STRIDE * (size_t)n; }

size_t ft_tree_work_size(int n) {
    return (size_t)W_JOINT * (size_t)n + 1 + 3 * (size_t)n + (size_t)n * (size_t)n;
}

int ft_tree_check_params(const double *p, int n) {
    int i;
    if (p[0] != (double)n) return 0;
    for (i = 0; i < n; ++i) {
        const double par = p[JB(i) + FT_TREE_PARENT], type = p[JB(i) + FT_TREE_TYPE];
        /* a parent before the joint (the recursions read it as such), a known joint type */
        if (!(par >= -1.0 && par < (double)i && par == (double)(int)par)) return 0;
        if (!(type == 0.0 || type == 1.0)) return 0;
    }
    return 1;
}

/* Rotation by angle about the unit axis (ax, ay, az), row-major (Rodrigues:
 * cos 1 + sin [a]x + (1 - cos) a a^T). */
static void axis_rotation(double angle, double ax, double ay, double az, double J[9]) {
    const double c = cos(angle), s = sin(angle);
    const double u = 1.0 - c;
    J[0] = c + u * ax * ax;
    J[1] = u * ax * ay - s * az;
    J[2] = u * ax * az + s * ay;
    J[3] = u * ay * ax + s * az;
    J[4] = c + u * ay * ay;
    J[5] = u * ay * az - s * ax;
    J[6] = u * az * ax - s * ay;
    J[7] = u * az * ay + s * ax;
    J[8] = c + u * az * az;
}

/* ---- kinematics ---------------------------------------------------------------------- */
/* Joint frames in their parents' frames at q: R_i, t_i into the scratch. */
static void kinematics(const double *p, const double *q, int n, double *w) {
    int i, r;
    for (i = 0; i < n; ++i) {
        const size_t b = JB(i), o = JW(i);
        const double ax = p[b + FT_TREE_AXIS], ay = p[b + FT_TREE_AXIS + 1], az = p[b + FT_TREE_AXIS + 2];
        const double qi = q[i];
        if (IS_REVOLUTE(p, b)) {
            /* revolute: R = R0 Rj(q), t = t0 */
            double J[9];
            axis_rotation(qi, ax, ay, az, J);
            for (r = 0; r < 3; ++r) {
                const double r0 = p[b + FT_TREE_ROT + 3 * r], r1 = p[b + FT_TREE_ROT + 1 + 3 * r],
                             r2 = p[b + FT_TREE_ROT + 2 + 3 * r];
                w[o + W_R + 3 * r] = r0 * J[0] + r1 * J[3] + r2 * J[6];
                w[o + W_R + 3 * r + 1] = r0 * J[1] + r1 * J[4] + r2 * J[7];
                w[o + W_R + 3 * r + 2] = r0 * J[2] + r1 * J[5] + r2 * J[8];
                w[o + W_T + r] = p[b + FT_TREE_POS + r];
            }
        } else {
            /* prismatic: R = R0, t = t0 + R0 a q */
            for (r = 0; r < 3; ++r) {
                const double r0 = p[b + FT_TREE_ROT + 3 * r], r1 = p[b + FT_TREE_ROT + 1 + 3 * r],
                             r2 = p[b + FT_TREE_ROT + 2 + 3 * r];
                w[o + W_R + 3 * r] = r0;
                w[o + W_R + 3 * r + 1] = r1;
                w[o + W_R + 3 * r + 2] = r2;
                w[o + W_T + r] = p[b + FT_TREE_POS + r] + (r0 * ax + r1 * ay + r2 * az) * qi;
            }
        }
    }
}

/* w[dst .. dst+6] += X_i^T f = (R f_l, R f_a + t x R f_l), X_i in the scratch at o */
static void force_to_parent(double *w, size_t o, size_t dst, const double f[6]) {
    const double *R = w + o + W_R, *t = w + o + W_T;
    const double rl0 = R[0] * f[0] + R[1] * f[1] + R[2] * f[2];
    const double rl1 = R[3] * f[0] + R[4] * f[1] + R[5] * f[2];
    const double rl2 = R[6] * f[0] + R[7] * f[1] + R[8] * f[2];
    const double ra0 = R[0] * f[3] + R[1] * f[4] + R[2] * f[5];
    const double ra1 = R[3] * f[3] + R[4] * f[4] + R[5] * f[5];
    const double ra2 = R[6] * f[3] + R[7] * f[4] + R[8] * f[5];
    w[dst] += rl0;
    w[dst + 1] += rl1;
    w[dst + 2] += rl2;
    w[dst + 3] += ra0 + t[1] * rl2 - t[2] * rl1;
    w[dst + 4] += ra1 + t[2] * rl0 - t[0] * rl2;
    w[dst + 5] += ra2 + t[0] * rl1 - t[1] * rl0;
}

/* ---- RNEA ---------------------------------------------------------------------------- */
/* b = C(q, dq) dq + G(q) at zero acceleration (after kinematics). */
static void rnea_bias(const double *p, const double *dq, int n, double *w, double *b_out) {
    const double g0 = -p[1], g1 = -p[2], g2 = -p[3];
    int i;
    /* forward pass: velocities, accelerations, body forces */
    for (i = 0; i < n; ++i) {
        const size_t b = JB(i), o = JW(i);
        const int par = PARENT(p, i);
        const double *R = w + o + W_R;
        double pv[6], pa[6]; /* the parent's velocity and acceleration, in its frame */
        double ul0, ul1, ul2, ua0, ua1, ua2, t0, t1, t2;
        double vl0, vl1, vl2, vw0, vw1, vw2, al0, al1, al2, aw0, aw1, aw2, ax, ay, az;
        double m, h0, h1, h2, ixx, ixy, ixz, iyy, iyz, izz;
        double fl0, fl1, fl2, fa0, fa1, fa2, gl0, gl1, gl2, ga0, ga1, ga2;
        int k;
        if (par < 0) {
            /* the base: at rest, accelerating against gravity */
            for (k = 0; k < 6; ++k) pv[k] = 0.0;
            pa[0] = g0;
            pa[1] = g1;
            pa[2] = g2;
            pa[3] = 0.0;
            pa[4] = 0.0;
            pa[5] = 0.0;
        } else {
            const size_t op = JW(par);
            for (k = 0; k < 6; ++k) {
                pv[k] = w[op + W_V + k];
                pa[k] = w[op + W_A + k];
            }
        }
        t0 = w[o + W_T];
        t1 = w[o + W_T + 1];
        t2 = w[o + W_T + 2];
        /* X v: w_c = R^T w_p, v_c = R^T (v_p + w_p x t) */
        ul0 = pv[0] + pv[4] * t2 - pv[5] * t1;
        ul1 = pv[1] + pv[5] * t0 - pv[3] * t2;
        ul2 = pv[2] + pv[3] * t1 - pv[4] * t0;
        ua0 = pa[0] + pa[4] * t2 - pa[5] * t1;
        ua1 = pa[1] + pa[5] * t0 - pa[3] * t2;
        ua2 = pa[2] + pa[3] * t1 - pa[4] * t0;
        vl0 = R[0] * ul0 + R[3] * ul1 + R[6] * ul2;
        vl1 = R[1] * ul0 + R[4] * ul1 + R[7] * ul2;
        vl2 = R[2] * ul0 + R[5] * ul1 + R[8] * ul2;
        vw0 = R[0] * pv[3] + R[3] * pv[4] + R[6] * pv[5];
        vw1 = R[1] * pv[3] + R[4] * pv[4] + R[7] * pv[5];
        vw2 = R[2] * pv[3] + R[5] * pv[4] + R[8] * pv[5];
        al0 = R[0] * ua0 + R[3] * ua1 + R[6] * ua2;
        al1 = R[1] * ua0 + R[4] * ua1 + R[7] * ua2;
        al2 = R[2] * ua0 + R[5] * ua1 + R[8] * ua2;
        aw0 = R[0] * pa[3] + R[3] * pa[4] + R[6] * pa[5];
        aw1 = R[1] * pa[3] + R[4] * pa[4] + R[7] * pa[5];
        aw2 = R[2] * pa[3] + R[5] * pa[4] + R[8] * pa[5];
        /* joint velocity S dq_i, then a += v x (S dq_i) */
        ax = p[b + FT_TREE_AXIS] * dq[i];
        ay = p[b + FT_TREE_AXIS + 1] * dq[i];
        az = p[b + FT_TREE_AXIS + 2] * dq[i];
        if (IS_REVOLUTE(p, b)) {
            /* S dq = (0, a dq): v x m = (v_l x m_w, v_w x m_w) */
            vw0 += ax;
            vw1 += ay;
            vw2 += az;
            al0 += vl1 * az - vl2 * ay;
            al1 += vl2 * ax - vl0 * az;
            al2 += vl0 * ay - vl1 * ax;
            aw0 += vw1 * az - vw2 * ay;
            aw1 += vw2 * ax - vw0 * az;
            aw2 += vw0 * ay - vw1 * ax;
        } else {
            /* S dq = (a dq, 0): v x m = (v_w x m_l, 0) */
            vl0 += ax;
            vl1 += ay;
            vl2 += az;
            al0 += vw1 * az - vw2 * ay;
            al1 += vw2 * ax - vw0 * az;
            al2 += vw0 * ay - vw1 * ax;
        }
        w[o + W_V] = vl0;
        w[o + W_V + 1] = vl1;
        w[o + W_V + 2] = vl2;
        w[o + W_V + 3] = vw0;
        w[o + W_V + 4] = vw1;
        w[o + W_V + 5] = vw2;
        w[o + W_A] = al0;
        w[o + W_A + 1] = al1;
        w[o + W_A + 2] = al2;
        w[o + W_A + 3] = aw0;
        w[o + W_A + 4] = aw1;
        w[o + W_A + 5] = aw2;
        /* body inertia (m, h, I_o): I x = (m x_l - h x x_w, I_o x_w + h x x_l) */
        m = p[b + FT_TREE_MASS];
        h0 = p[b + FT_TREE_H];
        h1 = p[b + FT_TREE_H + 1];
        h2 = p[b + FT_TREE_H + 2];
        ixx = p[b + FT_TREE_IO];
        ixy = p[b + FT_TREE_IO + 1];
        ixz = p[b + FT_TREE_IO + 2];
        iyy = p[b + FT_TREE_IO + 3];
        iyz = p[b + FT_TREE_IO + 4];
        izz = p[b + FT_TREE_IO + 5];
        /* I a */
        fl0 = m * al0 - (h1 * aw2 - h2 * aw1);
        fl1 = m * al1 - (h2 * aw0 - h0 * aw2);
        fl2 = m * al2 - (h0 * aw1 - h1 * aw0);
        fa0 = ixx * aw0 + ixy * aw1 + ixz * aw2 + (h1 * al2 - h2 * al1);
        fa1 = ixy * aw0 + iyy * aw1 + iyz * aw2 + (h2 * al0 - h0 * al2);
        fa2 = ixz * aw0 + iyz * aw1 + izz * aw2 + (h0 * al1 - h1 * al0);
        /* I v */
        gl0 = m * vl0 - (h1 * vw2 - h2 * vw1);
        gl1 = m * vl1 - (h2 * vw0 - h0 * vw2);
        gl2 = m * vl2 - (h0 * vw1 - h1 * vw0);
        ga0 = ixx * vw0 + ixy * vw1 + ixz * vw2 + (h1 * vl2 - h2 * vl1);
        ga1 = ixy * vw0 + iyy * vw1 + iyz * vw2 + (h2 * vl0 - h0 * vl2);
        ga2 = ixz * vw0 + iyz * vw1 + izz * vw2 + (h0 * vl1 - h1 * vl0);
        /* f = I a + v x* (I v),  v x* g = (v_w x g_l, v_w x g_a + v_l x g_l) */
        w[o + W_F] = fl0 + vw1 * gl2 - vw2 * gl1;
        w[o + W_F + 1] = fl1 + vw2 * gl0 - vw0 * gl2;
        w[o + W_F + 2] = fl2 + vw0 * gl1 - vw1 * gl0;
        w[o + W_F + 3] = fa0 + vw1 * ga2 - vw2 * ga1 + vl1 * gl2 - vl2 * gl1;
        w[o + W_F + 4] = fa1 + vw2 * ga0 - vw0 * ga2 + vl2 * gl0 - vl0 * gl2;
        w[o + W_F + 5] = fa2 + vw0 * ga1 - vw1 * ga0 + vl0 * gl1 - vl1 * gl0;
    }
    /* backward pass: joint forces, each body's force handed to its parent */
    for (i = n - 1; i >= 0; --i) {
        const size_t b = JB(i), o = JW(i);
        const int par = PARENT(p, i);
        double f[6];
        int k;
        for (k = 0; k < 6; ++k) f[k] = w[o + W_F + k];
        if (IS_REVOLUTE(p, b))
            b_out[i] = p[b + FT_TREE_AXIS] * f[3] + p[b + FT_TREE_AXIS + 1] * f[4] + p[b + FT_TREE_AXIS + 2] * f[5];
        else
            b_out[i] = p[b + FT_TREE_AXIS] * f[0] + p[b + FT_TREE_AXIS + 1] * f[1] + p[b + FT_TREE_AXIS + 2] * f[2];
        if (par >= 0) force_to_parent(w, o, JW(par) + W_F, f);
    }
}

/* ---- CRBA ---------------------------------------------------------------------------- */
/* Add the composite inertia of joint i (scratch at o, frame i) to w[dst]
 * (its parent's, parent frame). With hr = R h and Ir = R I R^T: m' = m,
 * h' = hr + m t, I' = Ir + m ((t.t) 1 - t t^T) - (hr t^T + t hr^T) + 2 (t.hr) 1. */
static void inertia_to_parent(double *w, size_t o, size_t dst) {
    const size_t c = o + W_I;
    const double *R = w + o + W_R, *t = w + o + W_T, *I = w + c + CI_I;
    const double m = w[c + CI_M], h0 = w[c + CI_H], h1 = w[c + CI_H + 1], h2 = w[c + CI_H + 2];
    const double t0 = t[0], t1 = t[1], t2 = t[2];
    double hr[3], tt, th, diag;
    int r, s;
    hr[0] = R[0] * h0 + R[1] * h1 + R[2] * h2;
    hr[1] = R[3] * h0 + R[4] * h1 + R[5] * h2;
    hr[2] = R[6] * h0 + R[7] * h1 + R[8] * h2;
    w[dst + CI_M] += m;
    w[dst + CI_H] += hr[0] + m * t0;
    w[dst + CI_H + 1] += hr[1] + m * t1;
    w[dst + CI_H + 2] += hr[2] + m * t2;
    tt = t0 * t0 + t1 * t1 + t2 * t2;
    th = t0 * hr[0] + t1 * hr[1] + t2 * hr[2];
    diag = m * tt + 2.0 * th;
    for (r = 0; r < 3; ++r) {
        const double tr = t[r], hrr = hr[r];
        /* row r of R I: (R I)_rk = sum_l R_rl I_lk */
        const double ri0 = R[3 * r] * I[0] + R[3 * r + 1] * I[3] + R[3 * r + 2] * I[6];
        const double ri1 = R[3 * r] * I[1] + R[3 * r + 1] * I[4] + R[3 * r + 2] * I[7];
        const double ri2 = R[3 * r] * I[2] + R[3 * r + 1] * I[5] + R[3 * r + 2] * I[8];
        for (s = 0; s < 3; ++s) {
            const double ts = t[s], hrs = hr[s];
            double v = ri0 * R[3 * s] + ri1 * R[3 * s + 1] + ri2 * R[3 * s + 2];
            v -= m * tr * ts + hrr * ts + tr * hrs;
            if (r == s) v += diag;
            w[dst + CI_I + 3 * r + s] += v;
        }
    }
}

/* M(q) (after kinematics), armature on the diagonal. */
static void crba_mass(const double *p, int n, double *w, double *M) {
    int i, j;
    /* joints on different branches do not couple: those entries stay zero */
    for (i = 0; i < n * n; ++i) M[i] = 0.0;
    /* composite inertias start as the bodies' own (m, h, I_o as a full 3 x 3) */
    for (i = 0; i < n; ++i) {
        const size_t b = JB(i), c = JW(i) + W_I;
        const double *io = p + b + FT_TREE_IO; /* xx, xy, xz, yy, yz, zz */
        w[c + CI_M] = p[b + FT_TREE_MASS];
        w[c + CI_H] = p[b + FT_TREE_H];
        w[c + CI_H + 1] = p[b + FT_TREE_H + 1];
        w[c + CI_H + 2] = p[b + FT_TREE_H + 2];
        w[c + CI_I] = io[0];
        w[c + CI_I + 1] = io[1];
        w[c + CI_I + 2] = io[2];
        w[c + CI_I + 3] = io[1];
        w[c + CI_I + 4] = io[3];
        w[c + CI_I + 5] = io[4];
        w[c + CI_I + 6] = io[2];
        w[c + CI_I + 7] = io[4];
        w[c + CI_I + 8] = io[5];
    }
    for (i = n - 1; i >= 0; --i) {
        const size_t b = JB(i), o = JW(i), c = o + W_I;
        const double ax = p[b + FT_TREE_AXIS], ay = p[b + FT_TREE_AXIS + 1], az = p[b + FT_TREE_AXIS + 2];
        const double m = w[c + CI_M], h0 = w[c + CI_H], h1 = w[c + CI_H + 1], h2 = w[c + CI_H + 2];
        const double *I = w + c + CI_I;
        double fl0, fl1, fl2, fa0, fa1, fa2;
        const int par = PARENT(p, i);
        /* column i: F = I_c S_i, then up the chain of ancestors */
        if (IS_REVOLUTE(p, b)) {
            /* S = (0, a): F = (-h x a, I a) */
            fl0 = -(h1 * az - h2 * ay);
            fl1 = -(h2 * ax - h0 * az);
            fl2 = -(h0 * ay - h1 * ax);
            fa0 = I[0] * ax + I[1] * ay + I[2] * az;
            fa1 = I[3] * ax + I[4] * ay + I[5] * az;
            fa2 = I[6] * ax + I[7] * ay + I[8] * az;
            M[i * n + i] = fa0 * ax + fa1 * ay + fa2 * az + p[b + FT_TREE_ARMATURE];
        } else {
            /* S = (a, 0): F = (m a, h x a) */
            fl0 = m * ax;
            fl1 = m * ay;
            fl2 = m * az;
            fa0 = h1 * az - h2 * ay;
            fa1 = h2 * ax - h0 * az;
            fa2 = h0 * ay - h1 * ax;
            M[i * n + i] = fl0 * ax + fl1 * ay + fl2 * az + p[b + FT_TREE_ARMATURE];
        }
        j = i;
        while (PARENT(p, j) >= 0) {
            const size_t oj = JW(j);
            const double *Rj = w + oj + W_R, *tj = w + oj + W_T;
            /* F <- X_j^T F */
            const double rl0 = Rj[0] * fl0 + Rj[1] * fl1 + Rj[2] * fl2;
            const double rl1 = Rj[3] * fl0 + Rj[4] * fl1 + Rj[5] * fl2;
            const double rl2 = Rj[6] * fl0 + Rj[7] * fl1 + Rj[8] * fl2;
            const double ra0 = Rj[0] * fa0 + Rj[1] * fa1 + Rj[2] * fa2;
            const double ra1 = Rj[3] * fa0 + Rj[4] * fa1 + Rj[5] * fa2;
            const double ra2 = Rj[6] * fa0 + Rj[7] * fa1 + Rj[8] * fa2;
            size_t bj;
            double mij;
            fl0 = rl0;
            fl1 = rl1;
            fl2 = rl2;
            fa0 = ra0 + tj[1] * rl2 - tj[2] * rl1;
            fa1 = ra1 + tj[2] * rl0 - tj[0] * rl2;
            fa2 = ra2 + tj[0] * rl1 - tj[1] * rl0;
            /* M_ij = S_j^T F, j the next ancestor */
            j = PARENT(p, j);
            bj = JB(j);
            if (IS_REVOLUTE(p, bj))
                mij = p[bj + FT_TREE_AXIS] * fa0 + p[bj + FT_TREE_AXIS + 1] * fa1 + p[bj + FT_TREE_AXIS + 2] * fa2;
            else
                mij = p[bj + FT_TREE_AXIS] * fl0 + p[bj + FT_TREE_AXIS + 1] * fl1 + p[bj + FT_TREE_AXIS + 2] * fl2;
            M[i * n + j] = mij;
            M[j * n + i] = mij;
        }
        /* hand the composite inertia of i to its parent */
        if (par >= 0) inertia_to_parent(w, o, JW(par) + W_I);
    }
}

/* ---- the plain functions ------------------------------------------------------------- */
void ft_tree_mb(const double *p, const double *q, const double *dq, double *M, double *b, double *ws) {
    const int n = (int)p[0];
    kinematics(p, q, n, ws);
    rnea_bias(p, dq, n, ws, b);
    crba_mass(p, n, ws, M);
}

void ft_tree_mass(const double *p, const double *q, double *M, double *ws) {
    const int n = (int)p[0];
    kinematics(p, q, n, ws);
    crba_mass(p, n, ws, M);
}

void ft_tree_bias(const double *p, const double *q, const double *dq, double *b, double *ws) {
    const int n = (int)p[0];
    kinematics(p, q, n, ws);
    rnea_bias(p, dq, n, ws, b);
}

int ft_tree_forward(const double *p, const double *q, const double *dq, const double *tau, double *out, double *M,
                    double *b, double *L, double *ws) {
    const int n = (int)p[0];
    int i;
    ft_tree_mb(p, q, dq, M, b, ws);
    for (i = 0; i < n; ++i) b[i] = tau[i] - b[i];
    return ft_spd_solve(n, M, b, out, L);
}

double ft_tree_forward_many(const double *p, ft_int rows, const double *Q, const double *DQ, const double *TAU,
                            double *out, double *M, double *b, double *L, double *ws) {
    const size_t n = (size_t)p[0];
    double s = 0.0;
    ft_int k;
    for (k = 0; k < rows; ++k) {
        const size_t r = (size_t)k * n;
        ft_tree_forward(p, Q + r, DQ + r, TAU + r, out, M, b, L, ws);
        s += out[0];
    }
    return s;
}

/* ---- the memo ------------------------------------------------------------------------ */
void ft_tree_memo_store(int n, const double *q, const double *dq, const double *M0, const double *b0, double *ws) {
    int i, j;
    ws[MEMO_FLAG(n)] = 1.0;
    for (i = 0; i < n; ++i) {
        ws[MEMO_Q(n) + i] = q[i];
        ws[MEMO_DQ(n) + i] = dq[i];
        ws[MEMO_B(n) + i] = b0[i];
        for (j = 0; j < n; ++j) ws[MEMO_M(n) + (size_t)n * i + j] = M0[i * n + j];
    }
}

int ft_tree_memo_take(int n, const double *q, const double *dq, double k, double *M, double *b, const double *ws) {
    int i, j;
    if (ws[MEMO_FLAG(n)] != 1.0) return 0;
    for (i = 0; i < n; ++i)
        if (ws[MEMO_Q(n) + i] != q[i] || ws[MEMO_DQ(n) + i] != dq[i]) return 0; /* exact match only */
    for (i = 0; i < n; ++i) {
        b[i] = ws[MEMO_B(n) + i] / k;
        for (j = 0; j < n; ++j) M[i * n + j] = ws[MEMO_M(n) + (size_t)n * i + j] / k;
    }
    return 1;
}

/* ---- plant families FT_PLANT_TREE and FT_PLANT_TREE_SHARED ------------------------ */
/* Scratch of the entries: the tree's (ft_tree_work_size), then M (n x n),
 * rhs (n), L (n x n); then, for gravity_coriolis, a zero velocity (n) and the
 * Coriolis matrix's scratch (ft_tree_coriolis_work_size). */
static size_t tree_solve_work_size(int n) { return ft_tree_work_size(n) + 2 * (size_t)n * (size_t)n + (size_t)n; }
static size_t tree_family_work_size(int n) {
    return tree_solve_work_size(n) + (size_t)n + ft_tree_coriolis_work_size(n);
}

/* acc = M^-1 ((tau + d) - b), M and b in the entry's scratch */
static int tree_solve(int n, const double *tau, const double *d, double *acc, double *ws) {
    double *M = ws + ft_tree_work_size(n);
    double *rhs = M + (size_t)n * (size_t)n, *L = rhs + n;
    int i;
    for (i = 0; i < n; ++i) rhs[i] = tau[i] + d[i] - rhs[i];
    return ft_spd_solve(n, M, rhs, acc, L);
}

static int tree_accel(const double *p, int n, const double *q, const double *dq, const double *tau, const double *d,
                      double *acc, double *ws) {
    double *M = ws + ft_tree_work_size(n);
    ft_tree_mb(p, q, dq, M, M + (size_t)n * (size_t)n, ws);
    return tree_solve(n, tau, d, acc, ws);
}

static void tree_bias(const double *p, int n, const double *q, const double *dq, double *M0, double *b0,
                      double *ws) {
    (void)n;
    ft_tree_mb(p, q, dq, M0, b0, ws);
}

/* The tree plant whose model is itself with its inertial parameters scaled by
 * k = p[ft_tree_param_size(n)]: M and b from the model's evaluation at this
 * state when the memo holds one (M0 / k, b0 / k), else the tree evaluated here. */
static int tree_shared_accel(const double *p, int n, const double *q, const double *dq, const double *tau,
                             const double *d, double *acc, double *ws) {
    double *M = ws + ft_tree_work_size(n), *b = M + (size_t)n * (size_t)n;
    if (!ft_tree_memo_take(n, q, dq, p[ft_tree_param_size(n)], M, b, ws)) ft_tree_mb(p, q, dq, M, b, ws);
    return tree_solve(n, tau, d, acc, ws);
}

/* The model side of FT_PLANT_TREE_SHARED (code-2 parameters): evaluated, then
 * kept in the memo for the plant's evaluation at the same state. */
static void tree_shared_bias(const double *p, int n, const double *q, const double *dq, double *M0, double *b0,
                             double *ws) {
    ft_tree_mb(p, q, dq, M0, b0, ws);
    ft_tree_memo_store(n, q, dq, M0, b0, ws);
}

/* G0 = the bias by RNEA at zero velocity, C0 the Coriolis matrix; the memo of the
 * shared tree (past the RNEA's scratch) is left as bias stored it */
static void tree_gravity_coriolis(const double *p, int n, const double *q, const double *dq, double *G0, double *C0,
                                  double *ws) {
    double *zero = ws + tree_solve_work_size(n);
    int i;
    if (G0) {
        for (i = 0; i < n; ++i) zero[i] = 0.0;
        ft_tree_bias(p, q, zero, G0, ws);
    }
    if (C0) ft_tree_coriolis(p, q, dq, C0, zero + n);
}

static long tree_param_size(int n, int as_model) {
    (void)as_model;
    return n >= 1 ? (long)ft_tree_param_size(n) : -1;
}

/* the shared tree's plant row is the tree's followed by k; its model's row is
 * the tree's (check_params sees both, so it checks the tree part only) */
static long tree_shared_param_size(int n, int as_model) {
    return n >= 1 ? (long)ft_tree_param_size(n) + (as_model ? 0 : 1) : -1;
}

const ft_plant_family ft_plant_tree = {"tree", FT_PLANT_TREE, tree_accel, tree_bias, tree_family_work_size,
                                       tree_param_size, ft_tree_check_params, tree_gravity_coriolis};
const ft_plant_family ft_plant_tree_shared = {"tree_shared", FT_PLANT_TREE_SHARED, tree_shared_accel,
                                              tree_shared_bias, tree_family_work_size, tree_shared_param_size,
                                              ft_tree_check_params, tree_gravity_coriolis};

/* ---- the Coriolis matrix --------------------------------------------------------------
 * With every body l in the world frame (spatial vectors linear part first, about
 * the world origin), its joint columns S_j (j on the path from the base to l),
 * spatial velocity v_l and spatial inertia I_l, the mass matrix is
 * M = sum_l J_l^T I_l J_l and
 *
 *     C = sum_l J_l^T (I_l dJ_l/dt + B(I_l, v_l) J_l),
 *     B(I, v) = 1/2 ((v x*) I - I (v x) + (I v) xbar*),    dS_j/dt = v_j x S_j,
 *
 * where (f xbar*) v = v x* f. This C satisfies C dq = the Coriolis and
 * centrifugal torques, and dM/dt - 2 C is skew-symmetric.
 *
 * Scratch (ft_tree_coriolis_work_size): per joint the world rotation Rw (3 x 3),
 * world position tw (3), world joint column S (6), body velocity V (6) and
 * spatial inertia I (6 x 6), each as one block of n; then 5 spatial vectors. */
#define CW_RW(n) ((size_t)0)
#define CW_TW(n) (CW_RW(n) + 9 * (size_t)(n))
#define CW_S(n) (CW_TW(n) + 3 * (size_t)(n))
#define CW_V(n) (CW_S(n) + 6 * (size_t)(n))
#define CW_I(n) (CW_V(n) + 6 * (size_t)(n))
#define CW_TMP(n) (CW_I(n) + 36 * (size_t)(n))

size_t ft_tree_coriolis_work_size(int n) { return CW_TMP(n) + 30; }

/* out = v x x (spatial motion cross product, linear part first) */
static void mcross_apply(const double *v, const double *x, double *out) {
    const double vl0 = v[0], vl1 = v[1], vl2 = v[2], w0 = v[3], w1 = v[4], w2 = v[5];
    const double xl0 = x[0], xl1 = x[1], xl2 = x[2], xw0 = x[3], xw1 = x[4], xw2 = x[5];
    out[0] = w1 * xl2 - w2 * xl1 + vl1 * xw2 - vl2 * xw1;
    out[1] = w2 * xl0 - w0 * xl2 + vl2 * xw0 - vl0 * xw2;
    out[2] = w0 * xl1 - w1 * xl0 + vl0 * xw1 - vl1 * xw0;
    out[3] = w1 * xw2 - w2 * xw1;
    out[4] = w2 * xw0 - w0 * xw2;
    out[5] = w0 * xw1 - w1 * xw0;
}

/* out = v x* f (spatial force cross product) */
static void fcross_apply(const double *v, const double *f, double *out) {
    const double vl0 = v[0], vl1 = v[1], vl2 = v[2], w0 = v[3], w1 = v[4], w2 = v[5];
    const double fl0 = f[0], fl1 = f[1], fl2 = f[2], fa0 = f[3], fa1 = f[4], fa2 = f[5];
    out[0] = w1 * fl2 - w2 * fl1;
    out[1] = w2 * fl0 - w0 * fl2;
    out[2] = w0 * fl1 - w1 * fl0;
    out[3] = w1 * fa2 - w2 * fa1 + vl1 * fl2 - vl2 * fl1;
    out[4] = w2 * fa0 - w0 * fa2 + vl2 * fl0 - vl0 * fl2;
    out[5] = w0 * fa1 - w1 * fa0 + vl0 * fl1 - vl1 * fl0;
}

/* out = I x, I 6 x 6 row-major */
static void inertia_apply(const double *I, const double *x, double *out) {
    int r, c;
    for (r = 0; r < 6; ++r) {
        double s = 0.0;
        for (c = 0; c < 6; ++c) s += I[6 * r + c] * x[c];
        out[r] = s;
    }
}

void ft_tree_coriolis(const double *p, const double *q, const double *dq, double *C, double *scratch) {
    const int n = (int)p[0];
    double *Rw = scratch + CW_RW(n), *tw = scratch + CW_TW(n), *S = scratch + CW_S(n), *V = scratch + CW_V(n);
    double *Iall = scratch + CW_I(n), *tmp = scratch + CW_TMP(n);
    double *Iv = tmp, *x = tmp + 6, *y = tmp + 12, *z = tmp + 18, *col = tmp + 24;
    int i, j, l, k, r, a, c2;
    /* ---- world-frame kinematics, joint columns, velocities and inertias ---------- */
    for (i = 0; i < n; ++i) {
        const size_t b = JB(i);
        const int par = PARENT(p, i);
        const double ax = p[b + FT_TREE_AXIS], ay = p[b + FT_TREE_AXIS + 1], az = p[b + FT_TREE_AXIS + 2];
        const double *P = p + b + FT_TREE_ROT; /* placement rotation */
        double *Rwi = Rw + 9 * (size_t)i, *twi = tw + 3 * (size_t)i, *Si = S + 6 * (size_t)i, *Vi = V + 6 * (size_t)i;
        double *Il = Iall + 36 * (size_t)i;
        double J[9], R[9], t0, t1, t2, awx, awy, awz, px, py, pz;
        double m, hl0, hl1, hl2, hr0, hr1, hr2, hw0, hw1, hw2, tt, th, tv[3], hv[3], io[9];
        /* the joint frame in its parent's frame: R = R0 Rj, t = t0 (+ R0 a q) */
        if (IS_REVOLUTE(p, b)) {
            axis_rotation(q[i], ax, ay, az, J);
        } else {
            for (k = 0; k < 9; ++k) J[k] = (k % 4 == 0) ? 1.0 : 0.0;
        }
        t0 = p[b + FT_TREE_POS];
        t1 = p[b + FT_TREE_POS + 1];
        t2 = p[b + FT_TREE_POS + 2];
        if (!IS_REVOLUTE(p, b)) {
            t0 += (P[0] * ax + P[1] * ay + P[2] * az) * q[i];
            t1 += (P[3] * ax + P[4] * ay + P[5] * az) * q[i];
            t2 += (P[6] * ax + P[7] * ay + P[8] * az) * q[i];
        }
        for (r = 0; r < 3; ++r) {
            const double r0 = P[3 * r], r1 = P[3 * r + 1], r2 = P[3 * r + 2];
            R[3 * r] = r0 * J[0] + r1 * J[3] + r2 * J[6];
            R[3 * r + 1] = r0 * J[1] + r1 * J[4] + r2 * J[7];
            R[3 * r + 2] = r0 * J[2] + r1 * J[5] + r2 * J[8];
        }
        /* the world frame: compose with the parent's */
        if (par < 0) {
            twi[0] = t0;
            twi[1] = t1;
            twi[2] = t2;
            for (k = 0; k < 9; ++k) Rwi[k] = R[k];
        } else {
            const double *Rwp = Rw + 9 * (size_t)par, *twp = tw + 3 * (size_t)par;
            for (r = 0; r < 3; ++r) {
                twi[r] = twp[r] + Rwp[3 * r] * t0 + Rwp[3 * r + 1] * t1 + Rwp[3 * r + 2] * t2;
                for (k = 0; k < 3; ++k)
                    Rwi[3 * r + k] = Rwp[3 * r] * R[k] + Rwp[3 * r + 1] * R[3 + k] + Rwp[3 * r + 2] * R[6 + k];
            }
        }
        /* the joint column S in the world frame */
        awx = Rwi[0] * ax + Rwi[1] * ay + Rwi[2] * az;
        awy = Rwi[3] * ax + Rwi[4] * ay + Rwi[5] * az;
        awz = Rwi[6] * ax + Rwi[7] * ay + Rwi[8] * az;
        px = twi[0];
        py = twi[1];
        pz = twi[2];
        if (IS_REVOLUTE(p, b)) {
            /* rotation about the axis through p: linear part p x a */
            Si[0] = py * awz - pz * awy;
            Si[1] = pz * awx - px * awz;
            Si[2] = px * awy - py * awx;
            Si[3] = awx;
            Si[4] = awy;
            Si[5] = awz;
        } else {
            Si[0] = awx;
            Si[1] = awy;
            Si[2] = awz;
            Si[3] = 0.0;
            Si[4] = 0.0;
            Si[5] = 0.0;
        }
        /* body velocity V_i = V_parent + S_i dq_i */
        for (k = 0; k < 6; ++k) Vi[k] = Si[k] * dq[i] + (par >= 0 ? V[6 * (size_t)par + k] : 0.0);
        /* spatial inertia about the world origin: [[m 1, -[h]x], [[h]x, I_w]] */
        m = p[b + FT_TREE_MASS];
        hl0 = p[b + FT_TREE_H];
        hl1 = p[b + FT_TREE_H + 1];
        hl2 = p[b + FT_TREE_H + 2];
        hr0 = Rwi[0] * hl0 + Rwi[1] * hl1 + Rwi[2] * hl2;
        hr1 = Rwi[3] * hl0 + Rwi[4] * hl1 + Rwi[5] * hl2;
        hr2 = Rwi[6] * hl0 + Rwi[7] * hl1 + Rwi[8] * hl2;
        hw0 = hr0 + m * px;
        hw1 = hr1 + m * py;
        hw2 = hr2 + m * pz;
        for (k = 0; k < 36; ++k) Il[k] = 0.0;
        Il[0 * 6 + 0] = m;
        Il[1 * 6 + 1] = m;
        Il[2 * 6 + 2] = m;
        Il[0 * 6 + 4] = hw2;
        Il[0 * 6 + 5] = -hw1;
        Il[1 * 6 + 3] = -hw2;
        Il[1 * 6 + 5] = hw0;
        Il[2 * 6 + 3] = hw1;
        Il[2 * 6 + 4] = -hw0;
        for (r = 0; r < 3; ++r)
            for (k = 0; k < 3; ++k) Il[(3 + r) * 6 + k] = -Il[r * 6 + 3 + k];
        /* I_w = R I_o R^T + m ((t.t) 1 - t t^T) - (hr t^T + t hr^T) + 2 (t.hr) 1 */
        tt = px * px + py * py + pz * pz;
        th = px * hr0 + py * hr1 + pz * hr2;
        tv[0] = px;
        tv[1] = py;
        tv[2] = pz;
        hv[0] = hr0;
        hv[1] = hr1;
        hv[2] = hr2;
        io[0] = p[b + FT_TREE_IO];
        io[1] = p[b + FT_TREE_IO + 1];
        io[2] = p[b + FT_TREE_IO + 2];
        io[3] = p[b + FT_TREE_IO + 1];
        io[4] = p[b + FT_TREE_IO + 3];
        io[5] = p[b + FT_TREE_IO + 4];
        io[6] = p[b + FT_TREE_IO + 2];
        io[7] = p[b + FT_TREE_IO + 4];
        io[8] = p[b + FT_TREE_IO + 5];
        for (r = 0; r < 3; ++r)
            for (k = 0; k < 3; ++k) {
                double s = 0.0;
                for (a = 0; a < 3; ++a)
                    for (c2 = 0; c2 < 3; ++c2) s += Rwi[3 * r + a] * io[3 * a + c2] * Rwi[3 * k + c2];
                s -= m * tv[r] * tv[k] + hv[r] * tv[k] + tv[r] * hv[k];
                if (r == k) s += m * tt + 2.0 * th;
                Il[(3 + r) * 6 + 3 + k] = s;
            }
    }
    /* ---- C = sum_l J_l^T (I_l dJ_l/dt + B(I_l, v_l) J_l) ----------------------------- */
    for (i = 0; i < n * n; ++i) C[i] = 0.0;
    for (l = 0; l < n; ++l) {
        const double *Il = Iall + 36 * (size_t)l, *v = V + 6 * (size_t)l;
        inertia_apply(Il, v, Iv);
        j = l;
        while (j >= 0) {
            const double *Sj = S + 6 * (size_t)j;
            /* col = I_l (v_j x S_j) + B(I_l, v_l) S_j */
            mcross_apply(V + 6 * (size_t)j, Sj, x);
            inertia_apply(Il, x, col);
            /* + 1/2 v x* (I S) */
            inertia_apply(Il, Sj, y);
            fcross_apply(v, y, z);
            for (k = 0; k < 6; ++k) col[k] += 0.5 * z[k];
            /* - 1/2 I (v x S) */
            mcross_apply(v, Sj, x);
            inertia_apply(Il, x, y);
            for (k = 0; k < 6; ++k) col[k] -= 0.5 * y[k];
            /* + 1/2 S x* (I v) */
            fcross_apply(Sj, Iv, z);
            for (k = 0; k < 6; ++k) col[k] += 0.5 * z[k];
            /* C_ij += S_i . col for every i on the path from l to the base */
            i = l;
            while (i >= 0) {
                double s = 0.0;
                for (k = 0; k < 6; ++k) s += S[6 * (size_t)i + k] * col[k];
                C[i * n + j] += s;
                i = PARENT(p, i);
            }
            j = PARENT(p, j);
        }
    }
}
