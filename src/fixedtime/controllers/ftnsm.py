"""The adaptive fixed-time nonsingular sliding-mode controller (paper Section 3).

Sliding variable (12)-(14), its derivative (16)-(17), control law (19)-(22),
adaptive term (23) and adaptation laws (24), on the nominal model. Every
ambiguous or broken spot of the printed paper is a named option (docs/paper-notes.md):

=================  =====================================  ==================
option             values (default first)                 where
=================  =====================================  ==================
``j_coeff``        ``derived`` | ``printed``              j1, j2 of (13)
``sbar_switch``    ``ignore`` | ``exact`` | ``tol``       branch of (13)/(17)
``theta_switch``   ``norm`` | ``element``                 Theta of (12)
``phi_switch``     ``norm`` | ``element``                 phi of (21)
``uv``             ``linear`` | ``printed`` | ``corless`` u_v of (23)
``second_exponent````varphi`` | ``phi``                  2nd term of (21)
``surface``        ``ftnsm`` | ``huang_jia`` | ``ni``     Remark 2 variables
``discretization`` ``explicit`` | ``implicit``            sampled reaching law
=================  =====================================  ==================

plus ``h0`` = (h1_hat(0), h2_hat(0)), default (0, 0).

``discretization`` is not an erratum but a choice of how a sampled controller
evaluates the reaching law over its control period h. "explicit" evaluates
(21)-(23) at the sample sigma_k (forward Euler, the paper's reading).
"implicit" solves sigma_{k+1} = sigma_k - h R(sigma_{k+1}) for the reaching
term R of (21)-(23) and uses (sigma_k - sigma_{k+1}) / h in its place, with the
adaptive estimates (24) advanced by implicit Euler (docs/paper-notes.md,
"Implicit discretisation"). The implicit law needs a sampled controller
(``hold="zoh"`` or a control period) and refuses ``uv="printed"``, whose
non-monotone boundary layer would make the implicit step ambiguous.

Notation: z1 = q - q_ref, z2 = dq - dq_ref (the paper's zeta_1, zeta_2),
r = Theta3/Theta4. With C(zeta) = M0^-1 and H = M0^-1(-C0 dq - G0) - ddq_ref the
law (19)-(21) is

    tau = C0 dq + G0 + M0 (ddq_ref - chi_dot S - chi S_dot
                           - Omega (alpha3 sig^phi(s) + alpha4 sig^e(s) + alpha5 s) - u_v)

with S = a1 sig^Theta(z1) + a2 sigma_d(z1), S_dot its derivative along z2
(Theta piecewise constant, as (16) does), e = varphi or phi. chi_dot, used in
(16)/(20) but never written, is

    chi_dot = (2 La Lb Lc / pi) ||z1||^(Lc-2) (z1 . z2) / (1 + Lb^2 ||z1||^(2 Lc)),

which is smooth for Lc >= 2 and 0 at z1 = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from .._validate import finite_float, vector
from .._kernels.mathops import abspow, dsigpow, pow_slope, sign, sigpow, switch_exponent
from ..plants import TwoLinkArm
from .base import REF_RENAMES, ControllerBase, _gain_array, renamed_keywords

FTNSM_CODE = 1

_PAPER_A1 = (1.6, 1.7)
_PAPER_A2 = (0.7, 1.3)


#: the largest odd exponent integer: the kernels hold the gains as float64, which holds every
#: integer up to 2**53 exactly (above it, only even ones)
_ODD_MAX = 2**53 - 1


def _odd(name, v):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
            or not math.isfinite(v) or not float(v).is_integer() or not 1 <= int(v) <= _ODD_MAX \
            or int(v) % 2 == 0:
        raise ValueError(f"{name} must be a positive odd integer, got {v!r} (at most 2**53 - 1: the kernels "
                         "hold it as a float64)")
    return int(v)


@dataclass(frozen=True)
class FTNSMGains:
    """Gains of the adaptive FTNSM; defaults are the paper's Section 4 values.

    Sliding variable (12)-(14):
        Lambda_a, Lambda_b, Lambda_c : chi(z1) = 1 + 2 La atan(Lb ||z1||^Lc)/pi (5, 2, 3);
                                       Lc >= 1 so that chi_dot stays bounded at z1 = 0
        Theta1, Theta2 : odd integers, Theta1 > Theta2; Theta switches 1 <-> Theta1/Theta2 (9, 7)
        Theta3, Theta4 : odd integers, Theta4 > Theta3; sigma_d exponent Theta3/Theta4 (11, 13)
        a1, a2         : diagonal gains alpha_1i, alpha_2i, per joint ((1.6, 1.7), (0.7, 1.3))
        Delta          : Delta_sigma_i, width of the quadratic branch of (13) [rad] (0.01)
    Reaching law (21)-(22):
        phi1, phi2     : odd integers, phi1 > phi2; phi switches 1 <-> phi1/phi2 (9, 7)
        varphi         : exponent of the second term, 0 < varphi < 1 (0.7)
        Psi, nu, mu    : Omega(s) = 1 + Psi - Psi exp(-nu ||s||^mu) (0.25, 4.5, 4)
        alpha3, alpha4, alpha5 : reaching gains (0.9, 0.6, 0.6)
    Adaptive part (23)-(24):
        Gamma          : boundary-layer width of u_v (0.01)
        ell1, ell2     : adaptation rates ell_1, ell_2 (1.4, 1.4)
        d1, d2         : leakage gains, printed as "partial_1", "partial_2" (1.5, 1.5)
    Numerical:
        sbar_tol       : tolerance of ``sbar_switch='tol'`` (1e-6)

    ``a1``/``a2``/``Delta`` accept a scalar (every joint) or one value per
    joint; ``None`` means the paper's two-joint values for n = 2 and the
    paper's joint-1 value (1.6 / 0.7) on every joint for other n.
    """

    Lambda_a: float = 5.0
    Lambda_b: float = 2.0
    Lambda_c: float = 3.0
    Theta1: int = 9
    Theta2: int = 7
    Theta3: int = 11
    Theta4: int = 13
    a1: object = None
    a2: object = None
    Delta: object = 0.01
    phi1: int = 9
    phi2: int = 7
    varphi: float = 0.7
    Psi: float = 0.25
    nu: float = 4.5
    mu: float = 4.0
    alpha3: float = 0.9
    alpha4: float = 0.6
    alpha5: float = 0.6
    Gamma: float = 0.01
    ell1: float = 1.4
    ell2: float = 1.4
    d1: float = 1.5
    d2: float = 1.5
    sbar_tol: float = 1e-6

    ODD = ("Theta1", "Theta2", "Theta3", "Theta4", "phi1", "phi2")
    PER_JOINT = ("a1", "a2", "Delta")

    def __post_init__(self):
        for name in self.ODD:
            object.__setattr__(self, name, _odd(name, getattr(self, name)))
        if not self.Theta1 > self.Theta2:
            raise ValueError(f"Theta1 must be an odd integer greater than Theta2 (got {self.Theta1}, {self.Theta2})")
        if not self.Theta4 > self.Theta3:
            raise ValueError(f"Theta4 must be an odd integer greater than Theta3 (got {self.Theta4}, {self.Theta3})")
        if not self.phi1 > self.phi2:
            raise ValueError(f"phi1 must be an odd integer greater than phi2 (got {self.phi1}, {self.phi2})")
        for f in fields(self):
            if f.name in self.ODD or f.name in self.PER_JOINT:
                continue
            object.__setattr__(self, f.name, finite_float(f.name, getattr(self, f.name), positive=True))
        if not self.varphi < 1.0:
            raise ValueError(f"varphi must satisfy 0 < varphi < 1, got {self.varphi!r}")
        if not self.Lambda_c >= 1.0:
            raise ValueError(f"Lambda_c must be >= 1 so that chi_dot is bounded at z1 = 0, got {self.Lambda_c!r}")
        for name in self.PER_JOINT:
            v = getattr(self, name)
            if v is None:
                continue
            arr = _gain_array(name, v)
            if arr.ndim > 1 or not np.isfinite(arr).all() or not (arr > 0).all():
                raise ValueError(f"{name} must be positive and finite (a scalar or one value per joint), got {v!r}")
            object.__setattr__(self, name, float(arr) if arr.ndim == 0 else tuple(arr.tolist()))

    def per_joint(self, name, n):
        v = getattr(self, name)
        if v is None:
            paper = {"a1": _PAPER_A1, "a2": _PAPER_A2}[name]
            v = paper if n == 2 else paper[0]
        return vector(f"FTNSM gain {name}", v, n, positive=True)

    SCALARS = ("Lambda_a", "Lambda_b", "Lambda_c", "Theta1", "Theta2", "Theta3", "Theta4", "phi1", "phi2",
               "varphi", "Psi", "nu", "mu", "alpha3", "alpha4", "alpha5", "Gamma", "ell1", "ell2", "d1",
               "d2", "sbar_tol")

    @classmethod
    def from_array(cls, arr, n):
        """Inverse of :meth:`as_array`; validates like the constructor (odd
        integers, orderings, positivity)."""
        arr = np.asarray(arr, dtype=np.float64)
        m = 3 * n + len(cls.SCALARS)
        if arr.shape != (m,):
            raise ValueError(f"FTNSM gains array must have length {m} for n = {n}, got shape {arr.shape}")
        kw = {name: float(arr[3 * n + i]) for i, name in enumerate(cls.SCALARS)}
        return cls(a1=tuple(arr[:n].tolist()), a2=tuple(arr[n:2 * n].tolist()),
                   Delta=tuple(arr[2 * n:3 * n].tolist()), **kw)

    def as_array(self, n):
        scal = [getattr(self, name) for name in self.SCALARS]
        return np.concatenate([self.per_joint("a1", n), self.per_joint("a2", n),
                               self.per_joint("Delta", n), np.array(scal, dtype=np.float64)])


@dataclass(frozen=True)
class AdaptiveFTNSM(ControllerBase):
    """Adaptive FTNSM controller (19)-(24); options as in the module docstring."""

    model: object = None
    gains: FTNSMGains = FTNSMGains()
    j_coeff: str = "derived"
    sbar_switch: str = "ignore"
    theta_switch: str = "norm"
    phi_switch: str = "norm"
    uv: str = "linear"
    second_exponent: str = "varphi"
    surface: str = "ftnsm"
    h0: tuple = (0.0, 0.0)
    discretization: str = "explicit"

    code = FTNSM_CODE
    name = "ftnsm"
    OPTIONS = {
        "j_coeff": ("derived", "printed"),
        "sbar_switch": ("ignore", "exact", "tol"),
        "theta_switch": ("norm", "element"),
        "phi_switch": ("norm", "element"),
        "uv": ("linear", "printed", "corless"),
        "second_exponent": ("varphi", "phi"),
        "surface": ("ftnsm", "huang_jia", "ni"),
        # appended last: its code is o[7], the codes before it keep their places
        "discretization": ("explicit", "implicit"),
    }
    n_state = 2
    STATE_NONNEGATIVE = True  # (h1_hat, h2_hat): adaptive estimates, as h0

    def __post_init__(self):
        if self.model is None:
            object.__setattr__(self, "model", TwoLinkArm.paper_nominal())
        if not isinstance(self.gains, FTNSMGains):
            raise TypeError(f"gains must be FTNSMGains, got {type(self.gains).__name__}")
        self._check_common()
        if self.discretization == "implicit" and self.uv == "printed":
            raise ValueError("discretization='implicit' needs a monotone u_v: uv='printed' jumps down at "
                             "|sigma_i| = Gamma when K > Gamma, so the implicit step would have several "
                             "solutions; use uv='linear' or uv='corless'")
        h0 = vector("h0", self.h0, 2, nonnegative=True)
        object.__setattr__(self, "h0", (float(h0[0]), float(h0[1])))
        self.gains.as_array(self.n_dof)

    def option_values(self):
        d = super().option_values()
        d["h0"] = list(self.h0)
        return d

    def _gains_array(self):
        return kernel_gains(self.gains.as_array(self.n_dof), self.n_dof)

    def gains_row(self) -> np.ndarray:
        return self.gains.as_array(self.n_dof)

    def kernel_gains(self, rows) -> np.ndarray:
        m = 3 * self.n_dof + _NSCALAR
        rows = np.asarray(rows, dtype=np.float64)
        return kernel_gains(rows[..., :m], self.n_dof)

    def initial_state(self):
        return np.array(self.h0, dtype=np.float64)

    # --- analysis helpers (Python) ------------------------------------------
    @renamed_keywords(**REF_RENAMES)
    def sliding_variable(self, q, dq, q_ref, dq_ref):
        """sigma of (12) (or the chosen Remark 2 variable) at one state."""
        W = self._scratch(q, dq, q_ref, dq_ref)
        ftnsm_surface(self.n_dof, self._gains_array(), self._option_codes(), W)
        return W[2].copy()

    @renamed_keywords(**REF_RENAMES)
    def sliding_derivative(self, q, dq, ddq, q_ref, dq_ref, ddq_ref):
        """Analytic sigma_dot of (16) given the actual acceleration ``ddq``:
        z2_dot + chi_dot S + chi S_dot."""
        W = self._scratch(q, dq, q_ref, dq_ref)
        chi, chid = ftnsm_surface(self.n_dof, self._gains_array(), self._option_codes(), W)
        return np.asarray(ddq, float) - np.asarray(ddq_ref, float) + chid * W[3] + chi * W[4]

    def _scratch(self, q, dq, q_ref, dq_ref):
        W = np.zeros((8, self.n_dof))
        W[0] = np.asarray(q, float) - np.asarray(q_ref, float)
        W[1] = np.asarray(dq, float) - np.asarray(dq_ref, float)
        return W

    def implicit_step(self, sigma, period, K):
        """sigma_{k+1} of the implicit reaching-law step from the sample ``sigma``
        (sigma_k) over the control ``period`` h with the adaptive gain ``K`` =
        h1_hat + h2_hat G: the solution of s = sigma - h R(s) that the implicit law
        uses (compiled, as in the loop). Any ``discretization`` setting of this
        controller gives the same answer (the other options choose R)."""
        n = self.n_dof
        sig = vector("sigma", sigma, n)
        h = finite_float("period", period, positive=True)
        K = finite_float("K", K)
        if K < 0:
            raise ValueError(f"K (the adaptive gain h1_hat + h2_hat G) must be >= 0, got {K!r}")
        if self.uv == "printed":
            raise ValueError("the implicit step needs a monotone u_v; uv='printed' is not")
        g = self._gains_array()
        o = self._option_codes()
        W = np.zeros((8, n))
        W[2] = sig
        nsig = float(np.sqrt(sig @ sig))
        phi_norm = switch_exponent(nsig, self.gains.phi1 / self.gains.phi2)
        implicit_update(n, g, o, h, nsig, phi_norm, K, W)
        return W[6].copy()

    def j_coefficients(self):
        """(j1, j2) per joint as used by the quadratic branch of (13): the values the
        kernel reads (:func:`kernel_gains`) for this controller's ``j_coeff``."""
        n = self.n_dof
        o = 3 * n + _NSCALAR + 2 * n * self.OPTIONS["j_coeff"].index(self.j_coeff)
        k = self._gains_array()
        return k[o:o + n].copy(), k[o + n:o + 2 * n].copy()


# Offsets of the scalar gains after the 3n per-joint entries.
_LA, _LB, _LC, _T1, _T2, _T3, _T4, _P1, _P2, _VPHI, _PSI, _NU, _MU, _A3, _A4, _A5, _GAM, \
    _ELL1, _ELL2, _D1, _D2, _SBTOL = range(22)
_NSCALAR = len(FTNSMGains.SCALARS)


def kernel_gains(arr, n):
    """The kernel's gains rows: ``FTNSMGains.as_array(n)`` rows (..., 3n + 22) followed by
    the constants j1, j2 of the quadratic branch of (13) per joint, for both readings of
    ``j_coeff``: [j1 derived (n), j2 derived (n), j1 printed (n), j2 printed (n)].

    They depend on the gains alone (Delta_i and r = Theta3/Theta4), so they are computed
    here once instead of two ``pow`` calls per joint at every RK stage (near the surface,
    where most of a run is spent, every joint is on that branch). Each is the expression
    the law used to evaluate, in Python floats (C ``pow``, the same function the compiled
    code calls), so the kernel's results do not change by a bit."""
    a = np.asarray(arr, dtype=np.float64)
    m = 3 * n + _NSCALAR
    if a.shape[-1] != m:
        raise ValueError(f"FTNSM gains rows must have {m} entries for n = {n}, got shape {a.shape}")
    rows = a.reshape(-1, m)
    out = np.empty((rows.shape[0], m + 4 * n))
    out[:, :m] = rows
    for b in range(rows.shape[0]):
        T3 = float(rows[b, 3 * n + _T3])
        T4 = float(rows[b, 3 * n + _T4])
        r = T3 / T4
        for i in range(n):
            D = float(rows[b, 2 * n + i])
            p1 = D ** (r - 1.0)
            p2 = D ** (r - 2.0)
            out[b, m + i] = (2.0 - r) * p1
            out[b, m + n + i] = (r - 1.0) * p2
            out[b, m + 2 * n + i] = (2.0 * T4 - T3 / T4) * p1
            out[b, m + 3 * n + i] = (T3 - T4 / T4) * p2
    return out.reshape(a.shape[:-1] + (m + 4 * n,))

_Z_FLOOR = 1e-12  # rad; guards |z1|^(r-1) when sbar_switch='tol' picks the power branch near 0


@njit(cache=True, forceinline=True, _nrt=False)
def ftnsm_surface(n, g, o, W):
    """From z1 = W[0], z2 = W[1] compute sigma = z2 + chi S into W[2], with
    S = a1 sig^Theta(z1) + a2 sigma_d(z1) into W[3] and S_dot into W[4];
    returns (chi, chi_dot). (Rows of one scratch array: no views in the loop.)"""
    s = 3 * n
    La = g[s + _LA]
    Lb = g[s + _LB]
    Lc = g[s + _LC]
    hi = g[s + _T1] / g[s + _T2]
    r = g[s + _T3] / g[s + _T4]
    jcode = o[0]
    sbar = o[1]
    theta_el = o[2] == 1
    surf = o[6]
    acc = 0.0
    for i in range(n):
        acc += W[0, i] * W[0, i]
    nrm1 = math.sqrt(acc)
    if surf == 0:
        x = Lb * abspow(nrm1, Lc)
        chi = 1.0 + 2.0 * La * math.atan(x) / math.pi
        if nrm1 == 0.0:
            chid = 0.0
        else:
            dot = 0.0
            for i in range(n):
                dot += W[0, i] * W[1, i]
            if Lc == 3.0:
                pw = nrm1
            elif Lc == 2.0:
                pw = 1.0
            else:
                pw = nrm1 ** (Lc - 2.0)
            chid = 2.0 * La * Lb * Lc / math.pi * pw * dot / (1.0 + x * x)
    else:
        chi = 1.0
        chid = 0.0
        if surf == 2:
            theta_el = True
    th_norm = switch_exponent(nrm1, hi)
    for i in range(n):
        a1 = g[i]
        a2 = g[n + i]
        D = g[2 * n + i]
        z = W[0, i]
        dz = W[1, i]
        az = abs(z)
        if surf == 1:
            th = hi
        elif theta_el:
            th = switch_exponent(az, hi)
        else:
            th = th_norm
        sT = sigpow(z, th)
        dT = dsigpow(z, th, dz)
        power = az >= D
        if not power and sbar != 0:
            sb = dz + chi * (a1 * sT + a2 * sigpow(z, r))
            if sbar == 1:
                power = sb == 0.0
            else:
                power = abs(sb) < g[s + _SBTOL]
        if power:
            # one pow serves both: |z|^(r-1) = |z|^r / |z|
            pz = az ** r
            sd = pz if z > 0.0 else -pz
            if dz == 0.0:
                sdd = 0.0
            elif az >= _Z_FLOOR:
                sdd = r * (pz / az) * dz
            else:
                sdd = r * _Z_FLOOR ** (r - 1.0) * dz
        else:
            # j1, j2 of (13), the quadratic branch: constants of the gains, in the kernel
            # layout after the scalars (kernel_gains), jcode picking the reading
            jo = s + _NSCALAR + 2 * n * jcode
            j1 = g[jo + i]
            j2 = g[jo + n + i]
            sd = j1 * z + j2 * sign(z) * z * z
            sdd = j1 * dz + 2.0 * j2 * az * dz
        W[3, i] = a1 * sT + a2 * sd
        W[4, i] = a1 * dT + a2 * sdd
        W[2, i] = dz + chi * W[3, i]
    return chi, chid


@njit(cache=True, forceinline=True, _nrt=False)
def ftnsm_law(n, g, o, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W):
    """Control law (19)-(23) and adaptation (24). Returns ||sigma||.

    ``h`` is the control period of a sampled controller (0 when it is evaluated
    continuously); only ``discretization="implicit"`` (o[7] == 1) uses it, and
    with h == 0 the implicit law is its own h -> 0 limit, the explicit one."""
    s = 3 * n
    for i in range(n):
        W[0, i] = q[i] - Rq[gi, i]
        W[1, i] = dq[i] - Rdq[gi, i]
    chi, chid = ftnsm_surface(n, g, o, W)
    nsig = 0.0
    Gq = 0.0
    ndq2 = 0.0
    for i in range(n):
        nsig += W[2, i] * W[2, i]
        Gq += q[i] * q[i]
        ndq2 += dq[i] * dq[i]
    nsig = math.sqrt(nsig)
    Gm = math.sqrt(Gq) + ndq2
    phi_hi = g[s + _P1] / g[s + _P2]
    phi_norm = switch_exponent(nsig, phi_hi)
    phi_el = o[3] == 1
    uv = o[4]
    second_phi = o[5] == 1
    Psi = g[s + _PSI]
    Omega = 1.0 + Psi - Psi * math.exp(-g[s + _NU] * abspow(nsig, g[s + _MU]))
    h1 = xc[0]
    h2 = xc[1]
    K = h1 + h2 * Gm
    Gam = g[s + _GAM]
    if o[7] == 1 and h > 0.0:
        return _ftnsm_implicit(n, g, o, h, Rddq, gi, xc, M0, b0, tau, dxc, W, chi, chid, nsig, Gm,
                               phi_norm, K)
    for i in range(n):
        si = W[2, i]
        asi = abs(si)
        ph = switch_exponent(asi, phi_hi) if phi_el else phi_norm
        e2 = ph if second_phi else g[s + _VPHI]
        reach = Omega * (g[s + _A3] * sigpow(si, ph) + g[s + _A4] * sigpow(si, e2) + g[s + _A5] * si)
        if uv == 2:  # corless
            if K * asi >= Gam:
                u_v = sign(si) * K
            else:
                u_v = si * K * K / Gam
        elif asi >= Gam:
            u_v = sign(si) * K
        elif uv == 0:  # linear
            u_v = si * K / Gam
        else:  # printed
            u_v = si / (Gam * Gam) * K * K
        W[5, i] = Rddq[gi, i] - chid * W[3, i] - chi * W[4, i] - reach - u_v
    for i in range(n):
        t = b0[i]
        for j in range(n):
            t += M0[i, j] * W[5, j]
        tau[i] = t
    dxc[0] = g[s + _ELL1] * (nsig - g[s + _D1] * h1)
    dxc[1] = g[s + _ELL2] * (nsig * Gm - g[s + _D2] * h2)
    return nsig


# ---- implicit (consistent) discretisation of the reaching law ------------------------
# At a tick with period h the sample sigma_k gives sigma_{k+1} = s, the solution of
#     s = sigma_k - h R(s),  R(s) = Omega(||s||) (a3 sig^phi(s) + a4 sig^e(s) + a5 s) + u_v(s; K),
# and the torque uses (sigma_k - s) / h in place of R(sigma_k) (docs/paper-notes.md).
# Per joint, for a fixed value w of Omega, a + h (w F(a) + U(a)) = |sigma_k,i| is strictly
# increasing in a = |s_i| >= 0 (F, U are the odd reaching and boundary-layer terms on a >= 0),
# so its root lies in [0, |sigma_k,i|] and s_i takes the sign of sigma_k,i. Omega couples the
# joints through rho = ||s||: rho - ||s(Omega(rho))|| is strictly increasing on [0, ||sigma_k||].

_IMPL_MAXIT = 400   # bisection alone needs ~60 + log2(|sigma| / |s|) halvings; Newton far fewer
_IMPL_RTOL = 4.0 * 2.220446049250313e-16


@njit(cache=True)
def _impl_residual(a, b, h, w, a3, a4, a5, ph, phi_el, phi_hi, e2, second_phi, uv, K, Gam):
    """G(a) = a + h (w F(a) + U(a)) - b on a >= 0 and its derivative G'(a)."""
    if phi_el:
        ph = switch_exponent(a, phi_hi)
        if second_phi:
            e2 = ph
    if a == 0.0:
        return -b, math.inf
    p1, d1 = pow_slope(a, ph)
    p2, d2 = pow_slope(a, e2)
    F = a3 * p1 + a4 * p2 + a5 * a
    dF = a3 * d1 + a4 * d2 + a5
    if uv == 2:  # corless
        if K * a >= Gam:
            U = K
            dU = 0.0
        else:
            U = a * K * K / Gam
            dU = K * K / Gam
    elif a >= Gam:
        U = K
        dU = 0.0
    elif uv == 0:  # linear
        U = a * K / Gam
        dU = K / Gam
    else:  # printed (refused by the controller; kept here so that the kernel stays total)
        U = a * K * K / (Gam * Gam)
        dU = K * K / (Gam * Gam)
    return a + h * (w * F + U) - b, 1.0 + h * (w * dF + dU)


@njit(cache=True)
def implicit_joint(sg, h, w, a3, a4, a5, ph, phi_el, phi_hi, e2, second_phi, uv, K, Gam):
    """The root s of s + h (w f(s) + u_v(s)) = sg for one joint: safeguarded
    Newton on the bracket [0, |sg|] (bisection whenever a Newton step leaves it or
    is not finite), to round-off. ``ph``/``e2`` are the exponents when fixed;
    ``phi_el`` switches phi element-wise at |s| = 1 inside the equation."""
    if sg == 0.0:
        return 0.0
    b = abs(sg)
    lo = 0.0
    hi = b
    x = b
    for _ in range(_IMPL_MAXIT):
        G, dG = _impl_residual(x, b, h, w, a3, a4, a5, ph, phi_el, phi_hi, e2, second_phi, uv, K, Gam)
        if G == 0.0:
            lo = x
            hi = x
            break
        if G > 0.0 or not math.isfinite(G):
            hi = x
        else:
            lo = x
        if hi - lo <= _IMPL_RTOL * hi:
            break
        xn = x - G / dG if math.isfinite(G) and math.isfinite(dG) and dG > 0.0 else -1.0
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        elif abs(xn - x) <= _IMPL_RTOL * x:
            # a converged Newton step: one more evaluation tightens the bracket onto it
            x = xn
            G, dG = _impl_residual(x, b, h, w, a3, a4, a5, ph, phi_el, phi_hi, e2, second_phi, uv, K, Gam)
            if G >= 0.0:
                hi = x
            else:
                lo = x
            break
        x = xn
    # of the bracket ends (within round-off of the root) the one with the smaller residual
    r = hi
    if lo != hi and lo > 0.0:
        Gl = _impl_residual(lo, b, h, w, a3, a4, a5, ph, phi_el, phi_hi, e2, second_phi, uv, K, Gam)[0]
        Gh = _impl_residual(hi, b, h, w, a3, a4, a5, ph, phi_el, phi_hi, e2, second_phi, uv, K, Gam)[0]
        if abs(Gl) <= abs(Gh):
            r = lo
    return r if sg > 0.0 else -r


@njit(cache=True, forceinline=True, _nrt=False)
def _impl_sweep(n, g, o, h, rho, phi_norm, K, W):
    """s(Omega(rho)) of every joint into W[6]; returns ||s||."""
    s = 3 * n
    Psi = g[s + _PSI]
    w = 1.0 + Psi - Psi * math.exp(-g[s + _NU] * abspow(rho, g[s + _MU]))
    phi_hi = g[s + _P1] / g[s + _P2]
    phi_el = o[3] == 1
    second_phi = o[5] == 1
    e2 = phi_norm if second_phi else g[s + _VPHI]
    acc = 0.0
    for i in range(n):
        si = implicit_joint(W[2, i], h, w, g[s + _A3], g[s + _A4], g[s + _A5], phi_norm, phi_el, phi_hi,
                            e2, second_phi, o[4], K, g[s + _GAM])
        W[6, i] = si
        acc += si * si
    return math.sqrt(acc)


@njit(cache=True, forceinline=True, _nrt=False)
def implicit_update(n, g, o, h, nsig, phi_norm, K, W):
    """sigma_{k+1} of the implicit step from sigma_k = W[2] into W[6]; returns
    ||sigma_{k+1}||. The scalar fixed point rho = ||s(Omega(rho))|| is bracketed
    by [0, ||sigma_k||] and found by regula falsi with the Illinois modification
    (bisection when a step leaves the bracket), to round-off."""
    if nsig == 0.0:
        for i in range(n):
            W[6, i] = 0.0
        return 0.0
    lo = 0.0
    flo = -_impl_sweep(n, g, o, h, 0.0, phi_norm, K, W)
    hi = nsig
    fhi = nsig - _impl_sweep(n, g, o, h, nsig, phi_norm, K, W)
    if fhi <= 0.0:
        return nsig - fhi
    side = 0
    rho = hi
    for _ in range(200):
        x = (lo * fhi - hi * flo) / (fhi - flo)
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
        rho = _impl_sweep(n, g, o, h, x, phi_norm, K, W)
        fx = x - rho
        if fx == 0.0 or abs(fx) <= _IMPL_RTOL * x:
            break
        if fx < 0.0:
            lo = x
            flo = fx
            if side == -1:
                fhi *= 0.5
            side = -1
        else:
            hi = x
            fhi = fx
            if side == 1:
                flo *= 0.5
            side = 1
        if hi - lo <= _IMPL_RTOL * hi:
            break
    return rho


@njit(cache=True, _nrt=False)
def _ftnsm_implicit(n, g, o, h, Rddq, gi, xc, M0, b0, tau, dxc, W, chi, chid, nsig, Gm, phi_norm, K):
    """The torque and adaptation of the implicit law at a tick of period h > 0."""
    s = 3 * n
    rho = implicit_update(n, g, o, h, nsig, phi_norm, K, W)
    for i in range(n):
        W[5, i] = Rddq[gi, i] - chid * W[3, i] - chi * W[4, i] - (W[2, i] - W[6, i]) / h
    for i in range(n):
        t = b0[i]
        for j in range(n):
            t += M0[i, j] * W[5, j]
        tau[i] = t
    # implicit Euler of (24) with the leakage at the new estimate and sigma_{k+1}; the
    # caller's xc += h dxc then lands on the new estimate
    h1 = xc[0]
    h2 = xc[1]
    e1 = h * g[s + _ELL1]
    e2 = h * g[s + _ELL2]
    h1n = (h1 + e1 * rho) / (1.0 + e1 * g[s + _D1])
    h2n = (h2 + e2 * rho * Gm) / (1.0 + e2 * g[s + _D2])
    dxc[0] = (h1n - h1) / h
    dxc[1] = (h2n - h2) / h
    return nsig


AdaptiveFTNSM._law = staticmethod(ftnsm_law)
