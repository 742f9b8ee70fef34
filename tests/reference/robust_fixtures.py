#!/usr/bin/env python3
"""Independent reference values for the robustness requirements (issue:
"robust by construction").

Run:  python3 tests/reference/robust_fixtures.py
Writes tests/reference/robust_fixtures.json (deterministic).

Inputs are fixed here (not outputs of flexloop): a PID with second-order
filter C(s) = num/den (coefficients rounded to 6 significant digits), the
paper's arm (Table 1: Ja = 0.03, Jm = 0.004, g = 9.81, l = 0.135) at a few
(k, M) points, and the fragile controller that cancels the pendulum mode.

For every point, computed with numpy/scipy/python-control only:
  * closed-loop poles = roots(Dc*Dg + Nc*Ng) (no cancellation); the smallest
    damping ratio -Re p/|p| among the poles with |p| < 20 rad/s;
  * load-disturbance response y = G/(1 + C G) = Ng*Dc/(Dc*Dg + Nc*Ng) to a unit
    torque step: scipy.signal.step on a dense grid (dt = 2e-4 s over 60 s),
    peak |y|, and the 1 % settling time = the last time |y| exceeds 1 % of the
    peak (linear interpolation of the band-edge crossing);
  * Ms = max |S(jw)|, alpha = 1/max |S - 1/2| (Seiler et al. 2020): dense log
    grid (200 000 points, 1e-3 .. 1e4 rad/s) refined by scipy bounded
    minimize_scalar around the best sample;
  * max |C(jw)| for w >= 1000 rad/s and max |C S(jw)| for w >= 30 rad/s, the
    same way;
  * the sampled loop: C by Tustin, G by ZOH, one sample of delay z^-1,
    Ts = 1 ms, evaluated pointwise on the unit circle (see `sampled`: the
    z-polynomials of python-control's sample_system lose this plant's undamped
    poles); stability by the argument principle; every gain crossover
    (|L(e^{jwT})| = 1) and phase crossover (Im = 0, Re < 0) found by sign
    changes on a dense grid of (0, pi/T) and refined by brentq; reported as the
    smallest |PM_i| and the smallest |GM_i| in dB;
  * the nonlinear arm (eqs. 4-5 with sin qa, torque limit +-2 N m), the
    controller realized by control.tf2ss, integrated by scipy solve_ivp
    (DOP853, rtol 1e-10, atol 1e-12) for reference steps, and the 2 %
    settling time / overshoot of qa (stepinfo definitions, final value = r).

And the instability island of a controller with a lightly damped resonance at
80 rad/s: the interval of k (M = 0.6) where the closed loop is unstable, by
bisection on the largest Re p/|p| of numpy roots.
"""
import json
import os

import control
import numpy as np
from scipy import integrate, optimize, signal

JA, JM, G, L = 0.03, 0.004, 9.81, 0.135

# A robust PID with second-order filter (zero form), rounded.
ROBUST_NUM = [64.1391, 28.1747, 513.883]
ROBUST_DEN = [1.0, 52.0120, 533.199, 0.0]
# The former default design: lightly damped zeros on the 4.8 rad/s pendulum pole.
FRAGILE_NUM = [56.14365621605866, 1.0724583542193906, 1283.4999112662554]
FRAGILE_DEN = [1.0, 38.14460528235721, 533.7478667274365, 0.0]
POINTS = [(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (31.0, 0.6), (22.2408, 0.3)]


def plant(k, m):
    mgl = m * G * L
    return [k], [JA * JM, 0.0, JA * k + mgl * JM + k * JM, 0.0, mgl * k]


def cl_den(cn, cd, gn, gd):
    return np.polyadd(np.polymul(cd, gd), np.polymul(cn, gn))


def freq(num, den, w):
    s = 1j * w
    return np.polyval(num, s) / np.polyval(den, s)


def peak(f, lo, hi, n=200_000):
    w = np.logspace(np.log10(lo), np.log10(hi), n)
    v = f(w)
    i = int(np.argmax(v))
    a, b = w[max(i - 1, 0)], w[min(i + 1, n - 1)]
    if i == 0:
        return float(v[0]), float(w[0])
    r = optimize.minimize_scalar(lambda x: -f(np.array([x]))[0], bounds=(a, b), method="bounded",
                                 options={"xatol": 1e-12 * b})
    return float(max(-r.fun, v[i])), float(r.x)


def disturbance(cn, cd, gn, gd, band=0.01):
    num = np.polymul(gn, cd)
    den = cl_den(cn, cd, gn, gd)
    t = np.arange(0.0, 60.0, 2e-4)
    _, y = signal.step((num, den), T=t)
    p = float(np.max(np.abs(y)))
    tol = band * p
    out = np.nonzero(np.abs(y) > tol)[0]
    i = int(out[-1])
    e0, e1 = abs(y[i]) - tol, abs(y[i + 1]) - tol
    ts = t[i] + e0 / (e0 - e1) * (t[i + 1] - t[i])
    return p, float(ts)


def sampled(cn, cd, gn, gd, ts=1e-3):
    """Sampled loop evaluated pointwise on the unit circle (no z-polynomials:
    python-control's sample_system loses the undamped plant poles of this arm
    to rounding, putting one outside the circle). ZOH by partial fractions of
    G(s)/s: Gd(z) = G(0) + sum_i (r_i/p_i) (z - 1)/(z - e^{p_i T}) for the
    distinct poles p_i of G with residues r_i; Tustin Cd(z) = C(2/T (z-1)/(z+1));
    delay 1/z. Stability: roots of the characteristic polynomial of the
    sampled loop built from the exact z-poles e^{p_i T} (numpy.poly)."""
    p = np.roots(gd)
    r = [np.polyval(gn, pi) / np.polyval(np.polyder(gd), pi) for pi in p]
    g0 = gn[-1] / gd[-1]
    zp = np.exp(p * ts)

    def gz(z):
        return g0 + sum(ri / pi * (z - 1) / (z - e) for ri, pi, e in zip(r, p, zp))

    def lval(w):
        z = np.exp(1j * w * ts)
        s = 2.0 / ts * (z - 1) / (z + 1)
        return np.polyval(cn, s) / np.polyval(cd, s) * gz(z) / z

    # Stability: 1 + Ld(z) = 0 <=> Dd(z) + Nd(z) = 0 with Dd from the exact poles.
    # Nd/Dd rebuilt by sampling Ld on the circle is not needed: count the
    # encirclements of -1 by the Nyquist plot of Ld over the whole circle
    # (argument principle), with the open-loop poles outside the circle: none
    # (ZOH plant poles on the circle are treated as inside by indenting:
    # evaluated on the circle of radius 1 + 1e-9).
    th = np.linspace(-np.pi, np.pi, 2_000_001)
    zz = (1.0 + 1e-9) * np.exp(1j * th)
    s_ = 2.0 / ts * (zz - 1) / (zz + 1)
    f = 1.0 + np.polyval(cn, s_) / np.polyval(cd, s_) * gz(zz) / zz
    winding = np.sum(np.diff(np.unwrap(np.angle(f)))) / (2 * np.pi)
    # 1 + Ld has as many poles outside the circle as Ld (none), so the number of
    # closed-loop poles outside is minus the winding (counter-clockwise).
    stable = bool(abs(round(winding)) == 0)
    wn = np.pi / ts
    w = np.linspace(1e-4, wn * (1 - 1e-9), 400_000)
    v = lval(w)
    mag = np.log(np.abs(v))
    pms, gms = [], []
    for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        wc = optimize.brentq(lambda x: np.log(abs(lval(x))), w[i], w[i + 1], xtol=1e-14)
        pm = (np.degrees(np.angle(lval(wc))) + 180.0 + 180.0) % 360.0 - 180.0
        pms.append(abs(pm))
    im = v.imag
    for i in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        if any(w[i] <= abs(pi.imag) <= w[i + 1] for pi in p) or abs(v[i]) > 1e3 or abs(v[i + 1]) > 1e3:
            continue  # through a pole of L on the circle, not a crossover
        wc = optimize.brentq(lambda x: lval(x).imag, w[i], w[i + 1], xtol=1e-14)
        val = lval(wc)
        if val.real < 0:
            gms.append(abs(20 * np.log10(1.0 / abs(val))))
    return stable, min(pms), min(gms)


def nonlinear(cn, cd, k, m, r, limit=2.0, t_end=15.0):
    ss = control.tf2ss(control.tf(cn, cd))
    a, b, c, d = (np.asarray(x, float) for x in (ss.A, ss.B, ss.C, ss.D))
    nc = a.shape[0]

    def rhs(_t, x):
        qa, dqa, qm, dqm = x[:4]
        xi = x[4:]
        e = r - qa
        u = float((c @ xi)[0] + d[0, 0] * e)
        tau = min(max(u, -limit), limit)
        ddqa = (-m * G * L * np.sin(qa) - k * (qa - qm)) / JA
        ddqm = (tau + k * (qa - qm)) / JM
        dxi = a @ xi + b[:, 0] * e
        return np.concatenate(([dqa, ddqa, dqm, ddqm], dxi))

    t = np.linspace(0.0, t_end, 30001)
    sol = integrate.solve_ivp(rhs, (0.0, t_end), np.zeros(4 + nc), t_eval=t, method="DOP853",
                              rtol=1e-10, atol=1e-12)
    y = sol.y[0]
    os_ = 100.0 * max(0.0, np.max(np.sign(r) * y) - abs(r)) / abs(r)
    tol = 0.02 * abs(r)
    out = np.nonzero(np.abs(y - r) > tol)[0]
    i = int(out[-1])
    e0, e1 = abs(y[i] - r) - tol, abs(y[i + 1] - r) - tol
    ts = t[i] + e0 / (e0 - e1) * (t[i + 1] - t[i])
    return float(ts), float(os_)


def max_re(cn, cd, k, m):
    gn, gd = plant(k, m)
    r = np.roots(cl_den(cn, cd, gn, gd))
    return float(np.max(r.real / np.abs(r)))


def island():
    n2 = np.polymul(ROBUST_NUM, [1.0, 2 * 0.01 * 80.0, 6400.0])
    d2 = np.polymul(ROBUST_DEN, [1.0, 2 * 0.0005 * 80.0, 6400.0])
    ks = np.linspace(10.0, 55.0, 4501)
    v = np.array([max_re(n2, d2, k, 0.6) for k in ks])
    bad = np.nonzero(v > 0)[0]
    lo = optimize.brentq(lambda k: max_re(n2, d2, k, 0.6), ks[bad[0] - 1], ks[bad[0]], xtol=1e-10)
    hi = optimize.brentq(lambda k: max_re(n2, d2, k, 0.6), ks[bad[-1]], ks[bad[-1] + 1], xtol=1e-10)
    return {"num": list(map(float, n2)), "den": list(map(float, d2)), "mass_kg": 0.6,
            "unstable_k_from": lo, "unstable_k_to": hi}


def main():
    cn, cd = ROBUST_NUM, ROBUST_DEN
    pts = []
    for k, m in POINTS:
        gn, gd = plant(k, m)
        den = cl_den(cn, cd, gn, gd)
        poles = np.roots(den)
        slow = [p for p in poles if abs(p) < 20.0]
        zeta = min(-p.real / abs(p) for p in slow)
        dp, dts = disturbance(cn, cd, gn, gd)
        s = lambda w: np.abs(1.0 / (1.0 + freq(np.polymul(cn, gn), np.polymul(cd, gd), w)))
        h = lambda w: np.abs(1.0 / (1.0 + freq(np.polymul(cn, gn), np.polymul(cd, gd), w)) - 0.5)
        ms, _ = peak(s, 1e-3, 1e4)
        half, _ = peak(h, 1e-3, 1e4)
        cs = lambda w: np.abs(freq(np.polymul(cn, gd), den, w))
        cs_peak, cs_w = peak(cs, 30.0, 1e5)
        st, spm, sgm = sampled(cn, cd, gn, gd)
        pts.append({
            "k_nm_per_rad": k, "mass_kg": m,
            "band_damping_ratio": zeta,
            "disturbance_peak_rad": dp, "disturbance_settling_s": dts,
            "ms": ms, "disk_alpha": 1.0 / half,
            "cs_peak_above_30": cs_peak, "cs_peak_freq_rad_s": cs_w,
            "sampled_stable": st, "sampled_phase_margin_deg": spm, "sampled_gain_margin_db": sgm,
        })
    cgain = lambda w: np.abs(freq(cn, cd, w))
    noise, _ = peak(cgain, 1000.0, 1e7)
    nl = []
    for k in (10.0, 55.0):
        for r in (0.1, 1.0):
            ts, os_ = nonlinear(cn, cd, k, 0.6, r)
            nl.append({"k_nm_per_rad": k, "step_rad": r, "settling_time_s": ts, "overshoot_pct": os_})
    fragile = {"num": FRAGILE_NUM, "den": FRAGILE_DEN,
               "max_re_at_k31_m0585": max_re(FRAGILE_NUM, FRAGILE_DEN, 31.0, 0.585),
               "max_re_at_k31_m06": max_re(FRAGILE_NUM, FRAGILE_DEN, 31.0, 0.6)}
    out = {"controller": {"num": cn, "den": cd}, "points": pts, "noise_gain_above_1000": noise,
           "nonlinear": nl, "fragile": fragile, "island": island()}
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "robust_fixtures.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print("wrote", path)


if __name__ == "__main__":
    main()
