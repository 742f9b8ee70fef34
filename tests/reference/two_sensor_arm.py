#!/usr/bin/env python3
"""Reference for design::family's two-sensor arm test
(`the_arm_with_a_motor_encoder_has_the_collocated_second_path`).

The Table 1 arm (Ja = 0.03, Jm = 0.004 kg m^2, l = 0.135 m, g = 9.81, no
damping) with both angles measured, under C_link = 2 N m/rad on the link
angle and C_motor = 0.5 s/(0.01 s + 1) on the motor angle; the loop broken
at the plant input, built by hand:
    L = C_link * k/D + C_motor * (Ja s^2 + m + k)/D,
    D = Ja Jm s^4 + (Ja k + m Jm + k Jm) s^2 + m k,  m = M g l.
Over a 10 x 10 grid of k in [10, 55] N m/rad and M in [0.3, 1.2] kg:
closed-loop stability (poles of feedback(L, 1)), and the smallest |GM| (dB)
and |PM| (deg) over every crossing (python-control stability_margins with
returnall=True; phase crossovers at w < 1e-6 rad/s dropped). Prints them:
    python3 tests/reference/two_sensor_arm.py
Output with python-control 0.10.2: stable everywhere, GM 13.9794 dB, PM 32.2308 deg.
"""

import control as ct
import numpy as np

JA, JM, G, L_M = 0.03, 0.004, 9.81, 0.135
C_LINK = ct.tf([2.0], [1.0])
C_MOTOR = ct.tf([0.5, 0.0], [0.01, 1.0])

gms, pms, unstable = [], [], 0
for k in np.linspace(10.0, 55.0, 10):
    for mass in np.linspace(0.3, 1.2, 10):
        m = mass * G * L_M
        den = [JA * JM, 0.0, JA * k + m * JM + k * JM, 0.0, m * k]
        loop = ct.minreal(C_LINK * ct.tf([k], den) + C_MOTOR * ct.tf([JA, 0.0, m + k], den), verbose=False)
        gm, pm, _, wpc, _, _ = ct.stability_margins(loop, returnall=True)
        gm_db = [abs(20 * np.log10(x)) for x, w in zip(np.atleast_1d(gm), np.atleast_1d(wpc)) if w > 1e-6]
        gms.append(min(gm_db) if gm_db else np.inf)
        pms.append(min(abs(x) for x in np.atleast_1d(pm)))
        unstable += int(any(np.real(ct.poles(ct.feedback(loop, 1))) >= 0))
print(f"unstable points: {unstable}; GM {min(gms):.4f} dB; PM {min(pms):.4f} deg")
