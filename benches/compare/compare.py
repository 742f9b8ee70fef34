#!/usr/bin/env python3
"""python-control + scipy side of the flexloop timing comparison.

Does the same work on the same loops as crates/design/benches/compare_python.rs:

1. `control.stability_margins(L, returnall=True)` and `control.step_info(T)`
   (T = L/(1+L)) on a 4th-, 8th-, 10th- and 12th-order loop (a PID with a
   first-order derivative filter times 1, 3, 4, 5 lightly damped modes), on the
   plant crate's 10th-order bench loop (four modes, zeta 0.01-0.05) and on the paper's arm
   (k = 31) with a PID2 controller, timed with timeit (best and median seconds per call).
2. The PID2 design C = (Kp + Ki/s + Kd s)/(s²/ωf² + 2ζ s/ωf + 1) by
   scipy.optimize.differential_evolution (seed 1, single worker), minimizing the
   worst-case 2 % settling time over k ∈ {31} and over {10, 20, 25, 31, 33, 55}
   with GM ≥ 20 dB and PM ≥ 40° as penalties from python-control's margins.
   The budget is capped (generations and wall time) so both designs finish in a
   few minutes.

Writes a JSON file (default benches/compare/python-results.json) that the
Rust side reads to print ratios; see benches/README.md. Not part of CI.
"""

import argparse
import json
import math
import platform
import statistics
import sys
import time
import timeit

import numpy as np
import scipy
import control as ct
from scipy.optimize import differential_evolution

# ---- the loops (identical definitions in compare_python.rs) -----------------
MODE_W = [2.0, 5.0, 11.0, 23.0, 47.0]  # rad/s
MODE_ZETA = 0.05
PID = dict(kp=0.2, ki=0.1, kd=0.01, tau=0.01)  # C = (Kd s² + Kp s + Ki)/(s (tau s + 1))
PAPER_K = [10.0, 20.0, 25.0, 31.0, 33.0, 55.0]
# PID2 for k = 31 found by `flexloop design --structure pid2` (k = 31 alone).
PID2_K31 = dict(kp=0.013871943516996152, ki=2.955570378225251, kd=0.12835291331983378,
                wf=41.451097430455235, zf=1.0543816202157892)


def mode_loop(order):
    """PID (2 poles) times (order-2)/2 modes ω²/(s² + 2ζω s + ω²)."""
    m = (order - 2) // 2
    num = np.array([PID["kd"], PID["kp"], PID["ki"]])
    den = np.array([PID["tau"], 1.0, 0.0])
    for w in MODE_W[:m]:
        num = np.polymul(num, [w * w])
        den = np.polymul(den, [1.0, 2.0 * MODE_ZETA * w, w * w])
    return ct.tf(num, den)


def arm(k, M=0.6, Ja=0.03, Jm=0.004, g=9.81, l=0.135):
    mgl = M * g * l
    return ct.tf([k], [Ja * Jm, 0.0, Ja * k + mgl * Jm + k * Jm, 0.0, mgl * k])


def light_tenth_order():
    """The plant crate's 10th-order bench loop (crates/plant/benches/margins.rs):
    2/(s(s + 1)) times modes at 20, 35, 60, 100 rad/s with zeta 0.02, 0.01, 0.03, 0.05."""
    den = np.array([1.0, 1.0, 0.0])
    for w, z in ((20.0, 0.02), (35.0, 0.01), (60.0, 0.03), (100.0, 0.05)):
        den = np.polymul(den, [1.0 / (w * w), 2.0 * z / w, 1.0])
    return ct.tf([2.0], den)


def pid2(kp, ki, kd, wf, zf):
    g = wf * wf
    return ct.tf([kd * g, kp * g, ki * g], [1.0, 2.0 * zf * wf, wf * wf, 0.0])


def loops():
    out = [(f"order{n}", mode_loop(n)) for n in (4, 8, 10, 12)]
    out.append(("light10", light_tenth_order()))
    out.append(("paper_pid2_k31", pid2(**PID2_K31) * arm(31.0)))
    return out


# ---- timing -------------------------------------------------------------------
def time_per_call(fn, repeat=15, min_time=0.1):
    """(best, median) seconds per call over `repeat` runs of at least `min_time` s.

    The best run is the figure compared: interference from other processes
    only ever adds time (timeit's documentation makes the same point), so the
    minimum is the reproducible one on a shared machine; the median is kept
    to show the spread.
    """
    t = timeit.Timer(fn)
    number, _ = t.autorange()
    number = max(1, int(number * min_time / 0.2))
    runs = [r / number for r in t.repeat(repeat=repeat, number=number)]
    return min(runs), statistics.median(runs)


def gm_pm_worst(L):
    """Worst distance of any phase-crossover gain margin from 0 dB, smallest |PM| (python-control)."""
    gm, pm, sm, wpc, wgc, wms = ct.stability_margins(L, returnall=True)
    gm = np.atleast_1d(gm)
    pm = np.atleast_1d(pm)
    gms = [abs(20 * math.log10(g)) for g in gm if np.isfinite(g) and g > 0]
    pms = [abs(p) for p in pm if np.isfinite(p)]
    return (min(gms) if gms else math.inf), (min(pms) if pms else math.inf)


# ---- design by differential evolution --------------------------------------------
LOG_BOUNDS = [(-4, 1), (-3, 2), (-4, 1), (0, 3), (math.log10(0.05), math.log10(2.0))]


def params(x):
    kp, ki, kd, wf, zf = (10.0 ** v for v in x)
    return dict(kp=kp, ki=ki, kd=kd, wf=wf, zf=zf)


def cost(x, ks):
    c = pid2(**params(x))
    worst = 0.0
    pen = 0.0
    for k in ks:
        L = c * arm(k)
        T = ct.feedback(L, 1)
        re = np.max(np.real(T.poles()))
        if re >= -1e-9:
            return 1e3 + 1e3 * max(re, 0.0)
        gm, pm = gm_pm_worst(L)
        pen += max(0.0, 20.0 - gm) / 20.0 + max(0.0, 40.0 - pm) / 40.0
        try:
            ts = ct.step_info(T)["SettlingTime"]
        except Exception:
            ts = math.inf
        if not np.isfinite(ts):
            ts = 1e2
        worst = max(worst, ts)
    return worst + (1e2 * (1.0 + pen) if pen > 0 else 0.0)


def design(ks, maxiter, budget_s, seed=1):
    t0 = time.perf_counter()
    evals = [0]

    def f(x):
        evals[0] += 1
        return cost(x, ks)

    def stop(xk, convergence=None):
        return time.perf_counter() - t0 > budget_s

    r = differential_evolution(f, LOG_BOUNDS, seed=seed, maxiter=maxiter, popsize=10, tol=1e-6,
                               polish=False, workers=1, updating="immediate", callback=stop)
    wall = time.perf_counter() - t0
    p = params(r.x)
    c = pid2(**p)
    worst_ts, gms, pms = 0.0, [], []
    for k in ks:
        L = c * arm(k)
        gm, pm = gm_pm_worst(L)
        gms.append(gm)
        pms.append(pm)
        worst_ts = max(worst_ts, ct.step_info(ct.feedback(L, 1))["SettlingTime"])
    return dict(ks=ks, wall_s=wall, evaluations=evals[0], generations=int(r.nit), cost=float(r.fun),
                params=p, worst_settling_s=float(worst_ts), worst_gm_db=float(min(gms)),
                worst_pm_deg=float(min(pms)),
                meets_margins=bool(min(gms) >= 20.0 and min(pms) >= 40.0))


def clean(v):
    """Strict JSON: non-finite floats (e.g. an infinite gain margin) become null."""
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [clean(x) for x in v]
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="benches/compare/python-results.json")
    ap.add_argument("--no-design", action="store_true", help="skip the differential-evolution designs")
    ap.add_argument("--budget", type=float, default=90.0, help="wall-time cap per design, s")
    ap.add_argument("--maxiter", type=int, default=60, help="DE generations cap per design")
    a = ap.parse_args()

    res = dict(python=platform.python_version(), control=ct.__version__, scipy=scipy.__version__,
               numpy=np.__version__, ops={}, ops_median={}, values={}, designs={})

    def timed(key, fn):
        res["ops"][key], res["ops_median"][key] = time_per_call(fn)
    for name, L in loops():
        T = ct.feedback(L, 1)
        gm, pm = gm_pm_worst(L)
        info = ct.step_info(T)
        res["values"][name] = dict(order=len(L.den[0][0]) - 1, worst_gm_db=gm, worst_pm_deg=pm,
                                   settling_s=info["SettlingTime"], overshoot_pct=info["Overshoot"])
        timed(f"margins/{name}", lambda: ct.stability_margins(L, returnall=True))
        timed(f"step_info/{name}", lambda: ct.step_info(T))
        print(f"{name:>16}: margins {1e3 * res['ops'][f'margins/{name}']:8.3f} ms  "
              f"step_info {1e3 * res['ops'][f'step_info/{name}']:8.3f} ms  "
              f"(GM {gm:.3f} dB, PM {pm:.3f}°, Ts {info['SettlingTime']:.4f} s)", flush=True)
    x31 = [math.log10(v) for v in PID2_K31.values()]
    timed("design_cost/k31", lambda: cost(x31, [31.0]))
    timed("design_cost/six_k", lambda: cost(x31, PAPER_K))
    print(f"DE cost function: k31 {1e3 * res['ops']['design_cost/k31']:.2f} ms, "
          f"six k {1e3 * res['ops']['design_cost/six_k']:.2f} ms per evaluation", flush=True)

    if a.no_design:
        # Keep the designs of the previous full run (they take minutes).
        try:
            with open(a.out) as f:
                res["designs"] = json.load(f).get("designs", {})
        except (OSError, ValueError):
            pass
    else:
        for label, ks in (("k31", [31.0]), ("six_k", PAPER_K)):
            d = design(ks, a.maxiter, a.budget)
            res["designs"][label] = d
            print(f"DE design {label}: {d['wall_s']:.1f} s, {d['evaluations']} evaluations, "
                  f"{d['generations']} generations, worst Ts {d['worst_settling_s']:.4f} s, "
                  f"GM {d['worst_gm_db']:.2f} dB, PM {d['worst_pm_deg']:.2f}°, params {d['params']}",
                  flush=True)
    with open(a.out, "w") as f:
        json.dump(clean(res), f, indent=2, allow_nan=False)
    print(f"written {a.out}")


if __name__ == "__main__":
    sys.exit(main())
