#!/usr/bin/env python3
"""Steady T_f isotherm of a column of slabs with the local conductivities `frostdem stats` prints.

Usage (docs/validation.md §2):
    frostdem stats [--contact-radius RULE] target/default-packing.json | python3 docs/figures/steady_front.py

In the steady state the heat flow is the same at every height, so
T(z) = T_b + (T_t - T_b) R(z)/R(L), R(z) = integral of dz/k from the sample's bottom face.
The sample is the paper's: between the plates at z = 0.01 and 0.16 m, warm end +1 degC, cold ends
-5/-7/-10 degC, T_f = -0.6 degC. Heights are printed above the sample's bottom face [m].
"""
import re
import sys

Z_BOTTOM, Z_TOP, T_WARM, T_F = 0.01, 0.16, 1.0, -0.6

slabs, inside = [], False
for line in sys.stdin:
    if "local_conductivity" in line:
        inside = True
        continue
    if inside:
        m = re.match(r"z ([\d.]+)\u2013([\d.]+) m\s+([\d.]+)\s*$", line.strip())
        if m:
            a, b, k = map(float, m.groups())
            if a >= Z_BOTTOM - 1e-9 and b <= Z_TOP + 1e-9:
                slabs.append((a, b, k))
        elif line.startswith("min/mean"):
            break
if not slabs:
    sys.exit("no local_conductivity profile on stdin")
res = [0.0]
for a, b, k in slabs:
    res.append(res[-1] + (b - a) / k)
fronts = []
for cold in (-5.0, -7.0, -10.0):
    target = (T_F - T_WARM) / (cold - T_WARM) * res[-1]
    for i, (a, b, k) in enumerate(slabs):
        if res[i + 1] >= target:
            fronts.append(a + (target - res[i]) * k - Z_BOTTOM)
            break
print("slab conductivity %.3f (bottom) to %.3f (top) W/(m K); series mean %.3f" % (
    slabs[0][2], slabs[-1][2], (Z_TOP - Z_BOTTOM) / res[-1]))
print("steady front at -5/-7/-10 degC: %s m" % " / ".join("%.4f" % f for f in fronts))
