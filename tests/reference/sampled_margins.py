#!/usr/bin/env python3
"""Independent reference margins of *sampled* loops, for `flexloop export --ts`.

Run:  python3 tests/reference/sampled_margins.py
Writes tests/reference/sampled_fixtures.json (deterministic, ~1-2 min) and
prints the table of headline margins against Ts.

The sampled loop is Ld(z) = Cd(z)·Gd(z) under negative unity feedback: the
plant G(s) discretized by the zero-order hold (ZOH), the controller C(s) by
ZOH, Tustin, or Tustin prewarped at 10 rad/s. Every quantity is computed in
80-digit arithmetic (mpmath) from the definitions, never from polynomial
coefficients in z (those are what loses precision at small Ts):

  * ZOH: the exact transition pair Phi = e^{A T}, Gamma = int_0^T e^{A t} dt B
    from mpmath's expm of the augmented matrix [[A, B], [0, 0]]·T, on the
    controllable canonical realization of the transfer function;
  * Tustin: the bilinear state-space formulas with s = K (z - 1)/(z + 1),
    K = 2/T or w_p / tan(w_p T / 2), checked against C(K (z - 1)/(z + 1))
    evaluated directly;
  * frequency response on the unit circle z = e^{j w T} from the modal form of
    each discrete system (mpmath eig), checked against a direct linear solve
    of (zI - Phi) x = Gamma at sample points (two routes, asserted to agree);
  * closed-loop stability: eigenvalues of the closed-loop discrete state
    matrix (stable iff every |lambda| < 1), 80 digits;
  * gain crossovers (|L| = 1) and phase crossovers (Im L = 0, Re L < 0, L
    finite, including w = pi/T when L(-1) < 0) bracketed on a dense grid in w
    (log-spaced on (1e-4, pi/T), refined around every continuous pole and
    zero) and refined by bisection to 1e-40 relative; PM = 180 + arg L wrapped
    to (-180, 180]; GM = -20 log10 |L| dB; headline GM closest to 0 dB, PM of
    smallest magnitude (MATLAB allmargin convention, as flexloop);
  * Ms = max|1/(1+L)|, Mt = max|L/(1+L)|, disk alpha = 1/max|1/(1+L) - 1/2|
    over w in (0, pi/T]: the five largest local maxima of the grid (which is
    also refined around every continuous closed-loop pole) refined by
    golden-section search.

Cross-checks stored alongside (not used as the reference):
  * `python_control`: control.sample_system(.., Ts, method) and
    stability_margins() (headline values) for Ts >= 1e-5. Its z-domain polynomials
    lose precision like flexloop's did: the disagreement is recorded, and the
    script asserts agreement only at Ts = 1e-2 (at 1e-3 it already calls the
    PID2 loop unstable).
  * `first_order_pm_deg`: the small-Ts expansion of the phase margin (derived
    in tests/reference/README.md, "Sampled loops"):
        PM(Ts) = PM_cont - kappa · w_c · Ts · 180/pi + O((w_c Ts)^2),
    kappa = 1/2 for a Tustin controller (only the hold's half-sample delay)
    and kappa = 1 for a ZOH controller (a second half sample from the
    controller's own hold equivalent). The script asserts it for Ts <= 1e-5.
"""

import json
import math
import sys

import mpmath as mp

mp.mp.dps = 80

LOOPS = [
    {
        "name": "pid2_k31",
        "description": "tests/hardening_inputs.rs result_json(): PID2 controller on the k = 31 flexible joint",
        "controller": {
            "num": [176.32059631685408, 430.2194477390662, 57.71965702069263],
            "den": [1.0, 58.02909102700863, 1452.921620918612, 0.0],
        },
        "plant": {"num": [31.0], "den": [0.00012, 0.0, 1.05717844, 0.0, 24.632910000000003]},
    },
    {
        "name": "pid2z_k31",
        "description": "designs/paper-k31.toml design: lightly damped controller zeros (zeta 0.0018) near the plant's first mode, negative headline margins",
        "controller": {
            "num": [321.6539609837114, 5.6293624963526305, 7510.363595350359],
            "den": [1.0, 90.62464496299035, 1555.4437589773115, 0.0],
        },
        "plant": {"num": [31.0], "den": [0.00012, 0.0, 1.05717844, 0.0, 24.632910000000003]},
    },
]

TS = [1e-2, 3e-3, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12]
METHODS = [("zoh", None), ("tustin", None), ("tustin", 10.0)]


def mpf_list(v):
    return [mp.mpf(x) for x in v]


def tf_to_ss(num, den):
    """Controllable canonical form of num/den (descending powers, proper)."""
    num, den = mpf_list(num), mpf_list(den)
    lead = den[0]
    a = [x / lead for x in den]
    n = len(a) - 1
    b = [mp.mpf(0)] * (n + 1 - len(num)) + [x / lead for x in num]
    d = b[0]
    c = [b[i] - d * a[i] for i in range(1, n + 1)]  # coefficients of s^{n-1} .. s^0
    A = mp.zeros(n, n)
    for j in range(n):
        A[0, j] = -a[j + 1]
    for i in range(1, n):
        A[i, i - 1] = 1
    B = mp.zeros(n, 1)
    B[0, 0] = 1
    C = mp.zeros(1, n)
    for j in range(n):
        C[0, j] = c[j]
    return A, B, C, d


def zoh_ss(ss, T):
    A, B, C, D = ss
    n = A.rows
    M = mp.zeros(n + 1, n + 1)
    for i in range(n):
        for j in range(n):
            M[i, j] = A[i, j] * T
        M[i, n] = B[i, 0] * T
    E = mp.expm(M)
    Phi = E[:n, :n]
    Gam = E[:n, n]
    return Phi, Gam, C, D


def tustin_ss(ss, T, wp):
    """Bilinear transform with s = K (z-1)/(z+1) (scipy's cont2discrete 'bilinear' with T -> 2/K)."""
    A, B, C, D = ss
    n = A.rows
    K = mp.mpf(2) / T if wp is None else mp.mpf(wp) / mp.tan(mp.mpf(wp) * T / 2)
    h = 2 / K  # effective sample time of the bilinear map
    I = mp.eye(n)
    ima = I - A * (h / 2)
    imai = mp.inverse(ima)
    Phi = imai * (I + A * (h / 2))
    Gam = imai * B * h
    Cd = C * imai
    Dd = D + (C * Gam)[0, 0] / 2
    return Phi, Gam, Cd, Dd, K


class Modal:
    """Discrete system in modal form: D + sum_i r_i / (z - lam_i)."""

    def __init__(self, Phi, Gam, C, D):
        lam, V = mp.eig(Phi)
        Vi = mp.inverse(V)
        g = Vi * Gam
        c = C * V
        self.lam = lam
        self.r = [c[0, i] * g[i, 0] for i in range(len(lam))]
        self.D = D
        self.direct = (Phi, Gam, C, D)

    def __call__(self, z):
        return self.D + mp.fsum(r / (z - l) for r, l in zip(self.r, self.lam))

    def is_zero_at(self, z):
        """True when the value at z is below 1e-40 of the magnitudes summed into it (exact zero)."""
        scale = abs(self.D) + mp.fsum(abs(r) / abs(z - l) for r, l in zip(self.r, self.lam))
        return abs(self(z)) <= mp.mpf("1e-40") * scale

    def solve(self, z):
        Phi, Gam, C, D = self.direct
        n = Phi.rows
        x = mp.lu_solve(z * mp.eye(n) - Phi, Gam)
        return (C * x)[0, 0] + D


def wrap_deg(a):
    w = a % 360
    return w - 360 if w > 180 else w


def bisect(f, a, b, rel=mp.mpf("1e-40")):
    fa = f(a)
    for _ in range(400):
        m = (a + b) / 2
        fm = f(m)
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
        if b - a <= rel * abs(b):
            break
    return (a + b) / 2


def golden_max(f, a, b, iters=120):
    g = (mp.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    x = (a + b) / 2
    return x, f(x)


def cont_roots(p):
    p = [mp.mpf(x) for x in p]
    while p and p[0] == 0:
        p = p[1:]
    if len(p) <= 1:
        return []
    return mp.polyroots(p, maxsteps=200, extraprec=200)


def polymul(a, b):
    out = [mp.mpf(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def grid(loop, T):
    wn = mp.pi / T
    lo, hi = mp.log10(mp.mpf("1e-4")), mp.log10(wn)
    npts = int(float(hi - lo) * 300) + 1
    ws = [mp.power(10, lo + (hi - lo) * k / npts) for k in range(npts)]
    roots = []
    for part in ("controller", "plant"):
        for key in ("num", "den"):
            roots += cont_roots(loop[part][key])
    # Continuous closed-loop poles: the (narrow) peaks of |S|, |T|, |S - 1/2| sit near them.
    cn, cd = mpf_list(loop["controller"]["num"]), mpf_list(loop["controller"]["den"])
    pn, pd = mpf_list(loop["plant"]["num"]), mpf_list(loop["plant"]["den"])
    num = polymul(cn, pn)
    den = polymul(cd, pd)
    num = [mp.mpf(0)] * (len(den) - len(num)) + num
    roots += cont_roots([a + b for a, b in zip(den, num)])
    for r in roots:
        m = abs(r)
        if m == 0 or m >= wn:
            continue
        hw = max(50 * abs(mp.re(r)), m * mp.mpf("1e-3"))
        # (k = 200 would sit exactly on an undamped pole: z = e^{jwT} = e^{pT}.)
        ws += [m - hw + 2 * hw * k / 400 for k in range(401) if k != 200]
    ws = sorted(w for w in ws if 0 < w < wn)
    ws.append(wn * (1 - mp.mpf("1e-15")))
    return ws


def reference(loop, method, wp, T):
    T = mp.mpf(T)
    gp = zoh_ss(tf_to_ss(loop["plant"]["num"], loop["plant"]["den"]), T)
    css = tf_to_ss(loop["controller"]["num"], loop["controller"]["den"])
    if method == "zoh":
        cp = zoh_ss(css, T)
        K = None
    else:
        Phi, Gam, Cd, Dd, K = tustin_ss(css, T, wp)
        cp = (Phi, Gam, Cd, Dd)
    G = Modal(*gp)
    Cm = Modal(*cp)
    cnum, cden = mpf_list(loop["controller"]["num"]), mpf_list(loop["controller"]["den"])

    # Two routes agree: modal form vs linear solve (and, for Tustin, C(K (z-1)/(z+1))).
    for z in [mp.exp(mp.mpc(0, w) * T) for w in (1, 7, 50)] + [mp.mpc("-0.5", "0.1")]:
        for sysm in (G, Cm):
            a, b = sysm(z), sysm.solve(z)
            assert abs(a - b) <= mp.mpf("1e-25") * abs(b), (a, b)
        if K is not None:
            s = K * (z - 1) / (z + 1)
            direct = mp.polyval(cnum, s) / mp.polyval(cden, s)
            assert abs(direct - Cm(z)) <= mp.mpf("1e-25") * abs(direct), (direct, Cm(z))

    def L(w):
        z = mp.exp(mp.mpc(0, 1) * w * T)
        return Cm(z) * G(z)

    ws = grid(loop, T)
    vals = [L(w) for w in ws]
    gcs, pcs = [], []
    for i in range(len(ws) - 1):
        a, b = vals[i], vals[i + 1]
        if (abs(a) > 1) != (abs(b) > 1):
            w = bisect(lambda x: mp.log(abs(L(x))), ws[i], ws[i + 1])
            lv = L(w)
            pm = wrap_deg(float(180 + mp.degrees(mp.arg(lv))))
            gcs.append({"freq_rad_s": float(w), "phase_margin_deg": pm})
        if (mp.im(a) > 0) != (mp.im(b) > 0):
            try:
                w = bisect(lambda x: mp.im(L(x)), ws[i], ws[i + 1])
                lv = L(w)
            except ZeroDivisionError:
                continue  # the sign change is a pole of L on the circle, not a crossover
            if mp.re(lv) < 0 and abs(lv) < mp.mpf("1e12") and abs(mp.im(lv)) <= mp.mpf("1e-20") * abs(lv):
                pcs.append({"freq_rad_s": float(w), "gain_margin_db": float(-20 * mp.log10(abs(lv)))})
    # z = -1 (w = pi/T): a phase crossover when L(-1) is real and negative.
    # (For the undamped even plants Gd(-1) = y(0) = 0 exactly: no crossover there.)
    lm1 = Cm(mp.mpf(-1)) * G(mp.mpf(-1))
    if not (Cm.is_zero_at(mp.mpf(-1)) or G.is_zero_at(mp.mpf(-1))) and mp.re(lm1) < 0:
        pcs.append({"freq_rad_s": float(mp.pi / T), "gain_margin_db": float(-20 * mp.log10(abs(lm1))), "nyquist": True})

    # Closed loop: x_p' = Phi_p x_p + Gam_p u, u = C_c x_c + D_c e, x_c' = Phi_c x_c + Gam_c e, e = -C_p x_p.
    Pp, Gp, Cp, Dp = gp
    Pc, Gc, Cc, Dc = cp
    assert Dp == 0
    n, m = Pp.rows, Pc.rows
    Acl = mp.zeros(n + m, n + m)
    for i in range(n):
        for j in range(n):
            Acl[i, j] = Pp[i, j] - Gp[i, 0] * Dc * Cp[0, j]
        for j in range(m):
            Acl[i, n + j] = Gp[i, 0] * Cc[0, j]
    for i in range(m):
        for j in range(n):
            Acl[n + i, j] = -Gc[i, 0] * Cp[0, j]
        for j in range(m):
            Acl[n + i, n + j] = Pc[i, j]
    ev = mp.eig(Acl, left=False, right=False)
    rho = max(abs(e) for e in ev)
    stable = rho < 1

    out = {
        "gain_crossovers": gcs,
        "phase_crossovers": pcs,
        "gain_margin_db": min((p["gain_margin_db"] for p in pcs), key=abs, default=None),
        "phase_margin_deg": min((g["phase_margin_deg"] for g in gcs), key=abs, default=None),
        "closed_loop_stable": bool(stable),
        "closed_loop_spectral_radius_minus_1": float(rho - 1),
    }
    pm_g = min(gcs, key=lambda g: abs(g["phase_margin_deg"]), default=None)
    out["phase_margin_freq_rad_s"] = pm_g["freq_rad_s"] if pm_g else None
    if stable:
        for key, f in (
            ("ms", lambda l: abs(1 / (1 + l))),
            ("mt", lambda l: abs(l / (1 + l))),
            ("disk_peak", lambda l: abs(1 / (1 + l) - mp.mpf(1) / 2)),
        ):
            fv = [f(v) for v in vals]
            # Refine the five largest local maxima of the grid (narrow peaks near
            # lightly damped closed-loop poles are not always the grid's largest value).
            local = [i for i in range(1, len(fv) - 1) if fv[i] >= fv[i - 1] and fv[i] >= fv[i + 1]]
            local += [0, len(fv) - 1]
            best = (mp.mpf(-1), None)
            for k in sorted(local, key=lambda i: fv[i], reverse=True)[:5]:
                a, b = ws[max(k - 1, 0)], ws[min(k + 1, len(ws) - 1)]
                w, v = golden_max(lambda x: f(L(x)), a, b)
                if v > best[0]:
                    best = (v, w)
            out[key] = float(best[0])
            out[key + "_freq_rad_s"] = float(best[1])
        out["disk_alpha"] = 1 / out.pop("disk_peak")
        out["disk_alpha_freq_rad_s"] = out.pop("disk_peak_freq_rad_s")
    return out


def continuous_pm(loop):
    """Continuous loop's headline PM and its crossover (for the first-order formula)."""
    cn, cd = mpf_list(loop["controller"]["num"]), mpf_list(loop["controller"]["den"])
    pn, pd = mpf_list(loop["plant"]["num"]), mpf_list(loop["plant"]["den"])

    def L(w):
        s = mp.mpc(0, w)
        return mp.polyval(cn, s) / mp.polyval(cd, s) * mp.polyval(pn, s) / mp.polyval(pd, s)

    ws = [mp.power(10, -4 + 8 * k / 8000) for k in range(8001)]
    best = None
    for i in range(len(ws) - 1):
        if (abs(L(ws[i])) > 1) != (abs(L(ws[i + 1])) > 1):
            w = bisect(lambda x: mp.log(abs(L(x))), ws[i], ws[i + 1])
            pm = wrap_deg(float(180 + mp.degrees(mp.arg(L(w)))))
            if best is None or abs(pm) < abs(best[0]):
                best = (pm, float(w))
    return best


def python_control(loop, method, wp, T):
    import warnings

    import control

    C = control.tf(loop["controller"]["num"], loop["controller"]["den"])
    G = control.tf(loop["plant"]["num"], loop["plant"]["den"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if method == "zoh":
            Cd = control.sample_system(C, T, "zoh")
        else:
            Cd = control.sample_system(C, T, "tustin", prewarp_frequency=wp)
        L = Cd * control.sample_system(G, T, "zoh")
        gm, pm, sm, wpc, wgc, wms = control.stability_margins(L)
        stable = bool(all(abs(p) < 1 for p in control.feedback(L, 1).poles()))
    gm_db = 20 * math.log10(gm) if gm is not None and math.isfinite(gm) and gm > 0 else None
    return {
        "gain_margin_db": gm_db,
        "phase_margin_deg": float(pm) if math.isfinite(pm) else None,
        "phase_crossover_rad_s": float(wpc) if math.isfinite(wpc) else None,
        "gain_crossover_rad_s": float(wgc) if math.isfinite(wgc) else None,
        "closed_loop_stable": stable,
    }


def main():
    import control
    import numpy
    import scipy

    fixtures = {
        "generator": {
            "script": "tests/reference/sampled_margins.py",
            "mpmath_dps": mp.mp.dps,
            "mpmath_version": mp.__version__,
            "python_control_version": control.__version__,
            "numpy_version": numpy.__version__,
            "scipy_version": scipy.__version__,
            "python_version": sys.version.split()[0],
            "conventions": "L(z) = Cd(z)·Gd(z), negative unity feedback; plant ZOH; frequencies rad/s of the physical signal in (0, pi/Ts]; PM wrapped to (-180, 180]; GM in dB, negative = gain reduction margin",
        },
        "cases": [],
    }
    print(f"{'loop':10} {'method':16} {'Ts':>7}  {'GM ref dB':>12} {'PM ref deg':>12} {'1st-order PM':>13} {'stable':>6}   python-control GM / PM / stable")
    for loop in LOOPS:
        pm_c, wc = continuous_pm(loop)
        for method, wp in METHODS:
            label = method if wp is None else f"{method}_prewarp_{wp:g}"
            for T in TS:
                ref = reference(loop, method, wp, T)
                kappa = 1.0 if method == "zoh" else 0.5
                fo = pm_c - kappa * wc * T * 180 / math.pi
                case = {
                    "loop": loop["name"],
                    "controller": loop["controller"],
                    "plant": loop["plant"],
                    "method": method,
                    "prewarp_rad_s": wp,
                    "ts_s": T,
                    "reference": ref,
                    "continuous_pm_deg": pm_c,
                    "continuous_pm_freq_rad_s": wc,
                    "first_order_pm_deg": fo,
                }
                if T <= 1e-5 and ref["phase_margin_deg"] is not None:
                    # Second-order remainder: well below 1e-6 deg at w_c·Ts <= 1e-4.
                    assert abs(ref["phase_margin_deg"] - fo) < 1e-6 + 1e3 * (wc * T) ** 2, (loop["name"], label, T, ref["phase_margin_deg"], fo)
                pc_txt = ""
                if T >= 1e-5:
                    pc = python_control(loop, method, wp, T)
                    case["python_control"] = pc
                    dis = []
                    if pc["phase_margin_deg"] is None or abs(pc["phase_margin_deg"] - ref["phase_margin_deg"]) > 1e-4:
                        dis.append(f"PM {pc['phase_margin_deg']} vs {ref['phase_margin_deg']}")
                    if ref["gain_margin_db"] is not None and (pc["gain_margin_db"] is None or abs(pc["gain_margin_db"] - ref["gain_margin_db"]) > 1e-4):
                        dis.append(f"GM {pc['gain_margin_db']} vs {ref['gain_margin_db']}")
                    if pc["closed_loop_stable"] != ref["closed_loop_stable"]:
                        dis.append(f"stable {pc['closed_loop_stable']} vs {ref['closed_loop_stable']}")
                    case["python_control_disagreements"] = dis
                    # (For pid2z_k31, whose margins are negative, python-control's headline
                    # values follow another convention than MATLAB's allmargin: recorded only.)
                    if T >= 1e-2 and loop["name"] == "pid2_k31":
                        assert not dis, (loop["name"], label, T, dis)
                    pc_txt = f"{pc['gain_margin_db']!s:>10.10} / {pc['phase_margin_deg']!s:>10.10} / {pc['closed_loop_stable']}"
                fixtures["cases"].append(case)
                gm = ref["gain_margin_db"]
                print(f"{loop['name']:10} {label:16} {T:7.0e}  {gm if gm is None else round(gm, 6)!s:>12} {round(ref['phase_margin_deg'], 6):>12} {round(fo, 6):>13} {str(ref['closed_loop_stable']):>6}   {pc_txt}", flush=True)
    out = __file__.rsplit("/", 1)[0] + "/sampled_fixtures.json"
    with open(out, "w") as f:
        json.dump(fixtures, f, indent=1)
        f.write("\n")
    print(f"wrote {out}: {len(fixtures['cases'])} cases")


if __name__ == "__main__":
    main()
