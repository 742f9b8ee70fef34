#!/usr/bin/env python3
"""Reference values for the ACC benchmark design (tests/acc_benchmark.rs).

Reads the committed result of `flexloop design designs/acc-benchmark.toml`
(tests/reference/acc_result.json: only its controller coefficients are used)
and, independently of flexloop, for stiffness values k on a grid over
[0.5, 2] of the plant x2/u = k/(s^2 (s^2 + 2k)) with the disturbance on
mass 2, x2/w = (s^2 + k)/(s^2 (s^2 + 2k)):

  * every gain and phase crossover of L = C*P (python-control
    stability_margins(returnall=True), crossings at frequencies below 1e-6
    rad/s or at a pole of L on the jw axis dropped: python-control reports
    the double pole of L at s = 0 and the plant's poles +-j sqrt(2k) as
    "phase crossovers"), each re-found as a root of a real polynomial in w
    (|N(jw)|^2 - |D(jw)|^2 for gain crossovers, Im(N(jw) conj D(jw)) with
    Re < 0 for phase crossovers) and asserted to agree to 1e-6;
  * the closed-loop poles (numpy roots of D_c D_p + N_c N_p);
  * the impulse responses of x2/w = P_w/(1 + L) and u/w = -C P_w/(1 + L)
    (python-control impulse_response, exact at the samples) on a grid of
    DT_S over HORIZON_S: the last sample with |x2| >= 0.1 (the settling time
    lies in [that, that + DT_S]) and max |u| over the samples.

Writes tests/reference/acc_fixtures.json.  Run from the repository root:
    python3 tests/reference/acc_benchmark.py
"""

import json
import os

import control as ct
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DT_S = 1e-3
HORIZON_S = 120.0
BAND = 0.1
K_GRID = [0.5 + 0.1 * i for i in range(16)]


def crossings(num, den):
    """Gain and phase crossovers of L = num/den as roots of polynomials in w."""
    n = np.poly1d(num)
    d = np.poly1d(den)

    def at_jw(p):
        # p(jw) = re(w) + j im(w) with real polynomials re, im in w.
        c = p.coeffs[::-1]
        re = np.poly1d([0.0])
        im = np.poly1d([0.0])
        for i, a in enumerate(c):
            term = np.poly1d([a] + [0.0] * i)
            r = i % 4
            if r == 0:
                re += term
            elif r == 1:
                im += term
            elif r == 2:
                re -= term
            else:
                im -= term
        return re, im

    nr, ni = at_jw(n)
    dr, di = at_jw(d)
    gain_poly = nr * nr + ni * ni - dr * dr - di * di
    phase_poly = ni * dr - nr * di  # Im(N conj D)
    real = lambda p: sorted(
        float(r.real) for r in np.roots(p.coeffs) if abs(r.imag) <= 1e-7 * max(1.0, abs(r)) and r.real > 1e-6
    )
    gcs = []
    for w in real(gain_poly):
        L = complex(np.polyval(num, 1j * w) / np.polyval(den, 1j * w))
        gcs.append(dict(freq_rad_s=w, phase_margin_deg=float(np.degrees(np.angle(L)) + 180.0)))
    pcs = []
    for w in real(phase_poly):
        L = complex(np.polyval(num, 1j * w) / np.polyval(den, 1j * w))
        if L.real < 0:
            pcs.append(dict(freq_rad_s=w, gain_margin_db=float(-20 * np.log10(abs(L)))))
    return gcs, pcs


def wrap180(x):
    y = (x + 180.0) % 360.0 - 180.0
    return 180.0 if y == -180.0 else y


def main():
    with open(os.path.join(HERE, "acc_result.json")) as f:
        r = json.load(f)
    cnum = [float(x) for x in r["controller"]["num"]]
    cden = [float(x) for x in r["controller"]["den"]]
    C = ct.tf(cnum, cden)
    t = np.arange(0.0, HORIZON_S + DT_S / 2, DT_S)
    out = []
    for k in K_GRID:
        pnum, pden, wnum = [k], [1.0, 0.0, 2 * k, 0.0, 0.0], [1.0, 0.0, k]
        lnum = np.polymul(cnum, pnum)
        lden = np.polymul(cden, pden)
        gcs, pcs = crossings(lnum, lden)
        # A pole of L on the jw axis (the plant's +-j sqrt(2k)) is not a
        # crossing: python-control and the polynomial roots may both report
        # one there (|L| = inf, a "gain margin" of about -290 dB).
        axis = [abs(p.imag) for p in np.roots(lden) if abs(p.real) <= 1e-9 * max(1.0, abs(p))]
        off_axis = lambda w: all(abs(w - a) > 1e-6 * w for a in axis)
        gcs = [g for g in gcs if off_axis(g["freq_rad_s"])]
        pcs = [p for p in pcs if off_axis(p["freq_rad_s"])]
        for g in gcs:
            g["phase_margin_deg"] = wrap180(g["phase_margin_deg"])
        # python-control's crossings, the s = 0 pseudo-crossings dropped.
        gm, pm, sm, wpc, wgc, wms = ct.stability_margins(ct.tf(lnum, lden), returnall=True)
        pc_gc = sorted(float(w) for w in np.atleast_1d(wgc) if w > 1e-6 and off_axis(w))
        pc_pc = sorted(float(w) for w in np.atleast_1d(wpc) if w > 1e-6 and off_axis(w))
        assert len(pc_gc) == len(gcs), (k, pc_gc, gcs)
        assert len(pc_pc) == len(pcs), (k, pc_pc, pcs)
        for w, g in zip(pc_gc, gcs):
            assert abs(w - g["freq_rad_s"]) <= 1e-6 * w, (k, w, g)
        for w, p in zip(pc_pc, pcs):
            assert abs(w - p["freq_rad_s"]) <= 1e-6 * w, (k, w, p)
        chi = np.polyadd(lden, lnum)
        poles = np.roots(chi)
        # x2/w = Pw Dc / chi (Pw's denominator is the plant's), u/w = -Nc Nw / chi.
        ty = ct.tf(np.polymul(wnum, cden), chi)
        tu = ct.tf(-np.polymul(cnum, wnum), chi)
        _, y = ct.impulse_response(ty, t)
        _, u = ct.impulse_response(tu, t)
        above = np.nonzero(np.abs(y) >= BAND)[0]
        assert above[-1] < len(t) - 1000, "horizon too short"
        out.append(
            dict(
                k=k,
                gain_crossovers=gcs,
                phase_crossovers=pcs,
                max_pole_real_part=float(max(poles.real)),
                settling_after_s=float(t[above[-1]]),
                peak_abs_u=float(np.max(np.abs(u))),
                peak_abs_x2=float(np.max(np.abs(y))),
            )
        )
    fixtures = dict(
        generator=dict(
            script="tests/reference/acc_benchmark.py",
            python_control=ct.__version__,
            numpy=np.__version__,
            dt_s=DT_S,
            horizon_s=HORIZON_S,
            band=BAND,
        ),
        controller=dict(num=cnum, den=cden),
        points=out,
    )
    with open(os.path.join(HERE, "acc_fixtures.json"), "w") as f:
        json.dump(fixtures, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
