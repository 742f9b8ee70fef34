#!/usr/bin/env python3
"""Independent reference for the two-sensor (`pid2-dual`) loop of the flexible-joint arm.

Run:  python3 tests/reference/dual_sensor_loop.py
Writes tests/reference/dual_sensor_fixtures.json (deterministic, ~1 min) and
prints a table of the headline values. Needs python-control (0.10.2 used),
numpy, scipy (`pip install control scipy`); no slycot.

Plant (linearized at angle 0, no damping), built as a state space from the
equations of motion -- never from the transfer functions:
    Ja qa'' = -m qa - k (qa - qm)
    Jm qm'' = tau + d + k (qa - qm),        m = M g l,
state x_p = (qa, qa', qm, qm'), input tau (the load-torque disturbance d adds
to tau at the plant input), outputs (qa, qm). Ja = 0.03, Jm = 0.004 kg m^2,
g = 9.81 m/s^2, l = 0.135 m. (Checked against qa/tau = k/D,
qm/tau = (Ja s^2 + m + k)/D, D = Ja Jm s^4 + (Ja k + m Jm + k Jm) s^2 + m k.)

Controller `pid2-dual` (parameters stored in the fixture):
    F       = wf^2/(s^2 + 2 zf wf s + wf^2)
    C_link  = (Kp + Ki/s + Kd s) F,  C_motor = (Kpm + Kdm s) F,
    C_r     = (b Kp + Ki/s) F,       u = C_r r - C_link qa - C_motor qm.
It is realized by hand as ONE minimal 3-state system with inputs (r, qa, qm)
and output u (the integral acts on e = r - qa, so C_r and C_link share the
integrator; F is in observable canonical form, the derivative terms enter its
s-coefficient input):
    xi' = r - qa
    p   = b Kp r - Kp qa + Ki xi - Kpm qm,   q = -Kd qa - Kdm qm
    x1' = -2 zf wf x1 + x2 + wf^2 q,   x2' = -wf^2 x1 + wf^2 p,   u = x1.
Its three transfer functions are checked against control.tf(C_r), -C_link,
-C_motor at test frequencies (two routes). A separate realization of C_r
would add an uncontrollable integrator (a pole at 0) to the closed loop;
the shared one gives the 4 + 3 = 7 closed-loop poles.

Closed loop: control.interconnect of the plant, the controller and the
summing junction tau = u + d; inputs (r, d), outputs (qa, qm, u). Its poles
are checked against a hand-assembled closed-loop A and against the roots of
the characteristic polynomial s dF D + wf^2 [(Kd s^2 + Kp s + Ki) k +
s (Kdm s + Kpm)(Ja s^2 + m + k)], dF = s^2 + 2 zf wf s + wf^2.

1. `loop_at_input`: L(s) = C_link G_link + C_motor G_motor, the loop broken at
   the plant input (the torque returned is -L tau, closed loop 1/(1 + L)),
   built as the state-space series -(controller restricted to (qa, qm)) * plant
   (7 states), evaluated exactly as C (jw I - A)^-1 B + D (linear solve), and
   checked against the polynomial product of the control.tf channels.
   Gain crossovers |L| = 1 (PM = 180 + arg L wrapped to (-180, 180]) and phase
   crossovers (Im L = 0 with Re L < 0, L finite; GM = -20 log10 |L| dB) for
   w in [1e-3, 1e5] rad/s: bracketed on a log grid (400 points/decade) refined
   around every pole and zero of L and every closed-loop pole (a geometric
   ladder w0 (1 +- 10^-e), e to 13, catches the narrow crossings next to the
   undamped poles of L), then brentq (xtol 1e-15 w, rtol 4 eps) on log|L| and
   on Im L/|L| (a sign change of Im L/|L| through a jw-axis pole of L is
   rejected: the value there is not 0). min_abs_gm_db = min |GM_i|,
   min_abs_pm_deg = min |PM_i|, and the signed GM closest to 0 dB / PM of
   smallest magnitude. Ms = max |1/(1 + L(jw))|: the 8 largest grid maxima
   refined by bounded Brent (xatol 1e-13 w). Cross-check (not the reference):
   python-control stability_margins(returnall=True) finds the same gain and
   phase crossovers (to ~1e-12) plus spurious "phase crossovers" at the
   jw-axis poles of L (w = 0 and the undamped plant modes), which are not
   crossovers (L is infinite there).
2. `sampled`: Ts = 1 ms. Each controller channel by Tustin (no prewarp,
   s = (2/Ts)(z-1)/(z+1)): the 3-state controller discretized with the
   bilinear state-space formulas in 50-digit mpmath (so the integrator stays
   exactly at z = 1; control.sample_system(.., 'tustin') puts it at
   1 + 2e-16), checked against control.sample_system of the state space
   (matrices, 1e-11) and of each control.tf channel separately (on the unit
   circle, 1e-9; 1e-7 at w <= 1 rad/s where polynomials in z lose digits).
   The plant (both outputs, one state space) by ZOH with control.sample_system,
   checked against expm of [[A, B], [0, 0]] Ts. One sample of computation delay
   z^-1 at the plant input. L(z) = -z^-1 Cd_y(z) Pd(z) is evaluated at
   z = e^{jwTs} with the controller as C_y(j (2/Ts) tan(w Ts/2)) (the Tustin
   map on the unit circle, exact, no cancellation in z - 1) and the plant by a
   linear solve of (zI - Phi) x = Gamma, checked against the 8-state discrete
   state space of L(z) (1e-10). Crossovers for w in (0, pi/Ts) as in 1 (grid
   400/decade, refined around the angles of the poles and zeros of L(z) and of
   the closed loop). w = pi/Ts itself is not a crossover: L(-1) = 0, the
   Tustin images of the strictly proper channels vanish at z = -1. Closed
   loop: control.interconnect of plant, delay, Tustin controller and
   tau = u_delayed + d (8 states), checked against a hand-assembled matrix;
   stable iff the spectral radius < 1.
3. `poles`: the 7 continuous closed-loop poles, sorted by (re, im); min
   damping zeta = -Re p/|p| over poles with |p| < 400 rad/s and < 20 rad/s
   (null if there is none).
4. `reference_step`: unit step of r, over 10 s. The response is exact at the
   grid points (x_{n+1} = Phi x_n + Gamma with the exact transition pair for
   h = 1e-4 s from expm of the augmented matrix) and between them (expm with
   the partial step). Settling time: the last time |qa - 1| = 0.02 (the last
   grid exceedance, refined by brentq to 1e-13 s). overshoot_pct =
   100 (sup qa - 1) and peak_abs_u_nm = sup |u|, the suprema over t >= 0:
   the largest interior grid maximum above the final value, refined by
   bounded Brent on the exact response; when there is none (qa approaches 1
   from below; |u| approaches its final value M g l from below) the supremum
   is the final value, not attained: overshoot 0, time null,
   `*_is_final_value` true. The grid is checked against a modal
   (eigen-decomposition) solution on a 10x finer grid (1e-5 s) over the whole
   horizon: same values at the common points (1e-9), no exceedance of the
   band later than the settling time, no larger peak.
5. `disturbance_step`: unit step of d (N m), over 20 s, the same way:
   peak_abs_qa_rad = max |qa| (refined), and the last time |qa| = 0.01 peak
   (the final value is 0: the integrator).

Schema of dual_sensor_fixtures.json (units: rad/s, s, deg, N m, rad; `_db`
fields in dB; null = undefined/none; floats in full precision):
{
 "generator": {script, python_control_version, numpy_version, scipy_version,
               python_version, conventions},
 "plant": {Ja_kg_m2, Jm_kg_m2, g_m_s2, l_m, equations},
 "controller": {structure: "pid2-dual", params: {kp, ki, kd, kpm, kdm,
                wf_rad_s, zf, b}, formula},
 "settings": {freq_grid_rad_s: [1e-3, 1e5], ts_s: 0.001, step_dt_s: 1e-4,
              reference_t_end_s: 10, disturbance_t_end_s: 20,
              settling_band_reference: 0.02, settling_fraction_disturbance: 0.01,
              damping_radii_rad_s: [400, 20]},
 "points": [ {
   "k_nm_rad", "mass_kg", "m_nm_rad" (= M g l),
   "loop_at_input": {
      "gain_crossovers": [{freq_rad_s, phase_margin_deg}, ...] (ascending w),
      "phase_crossovers": [{freq_rad_s, gain_margin_db}, ...] (ascending w),
      "min_abs_gm_db", "min_abs_pm_deg",          (null if no crossover)
      "gm_db_closest_to_0", "gm_freq_rad_s",      (signed headline GM)
      "pm_deg_smallest_abs", "pm_freq_rad_s",     (signed headline PM)
      "ms", "ms_freq_rad_s", "closed_loop_stable"},
   "sampled": {"ts_s", gain_crossovers, phase_crossovers, min_abs_gm_db,
      min_abs_pm_deg, gm_db_closest_to_0, gm_freq_rad_s, pm_deg_smallest_abs,
      pm_freq_rad_s, "closed_loop_stable", "spectral_radius",
      "closed_loop_poles": [[re, im], ...] (z-plane, 8)},
   "poles": {"closed_loop_poles": [[re, im], ...] (7), "max_real_part",
      "min_damping_below_400_rad_s", "min_damping_below_20_rad_s"},
   "reference_step": {"settling_time_2pct_s", "overshoot_pct", "peak_qa_rad",
      "peak_qa_time_s", "peak_qa_is_final_value", "peak_abs_u_nm",
      "peak_abs_u_time_s", "peak_abs_u_is_final_value", "final_u_nm" (= M g l),
      "final_qa_at_t_end", "t_end_s", "dt_s"},
   "disturbance_step": {"peak_abs_qa_rad", "peak_time_s",
      "settling_time_1pct_of_peak_s", "final_qa_at_t_end", "t_end_s", "dt_s"},
   "notes": [...]   (disagreements of python-control's stability_margins gain
                     crossovers with the reference, settling beyond the horizon)
 }, ... ]   (k outer loop over 10, 31, 55; M inner over 0.3, 0.6, 1.2)
}
"""

import json
import math
import sys
import warnings

import control as ct
import numpy as np
from scipy import linalg, optimize

JA, JM, G_ACC, L_ARM = 0.03, 0.004, 9.81, 0.135
PARAMS = {
    "kp": 1.6949254867061117,
    "ki": 7.102534591475641,
    "kd": 0.17735326613776758,
    "kpm": 0.2822147314892902,
    "kdm": 0.23834936354774408,
    "wf_rad_s": 1348.9160488325904,
    "zf": 1.3898743856784659,
    "b": 0.3062086423509556,
}
KS = [10.0, 31.0, 55.0]
MASSES = [0.3, 0.6, 1.2]
TS = 1e-3
W_LO, W_HI = 1e-3, 1e5
STEP_DT = 1e-4
T_REF, T_DIST = 10.0, 20.0
BAND_REF, FRAC_DIST = 0.02, 0.01
EPS = np.finfo(float).eps


# ---------------------------------------------------------------- models

def plant_ss(k, mass):
    m = mass * G_ACC * L_ARM
    A = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-(m + k) / JA, 0.0, k / JA, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [k / JM, 0.0, -k / JM, 0.0],
    ])
    B = np.array([[0.0], [0.0], [0.0], [1.0 / JM]])
    C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    return ct.ss(A, B, C, np.zeros((2, 1)), inputs=["tau"], outputs=["qa", "qm"], states=["qa", "qa_dot", "qm", "qm_dot"], name="plant")


def controller_ss(p):
    kp, ki, kd, kpm, kdm = p["kp"], p["ki"], p["kd"], p["kpm"], p["kdm"]
    wf, zf, b = p["wf_rad_s"], p["zf"], p["b"]
    w2 = wf * wf
    # states (xi, x1, x2); inputs (r, qa, qm)
    A = np.array([
        [0.0, 0.0, 0.0],
        [0.0, -2.0 * zf * wf, 1.0],
        [w2 * ki, -w2, 0.0],
    ])
    B = np.array([
        [1.0, -1.0, 0.0],
        [0.0, -w2 * kd, -w2 * kdm],
        [w2 * b * kp, -w2 * kp, -w2 * kpm],
    ])
    C = np.array([[0.0, 1.0, 0.0]])
    D = np.zeros((1, 3))
    return ct.ss(A, B, C, D, inputs=["r", "qa", "qm"], outputs=["u"], states=["xi", "x1", "x2"], name="controller")


def controller_tfs(p):
    wf, zf = p["wf_rad_s"], p["zf"]
    F = ct.tf([wf * wf], [1.0, 2.0 * zf * wf, wf * wf])
    s = ct.tf("s")
    c_link = (p["kp"] + p["ki"] / s + p["kd"] * s) * F
    c_motor = (p["kpm"] + p["kdm"] * s) * F
    c_r = (p["b"] * p["kp"] + p["ki"] / s) * F
    return ct.minreal(c_link, verbose=False), ct.minreal(c_motor, verbose=False), ct.minreal(c_r, verbose=False)


def freq_ss(sys, s):
    """C (s I - A)^-1 B + D by a linear solve (exact frequency response)."""
    A, B, C, D = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    return C @ np.linalg.solve(s * np.eye(n) - A, B) + D


def freq_tf(tf, s):
    return np.polyval(tf.num[0][0], s) / np.polyval(tf.den[0][0], s)


def pencil_zeros(sys):
    """Finite invariant zeros of a SISO state space (Rosenbrock pencil)."""
    A, B, C, D = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    M = np.block([[A, B], [C, D]])
    N = np.block([[np.eye(n), np.zeros((n, 1))], [np.zeros((1, n)), np.zeros((1, 1))]])
    ev = linalg.eigvals(M, N)
    return ev[np.isfinite(ev) & (np.abs(ev) < 1e12)]


def tustin_mp(sys, T, dps=50):
    """Bilinear (Tustin, no prewarp) state-space discretization in mpmath, rounded to floats.

    Same formulas as scipy's cont2discrete 'bilinear' (alpha = 1/2); in 50 digits the
    structural zeros survive (the integrator stays exactly at z = 1)."""
    import mpmath as mp

    with mp.workdps(dps):
        A, B, C, D = (mp.matrix(np.asarray(x).tolist()) for x in (sys.A, sys.B, sys.C, sys.D))
        n = A.rows
        I = mp.eye(n)
        Mi = mp.inverse(I - A * (mp.mpf(T) / 2))
        Ad = Mi * (I + A * (mp.mpf(T) / 2))
        Bd = Mi * B * mp.mpf(T)
        Cd = C * Mi
        Dd = D + C * Mi * B * (mp.mpf(T) / 2)
        f = lambda M: np.array([[float(M[i, j]) for j in range(M.cols)] for i in range(M.rows)])
        return ct.ss(f(Ad), f(Bd), f(Cd), f(Dd), T, inputs=list(sys.input_labels), outputs=list(sys.output_labels))


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def wrap_deg(a):
    w = math.fmod(a, 360.0)
    if w > 180.0:
        w -= 360.0
    elif w <= -180.0:
        w += 360.0
    return w


def sort_c(z):
    return sorted([[float(np.real(x)), float(np.imag(x))] for x in z], key=lambda v: (v[0], v[1]))


# ---------------------------------------------------------------- crossings

def ladder(w0, hw, lo, hi):
    pts = [w0 * (1.0 + sg * 10.0 ** (-e)) for e in np.linspace(0.25, 13.0, 52) for sg in (-1.0, 1.0)]
    pts += list(w0 + hw * np.linspace(-60.0, 60.0, 241))
    return [w for w in pts if lo < w < hi]


def crossings(Lf, ws):
    """Gain and phase crossovers of the frequency response Lf on the sorted grid ws."""
    vals = np.array([Lf(w) for w in ws])
    mag = np.abs(vals)
    gcs, pcs = [], []
    g = lambda w: math.log(abs(Lf(w)))
    f = lambda w: (lambda v: v.imag / abs(v))(Lf(w))
    for i in range(len(ws) - 1):
        a, b = ws[i], ws[i + 1]
        if np.isfinite(mag[i]) and np.isfinite(mag[i + 1]) and (mag[i] > 1.0) != (mag[i + 1] > 1.0):
            w = optimize.brentq(g, a, b, xtol=1e-15 * a, rtol=4 * EPS, maxiter=500)
            lv = Lf(w)
            assert abs(abs(lv) - 1.0) < 1e-11, (w, lv)
            gcs.append({"freq_rad_s": float(w), "phase_margin_deg": wrap_deg(180.0 + math.degrees(math.atan2(lv.imag, lv.real)))})
        fa, fb = vals[i].imag / mag[i], vals[i + 1].imag / mag[i + 1]
        if (fa > 0) != (fb > 0) and (vals[i].real < 0 or vals[i + 1].real < 0):
            w = optimize.brentq(f, a, b, xtol=1e-15 * a, rtol=4 * EPS, maxiter=500)
            lv = Lf(w)
            # a sign change through a jw-axis pole (or zero) of L is not a crossover
            if lv.real < 0 and np.isfinite(abs(lv)) and abs(lv) < 1e12 and abs(lv.imag) <= 1e-9 * abs(lv):
                pcs.append({"freq_rad_s": float(w), "gain_margin_db": float(-20.0 * math.log10(abs(lv)))})
    return gcs, pcs, vals


def summarize(gcs, pcs):
    out = {"gain_crossovers": gcs, "phase_crossovers": pcs}
    gm = min(pcs, key=lambda c: abs(c["gain_margin_db"]), default=None)
    pm = min(gcs, key=lambda c: (abs(c["phase_margin_deg"]), c["freq_rad_s"]), default=None)
    out["min_abs_gm_db"] = abs(gm["gain_margin_db"]) if gm else None
    out["min_abs_pm_deg"] = abs(pm["phase_margin_deg"]) if pm else None
    out["gm_db_closest_to_0"] = gm["gain_margin_db"] if gm else None
    out["gm_freq_rad_s"] = gm["freq_rad_s"] if gm else None
    out["pm_deg_smallest_abs"] = pm["phase_margin_deg"] if pm else None
    out["pm_freq_rad_s"] = pm["freq_rad_s"] if pm else None
    return out


# ---------------------------------------------------------------- time responses

def aug_expm(A, B, t):
    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A * t
    M[:n, n:] = B * t
    E = linalg.expm(M)
    return E[:n, :n], E[:n, n:]


class StepResponse:
    """Exact response of x' = A x + b (unit step on input column b), x(0) = 0."""

    def __init__(self, A, b, C, dt, t_end):
        self.A, self.b, self.C, self.dt = A, b.reshape(-1, 1), C, dt
        n_steps = int(round(t_end / dt))
        self.t = np.arange(n_steps + 1) * dt
        Phi, Gam = aug_expm(A, self.b, dt)
        Gam = Gam[:, 0]
        X = np.zeros((n_steps + 1, A.shape[0]))
        x = np.zeros(A.shape[0])
        for i in range(n_steps):
            x = Phi @ x + Gam
            X[i + 1] = x
        self.X = X
        self.Y = X @ C.T

    def y_at(self, t, row):
        i = min(int(t / self.dt), len(self.t) - 2)
        tau = t - self.t[i]
        Phi, Gam = aug_expm(self.A, self.b, tau)
        x = Phi @ self.X[i] + Gam[:, 0]
        return float(self.C[row] @ x)

    def modal_check(self, row, sub):
        """Modal solution on a grid sub times finer; returns (max diff at common points, fine t, fine y)."""
        lam, V = np.linalg.eig(self.A)
        xss = -np.linalg.solve(self.A, self.b[:, 0])
        c = np.linalg.solve(V, -xss)  # x(t) = xss + V e^{lam t} c
        cv = (self.C[row] @ V) * c
        tf_ = np.linspace(0.0, self.t[-1], (len(self.t) - 1) * sub + 1)
        yss = float(self.C[row] @ xss)
        y = np.empty_like(tf_)
        for j in range(0, len(tf_), 200000):
            tt = tf_[j:j + 200000]
            y[j:j + 200000] = yss + np.real(np.exp(np.outer(tt, lam)) @ cv)
        diff = float(np.max(np.abs(y[::sub] - self.Y[:, row])))
        return diff, tf_, y


def refine_extremum(resp, row, i, sign):
    """Refine the grid extremum at index i of sign*y by bounded Brent on the exact response."""
    if i == 0 or i == len(resp.t) - 1:
        return float(resp.t[i]), float(resp.Y[i, row])
    a, b = resp.t[i - 1], resp.t[i + 1]
    r = optimize.minimize_scalar(lambda t: -sign * resp.y_at(t, row), bounds=(a, b), method="bounded", options={"xatol": 1e-13, "maxiter": 500})
    t, y = float(r.x), resp.y_at(float(r.x), row)
    if sign * y < sign * resp.Y[i, row]:
        t, y = float(resp.t[i]), float(resp.Y[i, row])
    return t, y


def sup_response(resp, row, sign, final):
    """sup over t >= 0 of sign*y (the final value included): (time, y, is_final_value).

    The largest interior local maximum of the grid above the final value (by more
    than 1e-9 relative) is refined; otherwise the supremum is the final value,
    approached but not attained (time None)."""
    y = sign * resp.Y[:, row]
    thr = sign * final + 1e-9 * max(1.0, abs(final))
    cand = [i for i in range(1, len(y) - 1) if y[i] >= y[i - 1] and y[i] >= y[i + 1] and y[i] > thr]
    if not cand:
        assert y[-1] <= thr and np.max(y) <= thr, "sup at the end of the horizon but not the final value"
        return None, final, True
    i = max(cand, key=lambda j: y[j])
    t, v = refine_extremum(resp, row, i, sign)
    return t, v, False


def last_exit(resp, row, center, band, fine=None):
    """Last time |y - center| = band (None if never outside; inf flagged if outside at the end)."""
    e = np.abs(resp.Y[:, row] - center) - band
    idx = np.nonzero(e > 0)[0]
    if len(idx) == 0:
        return None, None
    i = int(idx[-1])
    if i == len(resp.t) - 1:
        return float("inf"), None
    sgn = 1.0 if resp.Y[i, row] > center else -1.0
    h = lambda t: sgn * (resp.y_at(t, row) - center) - band
    t = optimize.brentq(h, resp.t[i], resp.t[i + 1], xtol=1e-13, rtol=4 * EPS)
    check = None
    if fine is not None:
        tf_, yf = fine
        ef = np.abs(yf - center) - band
        jdx = np.nonzero(ef > 0)[0]
        check = float(tf_[jdx[-1]]) if len(jdx) else None
        # the finer grid's last exceedance lies in the refined crossing's grid interval
        assert check is not None and resp.t[i] - 1e-12 <= check <= t + 1e-12, (check, resp.t[i], t)
    return float(t), check


# ---------------------------------------------------------------- one point

def analyse(k, mass, p, ctfs):
    c_link, c_motor, c_r = ctfs
    P = plant_ss(k, mass)
    K = controller_ss(p)
    m = mass * G_ACC * L_ARM
    notes = []

    # the plant against the transfer functions (check only)
    den = [JA * JM, 0.0, JA * k + m * JM + k * JM, 0.0, m * k]
    for w in (0.3, 7.0, 61.0, 450.0):
        s = 1j * w
        gp = freq_ss(P, s)[:, 0]
        assert rel(gp[0], k / np.polyval(den, s)) < 1e-11
        assert rel(gp[1], np.polyval([JA, 0.0, m + k], s) / np.polyval(den, s)) < 1e-11
        kc = freq_ss(K, s)[0]
        assert rel(kc[0], freq_tf(c_r, s)) < 1e-11 and rel(kc[1], -freq_tf(c_link, s)) < 1e-11 and rel(kc[2], -freq_tf(c_motor, s)) < 1e-11

    # closed loop (r, d) -> (qa, qm, u)
    tau_sum = ct.summing_junction(inputs=["u", "d"], output="tau", name="tau_sum")
    CL = ct.interconnect([P, K, tau_sum], inplist=["r", "d"], outlist=["qa", "qm", "u"], inputs=["r", "d"], outputs=["qa", "qm", "u"])
    Acl = np.asarray(CL.A)
    # by hand: x = (xp, xc); tau = Cc xc + d; controller input (r, Cp xp)
    Ap, Bp, Cp = np.asarray(P.A), np.asarray(P.B), np.asarray(P.C)
    Ac, Bc, Cc = np.asarray(K.A), np.asarray(K.B), np.asarray(K.C)
    Ah = np.block([[Ap, Bp @ Cc], [Bc[:, 1:] @ Cp, Ac]])
    cl_poles = np.linalg.eigvals(Acl)
    for q in np.linalg.eigvals(Ah):
        assert np.min(np.abs(cl_poles - q)) <= 1e-9 * max(1.0, abs(q))

    # 1. loop at the plant input
    Ky = ct.ss(K.A, K.B[:, 1:], K.C, K.D[:, 1:])
    Lss = -(Ky * P)
    Lf = lambda w: complex(freq_ss(Lss, 1j * w)[0, 0])
    for w in (0.01, 2.0, 40.0, 900.0, 3e4):
        s = 1j * w
        lt = freq_tf(c_link, s) * k / np.polyval(den, s) + freq_tf(c_motor, s) * np.polyval([JA, 0.0, m + k], s) / np.polyval(den, s)
        assert rel(Lf(w), lt) < 1e-9, (w, Lf(w), lt)
    # characteristic polynomial by hand: s dF D + wf^2 [(Kd s^2 + Kp s + Ki) k + s (Kdm s + Kpm)(Ja s^2 + m + k)]
    wf, zf = p["wf_rad_s"], p["zf"]
    dF = [1.0, 2.0 * zf * wf, wf * wf]
    charp = np.polyadd(np.polymul(np.polymul([1.0, 0.0], dF), den),
                       wf * wf * np.polyadd(k * np.array([p["kd"], p["kp"], p["ki"]]),
                                            np.polymul([p["kdm"], p["kpm"], 0.0], [JA, 0.0, m + k])))
    zs = np.roots(charp)
    assert len(zs) == len(cl_poles)
    for q in zs:
        assert np.min(np.abs(cl_poles - q)) <= 1e-8 * max(1.0, abs(q)), (q, cl_poles)
    l_poles = np.linalg.eigvals(np.asarray(Lss.A))
    l_zeros = pencil_zeros(Lss)
    ws = list(np.logspace(math.log10(W_LO), math.log10(W_HI), int(8 * 400) + 1))
    for r in list(l_poles) + list(l_zeros) + list(cl_poles):
        if abs(r) > 0:
            ws += ladder(abs(r), max(abs(r.real), 1e-3 * abs(r)) / 20.0, W_LO, W_HI)
    ws = sorted(set(ws))
    gcs, pcs, vals = crossings(Lf, ws)
    cont = summarize(gcs, pcs)
    stable = bool(np.all(cl_poles.real < 0))
    cont["closed_loop_stable"] = stable
    sfun = lambda lv: 1.0 / abs(1.0 + lv)
    fv = np.array([sfun(v) for v in vals])
    local = [i for i in range(1, len(fv) - 1) if fv[i] >= fv[i - 1] and fv[i] >= fv[i + 1]] + [0, len(fv) - 1]
    best = (-1.0, None)
    for i in sorted(local, key=lambda j: fv[j], reverse=True)[:8]:
        a, b = ws[max(i - 1, 0)], ws[min(i + 1, len(ws) - 1)]
        r = optimize.minimize_scalar(lambda w: -sfun(Lf(w)), bounds=(a, b), method="bounded", options={"xatol": 1e-13 * a, "maxiter": 2000})
        cand = max((float(-r.fun), float(r.x)), (float(fv[i]), float(ws[i])))
        best = max(best, cand)
    cont["ms"], cont["ms_freq_rad_s"] = best if stable else (None, None)
    if stable and best[1] in (ws[0], ws[-1]):
        notes.append("Ms at the edge of the grid")

    # python-control cross-check (not the reference)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, wpc, wgc, _ = ct.stability_margins(Lss, returnall=True)
    pc_w = sorted(float(w) for w in np.atleast_1d(wgc) if np.isfinite(w) and w > 0)
    ref_w = [c["freq_rad_s"] for c in gcs]
    for w in pc_w:
        if not any(rel(w, x) < 1e-6 for x in ref_w):
            notes.append(f"python-control gain crossover {w!r} rad/s not in the reference")
    for x in ref_w:
        if not any(rel(w, x) < 1e-6 for w in pc_w):
            notes.append(f"reference gain crossover {x!r} rad/s not found by python-control stability_margins")

    # 2. sampled loop
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        Pd = ct.sample_system(P, TS, "zoh")
        Kd_pc = ct.sample_system(K, TS, "tustin")
        cdl = ct.sample_system(c_link, TS, "tustin")
        cdm = ct.sample_system(c_motor, TS, "tustin")
        cdr = ct.sample_system(c_r, TS, "tustin")
    Phi, Gam = aug_expm(Ap, Bp, TS)
    assert np.max(np.abs(Phi - np.asarray(Pd.A))) < 1e-12 * np.max(np.abs(Phi)) + 1e-15
    assert np.max(np.abs(Gam - np.asarray(Pd.B))) < 1e-12 * np.max(np.abs(Gam))
    Kd = tustin_mp(K, TS)
    for X, Y in zip((Kd.A, Kd.B, Kd.C, Kd.D), (Kd_pc.A, Kd_pc.B, Kd_pc.C, Kd_pc.D)):
        X, Y = np.asarray(X), np.asarray(Y)
        assert np.max(np.abs(X - Y)) <= 1e-11 * np.max(np.abs(X)), (X, Y)
    delay = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], TS, inputs=["u"], outputs=["u_del"], name="delay")
    Kdy = ct.ss(Kd.A, Kd.B[:, 1:], Kd.C, Kd.D[:, 1:], TS)
    Ld = -(Kdy * Pd * ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], TS))
    Kyc = ct.ss(K.A, K.B[:, 1:], K.C, K.D[:, 1:])

    def Ldf(w):
        # Tustin controller on the unit circle: s = (2/Ts)(z - 1)/(z + 1) = j (2/Ts) tan(w Ts/2), exactly
        z = np.exp(1j * w * TS)
        cy = freq_ss(Kyc, 2j / TS * math.tan(w * TS / 2))[0]
        pz = freq_ss(Pd, z)[:, 0]
        return complex(-(cy @ pz) / z)

    for w in (0.01, 2.0, 40.0, 900.0, 3000.0):
        z = np.exp(1j * w * TS)
        kd_ = freq_ss(Kd, z)[0]
        tol = 1e-9 if w > 1 else 1e-7  # polynomials in z lose digits next to z = 1
        assert rel(kd_[0], freq_tf(cdr, z)) < tol and rel(kd_[1], -freq_tf(cdl, z)) < tol and rel(kd_[2], -freq_tf(cdm, z)) < tol, w
        pz = freq_ss(Pd, z)[:, 0]
        lt = (freq_tf(cdl, z) * pz[0] + freq_tf(cdm, z) * pz[1]) / z
        assert rel(Ldf(w), lt) < tol, (w, Ldf(w), lt)
        assert rel(Ldf(w), complex(freq_ss(Ld, z)[0, 0])) < 1e-10, w
    tau_sum_d = ct.summing_junction(inputs=["u_del", "d"], output="tau", name="tau_sum", dt=TS)
    Pd = ct.ss(Pd.A, Pd.B, Pd.C, Pd.D, TS, inputs=["tau"], outputs=["qa", "qm"], name="plant_d")
    Kd = ct.ss(Kd.A, Kd.B, Kd.C, Kd.D, TS, inputs=["r", "qa", "qm"], outputs=["u"], name="controller_d")
    CLd = ct.interconnect([Pd, Kd, delay, tau_sum_d], inplist=["r", "d"], outlist=["qa", "qm", "u"], inputs=["r", "d"], outputs=["qa", "qm", "u"])
    zp = np.linalg.eigvals(np.asarray(CLd.A))
    # by hand: (xp, ud, xc): xp+ = Phi xp + Gam ud; ud+ = Cc xc + Dc_y Cp xp; xc+ = Ac xc + Bc_y Cp xp
    Pa, Pb, Pc = np.asarray(Pd.A), np.asarray(Pd.B), np.asarray(Pd.C)
    Ka, Kb, Kc, Kdd = np.asarray(Kd.A), np.asarray(Kd.B)[:, 1:], np.asarray(Kd.C), np.asarray(Kd.D)[:, 1:]
    Ahd = np.block([
        [Pa, Pb, np.zeros((4, 3))],
        [Kdd @ Pc, np.zeros((1, 1)), Kc],
        [Kb @ Pc, np.zeros((3, 1)), Ka],
    ])
    for q in np.linalg.eigvals(Ahd):
        assert np.min(np.abs(zp - q)) < 1e-9
    wn = math.pi / TS
    wsd = list(np.logspace(math.log10(W_LO), math.log10(wn), int(math.log10(wn / W_LO) * 400) + 1))[:-1]
    wsd.append(wn * (1 - 1e-13))
    crit = list(np.linalg.eigvals(np.asarray(Ld.A))) + list(pencil_zeros(Ld)) + list(zp)
    for lam in crit:
        if abs(lam) > 0:
            w0 = abs(np.angle(lam)) / TS
            if w0 > 0:
                ws_l = ladder(w0, max(abs(1 - abs(lam)) / TS, 1e-3 * w0) / 20.0, W_LO, wn)
                wsd += ws_l
    wsd = sorted(set(wsd))
    gcd, pcd, _ = crossings(Ldf, wsd)
    samp = {"ts_s": TS}
    samp.update(summarize(gcd, pcd))
    rho = float(np.max(np.abs(zp)))
    samp["closed_loop_stable"] = bool(rho < 1.0)
    samp["spectral_radius"] = rho
    samp["closed_loop_poles"] = sort_c(zp)

    # 3. poles
    mags = np.abs(cl_poles)
    damp = -cl_poles.real / np.where(mags > 0, mags, 1.0)

    def min_damp(radius):
        sel = [float(z) for z, r in zip(damp, mags) if r < radius]
        return min(sel) if sel else None

    poles = {
        "closed_loop_poles": sort_c(cl_poles),
        "max_real_part": float(np.max(cl_poles.real)),
        "min_damping_below_400_rad_s": min_damp(400.0),
        "min_damping_below_20_rad_s": min_damp(20.0),
    }

    # 4./5. steps (closed-loop-stable points only)
    ref = dist = None
    if stable:
        Ccl = np.asarray(CL.C)
        assert np.all(np.asarray(CL.D) == 0)
        rr = StepResponse(Acl, np.asarray(CL.B)[:, 0], Ccl, STEP_DT, T_REF)
        diff, tf_, yf = rr.modal_check(0, 10)
        assert diff < 1e-9, diff
        ts_ref, _ = last_exit(rr, 0, 1.0, BAND_REF, fine=(tf_, yf))
        dc = -Ccl @ np.linalg.solve(Acl, np.asarray(CL.B))  # DC gains (qa, qm, u) x (r, d)
        assert abs(dc[0, 0] - 1.0) < 1e-12 and abs(dc[2, 0] - m) < 1e-11 and abs(dc[0, 1]) < 1e-12
        tpk, ypk, qa_final_sup = sup_response(rr, 0, 1.0, float(dc[0, 0]))
        assert ypk >= np.max(yf) - 1e-12
        du, _, yuf = rr.modal_check(2, 10)
        assert du < 1e-9
        sgn_u = 1.0 if dc[2, 0] >= 0 else -1.0
        tu, yu, u_final_sup = sup_response(rr, 2, sgn_u, float(dc[2, 0]))
        assert sgn_u * yu >= np.max(sgn_u * yuf) - 1e-12 and abs(yu) >= np.max(np.abs(yuf)) - 1e-12
        ref = {
            "settling_time_2pct_s": ts_ref,
            "overshoot_pct": 100.0 * (ypk - 1.0),
            "peak_qa_rad": ypk,
            "peak_qa_time_s": tpk,
            "peak_qa_is_final_value": qa_final_sup,
            "peak_abs_u_nm": abs(yu),
            "peak_abs_u_time_s": tu,
            "peak_abs_u_is_final_value": u_final_sup,
            "final_u_nm": float(dc[2, 0]),
            "final_qa_at_t_end": float(rr.Y[-1, 0]),
            "t_end_s": T_REF,
            "dt_s": STEP_DT,
        }
        rd = StepResponse(Acl, np.asarray(CL.B)[:, 1], Ccl, STEP_DT, T_DIST)
        diff, tf_, yf = rd.modal_check(0, 10)
        assert diff < 1e-9, diff
        i = int(np.argmax(np.abs(rd.Y[:, 0])))
        tpk, ypk = refine_extremum(rd, 0, i, 1.0 if rd.Y[i, 0] > 0 else -1.0)
        assert abs(ypk) >= np.max(np.abs(yf)) - 1e-14
        ts_d, _ = last_exit(rd, 0, 0.0, FRAC_DIST * abs(ypk), fine=(tf_, yf))
        dist = {
            "peak_abs_qa_rad": abs(ypk),
            "peak_time_s": tpk,
            "settling_time_1pct_of_peak_s": ts_d,
            "final_qa_at_t_end": float(rd.Y[-1, 0]),
            "t_end_s": T_DIST,
            "dt_s": STEP_DT,
        }
        for key, v in (("reference", ts_ref), ("disturbance", ts_d)):
            if v is None or not math.isfinite(v):
                notes.append(f"{key} step does not settle within the horizon")
                (ref if key == "reference" else dist)["settling_time_2pct_s" if key == "reference" else "settling_time_1pct_of_peak_s"] = None

    return {
        "k_nm_rad": k,
        "mass_kg": mass,
        "m_nm_rad": m,
        "loop_at_input": cont,
        "sampled": samp,
        "poles": poles,
        "reference_step": ref,
        "disturbance_step": dist,
        "notes": notes,
    }


def fmt(x, spec):
    return "null" if x is None else format(x, spec)


def main():
    import scipy

    ctfs = controller_tfs(PARAMS)
    out = {
        "generator": {
            "script": "tests/reference/dual_sensor_loop.py",
            "python_control_version": ct.__version__,
            "numpy_version": np.__version__,
            "scipy_version": scipy.__version__,
            "python_version": sys.version.split()[0],
            "conventions": "L = C_link G_link + C_motor G_motor at the plant input, closed loop 1/(1+L); PM = 180 + arg L wrapped to (-180, 180] deg; GM = -20 log10|L| dB at Im L = 0, Re L < 0; sampled: L(z) = z^-1 (Cd_link Pd_link + Cd_motor Pd_motor), controller Tustin, plant ZOH, w in (0, pi/Ts); zeta = -Re p/|p|",
        },
        "plant": {
            "Ja_kg_m2": JA, "Jm_kg_m2": JM, "g_m_s2": G_ACC, "l_m": L_ARM,
            "equations": "Ja qa'' = -m qa - k (qa - qm); Jm qm'' = tau + d + k (qa - qm); m = M g l",
        },
        "controller": {
            "structure": "pid2-dual",
            "params": PARAMS,
            "formula": "F = wf^2/(s^2 + 2 zf wf s + wf^2); u = (b Kp + Ki/s) F r - (Kp + Ki/s + Kd s) F qa - (Kpm + Kdm s) F qm",
        },
        "settings": {
            "freq_grid_rad_s": [W_LO, W_HI], "ts_s": TS, "step_dt_s": STEP_DT,
            "reference_t_end_s": T_REF, "disturbance_t_end_s": T_DIST,
            "settling_band_reference": BAND_REF, "settling_fraction_disturbance": FRAC_DIST,
            "damping_radii_rad_s": [400.0, 20.0],
        },
        "points": [],
    }
    hdr = f"{'k':>4} {'M':>4} | {'GMmin dB':>9} {'PMmin deg':>9} {'Ms':>7} {'st':>2} | {'dGMmin':>8} {'dPMmin':>8} {'st':>2} | {'z<400':>7} {'z<20':>7} | {'Ts2% s':>8} {'OS %':>7} {'|u|max':>7} | {'|qa|pk d':>9} {'Ts1% s':>8}"
    print(hdr)
    print("-" * len(hdr))
    for k in KS:
        for mass in MASSES:
            pt = analyse(k, mass, PARAMS, ctfs)
            out["points"].append(pt)
            c, s, p, r, d = pt["loop_at_input"], pt["sampled"], pt["poles"], pt["reference_step"] or {}, pt["disturbance_step"] or {}
            print(
                f"{k:4.0f} {mass:4.1f} | {fmt(c['min_abs_gm_db'], '9.4f')} {fmt(c['min_abs_pm_deg'], '9.4f')} {fmt(c['ms'], '7.4f')} {'y' if c['closed_loop_stable'] else 'n':>2} | "
                f"{fmt(s['min_abs_gm_db'], '8.4f')} {fmt(s['min_abs_pm_deg'], '8.4f')} {'y' if s['closed_loop_stable'] else 'n':>2} | "
                f"{fmt(p['min_damping_below_400_rad_s'], '7.4f')} {fmt(p['min_damping_below_20_rad_s'], '7.4f')} | "
                f"{fmt(r.get('settling_time_2pct_s'), '8.5f')} {fmt(r.get('overshoot_pct'), '7.3f')} {fmt(r.get('peak_abs_u_nm'), '7.4f')} | "
                f"{fmt(d.get('peak_abs_qa_rad'), '9.6f')} {fmt(d.get('settling_time_1pct_of_peak_s'), '8.5f')}"
            )
            for n in pt["notes"]:
                print(f"       note: {n}")
    path = __file__.rsplit("/", 1)[0] + "/dual_sensor_fixtures.json" if "/" in __file__ else "dual_sensor_fixtures.json"
    with open(path, "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
