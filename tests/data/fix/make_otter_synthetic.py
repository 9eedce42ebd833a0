#!/usr/bin/env python3
"""Writes otter-synthetic.csv and otter-synthetic-truth.csv: a synthetic stand-in for the
otter survey of the R package telemetr (78 fixes of 4 bearings from 4 stations), whose
data is shipped only as binary R data (.rda) and could not be read here.

Four bases along a river, one otter moving along it; each fix is 4 bearings, one from
each base, with a Gaussian error of 3 degrees, rounded to whole degrees as hand-held
receivers are read, and the troubles real telemetry has: now and then a wild bearing (a
reflection off the valley side), one back bearing (180 degrees off), one fix with the
otter in its holt beside a base (the likelihood peaks on that base), one far down the
valley beyond the end of the line of bases (nearly parallel bearings), and a few with a
base that took its bearing twice (5 bearings in the group).

Deterministic: Python's Mersenne Twister with a fixed seed; run it again and the files
come out byte for byte the same.
"""
import math
import random

rng = random.Random(19810501)
SIGMA = 3.0
# Bases on the river's north bank, OSGB-like metres (easting, northing).
BASES = [("A", 351200.0, 462750.0), ("B", 351950.0, 462900.0),
         ("C", 352800.0, 463050.0), ("D", 353500.0, 462900.0)]


def river(t):
    """A point on the river at parameter t in [0, 1]: it runs east below the bases."""
    x = 350900.0 + 3000.0 * t
    y = 462250.0 + 380.0 * math.sin(2.4 * t + 0.3)
    return x, y


def bearing(fx, fy, tx, ty):
    return math.degrees(math.atan2(tx - fx, ty - fy)) % 360.0


rows = []
truth = []
t = 0.15
for k in range(78):
    g = f"F{k + 1:02d}"
    kind = "normal"
    # The otter wanders up and down the river, with side trips onto the banks.
    t = min(0.98, max(0.02, t + rng.gauss(0.0, 0.06)))
    x, y = river(t)
    x += rng.gauss(0.0, 40.0)
    y += rng.gauss(0.0, 40.0)
    if k == 30:
        # In the holt 5 m from base B: the other bases point at B.
        kind = "holt at base B"
        x, y = BASES[1][1] + 3.0, BASES[1][2] - 4.0
    if k == 55:
        # Far down the valley, west beyond the line of bases: nearly parallel bearings.
        kind = "far down the valley"
        x, y = 342000.0, 461800.0
    truth.append((g, x, y, kind))
    for j, (name, bx, by) in enumerate(BASES):
        repeats = 2 if (k % 19 == 7 and j == 2) else 1
        for _ in range(repeats):
            b = bearing(bx, by, x, y) + rng.gauss(0.0, SIGMA)
            if k == 30 and name == "B":
                # A receiver beside the transmitter hears it from everywhere: this one
                # read a bearing up the valley side, away from the river.
                b = 20.0 + rng.gauss(0.0, 10.0)
            elif rng.random() < 0.04:
                b += rng.choice([-1, 1]) * rng.uniform(20.0, 80.0)
            if k == 12 and name == "D":
                b += 180.0
            rows.append(f"{g},{name},{bx:.0f},{by:.0f},{round(b) % 360}")

with open("otter-synthetic.csv", "w") as f:
    f.write("group,station,x,y,bearing\n")
    f.write("\n".join(rows) + "\n")
with open("otter-synthetic-truth.csv", "w") as f:
    f.write("group,x,y,kind\n")
    for g, x, y, kind in truth:
        f.write(f"{g},{x:.1f},{y:.1f},{kind}\n")
