#!/usr/bin/env python3
"""Reference values for stiff and slow-pole systems, independent of flexloop.

Writes tests/reference/stiff_fixtures.json (read by tests/stiff_and_slow.rs):

* ``stiff``: random stable systems N/D with a parasitic pole (or pair) 1e6 to
  1e30 times faster than the others, D = (product of slow factors) times
  (1 + s/p_fast) or a fast quadratic, coefficients rounded to doubles;
* ``slow``: random systems with one real pole 1e-6 to 1e-12 of the others'
  scale (or alone: a first-order lag 1/(s + a)).

For each system, at 60 significant digits (mpmath):
* the roots of the rounded denominator (``mpmath.polyroots``), and of the
  unity-feedback characteristic polynomial D + N;
* the step response y(t) = G(0) + sum_i r_i e^{p_i t}, r_i = N(p_i)/(p_i D'(p_i))
  (the roots are simple at 60 digits), and from it, by a dense scan and
  bisection, the 10 % and 90 % first crossings (rise time), the 2 % settling
  time (last exit from the band), the overshoot in percent.

Run: python3 tests/reference/stiff_fixtures.py   (about a minute; seeded, deterministic)
"""
import json
import random

import mpmath as mp

mp.mp.dps = 60


def poly_mul(a, b):
    out = [mp.mpf(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def rounded(c):
    """Coefficients as the doubles flexloop is given (descending)."""
    return [float(x) for x in c]


def roots_of(c):
    c = [mp.mpf(x) for x in c]
    while c[0] == 0:
        c = c[1:]
    if len(c) == 1:
        return []
    return mp.polyroots(c, maxsteps=800, extraprec=600)


def horner(c, s):
    acc = mp.mpc(0)
    for x in c:
        acc = acc * s + x
    return acc


def deriv(c):
    n = len(c) - 1
    return [c[i] * (n - i) for i in range(n)]


def step_metrics(num, den):
    """Rise time, settling time, overshoot (percent) of N/D from the residues."""
    num = [mp.mpf(x) for x in num]
    den = [mp.mpf(x) for x in den]
    poles = roots_of(den)
    dd = deriv(den)
    yf = num[-1] / den[-1]
    res = [horner(num, p) / (p * horner(dd, p)) for p in poles]

    def y(t):
        return yf + mp.re(sum(r * mp.exp(p * t) for r, p in zip(res, poles)))

    band = mp.mpf("0.02") * abs(yf)
    # Envelope horizon: no band exit after T.
    def env(t):
        return sum(abs(r) * mp.exp(mp.re(p) * t) for r, p in zip(res, poles))

    def env_horizon(level):
        lo, hi = mp.mpf(0), mp.mpf(1)
        while env(hi) > level:
            hi *= 2
        for _ in range(200):
            mid = (lo + hi) / 2
            if env(mid) > level:
                lo = mid
            else:
                hi = mid
        return hi

    # The scan reaches the time where the envelope is 1e-4 of the band: the
    # settling time lies before env = band, and a peak above the band's
    # 1e-4 before the envelope falls that low.
    T = env_horizon(band * mp.mpf("1e-4"))
    n = 12000
    ts = [T * k / n for k in range(n + 1)]
    ys = [y(t) for t in ts]

    def bisect(f, a, b):
        fa = f(a)
        for _ in range(120):
            m = (a + b) / 2
            fm = f(m)
            if (fm > 0) == (fa > 0):
                a, fa = m, fm
            else:
                b = m
        return (a + b) / 2

    sgn = 1 if yf > 0 else -1

    def first(level):
        for k in range(n):
            if sgn * (ys[k + 1] - level) >= 0:
                if sgn * (ys[k] - level) >= 0:
                    return ts[k]
                return bisect(lambda t: sgn * (y(t) - level), ts[k], ts[k + 1])
        return None

    t10, t90 = first(mp.mpf("0.1") * yf), first(mp.mpf("0.9") * yf)
    settle = mp.mpf(0)
    for k in range(n, 0, -1):
        if abs(ys[k - 1] - yf) > band:
            settle = bisect(lambda t: abs(y(t) - yf) - band, ts[k - 1], ts[k])
            break
    # Overshoot: maximum of s*y from the grid, refined by golden section.
    k = max(range(n + 1), key=lambda k: sgn * ys[k])
    a, b = ts[max(k - 1, 0)], ts[min(k + 1, n)]
    gr = (mp.sqrt(5) - 1) / 2
    for _ in range(200):
        c, d = b - gr * (b - a), a + gr * (b - a)
        if sgn * y(c) > sgn * y(d):
            b = d
        else:
            a = c
    peak = max(sgn * y((a + b) / 2), sgn * ys[k], abs(yf))
    assert peak - abs(yf) == 0 or peak - abs(yf) > env(T), "peak not bounded by the envelope"

    overshoot = 100 * max(peak - abs(yf), 0) / abs(yf)
    return {
        "rise_time_s": float(t90 - t10) if t10 is not None and t90 is not None else None,
        "settling_time_s": float(settle),
        "overshoot_pct": float(overshoot),
        "dc_gain": float(yf),
    }


def cplx(z):
    return [float(mp.re(z)), float(mp.im(z))]


def random_slow_factor(rng, scale):
    """A real pole or a complex pair of magnitude ~scale, as a descending factor."""
    if rng.random() < 0.5:
        a = scale * mp.mpf(10) ** rng.uniform(-0.5, 0.5)
        return [mp.mpf(1), a], 1
    w = scale * mp.mpf(10) ** rng.uniform(-0.5, 0.5)
    z = mp.mpf(rng.uniform(0.15, 0.9))
    return [mp.mpf(1), 2 * z * w, w * w], 2


def case(rng, kind):
    den = [mp.mpf(1)]
    order = 0
    while order < rng.choice([2, 3, 4]):
        f, k = random_slow_factor(rng, 1)
        den = poly_mul(den, f)
        order += k
    if kind == "stiff":
        gap = mp.mpf(10) ** rng.uniform(6, 30)
        if rng.random() < 0.7:
            den = poly_mul(den, [1 / gap, mp.mpf(1)])
        else:
            z = mp.mpf(rng.uniform(0.3, 0.9))
            den = poly_mul(den, [1 / gap**2, 2 * z / gap, mp.mpf(1)])
        what = float(gap)
    else:
        rel = mp.mpf(10) ** rng.uniform(-12, -6)
        den = poly_mul(den, [mp.mpf(1), rel])
        what = float(rel)
    den_d = rounded(den)
    # Numerator: a gain giving DC gain 1..3, sometimes with a slow zero.
    g = float(den_d[-1] * rng.uniform(1, 3))
    num_d = [g] if rng.random() < 0.7 else [g / 0.5 * rng.uniform(0.2, 1), g]
    ol = step_metrics(num_d, den_d)
    chi = [mp.mpf(x) for x in den_d]
    for i, v in enumerate(reversed(num_d)):
        chi[len(chi) - 1 - i] += mp.mpf(v)
    cl_poles = roots_of(chi)
    return {
        "kind": kind,
        "parameter": what,
        "num": num_d,
        "den": den_d,
        "poles": [cplx(p) for p in roots_of(den_d)],
        "closed_loop_poles": [cplx(p) for p in cl_poles],
        "closed_loop_stable": all(mp.re(p) < 0 for p in cl_poles),
        "step": ol,
    }


def main():
    rng = random.Random(20261219)
    out = {"generator": f"mpmath {mp.__version__}, 60 digits", "stiff": [], "slow": []}
    for _ in range(24):
        out["stiff"].append(case(rng, "stiff"))
    for _ in range(16):
        out["slow"].append(case(rng, "slow"))
    # The issue's own examples.
    for den in ([1e-15, 1, 2, 1], [1e-20, 1, 2, 1], [1e-25, 1, 2, 1], [1e-30, 1, 2, 1], [1e-35, 1, 2, 1]):
        out["stiff"].append(
            {
                "kind": "stiff",
                "parameter": 1 / den[0],
                "num": [1.0],
                "den": den,
                "poles": [cplx(p) for p in roots_of(den)],
                "closed_loop_poles": [cplx(p) for p in roots_of([den[0], 1, 2, 2])],
                "closed_loop_stable": True,
                "step": step_metrics([1.0], den),
            }
        )
    for den in ([1.0, 1e-9], [1e12, 1.0]):
        out["slow"].append(
            {
                "kind": "slow",
                "parameter": den[1] / den[0],
                "num": [1.0],
                "den": den,
                "poles": [cplx(p) for p in roots_of(den)],
                "closed_loop_poles": [cplx(p) for p in roots_of([den[0], den[1] + 1])],
                "closed_loop_stable": True,
                "step": step_metrics([1.0], den),
            }
        )
    path = __file__.replace("stiff_fixtures.py", "stiff_fixtures.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    print(f"wrote {path}: {len(out['stiff'])} stiff, {len(out['slow'])} slow systems")


if __name__ == "__main__":
    main()
