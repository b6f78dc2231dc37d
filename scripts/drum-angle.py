#!/usr/bin/env python3
"""Dynamic angle of repose of a drum's bed from jostle's extended XYZ
trajectory (`jostle run … --save-every K --out drum.xyz`), standard
library only: per frame, the principal axis of the spheres' (x, y)
positions — the long axis of the bed's cross-section, which lies along
its free surface for a drum about half full or less — and its angle to
the horizontal; the mean over the frames from the SKIP-th on, their
spread, and the standard error of the mean.

    python3 scripts/drum-angle.py drum.xyz [SKIP]
"""
import math, sys

def frames(path):
    with open(path) as f:
        while True:
            head = f.readline()
            if not head:
                return
            n = int(head)
            comment = f.readline()
            rows = [f.readline().split() for _ in range(n)]
            yield comment, rows

def angle(rows):
    xs = [float(r[2]) for r in rows]
    ys = [float(r[3]) for r in rows]
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs) / n
    syy = sum((y - my) ** 2 for y in ys) / n
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / n
    # Major axis direction.
    th = 0.5 * math.atan2(2 * sxy, sxx - syy)
    return math.degrees(th)

path = sys.argv[1]
skip = int(sys.argv[2]) if len(sys.argv) > 2 else 0
a = [angle(rows) for k, (_, rows) in enumerate(frames(path)) if k >= skip]
m = sum(a) / len(a)
sd = (sum((x - m) ** 2 for x in a) / len(a)) ** 0.5
se = sd / len(a) ** 0.5
print(f"{path}: {len(a)} frames, angle {m:.2f}°, spread {sd:.2f}° (sd), standard error {se:.2f}°")
