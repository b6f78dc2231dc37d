#!/usr/bin/env python3
"""Silo discharge against Beverloo's law (issue #32), with jostle and the
standard library only.

A flat-bottomed silo (radius 45 mm) of glass beads (radius 1.5 mm) is
settled once on a closed floor, then discharged through a circular orifice
in a meshed floor for each of five diameters D (D/d = 5, 6, 8, 10, 12),
every bead that falls out put back in at rest above the bed, so the fill
height stays and the flow is steady. Per orifice the discharge rate is the
slope of the mass that has left against time after the flow has set in;
the bulk density is the settled bed's. The rates are fitted to

    W = C · ρ_b · √g · (D − k·d)^(5/2)

(least squares over k, C closed-form for each k), and the fit's R² given.
Then the fill-height check (Janssen): at D/d = 8 the bed cut to 2.5 D
(+ 1 cm) above the floor against the full one.

    python3 scripts/beverloo.py [--jostle PATH] [--work DIR] [--out results/beverloo]

writes OUT.csv (one row per orifice, measured and fitted), OUT-fit.csv
(the fitted curve, for the plot), OUT.md (the table, the fit, the run's
settings), and OUT.png / OUT.svg through `jostle bench plot`. It runs seven
jostle runs of up to 28,000 beads: about 30 minutes on two cores. Runs whose
output is in the work folder already are not run again.
"""
import argparse
import csv
import math
import pathlib
import random
import subprocess
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from meshes import annulus, write_obj  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent

R_SILO = 0.045          # m
FLOOR = 0.01            # the floor's height, m
R_BEAD = 0.0015         # m
D_BEAD = 2 * R_BEAD
DENSITY = 2500.0        # kg/m³
DT = 2.5e-5             # s
G = 9.81
ORIFICES = [5, 6, 8, 10, 12]   # D/d
JANSSEN = 8                    # D/d of the fill-height check
SETTLE = 0.3            # s
DISCHARGE = 0.45        # s
SET_IN = 0.12           # s: the rate is fitted after this
LOOK = 80               # steps between looks at the outlet (2 ms)

MODEL = f"""
[model]
response = "dem"
normal = "hertz"
tangential = "history"
damping_form = "ratio"
dt = {DT}

[material]
density = {DENSITY}
youngs = 5e6
poisson = 0.3
friction = 0.5
rolling_friction = 0.05
restitution_coeff = 0.5

[boundaries]
ground = 0.0

[[walls]]
name = "silo"
shape = "cylinder"
centre = [0.0, 0.0, 0.0]
axis = [0.0, 1.0, 0.0]
radius = {R_SILO}
span = [0.0, 0.4]
caps = false
"""


def packing(seed=1):
    """A loose jittered lattice in the silo, 2.1 radii apart, 147 mm tall."""
    rng = random.Random(seed)
    s = 2.1 * R_BEAD
    rows = []
    y = FLOOR + R_BEAD + 5e-4
    while y < FLOOR + 0.147:
        n = int((R_SILO - R_BEAD) / s) + 1
        for i in range(-n, n + 1):
            for k in range(-n, n + 1):
                x, z = i * s, k * s
                if math.hypot(x, z) < R_SILO - R_BEAD - 5e-4:
                    j = lambda: rng.uniform(-0.02, 0.02) * R_BEAD
                    rows.append((x + j(), y + j(), z + j()))
        y += s
    return rows


def run(jostle, work, args):
    print("beverloo: jostle " + " ".join(args), flush=True)
    subprocess.run([jostle, *args], cwd=work, check=True)


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def slope(ts, ms):
    n = len(ts)
    mt, mm = sum(ts) / n, sum(ms) / n
    return sum((t - mt) * (m - mm) for t, m in zip(ts, ms)) / sum((t - mt) ** 2 for t in ts)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--jostle", default=str(ROOT / "target" / "release" / "jostle"))
    p.add_argument("--work", default="beverloo-work")
    p.add_argument("--out", default=str(ROOT / "results" / "beverloo"))
    a = p.parse_args()
    work = pathlib.Path(a.work).resolve()
    work.mkdir(parents=True, exist_ok=True)
    jostle = str(pathlib.Path(a.jostle).resolve())

    # The settled bed, on a closed floor.
    beads = packing()
    with open(work / "loose.csv", "w") as f:
        f.write("x,y,z,r\n")
        for x, y, z in beads:
            f.write(f"{x:.7g},{y:.7g},{z:.7g},{R_BEAD}\n")
    (work / "settle.toml").write_text(
        MODEL + f"""
[[walls]]
name = "floor"
shape = "plane"
point = [0.0, {FLOOR}, 0.0]
normal = [0.0, 1.0, 0.0]
"""
    )
    settled = work / "settled.csv"
    if not settled.exists():
        run(jostle, work, ["run", "settle.toml", "-e", "cpu-grid", "--init", "loose.csv",
                           "-s", str(round(SETTLE / DT)), "--out", "settled.csv", "-q"])
    bed = [(float(r["x"]), float(r["y"]), float(r["z"])) for r in read_csv(settled)]
    top = sorted(y for _, y, _ in bed)[int(0.99 * len(bed))]
    # Bulk density over the middle of the bed (clear of floor and surface).
    lo, hi = FLOOR + 0.01, top - 0.01
    inside = sum(1 for _, y, _ in bed if lo < y < hi)
    mass = DENSITY * 4 / 3 * math.pi * R_BEAD ** 3
    rho_b = inside * mass / (math.pi * R_SILO ** 2 * (hi - lo))
    print(f"beverloo: {len(bed)} beads, bed top {top * 1e3:.1f} mm, bulk density {rho_b:.1f} kg/m³")

    def discharge(ratio, name, init, fill_top):
        """The steady rate through an orifice of D/d = `ratio` from the bed
        `init` whose top is at `fill_top`, kept there by re-insertion."""
        d_o = ratio * D_BEAD
        v, fc = annulus(d_o / 2, R_SILO + 0.003, 96)
        write_obj(work / f"D{ratio}.obj", v, fc, f"a silo floor with a {d_o * 1e3:.0f} mm orifice")
        (work / f"{name}.toml").write_text(
            MODEL + f"""
[[walls]]
name = "floor"
shape = "mesh"
file = "D{ratio}.obj"
translate = [0.0, {FLOOR}, 0.0]

[[outlets]]
name = "orifice"
shape = "block"
lo = [-0.1, -0.1, -0.1]
hi = [0.1, {FLOOR - 0.004}, 0.1]
reinsert = {{ lo = [-0.03, {fill_top + 0.004}, -0.03], hi = [0.03, {fill_top + 0.024}, 0.03] }}
"""
        )
        log = work / f"{name}-out.csv"
        if not log.exists():
            run(jostle, work, ["run", f"{name}.toml", "-e", "cpu-grid", "--init", init,
                               "-s", str(round(DISCHARGE / DT)), "--outlet-every", str(LOOK),
                               "--outlet-log", log.name, "--out", f"{name}-end.csv", "-q"])
        rows = read_csv(log)
        ts, ms, total = [], [], 0.0
        for r in rows:
            total += float(r["mass"])
            if float(r["time"]) >= SET_IN:
                ts.append(float(r["time"]))
                ms.append(total)
        w = slope(ts, ms)
        back = sum(int(r["reinserted"]) for r in rows)
        gone = sum(int(r["removed"]) for r in rows)
        print(f"beverloo: {name}: {w:.4e} kg/s ({gone} left, {back} put back)")
        return d_o, w, gone, back

    rates = []
    for ratio in ORIFICES:
        d_o, w, gone, back = discharge(ratio, f"D{ratio}", "settled.csv", top)
        rates.append((ratio, d_o, w, gone, back))

    # Janssen: the rate does not depend on the fill height above about
    # 2.5 D. The bed cut to 2.5 D + 1 cm above the floor, D/d = 8.
    ratio = JANSSEN
    low_top = FLOOR + 2.5 * ratio * D_BEAD + 0.01
    with open(work / "settled-low.csv", "w") as f:
        f.write("x,y,z,r\n")
        for x, y, z in bed:
            if y < low_top:
                f.write(f"{x:.7g},{y:.7g},{z:.7g},{R_BEAD}\n")
    _, w_low, _, _ = discharge(ratio, f"D{ratio}-low", "settled-low.csv", low_top)
    w_full = next(w for r, _, w, _, _ in rates if r == ratio)
    janssen = w_low / w_full - 1
    print(f"beverloo: fill {(low_top - FLOOR) * 1e3:.0f} mm against {(top - FLOOR) * 1e3:.0f} mm: "
          f"{janssen * 100:+.1f} %")

    # Fit C and k: for each k the least-squares C, the k of least residual.
    def f(d_o, k):
        return rho_b * math.sqrt(G) * max(d_o - k * D_BEAD, 0.0) ** 2.5

    best = None
    for i in range(0, 3001):
        k = i * 1e-3
        fs = [f(d_o, k) for _, d_o, _, _, _ in rates]
        c = sum(w * fi for (_, _, w, _, _), fi in zip(rates, fs)) / sum(fi * fi for fi in fs)
        ssr = sum((w - c * fi) ** 2 for (_, _, w, _, _), fi in zip(rates, fs))
        if best is None or ssr < best[0]:
            best = (ssr, k, c)
    ssr, k, c = best
    mean = sum(w for _, _, w, _, _ in rates) / len(rates)
    r2 = 1 - ssr / sum((w - mean) ** 2 for _, _, w, _, _ in rates)
    print(f"beverloo: fit C = {c:.3f}, k = {k:.3f}, R² = {r2:.4f}")

    out = pathlib.Path(a.out)
    with open(f"{out}.csv", "w") as fh:
        fh.write("series,D_over_d,D_mm,rate_kg_s,fit_kg_s,left,put_back\n")
        for ratio, d_o, w, gone, back in rates:
            fh.write(f"measured,{ratio},{d_o * 1e3:.1f},{w:.5e},{c * f(d_o, k):.5e},{gone},{back}\n")
    with open(f"{out}-fit.csv", "w") as fh:
        fh.write("series,D_mm,rate_kg_s\n")
        for ratio, d_o, w, _, _ in rates:
            fh.write(f"jostle,{d_o * 1e3:.1f},{w:.5e}\n")
        for i in range(41):
            d_o = (4 + 9 * i / 40) * D_BEAD
            fh.write(f"Beverloo fit,{d_o * 1e3:.2f},{c * f(d_o, k):.5e}\n")
    subprocess.run([jostle, "bench", "plot", f"{out}-fit.csv", "--x", "D_mm", "--y", "rate_kg_s",
                    "--series", "series", "--linear", "--title",
                    f"Silo discharge: jostle and Beverloo (C = {c:.2f}, k = {k:.2f}, R² = {r2:.3f})",
                    "-o", str(out)], check=True)
    table = "\n".join(
        f"| {ratio} | {d_o * 1e3:.0f} | {w:.4e} | {c * f(d_o, k):.4e} | {gone} |"
        for ratio, d_o, w, gone, _ in rates
    )
    pathlib.Path(f"{out}.md").write_text(f"""# Silo discharge against Beverloo (issue #32)

Written by `scripts/beverloo.py`: a flat-bottomed silo of radius
{R_SILO * 1e3:.0f} mm, {len(bed)} glass beads of radius {R_BEAD * 1e3} mm (density
{DENSITY:.0f} kg/m³, Hertz–Mindlin with history, E = 5 MPa, ν = 0.3, μ = 0.5,
rolling resistance μr = 0.05, restitution 0.5, dt = {DT} s), settled
{SETTLE} s on a closed floor (bed top {top * 1e3:.1f} mm above the ground, the
floor at {FLOOR * 1e3:.0f} mm), then discharged {DISCHARGE} s through an orifice of
diameter D in a meshed floor, every bead that falls out put back in at rest
above the bed (the fill height stays). The rate is the slope of the mass
out against time after {SET_IN} s; the bulk density ρ_b = {rho_b:.1f} kg/m³ is the
settled bed's, between 1 cm above the floor and 1 cm below its top.

| D/d | D (mm) | W measured (kg/s) | W fitted (kg/s) | beads out |
|---|---|---|---|---|
{table}

Fit of W = C·ρ_b·√g·(D − k·d)^(5/2): **C = {c:.3f}, k = {k:.3f}, R² = {r2:.4f}**
(the issue asks for C in 0.5–0.7, k in 1–2, R² ≥ 0.99).

Fill height (Janssen: the rate should not depend on it above about 2.5 D):
at D/d = {JANSSEN} the bed cut to {(low_top - FLOOR) * 1e3:.0f} mm above the floor ({(low_top - FLOOR) / (JANSSEN * D_BEAD):.1f} D)
discharges at {w_low:.4e} kg/s against {w_full:.4e} kg/s from {(top - FLOOR) * 1e3:.0f} mm
({(top - FLOOR) / (JANSSEN * D_BEAD):.1f} D): **{janssen * 100:+.1f} %** (the issue asks for 5 %).

![jostle's rates and the fit](beverloo.png)
""")


if __name__ == "__main__":
    main()
