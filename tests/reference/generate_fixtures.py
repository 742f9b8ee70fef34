#!/usr/bin/env python3
"""Independent reference values (fixtures) for flexloop.

Run:  python3 tests/reference/generate_fixtures.py
Writes tests/reference/fixtures.json (deterministic: no random numbers are used
at generation time; the compensator gains were found once by a seeded
scipy.optimize.differential_evolution search, see `--search`, and are
hard-coded below rounded to 4 significant digits).

What it computes, for every loop L(s) = num/den (descending powers of s,
negative unity feedback, S = 1/(1+L), T = L/(1+L)):
  * poles, zeros, closed-loop poles = roots(den + num) (no cancellation),
    stability with a relative tolerance on Re, count of open-loop RHP poles;
  * every gain crossover (|L(jw)| = 1, w > 0) with phase margin wrapped to
    (-180, 180] and the MATLAB allmargin delay margin (PM mod 360)*pi/180/w;
  * every phase crossover (Im L = 0, Re L < 0, |L| finite, w >= 0) with its gain
    margin; headline GM (closest to 0 dB) and PM (smallest |PM|), i.e. MATLAB
    allmargin/margin convention;
  * Ms = ||S||inf, Mt = ||T||inf, balanced disk margin (Seiler, Packard,
    Gahinet, IEEE CSM 2020): alpha = 1/||S - 1/2||inf, disk GM
    (1+alpha/2)/(1-alpha/2), disk PM 2 atan(alpha/2), with peak frequencies;
  * closed-loop step metrics (MATLAB stepinfo definitions) from the exact
    continuous-time response;
  * for the undamped flexible-joint plant (paper eq. 6, Table 1) alone: the
    real-negative band, closed-form mode frequencies, the paper's "GM" numbers
    and the analytic open-loop step response.

Methods (each quantity is obtained by two independent routes and the script
asserts they agree):
  * gain crossovers: real positive roots of |N(jw)|^2 - |D(jw)|^2 (numpy.roots
    after frequency scaling) AND sign changes of log|L(jw)| on a dense log grid;
    both refined with scipy.optimize.brentq (rtol 4 eps) on log|L(jw)|; beside a
    pole on the jw axis, where neither resolves them, 60-digit mpmath bisection
    (`crossovers_beside_axis_poles`);
  * phase crossovers: real roots of Im(N(jw) conj D(jw)) AND sign changes of
    Im L on the grid, refined by brentq on sin(arg L);
  * H-infinity peaks: dense log grid + scipy.optimize.minimize_scalar (bounded)
    AND stationary points of |F(jw)|^2 = P(x)/Q(x), x = w^2 (roots of
    P'Q - PQ'); frequency refined by brentq on d log|F(jw)|/dw;
  * step: y(t) = C Gamma(t) B + D with Gamma(t) = int_0^t e^{A tau} d tau from
    the augmented matrix exponential expm([[A, B], [0, 0]] t) (scipy.linalg),
    balanced controllable realization; crossings bracketed on a dense grid
    (exact discrete recursion) and refined by brentq to rtol ~1e-13; peak and
    undershoot times as zeros of dy/dt = C e^{At} B; y at those times is
    re-checked against a 50-digit mpmath residue sum (distinct poles) to 1e-9.

python-control is run on every loop and its raw results are stored in the
`python_control` sub-objects.  Where python-control is known to be wrong or
imprecise, and what this script does instead:
  * stability_margins(returnall=True) reports spurious "phase crossovers" at
    frequencies of poles of L on the jw axis (gain margins ~1e-14 or similar):
    they are filtered out here (a pole of L on the axis is not a phase
    crossover); affected loops are listed in each loop's `notes`.
  * For the undamped plant (L(jw) real for all w), python-control 0.10.2 returns
    no phase crossover at all (the real-negative band is invisible to it),
    PM = 0.0 at the two G = -1 crossings and PM = -180 at the G = +1 crossing
    just above w2 (our wrap is to (-180, 180], giving +180); MATLAB prints a
    residue 3.21e-12 deg.  Here the crossings come from the closed form
    a w^4 - b w^2 + c = -+k, PM = 0 exactly, and the band (w1, w2) is reported.
    Note: there are THREE gain crossovers (~7.276, ~93.578, ~93.893 rad/s for
    k = 31), not one.
  * step_info reads rise/settling/peak times off the sample grid (accuracy ~dt);
    here they are root-found on the continuous response (~1e-12 relative).
    Agreement with step_info on a fine grid is asserted to max(1e-3 rel, 2 dt).
  * norm(p='inf') without slycot (not installed here) is a Hamiltonian bisection with
    numpy.isclose tests (~1e-6 relative); disk_margins() evaluates on a user
    grid only.  Both are stored raw; the peaks here are located exactly.

Tool versions used to produce the committed fixtures.json are written into
its `generator` object (python-control 0.10.2, numpy 2.4.6, scipy 1.17.1 at the
time of writing).
"""

import json
import math
import os
import sys
import warnings

import numpy as np
import scipy
import scipy.linalg as sla
import scipy.signal as ssig
from scipy.optimize import brentq, minimize_scalar

import control

warnings.filterwarnings("ignore")

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "fixtures.json")
EPS = np.finfo(float).eps
RTOL_BRENT = 4 * EPS
STAB_RTOL = 1e-9          # |Re p| <= STAB_RTOL*|p| counts as "on the axis"

# ----------------------------------------------------------------------------
# Plant: flexible joint, paper eq. (6), Table 1
# ----------------------------------------------------------------------------
JA, JM, GRAV, LL, MASS = 0.03, 0.004, 9.81, 0.135, 0.6
MGL = MASS * GRAV * LL


def flex_plant(k):
    num = [float(k)]
    den = [JA * JM, 0.0, JA * k + MGL * JM + k * JM, 0.0, MGL * k]
    return num, den


def flex_modes(k):
    """Closed-form mode frequencies w1 < w2 (rad/s) of the undamped plant."""
    a = JA * JM
    b = JA * k + MGL * JM + k * JM
    c = MGL * k
    disc = math.sqrt(b * b - 4 * a * c)
    x1 = (b - disc) / (2 * a)
    x1 = c / (a * ((b + disc) / (2 * a)))       # accurate small root
    x2 = (b + disc) / (2 * a)
    return math.sqrt(x1), math.sqrt(x2)


def pid_f2(Kp, Ki, Kd, wf, z):
    num = [Kd, Kp, Ki]
    den = list(np.polymul([1 / wf ** 2, 2 * z / wf, 1.0], [1.0, 0.0]))
    return num, den


def pd_f2(Kp, Kd, wf, z):
    return [Kd, Kp], [1 / wf ** 2, 2 * z / wf, 1.0]


def series(c, g):
    return (list(np.polymul(c[0], g[0])), list(np.polymul(c[1], g[1])))


# Gains found by `--search` (seeded differential evolution minimizing the
# closed-loop spectral abscissa with a penalty on Ms > 1.8), rounded.
COMP = {
    "pid_k31": (0.9917, 2.754, 0.3919, 66.42, 0.3943),
    "pd_k31": (5.851, 0.3230, 72.19, 0.3586),
    "pid_k10": (1.734, 4.746, 0.2367, 39.17, 0.4366),
    "pid_k55": (0.6406, 1.877, 0.3689, 91.58, 0.3177),
}


def butter_den(n, wc):
    _, a = ssig.butter(n, wc, analog=True, output="ba")
    return list(a / a[-1])          # normalised to unit DC value


def modes_den(ws, zs):
    d = np.array([1.0])
    for w, z in zip(ws, zs):
        d = np.polymul(d, [1 / w ** 2, 2 * z / w, 1.0])
    return list(d)


def build_loops():
    P = np.polymul
    L = []

    def add(name, desc, num, den, kind="generic", **extra):
        num = np.trim_zeros(np.asarray(num, float), "f")
        den = np.trim_zeros(np.asarray(den, float), "f")
        d = dict(name=name, description=desc, num=[float(x) for x in num],
                 den=[float(x) for x in den], kind=kind)
        d.update(extra)
        L.append(d)

    add("int_first_order", "1/(s(s+1)): type 1, phase -> -180 only asymptotically (no phase crossover)",
        [1.0], [1.0, 1.0, 0.0])
    add("int_third_order", "10/(s(s+1)(s+5)): classic type 1, GM = 20log10(3) at sqrt(5)",
        [10.0], P([1, 0], P([1, 1], [1, 5])))
    add("double_int_lead", "10(s+1)/(s^2(0.1s+1)): double integrator with lead",
        [10.0, 10.0], P([1, 0, 0], [0.1, 1]))
    add("first_order_lag", "2/(s+1): |S-1/2| <= 1/2 everywhere, alpha = 2, disk GM infinite",
        [2.0], [1.0, 1.0])
    add("resonant_collocated", "2/(s(s+1)) * 100/16 (s^2+0.16s+16)/(s^2+0.4s+100): lightly damped zero pair below pole pair, 3 gain crossovers",
        P([2 * 100 / 16], [1, 2 * 0.02 * 4, 16]), P([1, 1, 0], [1, 0.4, 100]))
    add("resonant_three_crossovers", "500/(s(s+1)(s^2+0.4s+100)): lightly damped resonance lifts |L| above 0 dB again: 3 gain crossovers (two with negative PM), closed loop stable",
        [500.0], P([1, 1, 0], [1, 0.4, 100]))
    add("light_damped_mode", "0.1*100/((s+1)(s^2+0.2s+100)): lightly damped mode (zeta 0.01), type 0",
        [10.0], P([1, 1], [1, 0.2, 100]))
    add("nonminimum_phase", "(-s+2)/(s(s+3)): RHP zero, closed-loop step has undershoot",
        [-1.0, 2.0], [1.0, 3.0, 0.0])
    add("nonminimum_phase_type0", "0.5(-s+1)/((s+1)(0.5s+1)): RHP zero, type 0, |L| < 1 (no gain crossover)",
        [-0.5, 0.5], P([1, 1], [0.5, 1]))
    add("conditionally_stable", "5e5(s+10)^2/(s^3(s+100)^2): two phase crossovers (lower and upper GM), stable",
        P([5e5], P([1, 10], [1, 10])), P([1, 0, 0, 0], P([1, 100], [1, 100])))
    add("conditionally_stable_unstable_gain", "2e6(s+10)^2/(s^3(s+100)^2): same loop with too much gain, unstable closed loop",
        P([2e6], P([1, 10], [1, 10])), P([1, 0, 0, 0], P([1, 100], [1, 100])))
    add("ol_unstable_cl_stable", "10(s+1)/(s(s-1)): open-loop unstable, closed-loop stable",
        [10.0, 10.0], [1.0, -1.0, 0.0])
    add("ol_unstable_biproper", "(s+2)/(s-1): biproper, open-loop unstable, closed loop stable; phase crossover at w = 0 (L(0) = -2)",
        [1.0, 2.0], [1.0, -1.0])
    add("cl_unstable_type1", "100/(s(s+1)(s+5)): unstable closed loop, negative GM",
        [100.0], P([1, 0], P([1, 1], [1, 5])))
    add("cl_unstable_triple_lag", "10/(s+1)^3: unstable closed loop (K > 8)",
        [10.0], P([1, 1], P([1, 1], [1, 1])))
    add("jw_pole_loop", "10(s+1)^2/(s(s^2+4)): open-loop poles at +-2j (python-control spurious GM), closed loop stable",
        P([10], P([1, 1], [1, 1])), P([1, 0], [1, 0, 4]))
    add("butterworth8", "0.9/B8(s): 8th-order Butterworth (wc = 1) loop, |L| < 1 (no gain crossover), several phase crossovers",
        [0.9], butter_den(8, 1.0))
    add("butterworth10_1000", "0.8/B10(s/1000): 10th-order Butterworth at 1000 rad/s (widely scaled coefficients)",
        [0.8], butter_den(10, 1000.0))
    add("cascaded_modes10", "2/(s(s+1)) * prod 4 lightly damped modes (20, 35, 60, 100 rad/s; zeta 0.02, 0.01, 0.03, 0.05): 10th order",
        [2.0], P([1, 1, 0], modes_den([20, 35, 60, 100], [0.02, 0.01, 0.03, 0.05])))
    # From a randomized comparison of builds (trial 1951 of the 4000-loop dump): with the
    # axis pole divided out of the phase-crossover polynomial from the leading coefficient
    # (unstable for a root far above the others), flexloop up to session 4 missed the
    # crossover at 0.319 rad/s.
    add("axis_pole_and_light_mode", "9th-order loop: undamped poles at +-28.79j, a zeta = 0.005 mode at 0.316 rad/s "
        "and phase crossovers at 0.218 and 0.319 rad/s beside it; unstable closed loop",
        [0.08033796589043626, 0.22756387434225958, 0.526254515252626, 1.3156507348466817],
        [22.40561935335523, 5.609109302598686, 18574.876947511, 4649.993361940823, 3999.8900652551433,
         907.6018919064045, 273.1218677846971, 54.35334685545573, 5.927450481901462, 1.0])
    add("biproper_lead_lag", "4(s+1)(s+3)/((s+0.5)(s+10)): biproper lead-lag, |L| > 1 everywhere (no crossovers), alpha > 2",
        P([4], P([1, 1], [1, 3])), P([1, 0.5], [1, 10]))
    add("biproper_nmp", "-0.5(s-4)(s+1)/((s+2)(s+3)): biproper with RHP zero",
        P([-0.5], P([1, -4], [1, 1])), P([1, 2], [1, 3]))

    for k in (31, 10, 20, 25, 33, 55):
        n, d = flex_plant(k)
        add(f"flex_plant_k{k}", f"Undamped flexible joint alone, eq. (6), Table 1 with k = {k} N m/rad: L(jw) real for every w",
            n, d, kind="flex_undamped", k=float(k))
    comps = [("flex_k31_pid_f2", "pid_k31", 31), ("flex_k31_pd_f2", "pd_k31", 31),
             ("flex_k10_pid_f2", "pid_k10", 10), ("flex_k55_pid_f2", "pid_k55", 55)]
    for name, key, k in comps:
        p = COMP[key]
        c = pid_f2(*p) if key.startswith("pid") else pd_f2(*p)
        n, d = series(c, flex_plant(k))
        form = ("C = (Kp + Ki/s + Kd s)/(s^2/wf^2 + 2 z s/wf + 1), (Kp, Ki, Kd, wf, z) = "
                if key.startswith("pid") else "C = (Kp + Kd s)/(s^2/wf^2 + 2 z s/wf + 1), (Kp, Kd, wf, z) = ")
        add(name, f"Flexible joint k = {k} with {form}{p}; L keeps the undamped plant poles on the jw axis",
            n, d, kind="flex_comp", k=float(k), compensator=dict(num=[float(x) for x in c[0]],
                                                                  den=[float(x) for x in c[1]],
                                                                  params=list(p)))
    return L


# ----------------------------------------------------------------------------
# Helpers
# ----------------------------------------------------------------------------
def fl(x):
    """JSON-safe float: None for nan/inf."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def cplx_list(r):
    r = sorted(np.asarray(r, complex), key=lambda z: (round(z.real, 12), z.imag))
    return [[float(z.real), float(z.imag)] for z in r]


def jw_coeffs(c):
    """Coefficients (descending, in w) of c(jw)."""
    n = len(c) - 1
    return np.array([c[i] * (1j) ** (n - i) for i in range(n + 1)], complex)


def scaled(c, w0):
    """Coefficients of c(w0 x) (descending in x)."""
    n = len(c) - 1
    return np.array([c[i] * w0 ** (n - i) for i in range(n + 1)], float)


def Ljw(num, den, w):
    s = 1j * np.asarray(w, float)
    return np.polyval(num, s) / np.polyval(den, s)


def real_pos_roots(p, imag_rtol=1e-7):
    p = np.trim_zeros(np.asarray(p, float), "f")
    if len(p) <= 1:
        return []
    r = np.roots(p)
    out = [z.real for z in r if abs(z.imag) <= imag_rtol * max(abs(z), 1e-300) and z.real > 0]
    return sorted(out)


def char_freq(num, den):
    r = np.concatenate([np.roots(num) if len(num) > 1 else [], np.roots(den) if len(den) > 1 else []])
    m = np.abs(r)
    m = m[m > 1e-12]
    if len(m) == 0:
        return 1.0, 1.0, 1.0
    return float(np.exp(np.mean(np.log(m)))), float(m.min()), float(m.max())


def freq_grid(num, den, per_decade=2000):
    w0, lo, hi = char_freq(num, den)
    lo = min(lo, 1.0) * 1e-3
    hi = max(hi, 1.0) * 1e3
    n = int(per_decade * math.log10(hi / lo)) + 1
    return np.logspace(math.log10(lo), math.log10(hi), n)


def jw_axis_pole_freqs(den):
    out = []
    if len(den) <= 1:
        return out
    for p in np.roots(den):
        if abs(p.real) <= STAB_RTOL * max(abs(p), 1e-300) + 1e-14 and p.imag >= 0:
            out.append(abs(p.imag))
    return sorted(out)


def wrap180(x):
    y = math.fmod(x + 180.0, 360.0)
    if y <= 0:
        y += 360.0
    return y - 180.0          # in (-180, 180]


def bracket_root(f, x, lo_lim=None):
    """Find a sign change of f around x (relative widening)."""
    fx = f(x)
    if fx == 0:
        return x, x
    for d in (1e-9, 1e-7, 1e-5, 1e-3, 1e-2, 3e-2):
        a, b = x * (1 - d), x * (1 + d)
        if f(a) * f(b) < 0:
            return a, b
    return None


# ----------------------------------------------------------------------------
# Margins
# ----------------------------------------------------------------------------
def gain_crossovers(num, den, grid):
    w0, _, _ = char_freq(num, den)

    def f(w):
        s = 1j * w
        return math.log(abs(np.polyval(num, s))) - math.log(abs(np.polyval(den, s)))

    # method 1: polynomial roots of |N|^2 - |D|^2 in x = w/w0
    ns, ds = scaled(num, w0), scaled(den, w0)
    Nj, Dj = jw_coeffs(ns), jw_coeffs(ds)
    pn = np.polymul(Nj, np.conj(Nj)).real
    pd = np.polymul(Dj, np.conj(Dj)).real
    poly = np.polysub(pn, pd)
    cand = [w0 * x for x in real_pos_roots(poly)]
    m1 = []
    for w in cand:
        br = bracket_root(f, w)
        if br is None:
            # tangency or false root: accept only if |L| == 1 to high accuracy
            if abs(f(w)) < 1e-9:
                m1.append(w)
            continue
        a, b = br
        m1.append(w if a == b else brentq(f, a, b, xtol=1e-300, rtol=RTOL_BRENT, maxiter=500))
    m1 = dedup(m1)
    # method 2: grid sign changes
    fv = np.array([f(w) for w in grid])
    m2 = []
    for i in range(len(grid) - 1):
        if fv[i] == 0:
            m2.append(grid[i])
        elif fv[i] * fv[i + 1] < 0:
            m2.append(brentq(f, grid[i], grid[i + 1], xtol=1e-300, rtol=RTOL_BRENT, maxiter=500))
    m2 = dedup(m2)
    assert len(m1) == len(m2), ("gain crossover count mismatch", m1, m2)
    for a, b in zip(m1, m2):
        assert abs(a - b) <= 1e-11 * a, ("gain crossover mismatch", a, b)
    out = []
    for w in m1:
        Lw = Ljw(num, den, w)
        pm = wrap180(180.0 + math.degrees(math.atan2(Lw.imag, Lw.real)))
        dm = (pm % 360.0) * math.pi / 180.0 / w
        out.append(dict(freq_rad_s=float(w), phase_margin_deg=float(pm), delay_margin_s=float(dm)))
    # method 3, beside jw-axis poles only
    near = crossovers_beside_axis_poles(num, den)
    for c in near:
        assert all(abs(c["freq_rad_s"] - o["freq_rad_s"]) > 1e-9 * c["freq_rad_s"] for o in out), \
            ("crossover beside an axis pole also found by the double-precision routes", c, out)
    return sorted(out + near, key=lambda c: c["freq_rad_s"])


def crossovers_beside_axis_poles(num, den, dps=60):
    """Gain crossovers within 1e-6 relative of a pole of L on (or within STAB_RTOL of)
    the jw axis. |L| -> infinity at an undamped pole, so when |N(jwp)| is small beside
    |D'(jwp)| there is a crossover on each side within ~1e-11 relative, where double
    precision cannot even evaluate |L| (D(jw) cancels to a few digits) and the other two
    routes see none. Here: the pole to 60 digits (mpmath findroot from numpy's root),
    then on each side log|L| at w = wp (1 +- 10^t) bisected in t in [-40, -6] when it
    changes sign there (|L| stays finite at the pole if it is not exactly on the axis,
    and may then stay below 1: no crossover). PM from the 60-digit L."""
    out = []
    if mp is None or len(den) <= 2:
        return out
    with mp.workdps(dps):
        N = [mp.mpf(float(c)) for c in num]
        D = [mp.mpf(float(c)) for c in den]

        def L(w):
            s = mp.mpc(0, w)
            return mp.polyval(N, s) / mp.polyval(D, s)

        for p in np.roots(den):
            if not (p.imag > 0 and abs(p.real) <= STAB_RTOL * abs(p)):
                continue
            r = mp.findroot(lambda z: mp.polyval(D, z), mp.mpc(p.real, p.imag))
            wp = r.imag
            for side in (-1, 1):
                def g(t):
                    return mp.log(abs(L(wp * (1 + side * mp.power(10, t)))))
                lo, hi = mp.mpf(-40), mp.mpf(-6)
                if not (g(lo) > 0 > g(hi)):
                    continue
                for _ in range(200):
                    mid = (lo + hi) / 2
                    if g(mid) > 0:
                        lo = mid
                    else:
                        hi = mid
                w = wp * (1 + side * mp.power(10, (lo + hi) / 2))
                Lw = L(w)
                pm = wrap180(180.0 + float(mp.degrees(mp.atan2(Lw.imag, Lw.real))))
                dm = (pm % 360.0) * math.pi / 180.0 / float(w)
                out.append(dict(freq_rad_s=float(w), phase_margin_deg=float(pm), delay_margin_s=float(dm)))
    return out


def dedup(ws, rtol=1e-9):
    ws = sorted(ws)
    out = []
    for w in ws:
        if not out or abs(w - out[-1]) > rtol * max(abs(w), 1e-300):
            out.append(w)
    return out


def phase_crossovers(num, den, grid):
    w0, _, _ = char_freq(num, den)
    axis = jw_axis_pole_freqs(den)
    notes = []

    def on_axis_pole(w):
        return any(abs(w - wp) <= 1e-6 * max(wp, 1e-300) for wp in axis)

    def g(w):  # sin(arg L)
        s = 1j * w
        z = np.polyval(num, s) * np.conj(np.polyval(den, s))
        return z.imag / abs(z)

    def accept(w):
        if on_axis_pole(w):
            return False
        Lw = Ljw(num, den, w)
        return np.isfinite(Lw).all() and Lw.real < 0 and abs(Lw.imag) <= 1e-8 * abs(Lw)

    ns, ds = scaled(num, w0), scaled(den, w0)
    prod = np.polymul(jw_coeffs(ns), np.conj(jw_coeffs(ds)))
    im = prod.imag
    if np.max(np.abs(im)) <= 1e-13 * np.max(np.abs(prod)):
        return None, ["Im L(jw) is identically zero: L(jw) real at every frequency"]
    m1 = []
    for x in real_pos_roots(im):
        w = w0 * x
        if on_axis_pole(w):
            continue
        br = bracket_root(g, w)
        if br is None:
            if abs(g(w)) < 1e-9 and accept(w):
                m1.append(w)
            continue
        a, b = br
        w = w if a == b else brentq(g, a, b, xtol=1e-300, rtol=RTOL_BRENT, maxiter=500)
        if accept(w):
            m1.append(w)
    m1 = dedup(m1)
    gv = np.array([g(w) for w in grid])
    m2 = []
    for i in range(len(grid) - 1):
        if gv[i] == 0 and i > 0 and accept(grid[i]):
            m2.append(grid[i])
        elif gv[i] * gv[i + 1] < 0:
            w = brentq(g, grid[i], grid[i + 1], xtol=1e-300, rtol=RTOL_BRENT, maxiter=500)
            if accept(w):
                m2.append(w)
    m2 = dedup(m2)
    assert len(m1) == len(m2), ("phase crossover count mismatch", m1, m2)
    for a, b in zip(m1, m2):
        assert abs(a - b) <= 1e-10 * a, ("phase crossover mismatch", a, b)
    out = []
    # w = 0
    d0 = np.polyval(den, 0.0)
    if d0 != 0:
        L0 = np.polyval(num, 0.0) / d0
        if L0 < 0:
            out.append(dict(freq_rad_s=0.0, gain_margin_db=float(-20 * math.log10(abs(L0)))))
    for w in m1:
        Lw = Ljw(num, den, w)
        out.append(dict(freq_rad_s=float(w), gain_margin_db=float(-20 * math.log10(abs(Lw)))))
    return out, notes


def python_control_margins(num, den):
    L = control.tf(num, den)
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(L, returnall=True)
    gm_s, pm_s, sm_s, wpc_s, wgc_s, wms_s = control.stability_margins(L)
    return dict(
        gm=[fl(x) for x in np.atleast_1d(gm)], pm_deg=[fl(x) for x in np.atleast_1d(pm)],
        sm=[fl(x) for x in np.atleast_1d(sm)], wpc=[fl(x) for x in np.atleast_1d(wpc)],
        wgc=[fl(x) for x in np.atleast_1d(wgc)], wms=[fl(x) for x in np.atleast_1d(wms)],
        summary=dict(gm=fl(gm_s), pm_deg=fl(pm_s), sm=fl(sm_s), wpc=fl(wpc_s), wgc=fl(wgc_s), wms=fl(wms_s)),
    )


def compare_pc_margins(pc, gcs, pcs, den, notes, disagreements):
    axis = jw_axis_pole_freqs(den)
    # gain crossovers
    wgc = [w for w in pc["wgc"] if w is not None]
    pmc = pc["pm_deg"]
    for c in gcs:
        j = None
        for i, w in enumerate(pc["wgc"]):
            if w is not None and abs(w - c["freq_rad_s"]) <= 1e-6 * c["freq_rad_s"]:
                j = i
        if j is None:
            disagreements.append(f"gain crossover at {c['freq_rad_s']!r} rad/s missing from python-control wgc={wgc}")
            continue
        dw = abs(pc["wgc"][j] - c["freq_rad_s"]) / c["freq_rad_s"]
        dp = abs(wrap180(pmc[j] - c["phase_margin_deg"]))
        if dw > 1e-8 or dp > 1e-6:
            disagreements.append(f"gain crossover {c['freq_rad_s']!r}: python-control w={pc['wgc'][j]!r} pm={pmc[j]!r} vs refined pm={c['phase_margin_deg']!r} (rel dw {dw:.2e}, dpm {dp:.2e} deg)")
    if len(wgc) != len(gcs):
        disagreements.append(f"python-control lists {len(wgc)} gain crossovers, refined {len(gcs)}: {wgc}")
    # phase crossovers
    if pcs is None:
        return
    spurious = []
    for i, w in enumerate(pc["wpc"]):
        if w is None:
            continue
        match = [c for c in pcs if abs(c["freq_rad_s"] - w) <= 1e-6 * max(w, 1e-12) + 1e-12]
        if match:
            c = match[0]
            gmdb = 20 * math.log10(pc["gm"][i]) if pc["gm"][i] and pc["gm"][i] > 0 else None
            if gmdb is None or abs(gmdb - c["gain_margin_db"]) > 1e-6:
                disagreements.append(f"phase crossover {w!r}: python-control gm {pc['gm'][i]!r} ({gmdb} dB) vs refined {c['gain_margin_db']!r} dB")
        elif any(abs(w - wp) <= 1e-5 * max(wp, 1e-12) for wp in axis):
            spurious.append((w, pc["gm"][i]))
        else:
            disagreements.append(f"python-control phase crossover at {w!r} rad/s (gm {pc['gm'][i]!r}) not found by refined methods")
    for c in pcs:
        if not any(w is not None and abs(c["freq_rad_s"] - w) <= 1e-6 * max(w, 1e-12) + 1e-12 for w in pc["wpc"]):
            disagreements.append(f"refined phase crossover {c['freq_rad_s']!r} rad/s ({c['gain_margin_db']!r} dB) missing from python-control")
    if spurious:
        notes.append("python-control stability_margins reports spurious phase crossovers at jw-axis poles of L "
                     f"(freq, gm): {[(repr(w), repr(g)) for w, g in spurious]}; filtered out")


def headline(gcs, pcs):
    gm = None
    if pcs:
        gm = min(pcs, key=lambda c: abs(c["gain_margin_db"]))["gain_margin_db"]
    pm = None
    if gcs:
        pm = min(gcs, key=lambda c: (abs(c["phase_margin_deg"]), c["freq_rad_s"]))["phase_margin_deg"]
    return gm, pm


# ----------------------------------------------------------------------------
# H-infinity peaks of rational F = A/B on the jw axis (B stable)
# ----------------------------------------------------------------------------
def peak(A, B, grid):
    A = np.trim_zeros(np.asarray(A, float), "f")
    B = np.trim_zeros(np.asarray(B, float), "f")
    absF = lambda w: abs(np.polyval(A, 1j * w) / np.polyval(B, 1j * w))
    # limits
    v0 = abs(np.polyval(A, 0.0) / np.polyval(B, 0.0))
    if len(A) < len(B):
        vinf = 0.0
    elif len(A) == len(B):
        vinf = abs(A[0] / B[0])
    else:
        raise ValueError("improper")
    # method 1: grid + bounded minimisation
    vals = np.abs(np.polyval(A, 1j * grid) / np.polyval(B, 1j * grid))
    i = int(np.argmax(vals))
    u = np.log(grid)
    if 0 < i < len(grid) - 1:
        r = minimize_scalar(lambda uu: -absF(math.exp(uu)), bounds=(u[i - 1], u[i + 1]), method="bounded",
                            options=dict(xatol=1e-13, maxiter=500))
        v1, w1 = -r.fun, math.exp(r.x)
    else:
        v1, w1 = vals[i], grid[i]
    cands1 = [(v0, 0.0), (vinf, math.inf), (v1, w1)]
    best1 = max(cands1, key=lambda t: t[0])
    # method 2: stationary points of P(x)/Q(x), x = (w/w0)^2
    w0, _, _ = char_freq(A, B) if len(A) > 1 or len(B) > 1 else (1.0, 1, 1)
    As, Bs = scaled(A, w0), scaled(B, w0)
    Pw = np.polymul(jw_coeffs(As), np.conj(jw_coeffs(As))).real
    Qw = np.polymul(jw_coeffs(Bs), np.conj(jw_coeffs(Bs))).real
    # even polynomials in w -> polynomials in x = w^2
    Px = Pw[::-1][::2][::-1]
    Qx = Qw[::-1][::2][::-1]
    st = np.polysub(np.polymul(np.polyder(Px), Qx), np.polymul(Px, np.polyder(Qx)))
    cands2 = [(v0, 0.0), (vinf, math.inf)]
    for x in real_pos_roots(st, imag_rtol=1e-6):
        w = w0 * math.sqrt(x)
        cands2.append((absF(w), w))
    best2 = max(cands2, key=lambda t: t[0])
    assert abs(best1[0] - best2[0]) <= 1e-9 * best2[0], ("peak mismatch", best1, best2)
    value = max(best1[0], best2[0])
    w = best2[1]
    if math.isfinite(w) and w > 0:
        # refine frequency: zero of d log|F(jw)|/dw = -Im(A'/A - B'/B) at s = jw
        dA, dB = np.polyder(A), np.polyder(B)

        def dlog(w):
            s = 1j * w
            return -(np.polyval(dA, s) / np.polyval(A, s) - np.polyval(dB, s) / np.polyval(B, s)).imag
        br = bracket_root(dlog, w)
        if br is not None and br[0] != br[1]:
            w = brentq(dlog, br[0], br[1], xtol=1e-300, rtol=RTOL_BRENT, maxiter=500)
        value = max(value, absF(w))
    return dict(value=float(value), freq=(None if not math.isfinite(w) else float(w)),
                at_infinity=not math.isfinite(w), grid_minimize=[float(best1[0]), fl(best1[1])],
                stationary_points=[float(best2[0]), fl(best2[1])])


def pc_norm(A, B):
    try:
        return fl(control.norm(control.tf(A, B), p="inf", tol=1e-10, print_warning=False))
    except Exception as e:   # pragma: no cover
        return f"error: {e}"


def sensitivity_block(num, den, grid, disagreements, notes):
    N = np.asarray(num, float)
    D = np.asarray(den, float)
    CL = np.polyadd(D, N)
    pS = peak(D, CL, grid)
    pT = peak(N, CL, grid)
    pD = peak(np.polysub(D, N), 2 * CL, grid)   # S - 1/2 = (D - N) / (2 (D + N))
    alpha = 1.0 / pD["value"]
    inf_gm = alpha >= 2.0 * (1 - 1e-13)
    if inf_gm:
        notes.append(f"disk margin: alpha = {alpha!r} >= 2 (||S - 1/2||inf = 1/2 attained at w = inf): disk GM infinite, disk PM 90 deg")
    dgm = None if inf_gm else (1 + alpha / 2) / (1 - alpha / 2)
    out = dict(
        ms=pS["value"], ms_freq_rad_s=pS["freq"], ms_at_infinity=pS["at_infinity"],
        mt=pT["value"], mt_freq_rad_s=pT["freq"], mt_at_infinity=pT["at_infinity"],
        disk_alpha=alpha, disk_gm=dgm, disk_gm_infinite=inf_gm,
        disk_gm_db=None if dgm is None else 20 * math.log10(dgm),
        disk_pm_deg=math.degrees(2 * math.atan(alpha / 2)),
        disk_freq_rad_s=pD["freq"], disk_at_infinity=pD["at_infinity"],
    )
    pcn = dict(norm_S=pc_norm(D, CL), norm_T=pc_norm(N, CL))
    for key, ref in (("norm_S", pS["value"]), ("norm_T", pT["value"])):
        v = pcn[key]
        if isinstance(v, float) and abs(v - ref) > 1e-5 * ref:
            disagreements.append(f"python-control norm {key} = {v!r} vs refined {ref!r} (rel {abs(v-ref)/ref:.2e})")
    try:
        dm = control.disk_margins(control.tf(num, den), grid)
        pcn["disk_margins_on_grid"] = dict(alpha=fl(dm[0]), gm_db=fl(dm[1]), pm_deg=fl(dm[2]))
        if abs(dm[0] - alpha) > 1e-5 * alpha:
            disagreements.append(f"python-control disk_margins alpha {dm[0]!r} vs refined {alpha!r}")
    except Exception as e:   # pragma: no cover
        pcn["disk_margins_on_grid"] = f"error: {e}"
    out["checks"] = dict(S=pS, T=pT, S_minus_half=pD)
    return out, pcn


# ----------------------------------------------------------------------------
# Step response
# ----------------------------------------------------------------------------
class StepResp:
    def __init__(self, num, den):
        A, B, C, D = ssig.tf2ss(num, den)
        Ab, T = sla.matrix_balance(A, permute=False)
        tdiag = np.diag(T)
        self.A = Ab
        self.B = B[:, 0] / tdiag
        self.C = C[0, :] * tdiag
        self.D = float(D[0, 0])
        self.n = A.shape[0]

    def y(self, t):
        n = self.n
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = self.A
        M[:n, n] = self.B
        E = sla.expm(M * t)
        return float(self.C @ E[:n, n] + self.D)

    def dy(self, t):
        return float(self.C @ sla.expm(self.A * t) @ self.B)

    def grid(self, tend, npts):
        n = self.n
        dt = tend / (npts - 1)
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = self.A
        M[:n, n] = self.B
        E = sla.expm(M * dt)
        Phi, Gam = E[:n, :n], E[:n, n]
        x = np.zeros(n)
        ys = np.empty(npts)
        for k in range(npts):
            ys[k] = self.C @ x + self.D
            x = Phi @ x + Gam
        return np.linspace(0, tend, npts), ys, dt


def root(f, a, b):
    fa, fb = f(a), f(b)
    if fa == 0:
        return a
    if fb == 0:
        return b
    return brentq(f, a, b, xtol=1e-300, rtol=RTOL_BRENT, maxiter=500)


try:
    import mpmath as mp
except ImportError:   # pragma: no cover
    mp = None


def mpmath_step(num, cl, t):
    """y(t) = N(0)/CL(0) + sum_p N(p) e^{pt} / (p CL'(p)) in 50 digits (distinct poles only)."""
    with mp.workdps(50):
        c = [mp.mpf(float(x)) for x in cl]
        n = [mp.mpf(float(x)) for x in num]
        r = mp.polyroots(c, maxsteps=400, extraprec=400)
        for i in range(len(r)):
            for j in range(i):
                if abs(r[i] - r[j]) < mp.mpf(10) ** -20 * (1 + abs(r[i])):
                    return None     # repeated pole: skip this check
        dc = [ci * (len(c) - 1 - i) for i, ci in enumerate(c[:-1])]
        y = mp.polyval(n, 0) / mp.polyval(c, 0)
        for p in r:
            y += mp.polyval(n, p) / (p * mp.polyval(dc, p)) * mp.exp(p * t)
        return float(mp.re(y))


def step_metrics(num, den, cl_poles, disagreements):
    num = np.trim_zeros(np.asarray(num, float), "f")
    cl = np.polyadd(den, num)
    sr = StepResp(num, cl)
    yf = float(np.polyval(num, 0.0) / np.polyval(cl, 0.0))
    sigma = min(-p.real for p in cl_poles)
    wmax = max(abs(p) for p in cl_poles)
    tend = 25.0 / sigma
    for attempt in range(6):
        npts = int(min(max(100001, 40 * wmax * tend), 2_000_001))
        t, ys, dt = sr.grid(tend, npts)
        tail = ys[int(0.7 * npts):]
        if np.max(np.abs(tail - yf)) < 0.005 * abs(yf):
            break
        tend *= 2
    else:
        raise AssertionError("step response does not settle within horizon")
    sg = 1.0 if yf > 0 else -1.0
    ay = abs(yf)
    # rise time
    def first_cross(level):
        idx = np.nonzero(sg * ys >= level * ay)[0][0]
        if idx == 0:
            return 0.0
        return root(lambda tt: sg * sr.y(tt) - level * ay, t[idx - 1], t[idx])
    t10, t90 = first_cross(0.1), first_cross(0.9)
    # settling
    out_idx = np.nonzero(np.abs(ys - yf) > 0.02 * ay)[0]
    if len(out_idx) == 0:
        ts = 0.0
    else:
        k = out_idx[-1]
        if k == 0:
            ts = 0.0   # only the jump at t = 0 (biproper) is outside the band
        else:
            ts = root(lambda tt: abs(sr.y(tt) - yf) - 0.02 * ay, t[k], t[k + 1])
    # extremes
    def extreme(sign):
        v = sign * sg * ys
        i = int(np.argmax(v))
        if i == len(ys) - 1:
            return None
        if i == 0:
            return 0.0, ys[0]
        lo, hi = t[max(i - 1, 0)], t[min(i + 1, len(t) - 1)]
        d = lambda tt: sr.dy(tt)
        if d(lo) * d(hi) < 0:
            tp = root(d, lo, hi)
        else:
            r = minimize_scalar(lambda tt: -sign * sg * sr.y(tt), bounds=(lo, hi), method="bounded",
                                options=dict(xatol=1e-14))
            tp = r.x
        return tp, sr.y(tp)
    mx = extreme(+1)
    mn = extreme(-1)
    ymax_s = sg * mx[1] if mx else ay
    overshoot = max(0.0, 100.0 * (ymax_s - ay) / ay)
    ymin_s = sg * mn[1] if mn else ay
    undershoot = max(0.0, -100.0 * ymin_s / ay)
    cands = [(ay, None)]
    if mx:
        cands.append((abs(mx[1]), mx[0]))
    if mn:
        cands.append((abs(mn[1]), mn[0]))
    pk, pkt = max(cands, key=lambda c: (c[0], c[1] is not None))
    res = dict(rise_time_s=t90 - t10, t10_s=t10, t90_s=t90, settling_time_s=ts,
               overshoot_pct=overshoot, undershoot_pct=undershoot, peak=pk, peak_time_s=pkt,
               final_value=yf, settling_band=0.02, rise_limits=[0.1, 0.9])
    # third, independent check: residue sum in 50-digit arithmetic (mpmath)
    if mp is not None:
        for tt in (t10, t90, ts, pkt):
            if tt is not None and tt > 0:
                ye = mpmath_step(num, cl, tt)
                if ye is not None:
                    assert abs(ye - sr.y(tt)) <= 1e-9 * max(ay, abs(ye)), ("mpmath step check", tt, ye, sr.y(tt))
    if pkt is None:
        res["peak_note"] = "monotone approach: sup |y| = |final value| approached as t -> inf"
    # python-control step_info on the same fine grid
    si = control.step_info(control.tf(num, cl), T=t)
    raw = {k: fl(v) for k, v in si.items()}
    tol = lambda ref: max(1e-3 * abs(ref), 2 * dt)
    checks = [("RiseTime", res["rise_time_s"], tol), ("SettlingTime", ts, tol),
              ("Overshoot", overshoot, lambda r: max(1e-3 * abs(r), 1e-3)),
              ("Undershoot", undershoot, lambda r: max(1e-3 * abs(r), 1e-3)),
              ("Peak", pk, lambda r: 1e-3 * abs(r)), ("SteadyStateValue", yf, lambda r: 1e-9 * abs(r))]
    if pkt is not None:
        checks.append(("PeakTime", pkt, tol))
    for key, ref, tl in checks:
        v = raw[key]
        if v is None or abs(v - ref) > tl(ref):
            disagreements.append(f"step_info {key}: python-control {v!r} vs refined {ref!r}")
    return res, dict(step_info_fine_grid=raw, grid_dt_s=dt, grid_t_end_s=float(t[-1]))


# ----------------------------------------------------------------------------
# Undamped flexible joint alone
# ----------------------------------------------------------------------------
def flex_undamped(loop, grid, notes, disagreements):
    k = loop["k"]
    num, den = loop["num"], loop["den"]
    a, b, c = JA * JM, JA * k + MGL * JM + k * JM, MGL * k
    w1, w2 = flex_modes(k)
    G = lambda w: k / (a * w ** 4 - b * w ** 2 + c)       # real, exact
    # gain crossovers: a w^4 - b w^2 + c = +-k   (closed form in x = w^2)
    gcs = []
    for sgn in (+1, -1):
        cc = c - sgn * k
        disc = b * b - 4 * a * cc
        if disc < 0:
            continue
        for x in ((b - math.sqrt(disc)) / (2 * a), (b + math.sqrt(disc)) / (2 * a)):
            if x > 0:
                w = math.sqrt(x)
                f = lambda ww: math.log(abs(G(ww)))
                br = bracket_root(f, w)
                if br and br[0] != br[1]:
                    w = brentq(f, br[0], br[1], xtol=1e-300, rtol=RTOL_BRENT)
                # unwrapped phase: 0 below w1, -180 in (w1, w2), -360 above w2
                ph = 0.0 if w < w1 else (-180.0 if w < w2 else -360.0)
                pm = wrap180(180.0 + ph)
                gcs.append(dict(freq_rad_s=w, phase_margin_deg=pm, delay_margin_s=(pm % 360.0) * math.pi / 180 / w,
                                value_of_L=sgn * 1.0))
    gcs.sort(key=lambda d: d["freq_rad_s"])
    for d in gcs:
        d.pop("value_of_L")
    # check against generic polynomial method
    gen = gain_crossovers(num, den, grid)
    assert len(gen) == len(gcs) and all(abs(x["freq_rad_s"] - y["freq_rad_s"]) < 1e-11 * y["freq_rad_s"]
                                       for x, y in zip(gen, gcs)), (gen, gcs)
    # paper "GM" numbers
    wstar = math.sqrt(w1 * w2)
    paper_gm = -20 * math.log10(abs(G(wstar)))
    wmax = math.sqrt(b / (2 * a))        # stationary point of the denominator in the band
    r = minimize_scalar(lambda w: abs(G(w)), bounds=(w1 * (1 + 1e-9), w2 * (1 - 1e-9)), method="bounded",
                        options=dict(xatol=1e-12))
    assert abs(r.x - wmax) < 1e-5 * wmax
    band_max = -20 * math.log10(abs(G(wmax)))
    notes.append("L(jw) is real at every frequency: every w in (w1, w2) is a phase crossover (real-negative band); "
                 "reported as a band, loop marginal; no isolated phase crossovers; headline GM null")
    # open-loop step (sum of cosines)
    K = k / a
    dc = K / (w1 ** 2 * w2 ** 2)
    y = lambda t: dc * (1 + (w1 ** 2 * math.cos(w2 * t) - w2 ** 2 * math.cos(w1 * t)) / (w2 ** 2 - w1 ** 2))
    dy = lambda t: dc * (-w1 ** 2 * w2 * math.sin(w2 * t) + w2 ** 2 * w1 * math.sin(w1 * t)) / (w2 ** 2 - w1 ** 2)
    # check against expm
    sr = StepResp(np.asarray(num), np.asarray(den))
    for tt in (0.1, 0.37, 1.0, 2.5):
        assert abs(sr.y(tt) - y(tt)) < 1e-9 * dc, (tt, sr.y(tt), y(tt))
    tg = np.linspace(0, 2.2 * math.pi / w1, 220001)
    yg = np.array([y(tt) for tt in tg])

    def first(level):
        i = np.nonzero(yg >= level * dc)[0][0]
        return brentq(lambda tt: y(tt) - level * dc, tg[i - 1], tg[i], xtol=1e-300, rtol=RTOL_BRENT)
    t10, t90 = first(0.1), first(0.9)
    i = int(np.argmax(yg))
    # first local maximum of y (zero of dy near the first large peak, around pi/w1)
    tp = brentq(dy, tg[i - 1], tg[i + 1], xtol=1e-300, rtol=RTOL_BRENT) if dy(tg[i - 1]) * dy(tg[i + 1]) < 0 else tg[i]
    j = int(np.argmin(yg))
    tm = brentq(dy, tg[j - 1], tg[j + 1], xtol=1e-300, rtol=RTOL_BRENT) if 0 < j < len(tg) - 1 and dy(tg[j - 1]) * dy(tg[j + 1]) < 0 else tg[j]
    inf_y = -dc * 2 * w1 ** 2 / (w2 ** 2 - w1 ** 2)
    sup = dc * 2 * w2 ** 2 / (w2 ** 2 - w1 ** 2)
    ol_step = dict(
        final_value=dc, dc_gain_formula="1/(M g l)", rise_time_s=t90 - t10, t10_s=t10, t90_s=t90,
        settling_time_s=None, settles=False, settling_reason="undamped modes: sum of two undamped cosines, never stays in any band",
        peak_supremum=sup, overshoot_pct_supremum=100 * (sup - dc) / dc,
        first_period_peak=y(tp), first_period_peak_time_s=tp,
        undershoot_pct_supremum=-100 * inf_y / dc, infimum=inf_y,
        first_period_min=y(tm), first_period_min_time_s=tm,
        first_period_undershoot_pct=max(0.0, -100 * y(tm) / dc),
        formula="y(t) = (1/(M g l)) [1 + (w1^2 cos w2 t - w2^2 cos w1 t)/(w2^2 - w1^2)]",
        note="peak_supremum = sup_t y(t) = 2 w2^2/(w2^2-w1^2) * DC and infimum = -2 w1^2/(w2^2-w1^2) * DC "
             "(approached, not necessarily attained); first_period_peak/min = max/min of y over the first period "
             "2 pi/w1, located by brentq on dy/dt",
    )
    tgrid = np.linspace(0, 10, 100001)
    si = control.step_info(control.tf(num, den), T=tgrid)
    ol_pc = {kk: fl(v) for kk, v in si.items()}
    if ol_pc["RiseTime"] is None or abs(ol_pc["RiseTime"] - (t90 - t10)) > 2 * (tgrid[1] - tgrid[0]):
        disagreements.append(f"open-loop step_info RiseTime {ol_pc['RiseTime']!r} vs refined {t90 - t10!r}")
    special = dict(
        mode_freqs_rad_s=[w1, w2],
        real_negative_bands=[[w1, w2]],
        paper_gm_limit_db=paper_gm, paper_gm_limit_freq_rad_s=wstar,
        paper_gm_limit_definition="-20 log10 |G(j sqrt(w1 w2))|",
        band_max_gm_db=band_max, band_max_gm_freq_rad_s=wmax,
        band_max_gm_definition="max over (w1, w2) of -20 log10 |G(jw)|, at w = sqrt((w1^2 + w2^2)/2)",
        band_gm_range_db=[None, band_max],
        band_gm_range_note="gain margins in the band range from -inf (at w1, w2) up to band_max_gm_db",
        open_loop_step=ol_step,
    )
    return gcs, special, dict(open_loop_step_info_grid_dt_0p0001=ol_pc)


# ----------------------------------------------------------------------------
def analyse(loop):
    num = np.asarray(loop["num"], float)
    den = np.asarray(loop["den"], float)
    notes, dis = [], []
    grid = freq_grid(num, den)
    poles = np.roots(den) if len(den) > 1 else np.array([])
    zeros = np.roots(num) if len(num) > 1 else np.array([])
    clp = np.roots(np.polyadd(den, num))
    on_axis = [p for p in clp if abs(p.real) <= STAB_RTOL * max(abs(p), 1e-300) + 1e-14]
    stable = all(p.real < 0 for p in clp) and not on_axis
    marginal = bool(on_axis) and all(p.real < 0 or p in on_axis for p in clp)
    rhp = int(sum(1 for p in poles if p.real > STAB_RTOL * max(abs(p), 1e-300)))
    res = dict(name=loop["name"], description=loop["description"], num=loop["num"], den=loop["den"])
    for key in ("k", "compensator"):
        if key in loop:
            res[key] = loop[key]
    res.update(poles=cplx_list(poles), zeros=cplx_list(zeros), closed_loop_poles=cplx_list(clp),
               closed_loop_stable=bool(stable), closed_loop_marginal=bool(marginal),
               open_loop_rhp_poles=rhp,
               open_loop_jw_axis_pole_freqs_rad_s=[float(w) for w in jw_axis_pole_freqs(den)])
    pc = python_control_margins(num, den)
    special = None
    if loop["kind"] == "flex_undamped":
        gcs, special, pc_extra = flex_undamped(loop, grid, notes, dis)
        pcs = None
        pc.update(pc_extra)
        # python-control on the undamped plant
        notes.append(f"python-control stability_margins raw: pm {pc['pm_deg']!r} at wgc {pc['wgc']!r}; gm {pc['gm']!r} at wpc {pc['wpc']!r}")
        for c in gcs:
            for i, w in enumerate(pc["wgc"]):
                if w is not None and abs(w - c["freq_rad_s"]) < 1e-6 * w and pc["pm_deg"][i] != c["phase_margin_deg"]:
                    dis.append(f"gain crossover {c['freq_rad_s']!r}: python-control pm {pc['pm_deg'][i]!r} deg vs exact {c['phase_margin_deg']!r}")
    else:
        gcs = gain_crossovers(num, den, grid)
        pcs, n2 = phase_crossovers(num, den, grid)
        notes += n2
        compare_pc_margins(pc, gcs, pcs, den, notes, dis)
    gm, pm = headline(gcs, pcs or [])
    res.update(gain_crossovers=gcs, phase_crossovers=pcs if pcs is not None else [],
               real_negative_bands=[], gain_margin_db=gm, phase_margin_deg=pm)
    if special:
        res.update({k: v for k, v in special.items() if k != "open_loop_step"})
    if stable:
        sens, pcn = sensitivity_block(num, den, grid, dis, notes)
        checks = sens.pop("checks")
        res.update(sens)
        pc.update(pcn)
        step, pcs_step = step_metrics(num, den, clp, dis)
        res["closed_loop_step"] = step
        pc.update(pcs_step)
    else:
        for k_ in ("ms", "ms_freq_rad_s", "ms_at_infinity", "mt", "mt_freq_rad_s", "mt_at_infinity",
                   "disk_alpha", "disk_gm", "disk_gm_infinite", "disk_gm_db", "disk_pm_deg", "disk_freq_rad_s",
                   "disk_at_infinity"):
            res[k_] = None
        res["closed_loop_step"] = None
        notes.append("closed loop not asymptotically stable"
                     + (" (marginal: closed-loop poles on the jw axis)" if marginal else "")
                     + ": sensitivity peaks, disk margin and closed-loop step are null")
    if special:
        res["open_loop_step"] = special["open_loop_step"]
    res["notes"] = notes
    res["python_control"] = pc
    res["python_control_disagreements"] = dis
    return res


def search():   # pragma: no cover  (used once to find COMP; not run by default)
    from scipy.optimize import differential_evolution
    for kind, k in (("pid", 31), ("pd", 31), ("pid", 10), ("pid", 55)):
        def cost(x):
            p = np.exp(x)
            c = pid_f2(*p) if kind == "pid" else pd_f2(*p)
            n, d = series(c, flex_plant(k))
            a = np.max(np.roots(np.polyadd(d, n)).real)
            if a >= -1e-6:
                return 10 + a
            sm = control.stability_margins(control.tf(n, d), returnall=True)[2]
            ms = 1 / min(sm.min() if len(sm) else 1, 1)
            return a + 10 * max(0, ms - 1.8)
        b = [(np.log(0.01), np.log(100)), (np.log(0.01), np.log(100)), (np.log(0.001), np.log(10)),
             (np.log(1), np.log(500)), (np.log(0.1), np.log(2))]
        if kind == "pd":
            b = [b[0], b[2], b[3], b[4]]
        r = differential_evolution(cost, b, seed=1, maxiter=60, tol=1e-8, polish=False)
        print(kind, k, r.fun, list(np.exp(r.x)))


def main():
    if "--search" in sys.argv:
        search()
        return
    loops = build_loops()
    out = dict(generator=dict(
        script="tests/reference/generate_fixtures.py",
        python_control_version=control.__version__, numpy_version=np.__version__, scipy_version=scipy.__version__,
        python_version=sys.version.split()[0],
        conventions="descending powers of s; negative unity feedback; L = num/den; S = 1/(1+L); T = L/(1+L); "
                    "frequencies rad/s, times s, angles deg, gains dB where the field name says _db",
    ), loops=[])
    for lp in loops:
        r = analyse(lp)
        out["loops"].append(r)
        gcs = ", ".join(f"{c['freq_rad_s']:.6g}:{c['phase_margin_deg']:.4g}" for c in r["gain_crossovers"])
        pcs = ", ".join(f"{c['freq_rad_s']:.6g}:{c['gain_margin_db']:.4g}" for c in r["phase_crossovers"])
        st = r["closed_loop_step"]
        print(f"{r['name']:38s} stable={r['closed_loop_stable']!s:5s} GM={r['gain_margin_db']} PM={r['phase_margin_deg']}"
              f"\n    gc[{gcs}] pc[{pcs}] Ms={r.get('ms')} "
              + (f"tr={st['rise_time_s']:.6g} ts={st['settling_time_s']:.6g} OS={st['overshoot_pct']:.4g}%" if st else "")
              + (f"\n    python-control disagreements: {len(r['python_control_disagreements'])}" if r["python_control_disagreements"] else ""))
    with open(OUT, "w") as f:
        json.dump(out, f, indent=1, allow_nan=False)
        f.write("\n")
    print(f"wrote {OUT}: {len(out['loops'])} loops")


if __name__ == "__main__":
    main()
