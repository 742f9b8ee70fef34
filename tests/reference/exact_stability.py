#!/usr/bin/env python3
"""Reference values for the exact stability decisions (plant::exact, box_certify).

Independent of flexloop: every f64 input is taken as the exact rational it is
(fractions.Fraction), polynomial products are formed exactly, and the roots
are counted by half-plane from mpmath.polyroots at 400 bits (checked against
an exact Routh array in Fractions whenever its first column has no zero).

Writes tests/reference/exact_fixtures.json:
- "polynomials": descending coefficients (f64) with exact counts (lhp, axis, rhp);
- "thin_band": the default controller times a lightly damped biquad near the
  joint mode (BRIEF-style false-proof cases), on the Table 1 arm at M = 0.6 kg:
  for each case the controller, a stiffness box around the band, and points
  of the box with their exact right-half-plane root counts.

Run: python3 tests/reference/exact_stability.py  (needs mpmath)
"""
import json
import random
from fractions import Fraction as F

import mpmath

mpmath.mp.prec = 400


def pmul(a, b):
    out = [F(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def padd(a, b):
    n = max(len(a), len(b))
    a = [F(0)] * (n - len(a)) + list(a)
    b = [F(0)] * (n - len(b)) + list(b)
    return [x + y for x, y in zip(a, b)]


def counts(desc):
    """(lhp, axis, rhp) of the exact polynomial with Fraction coefficients (descending)."""
    while desc and desc[0] == 0:
        desc = desc[1:]
    origin = 0
    while desc and desc[-1] == 0:
        desc = desc[:-1]
        origin += 1
    n = len(desc) - 1
    if n == 0:
        return 0, origin, 0
    roots = mpmath.polyroots([mpmath.mpf(c.numerator) / c.denominator for c in desc], maxsteps=2000, extraprec=2000)
    lhp = axis = rhp = 0
    for r in roots:
        re = mpmath.re(r)
        if abs(re) <= mpmath.mpf(10) ** -80 * max(abs(r), 1):
            axis += 1
        elif re < 0:
            lhp += 1
        else:
            rhp += 1
    routh = routh_rhp(desc)
    if routh is not None:
        assert routh == rhp and axis == 0, (desc, routh, rhp, axis)
    return lhp, axis + origin, rhp


def routh_rhp(desc):
    """Sign changes of the exact Routh first column, or None if a zero appears."""
    r0 = desc[0::2]
    r1 = desc[1::2]
    col = [r0[0]]
    n = len(desc) - 1
    while len(col) < n + 1:
        if not r1 or r1[0] == 0:
            return None
        col.append(r1[0])
        nxt = []
        for j in range(len(r0) - 1):
            c = r1[j + 1] if j + 1 < len(r1) else F(0)
            nxt.append(r0[j + 1] - r0[0] * c / r1[0])
        r0, r1 = r1, nxt
    return sum(1 for a, b in zip(col, col[1:]) if (a > 0) != (b > 0))


def fx(values):
    return [F(v) for v in values]


def arm_den(k, m, ja=0.03, jm=0.004):
    ja, jm, k, m = F(ja), F(jm), F(k), F(m)
    return [ja * jm, F(0), ja * k + m * jm + k * jm, F(0), m * k]


def main():
    out = {"polynomials": [], "thin_band": []}
    polys = [
        [1.0, 1.0, 1.0, 1.00000001],
        [1.0, 1.0, 1.0, 0.99999999],
        [1.0, 1.0, 1.0, 1.0],
        [1.0, 0.0, 3.0, 0.0, 3.0, 0.0, 1.0],
        [1.0, 0.0, 2.0, 0.0, 1.0],
        [1.0, 1.0, 1.0, 1.0, 1.0],
        [1e160, 3e160, 2e160, 1e160],
        [1e-250, 3e-250, 2e-250, 1e-250],
        [1.0, 20.0, 190.0, 1140.0, 4845.0, 15504.0, 38760.0, 77520.0, 125970.0, 167960.0, 184756.0,
         167960.0, 125970.0, 77520.0, 38760.0, 15504.0, 4845.0, 1140.0, 190.0, 20.0, 4.0],
    ]
    for p in polys:
        lhp, axis, rhp = counts(fx(p))
        out["polynomials"].append({"desc": p, "lhp": lhp, "axis": axis, "rhp": rhp})

    # The default design's pid2z (designs/paper-robust.toml, seed 1).
    c_num = [62.44045508419392, 17.538796083826885, 484.07913270961075]
    c_den = [1.0, 52.00900335966363, 510.91883978324876, 0.0]
    m = 0.6 * (9.81 * 0.135)  # the f64 the arm's box computes: M·(g·l)·cos 0
    rng = random.Random(20261223)
    cases = [(64.6, 1e-6, 1e-5)]
    while len(cases) < 12:
        cases.append((rng.uniform(55.0, 75.0), 10 ** rng.uniform(-7, -5.5), 10 ** rng.uniform(-5.5, -4.5)))
    for w, zn, zd in cases:
        bn = [1.0, 2.0 * zn * w, w * w]
        bd = [1.0, 2.0 * zd * w, w * w]
        num = [float(v) for v in pmul(fx(c_num), fx(bn))]
        den = [float(v) for v in pmul(fx(c_den), fx(bd))]
        # The stiffness where the joint mode sits at w: ω2(k) = w (undamped arm).
        lo, hi = 10.0, 55.0
        for _ in range(80):
            k = 0.5 * (lo + hi)
            d = arm_den(k, m)
            mm = [float(x) for x in d]
            disc = (mm[2] ** 2 - 4 * mm[0] * mm[4]) ** 0.5
            w2 = ((mm[2] + disc) / (2 * mm[0])) ** 0.5
            if w2 < w:
                lo = k
            else:
                hi = k
        kc = 0.5 * (lo + hi)
        box = [kc - 0.02, kc + 0.02]
        pts = []
        for i in range(41):
            k = box[0] + (box[1] - box[0]) * i / 40
            chi = padd(pmul(fx(den), arm_den(k, m)), [F(v) * F(k) for v in num])
            _, axis, rhp = counts(chi)
            pts.append({"k": k, "rhp": rhp, "axis": axis})
        out["thin_band"].append({"w_rad_s": w, "zeta_num": zn, "zeta_den": zd, "num": num, "den": den,
                                 "k_box": box, "mass_kg": 0.6, "points": pts})
    path = __file__.rsplit("/", 1)[0] + "/exact_fixtures.json"
    with open(path, "w") as fh:
        json.dump(out, fh, indent=1)
    for c in out["thin_band"]:
        print(c["w_rad_s"], sum(p["rhp"] > 0 for p in c["points"]), "unstable points of", len(c["points"]))


if __name__ == "__main__":
    main()
