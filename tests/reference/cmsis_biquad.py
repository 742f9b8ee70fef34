#!/usr/bin/env python3
"""CMSIS-DSP reference for flexloop's fixed-point cascades (export::fixed).

Run:    python3 tests/reference/cmsis_biquad.py
Needs:  numpy, and the CMSIS-DSP Python wrapper (a binary wheel; the kernels
        are CMSIS's generic C path):
            pip install --only-binary=:all: --no-deps cmsisdsp==1.10.1
Writes: tests/reference/cmsis_fixtures.json (overwritten; deterministic, no
        random numbers) and prints one summary line per cascade. ~1 s.

For four hand-written cascades (Ts = 1 ms) the script quantizes the sections
to q15 and q31 with the scaling rule of export::fixed, written here from its
description (not from the Rust):

  * grid: 0, N = 2000 points (pi/Ts)*10**(-6*(1 - i/(N-1))), i = 0..N-1, and
    the angle/Ts of every section's complex pole pair;
  * P_k = max over the grid of |H_1...H_k(e^{jwTs})| (here: direct evaluation
    of b(z^-1)/a(z^-1) with numpy); from the first section with a pole of
    magnitude >= 1 on, P_k = unbounded_peak/U instead;
  * e_k = smallest integer with 2**e_k >= margin*P_k, e_0 = 0; section k's
    numerator times 2**(e_{k-1} - e_k); full scale S_k = U*2**e_k;
  * CMSIS coefficients b0, b1, b2, A1 = -a1, A2 = -a2; postShift = smallest
    s >= 0 with every round(c*2**(F-s)) in [-2**F, 2**F - 1], F = 15 or 31,
    rounding to nearest with ties away from zero;
  * input integers round(u/U*2**F), same rounding, saturated to the word.

It then runs CMSIS's arm_biquad_cascade_df1_q15/_q31 on those integers and
arm_biquad_cascade_df1_f32 on the unscaled sections (CMSIS signs) and on the
input as float32, and stores everything. One cascade (the PI) integrates a
step past its full scale: q15 saturates, q31 wraps. Every input also has a
burst at 1.5*U, which the input quantization saturates.

f64 values are stored twice: readable, and as their IEEE-754 bit patterns
(`*_bits`, unsigned 64-bit integers) so the Rust test reads them exactly.
"""

import json
import math
import platform
import re
import struct
import sys
import time
from pathlib import Path

import numpy as np
import cmsisdsp as dsp

TS = 1e-3
N_GRID = 2000
DECADES = 6.0
N_SAMPLES = 400


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def round_half_away(x):
    a = abs(x)
    r = math.floor(a)
    if a - r >= 0.5:
        r += 1
    return int(r) if x >= 0 else -int(r)


# ---------------------------------------------------------------- cascades
# Sections (b, a) with H(z) = (b0 + b1 z^-1 + b2 z^-2)/(1 + a1 z^-1 + a2 z^-2),
# executed in order. Literals written by hand (the comments say what they are).
CASES = [
    {
        "name": "pole_pair_near_one",
        "description": "lead-lag (zero 0.95, pole 0.9, gain 0.2), then a resonant pair "
        "0.9994*e^{+-j0.01} (6e-4 from the unit circle, 10 rad/s) with zeros 0.99*e^{+-j0.015}",
        "sections": [
            ([0.2, -0.19, 0.0], [1.0, -0.9, 0.0]),
            # a1 = -2*0.9994*cos(0.01), a2 = 0.9994**2; b = 0.01*[1, -2*0.99*cos(0.015), 0.99**2]
            ([0.01, -0.0197977725418, 0.009801], [1.0, -1.99870006083, 0.99880036]),
        ],
        "scaling": {"input_full_scale": 1.0, "margin": 2.0, "unbounded_peak": None},
    },
    {
        "name": "pi_integrator",
        "description": "PI by Tustin, Kp = 2, Ki = 40 /s: [2.02, -1.98]/(1 - z^-1); "
        "the step integrates past the full scale 8 (unbounded peak 4, margin 2)",
        "sections": [([2.02, -1.98, 0.0], [1.0, -1.0, 0.0])],
        "scaling": {"input_full_scale": 1.0, "margin": 2.0, "unbounded_peak": 4.0},
    },
    {
        "name": "lead",
        "description": "first-order lead 3*(1 - 0.99 z^-1)/(1 - 0.8 z^-1): DC gain 0.15, "
        "Nyquist gain 3.317; input full scale 0.5",
        "sections": [([3.0, -2.97, 0.0], [1.0, -0.8, 0.0])],
        "scaling": {"input_full_scale": 0.5, "margin": 1.5, "unbounded_peak": None},
    },
    {
        "name": "pid_three",
        "description": "lead (zero 0.95, pole 0.5, gain 4), a damped pair 0.998*e^{+-j0.05} with "
        "zeros 0.97*e^{+-j0.04}, then the Tustin integrator Ts/2*(1 + z^-1)/(1 - z^-1)",
        "sections": [
            ([4.0, -3.8, 0.0], [1.0, -0.5, 0.0]),
            # a1 = -2*0.998*cos(0.05), a2 = 0.998**2; b = 0.05*[1, -2*0.97*cos(0.04), 0.97**2]
            ([0.05, -0.0969224103, 0.047045], [1.0, -1.99350552, 0.996004]),
            ([0.0005, 0.0005, 0.0], [1.0, -1.0, 0.0]),
        ],
        "scaling": {"input_full_scale": 2.0, "margin": 2.0, "unbounded_peak": 10.0},
    },
]


def input_signal(full_scale):
    """A step of 0.6*U at sample 10, a sine of 0.35*U (period 37 samples), and
    a burst of 1.5*U at samples 300..304 (saturated by the quantization)."""
    u = []
    for n in range(N_SAMPLES):
        v = (0.6 if n >= 10 else 0.0) + 0.35 * math.sin(2.0 * math.pi * n / 37.0)
        if 300 <= n < 305:
            v = 1.5
        u.append(v * full_scale)
    return u


# ---------------------------------------------------------------- the rule
def grid(sections):
    nyq = math.pi / TS
    g = [0.0] + [nyq * 10.0 ** (-DECADES * (1.0 - i / (N_GRID - 1))) for i in range(N_GRID)]
    for _, a in sections:
        disc = a[1] * a[1] - 4.0 * a[2]
        if disc < 0.0:
            g.append(math.atan2(math.sqrt(-disc) / 2.0, -a[1] / 2.0) / TS)
    return sorted(g)


def exponent(x):
    """Smallest integer e with 2**e >= x."""
    m, e = math.frexp(x)  # x = m * 2**e, 0.5 <= m < 1
    return e - 1 if m == 0.5 else e


def scale(sections, sc):
    u_fs, margin, unb = sc["input_full_scale"], sc["margin"], sc["unbounded_peak"]
    zi = np.exp(-1j * np.array(grid(sections)) * TS)
    cum = np.ones_like(zi)
    unbounded = False
    exps, peaks, scaled = [], [], []
    prev = 0
    for b, a in sections:
        if np.max(np.abs(np.roots(a))) >= 1.0 - 1e-9:
            unbounded = True
        if unbounded:
            assert unb is not None
            p_rel = unb / u_fs
        else:
            cum = cum * (b[0] + b[1] * zi + b[2] * zi**2) / (a[0] + a[1] * zi + a[2] * zi**2)
            p_rel = float(np.max(np.abs(cum)))
        x = margin * p_rel
        # keep a grid peak away from ties of the exponent (the Rust evaluates
        # it differently; a stated unbounded peak is exact on both sides)
        frac = math.frexp(x)[0]
        assert unbounded or (abs(frac - 0.5) > 1e-6 and abs(frac - 1.0) > 1e-6), (b, a, x)
        e = exponent(x)
        g = math.ldexp(1.0, prev - e)
        scaled.append([b[0] * g, b[1] * g, b[2] * g, -a[1], -a[2]])
        exps.append(e)
        peaks.append(p_rel * u_fs)
        prev = e
    return exps, peaks, scaled


def quantize(scaled, frac_bits):
    lo, hi = -(2**frac_bits), 2**frac_bits - 1
    for s in range(frac_bits + 1):
        ints = [[round_half_away(math.ldexp(c, frac_bits - s)) for c in st] for st in scaled]
        if all(lo <= v <= hi for st in ints for v in st):
            return s, ints
    raise ValueError("no postShift")


def quantize_input(u, u_fs, frac_bits):
    lo, hi = -(2**frac_bits), 2**frac_bits - 1
    return [min(max(round_half_away(v / u_fs * 2.0**frac_bits), lo), hi) for v in u]


# ---------------------------------------------------------------- CMSIS runs
def run_q15(ints, post_shift, x):
    n = len(ints)
    c = np.array([v for st in ints for v in (st[0], 0, st[1], st[2], st[3], st[4])], dtype=np.int16)
    s = dsp.arm_biquad_casd_df1_inst_q15()
    dsp.arm_biquad_cascade_df1_init_q15(s, n, c, np.zeros(4 * n, dtype=np.int16), post_shift)
    return c, dsp.arm_biquad_cascade_df1_q15(s, np.array(x, dtype=np.int16))


def run_q31(ints, post_shift, x):
    n = len(ints)
    c = np.array([v for st in ints for v in st], dtype=np.int32)
    s = dsp.arm_biquad_casd_df1_inst_q31()
    dsp.arm_biquad_cascade_df1_init_q31(s, n, c, np.zeros(4 * n, dtype=np.int32), post_shift)
    return c, dsp.arm_biquad_cascade_df1_q31(s, np.array(x, dtype=np.int32))


def run_f32(sections, u):
    n = len(sections)
    c = np.array([v for b, a in sections for v in (b[0], b[1], b[2], -a[1], -a[2])], dtype=np.float32)
    s = dsp.arm_biquad_casd_df1_inst_f32()
    dsp.arm_biquad_cascade_df1_init_f32(s, n, c, np.zeros(4 * n, dtype=np.float32))
    x = np.array(u, dtype=np.float32)
    return c, x, dsp.arm_biquad_cascade_df1_f32(s, x)


def run_f64(sections, u):
    """Plain double-precision DF1 of the unscaled cascade, for the summary."""
    y = list(u)
    for b, a in sections:
        x1 = x2 = y1 = y2 = 0.0
        out = []
        for x in y:
            v = b[0] * x + b[1] * x1 + b[2] * x2 - a[1] * y1 - a[2] * y2
            x2, x1, y2, y1 = x1, x, y1, v
            out.append(v)
        y = out
    return y


def main():
    t0 = time.time()
    cases = []
    for case in CASES:
        secs, sc = case["sections"], case["scaling"]
        u = input_signal(sc["input_full_scale"])
        exps, peaks, scaled = scale(secs, sc)
        scales = [sc["input_full_scale"] * 2.0**e for e in exps]
        out = {
            "name": case["name"],
            "description": case["description"],
            "ts_s": TS,
            "sections": [
                {"b": list(b), "a": list(a), "b_bits": [bits(v) for v in b], "a_bits": [bits(v) for v in a]}
                for b, a in secs
            ],
            "scaling": sc,
            "input_u": u,
            "input_u_bits": [bits(v) for v in u],
            "exponents": exps,
            "section_scales": scales,
            "section_peaks": peaks,
        }
        y64 = run_f64(secs, [min(max(v, -sc["input_full_scale"]), sc["input_full_scale"]) for v in u])
        summary = [case["name"]]
        for word, frac, runner in [("q15", 15, run_q15), ("q31", 31, run_q31)]:
            ps, ints = quantize(scaled, frac)
            x = quantize_input(u, sc["input_full_scale"], frac)
            c, y = runner(ints, ps, x)
            yv = [int(v) for v in y]
            lim = 2**frac
            out[word] = {
                "post_shift": ps,
                "coeffs": [int(v) for v in c],
                "input": x,
                "output": yv,
                "saturated_samples": sum(1 for v in yv if v in (lim - 1, -lim)),
            }
            yp = [v / lim * scales[-1] for v in yv]
            dev = max(abs(p - q) for p, q in zip(yp[:150], y64[:150]))
            summary.append(f"{word}: postShift {ps}, |dev| over 150 samples {dev:.2e}")
        c, x, y = run_f32(secs, u)
        out["f32"] = {"coeffs": [float(v) for v in c], "input": [float(v) for v in x], "output": [float(v) for v in y]}
        if case["name"] == "pi_integrator":
            q15, q31 = out["q15"]["output"], out["q31"]["output"]
            assert out["q15"]["saturated_samples"] > 10, "the PI must saturate in q15"
            assert any(a > 2**30 and b < 0 for a, b in zip(q31, q31[1:])), "the PI must wrap in q31"
            summary.append(f"q15 saturated {out['q15']['saturated_samples']} samples, q31 wraps")
        print("; ".join(summary))
        cases.append(out)
    doc = {
        "generator": {
            "script": "tests/reference/cmsis_biquad.py",
            "cmsisdsp_version": getattr(dsp, "__version__", "1.10.1"),
            "numpy_version": np.__version__,
            "python_version": platform.python_version(),
            "rule": __doc__.split("It then runs")[0].split("(not from the Rust):")[1].strip(),
        },
        "cases": cases,
    }
    path = Path(__file__).with_name("cmsis_fixtures.json")
    text = json.dumps(doc, indent=1)
    # one line per list of numbers
    text = re.sub(r"\[([-+0-9.e,\s]+)\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text)
    path.write_text(text + "\n")
    print(f"wrote {path} in {time.time() - t0:.2f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
