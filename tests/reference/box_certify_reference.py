#!/usr/bin/env python3
"""Independent reference values for `flexloop certify` (design::box_certify).

Run:  python3 tests/reference/box_certify_reference.py
Writes tests/reference/box_certify_fixtures.json. Needs only mpmath (pure
Python); every root is computed by mpmath.polyroots at 40 significant digits,
never by flexloop.

Cases:
  * island: P(s; X, T) = s^4 + s^3 + c2 s^2 + c1 s + c0 with
      c1 = 10 + X + T, c2 = 20 + 2X + 2T, c0 = 100 + 20(X + T) + 2 X T + rho,
    multilinear in (X, T). Hand derivation: the Hurwitz determinant is
      D3 = c3 c2 c1 - c1^2 - c3^2 c0 = c1 (c2 - c1) - c0 = X^2 + T^2 - rho,
    and D2 = c2 - c1 = 10 + X + T > 0, c0 > 0 on the box [-2, 2]^2, so the
    closed loop is unstable exactly on the disk X^2 + T^2 < rho. With
    rho = 4e-6 the disk has radius 2e-3, while a 1000 x 1000 grid of the box
    has step 4/999 ~ 4e-3 and no grid point within 2.8e-3 of the centre:
    the grid misses the island. The script checks D3 against the roots at
    sample points, and the instability at the centre and the stability at
    the nearest grid point.
  * second_order: P(s; k, m) = s^2 + (k m - 0.5) s + (k - m + 1) on
    k, m in [0.2, 2]: stable iff k m > 0.5 and m < k + 1 (analytic). The
    unstable area fraction is integrated exactly.
  * kharitonov: interval quartics s^4 + [a3] s^3 + [a2] s^2 + [a1] s + [a0];
    the four Kharitonov polynomials decide the whole box (Kharitonov 1978).
  * fragile_arm: the flexible-joint arm (Table 1, eq. 6) under a PID with
    second-order filter whose lightly damped zeros sit at 4 rad/s: the
    stability boundary m_b(k) (gravity stiffness, N m/rad) found by bisection
    on the largest real part of the closed-loop roots.
"""
import json
import os

import mpmath as mp

mp.mp.dps = 40


def roots(desc):
    return mp.polyroots(desc, maxsteps=400, extraprec=200)


def max_re(desc):
    return max(r.real for r in roots(desc))


def pmul(a, b):
    r = [mp.mpf(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            r[i + j] += x * y
    return r


def padd(a, b):
    n = max(len(a), len(b))
    a = [mp.mpf(0)] * (n - len(a)) + list(a)
    b = [mp.mpf(0)] * (n - len(b)) + list(b)
    return [x + y for x, y in zip(a, b)]


out = {}

# ---------------------------------------------------------------- island
rho = mp.mpf("4e-6")


def island_poly(x, t):
    c1 = 10 + x + t
    c2 = 20 + 2 * x + 2 * t
    c0 = 100 + 20 * (x + t) + 2 * x * t + rho
    return [1, 1, c2, c1, c0]


# D3 = X^2 + T^2 - rho agrees with the roots' side at sample points.
for x, t in [(0, 0), (mp.mpf("0.0005"), 0), (mp.mpf("0.002"), mp.mpf("-0.001")), (1, 1), (-2, 2), (2, -2), (-2, -2)]:
    d3 = x * x + t * t - rho
    mr = max_re(island_poly(x, t))
    assert (d3 < 0) == (mr > 0), (x, t, d3, mr)
n = 1000
grid = [mp.mpf(-2) + 4 * mp.mpf(i) / (n - 1) for i in range(n)]
nearest = min(abs(g) for g in grid)
nearest_dist = mp.sqrt(2) * nearest
assert nearest_dist > mp.sqrt(rho)
out["island"] = {
    "box": [[-2.0, 2.0], [-2.0, 2.0]],
    "rho": float(rho),
    "centre": [0.0, 0.0],
    "radius": float(mp.sqrt(rho)),
    "grid_points_per_axis": n,
    "nearest_grid_point_distance": float(nearest_dist),
    "centre_max_real_part": float(max_re(island_poly(0, 0))),
    "nearest_grid_point_max_real_part": float(max_re(island_poly(nearest, nearest))),
}
assert out["island"]["centre_max_real_part"] > 0
assert out["island"]["nearest_grid_point_max_real_part"] < 0

# ---------------------------------------------------------- second order
lo, hi = mp.mpf("0.2"), mp.mpf(2)


def unstable_height(k):
    # m in [lo, hi] with k m < 0.5 or m > k + 1 (union of two intervals).
    a = min(max(mp.mpf("0.5") / k, lo), hi)  # [lo, a) unstable by the s-term
    b = min(max(k + 1, lo), hi)  # (b, hi] unstable by the constant term
    h = (a - lo) + (hi - b)
    overlap = max(mp.mpf(0), a - b)
    return h - overlap


area = mp.quad(unstable_height, [lo, mp.mpf("0.25"), (mp.sqrt(3) - 1) / 2, 1, hi])
frac = area / (hi - lo) ** 2
for k, m in [(0.3, 0.3), (0.5, 1.6), (1.5, 1.5), (1.0, 0.4), (0.25, 1.99)]:
    k, m = mp.mpf(k), mp.mpf(m)
    analytic_stable = k * m > 0.5 and m < k + 1
    assert analytic_stable == (max_re([1, k * m - mp.mpf("0.5"), k - m + 1]) < 0)
out["second_order"] = {"box": [[0.2, 2.0], [0.2, 2.0]], "unstable_area_fraction": float(frac)}

# ------------------------------------------------------------ kharitonov


def kharitonov(iv):
    # iv: ascending [(lo, hi)] for a0..an. The four polynomials (ascending)
    # follow the patterns (lo, lo, hi, hi), (hi, hi, lo, lo), (lo, hi, hi, lo), (hi, lo, lo, hi).
    pats = [("l", "l", "h", "h"), ("h", "h", "l", "l"), ("l", "h", "h", "l"), ("h", "l", "l", "h")]
    polys = []
    for p in pats:
        asc = [iv[i][0] if p[i % 4] == "l" else iv[i][1] for i in range(len(iv))]
        polys.append(list(reversed(asc)))
    return polys


cases = []
for name, iv_desc in [
    # s^4 + [a3] s^3 + [a2] s^2 + [a1] s + [a0], descending intervals, lead fixed 1.
    ("robust", [(1, 1), (4, 5), (8, 10), (6, 8), (1, 3)]),
    ("one_kharitonov_unstable", [(1, 1), (1, 4), (3, 6), (2, 6), (1, 4)]),
]:
    iv_asc = [tuple(mp.mpf(v) for v in t) for t in reversed(iv_desc)]
    polys = kharitonov(iv_asc)
    mrs = [float(max_re(p)) for p in polys]
    cases.append({
        "name": name,
        "intervals_descending": [list(map(float, t)) for t in iv_desc],
        "kharitonov_polynomials_descending": [[float(c) for c in p] for p in polys],
        "kharitonov_max_real_parts": mrs,
        "box_stable": all(v < 0 for v in mrs),
    })
assert cases[0]["box_stable"] and not cases[1]["box_stable"]
out["kharitonov"] = cases

# ----------------------------------------------------------- fragile arm
Ja, Jm, g, l = mp.mpf("0.03"), mp.mpf("0.004"), mp.mpf("9.81"), mp.mpf("0.135")
nc = [mp.mpf(x) for x in ["64.806", "0.5184", "1036.9"]]
dc = [mp.mpf(1), mp.mpf("53.38268903453526"), mp.mpf("439.9552247915491"), mp.mpf(0)]


def arm_poly(k, m):
    dg = [Ja * Jm, 0, Ja * k + m * Jm + k * Jm, 0, m * k]
    return padd(pmul(dc, dg), [k * x for x in nc])


boundary = []
for k in [10, 20, 32.5, 45, 55]:
    k = mp.mpf(k)
    a, b = mp.mpf("0.4"), mp.mpf("0.7")
    assert max_re(arm_poly(k, a)) > 0 and max_re(arm_poly(k, b)) < 0
    for _ in range(60):
        mid = (a + b) / 2
        if max_re(arm_poly(k, mid)) > 0:
            a = mid
        else:
            b = mid
    boundary.append([float(k), float((a + b) / 2)])
out["fragile_arm"] = {
    "controller_num": [64.806, 0.5184, 1036.9],
    "controller_den": [1.0, 53.38268903453526, 439.9552247915491, 0.0],
    "box_k": [10.0, 55.0],
    "box_mass_kg": [0.3, 1.2],
    "boundary_k_m": boundary,
    "note": "closed loop unstable for gravity stiffness m < m_b(k), stable above (checked at the bracket ends)",
}

path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "box_certify_fixtures.json")
with open(path, "w") as f:
    json.dump(out, f, indent=1)
    f.write("\n")
print("wrote", path)
