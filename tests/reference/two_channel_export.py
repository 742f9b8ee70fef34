#!/usr/bin/env python3
"""Independent step responses of a two-channel controller, for the C export
of `flexloop export --format c --ts` (tests/export_two_channel.rs).

Run:  python3 tests/reference/two_channel_export.py
Reads tests/reference/two_channel_export_result.json (a `flexloop design`
result of structure pid2-dual on the arm with both angles measured: the
control law u = C_r(s)*r - C_link(s)*qa - C_motor(s)*qm) and writes
tests/reference/two_channel_export_fixtures.json (deterministic, a few
seconds).

For each channel C (reference path C_r, link channel C_link, motor channel
C_motor), from its continuous coefficients alone:

  * the Tustin discretization by python-control, `control.c2d(C, Ts,
    'tustin')`, and its response to a unit step sampled at k*Ts, k = 0..N-1,
    by `control.forced_response`, checked against `scipy.signal.lfilter` on
    the same num/den in z (two routes, asserted to agree to 1e-11 of the
    peak);
  * the continuous channel's unit-step response at the same instants,
    `control.step_response` (every `CONTINUOUS_STRIDE`-th sample only).

The test feeds a unit step into one input of the generated `NAME_step(&st,
r, qa, qm)` with the others zero, so it sees +C_r, -C_link and -C_motor.
"""

import json
import os

import control
import numpy as np
import scipy
import scipy.signal

HERE = os.path.dirname(os.path.abspath(__file__))
RESULT = os.path.join(HERE, "two_channel_export_result.json")
OUT = os.path.join(HERE, "two_channel_export_fixtures.json")

# Sample time, s: below the Nyquist limit pi/3177 = 0.99 ms of the
# controller's filter pole; samples simulated; every how many samples the
# continuous response is stored.
TS = 5e-4
N = 800
CONTINUOUS_STRIDE = 8


def channels(result):
    c = result["controller"]
    return {
        "reference": c["reference"],
        "link": {"num": c["num"], "den": c["den"]},
        "motor": c["motor"],
    }


def main():
    with open(RESULT) as f:
        result = json.load(f)
    t = np.arange(N) * TS
    out = {
        "source": "two_channel_export_result.json",
        "generator": {
            "script": "tests/reference/two_channel_export.py",
            "python_control": control.__version__,
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
        "ts_s": TS,
        "samples": N,
        "continuous_stride": CONTINUOUS_STRIDE,
        "channels": {},
    }
    for name, tf in channels(result).items():
        c = control.tf(tf["num"], tf["den"])
        cd = control.c2d(c, TS, "tustin")
        y = np.asarray(control.forced_response(cd, T=t, U=np.ones(N)).outputs).reshape(-1)
        b, a = np.asarray(cd.num[0][0], float), np.asarray(cd.den[0][0], float)
        y2 = scipy.signal.lfilter(b, a, np.ones(N))
        peak = np.max(np.abs(y))
        assert np.max(np.abs(y - y2)) <= 1e-11 * peak, (name, np.max(np.abs(y - y2)) / peak)
        yc = np.asarray(control.step_response(c, T=t).outputs).reshape(-1)
        out["channels"][name] = {
            "num": tf["num"],
            "den": tf["den"],
            "tustin_num_z": [float(v) for v in b],
            "tustin_den_z": [float(v) for v in a],
            "tustin_step": [float(v) for v in y],
            "continuous_step": [float(v) for v in yc[::CONTINUOUS_STRIDE]],
        }
        print(f"{name:9s}: Tustin step peak {peak:.6g}, final {y[-1]:.6g}; continuous final {yc[-1]:.6g}")
    with open(OUT, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
