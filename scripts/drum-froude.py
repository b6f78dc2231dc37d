#!/usr/bin/env python3
"""A rotating drum's dynamic angle of repose against its Froude number,
jostle and LAMMPS side by side (issue #32), with the standard library.

The drum of docs/src/cases/drum.toml (radius 10 cm, depth 6 cm, closed,
axis z) holds 2000 glass beads (radius 3 mm) that start at rest on a
lattice in its lower half, the same lattice for both codes. Both run the
same model, one both codes have exactly (docs/src/porting-lammps.md):
Hertz with E = 50 MPa, ν = 0.3, Mindlin history friction μ = 0.5, the
restitution 0.5 through LAMMPS' `damping tsuji` (jostle's ratio form
with Tsuji's ζ and ζt from the porting table), the dashpot always on, the
wall of the beads' own material, no rolling resistance; dt = 2e-5 s. The
drum turns at PERIODS seconds a turn (Froude number Fr = ω²R/g); frames
every 0.1 s; the angle (scripts/drum-angle.py: the principal axis of the
bed's cross-section) is averaged from SKIP_T on.

LAMMPS (Debian's `lmp`, 2 MPI ranks) turns a `region cylinder … side in
rotate v_theta …` with `fix wall/gran/region`, as its own
examples/granular/in.pour.drum does; jostle a `[[walls]]` cylinder with
`rotate`.

    python3 scripts/drum-froude.py [--jostle PATH] [--work DIR] [--out results/drum-froude]

writes OUT.csv (period, Froude number, code, angle, its spread and
standard error, frames), OUT.md, and OUT.png / OUT.svg (`jostle bench
plot`). About 15 minutes on two cores.
"""
import argparse
import math
import pathlib
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

R_DRUM, DEPTH, Y_AXIS = 0.1, 0.06, 0.105
R_BEAD, DENSITY, N = 0.003, 2500.0, 2000
DT, T_END, SKIP_T, EVERY_T = 2e-5, 4.0, 1.5, 0.1
PERIODS = [12.0, 6.0, 3.0]
E, NU, MU, REST = 5e7, 0.3, 0.5, 0.5
# LAMMPS 29 Sep 2021 has no `damping coeff_restitution`: its `damping
# tsuji` with the restitution, and jostle's ratio form with Tsuji's ζ
# (docs/src/porting-lammps.md: Marshall 2009 eq. 53, LAMMPS' √2 and scale).
ALPHA = sum(c * REST ** k for k, c in enumerate(
    [1.2728, -4.2783, 11.087, -22.348, 27.467, -18.022, 4.8218]))
ZETA = math.sqrt(2 / 5) * ALPHA
ZETA_T = ZETA * math.sqrt((2 - NU) / (2 * (1 - NU)))
G = 9.81


def lattice():
    """N sites 2.2 r apart in the drum's lower half, clear of its walls."""
    s = 2.2 * R_BEAD
    reach = R_DRUM - R_BEAD - 0.001
    zs = []
    z = -(DEPTH / 2 - R_BEAD - 0.001)
    while z <= DEPTH / 2 - R_BEAD - 0.001 + 1e-9:
        zs.append(z)
        z += s
    sites = []
    n = int(reach / s) + 1
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            x, y = i * s, j * s
            if math.hypot(x, y) < reach:
                sites.append((x, y))
    sites.sort(key=lambda p: (p[1], abs(p[0])))
    per_layer = math.ceil(N / len(zs))
    out = [(x, y + Y_AXIS, z) for z in zs for x, y in sites[:per_layer]]
    return out[:N]


def angle(xs, ys):
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs) / n
    syy = sum((y - my) ** 2 for y in ys) / n
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / n
    return math.degrees(0.5 * math.atan2(2 * sxy, sxx - syy))


def xyz_frames(path):
    """(time, xs, ys) of each frame of jostle's extended XYZ."""
    with open(path) as f:
        while True:
            head = f.readline()
            if not head:
                return
            n = int(head)
            comment = f.readline()
            time = float(comment.split("Time=")[1].split()[0]) if "Time=" in comment else None
            rows = [f.readline().split() for _ in range(n)]
            yield time, [float(r[2]) for r in rows], [float(r[3]) for r in rows]


def dump_frames(path, dt):
    """(time, xs, ys) of each frame of a LAMMPS dump (id x y z)."""
    with open(path) as f:
        lines = f.read().split("\n")
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            n = int(lines[k + 3])
            cols = lines[k + 8].split()[2:]
            ix, iy = cols.index("x"), cols.index("y")
            rows = [lines[k + 9 + i].split() for i in range(n)]
            yield step * dt, [float(r[ix]) for r in rows], [float(r[iy]) for r in rows]
            k += 9 + n
        else:
            k += 1


def summary(frames):
    # Times from f32 steps (jostle) fall a little short of 1.5 s: 1e-6 slack.
    a = [angle(xs, ys) for t, xs, ys in frames if t is not None and t >= SKIP_T - 1e-6]
    m = sum(a) / len(a)
    sd = (sum((x - m) ** 2 for x in a) / len(a)) ** 0.5
    return m, sd, sd / len(a) ** 0.5, len(a)


def jostle_case(period):
    return f"""# written by scripts/drum-froude.py
[model]
response = "dem"
normal = "hertz"
tangential = "history"
damping_form = "ratio"
damping_mode = "always"
dt = {DT}

[material]
damping = {ZETA:.6f}
tangential_damping = {ZETA_T:.6f}
density = {DENSITY}
youngs = {E}
poisson = {NU}
friction = {MU}

[boundaries]
ground = 0.0
wall_material = "particles"

[[walls]]
name = "drum"
shape = "cylinder"
centre = [0.0, {Y_AXIS}, 0.0]
axis = [0.0, 0.0, 1.0]
radius = {R_DRUM}
span = [{-DEPTH / 2}, {DEPTH / 2}]
rotate = {{ point = [0.0, {Y_AXIS}, 0.0], axis = [0.0, 0.0, 1.0], period = {period} }}
"""


def lammps_input(period):
    omega = 2 * math.pi / period
    return f"""# written by scripts/drum-froude.py
units si
atom_style sphere
boundary f f f
newton off
comm_modify vel yes
read_data beads.data
pair_style granular
pair_coeff * * hertz/material {E} {REST} {NU} tangential mindlin NULL 1.0 {MU} damping tsuji
variable theta equal {omega}*time
region drum cylinder z 0.0 {Y_AXIS} {R_DRUM} {-DEPTH / 2} {DEPTH / 2} side in units box rotate v_theta 0.0 {Y_AXIS} 0.0 0 0 1
fix walls all wall/gran/region granular hertz/material {E} {REST} {NU} tangential mindlin NULL 1.0 {MU} damping tsuji region drum
fix move all nve/sphere
fix down all gravity {G} vector 0 -1 0
neighbor 0.0006 bin
neigh_modify delay 0 every 1 check yes
timestep {DT}
dump frames all custom {round(EVERY_T / DT)} drum.dump id x y z
dump_modify frames sort id
thermo 10000
run {round(T_END / DT)}
"""


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--jostle", default=str(ROOT / "target" / "release" / "jostle"))
    p.add_argument("--work", default="drum-froude-work")
    p.add_argument("--out", default=str(ROOT / "results" / "drum-froude"))
    a = p.parse_args()
    jostle = str(pathlib.Path(a.jostle).resolve())
    work = pathlib.Path(a.work).resolve()
    work.mkdir(parents=True, exist_ok=True)
    if not shutil.which("lmp") or not shutil.which("mpirun"):
        sys.exit("drum-froude: needs LAMMPS (lmp) and mpirun: scripts/setup.sh --test installs them")
    beads = lattice()
    with open(work / "beads.csv", "w") as f:
        f.write("x,y,z,r\n")
        for x, y, z in beads:
            f.write(f"{x:.7g},{y:.7g},{z:.7g},{R_BEAD}\n")
    with open(work / "beads.data", "w") as f:
        f.write(f"drum beads, written by scripts/drum-froude.py\n\n{len(beads)} atoms\n1 atom types\n\n")
        f.write(f"-0.12 0.12 xlo xhi\n-0.01 0.23 ylo yhi\n-0.04 0.04 zlo zhi\n\nAtoms # sphere\n\n")
        for k, (x, y, z) in enumerate(beads):
            f.write(f"{k + 1} 1 {2 * R_BEAD} {DENSITY} {x:.7g} {y:.7g} {z:.7g}\n")
    rows = []
    for period in PERIODS:
        omega = 2 * math.pi / period
        fr = omega ** 2 * R_DRUM / G
        tag = f"T{period:g}"
        (work / f"{tag}.toml").write_text(jostle_case(period))
        xyz = work / f"{tag}.xyz"
        if not xyz.exists():
            print(f"drum-froude: jostle, a turn every {period} s", flush=True)
            subprocess.run([jostle, "run", f"{tag}.toml", "-e", "cpu-grid", "--init", "beads.csv",
                            "-s", str(round(T_END / DT)), "--save-every", str(round(EVERY_T / DT)),
                            "--out", xyz.name, "--walls-out", "none", "-q"], cwd=work, check=True)
        run_dir = work / f"{tag}-lammps"
        run_dir.mkdir(exist_ok=True)
        shutil.copy(work / "beads.data", run_dir / "beads.data")
        (run_dir / "drum.in").write_text(lammps_input(period))
        if not (run_dir / "drum.dump").exists():
            print(f"drum-froude: LAMMPS, a turn every {period} s", flush=True)
            subprocess.run(["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", "2", "lmp",
                            "-in", "drum.in", "-log", "drum.log", "-screen", "none"],
                           cwd=run_dir, check=True)
        for code, frames in (("jostle", xyz_frames(xyz)), ("LAMMPS", dump_frames(run_dir / "drum.dump", DT))):
            m, sd, se, n = summary(frames)
            print(f"drum-froude: T = {period} s, Fr = {fr:.4f}, {code}: {m:.2f}° (sd {sd:.2f}°, se {se:.2f}°, {n} frames)")
            rows.append((period, fr, code, m, sd, se, n))
    out = pathlib.Path(a.out)
    with open(f"{out}.csv", "w") as f:
        f.write("code,period_s,froude,angle_deg,sd_deg,se_deg,frames\n")
        for period, fr, code, m, sd, se, n in rows:
            f.write(f"{code},{period},{fr:.5f},{m:.3f},{sd:.3f},{se:.3f},{n}\n")
    subprocess.run([jostle, "bench", "plot", f"{out}.csv", "--x", "froude", "--y", "angle_deg",
                    "--series", "code", "--linear", "--title",
                    "Drum: dynamic angle of repose against Froude number, jostle and LAMMPS",
                    "-o", str(out)], check=True)
    by = {(r[0], r[2]): r for r in rows}
    table = "\n".join(
        f"| {period:g} | {by[(period, 'jostle')][1]:.4f} | {by[(period, 'jostle')][3]:.2f}° ± {by[(period, 'jostle')][5]:.2f}° "
        f"| {by[(period, 'LAMMPS')][3]:.2f}° ± {by[(period, 'LAMMPS')][5]:.2f}° "
        f"| {by[(period, 'jostle')][3] - by[(period, 'LAMMPS')][3]:+.2f}° |"
        for period in PERIODS
    )
    version = subprocess.run(["lmp", "-h"], capture_output=True, text=True).stdout
    version = next((l.split("Simulator - ")[-1].split(" - ")[0] for l in version.splitlines()
                    if "Large-scale" in l), "?")
    pathlib.Path(f"{out}.md").write_text(f"""# A rotating drum: jostle and LAMMPS side by side (issue #32)

Written by `scripts/drum-froude.py`. The drum of `docs/src/cases/drum.toml`
(radius {R_DRUM * 100:g} cm, depth {DEPTH * 100:g} cm, closed, axis z), {N} glass beads of
radius {R_BEAD * 1e3:g} mm (density {DENSITY:g} kg/m³) started at rest on the same lattice in
its lower half in both codes; Hertz with E = {E:g} Pa, ν = {NU}, Mindlin history
friction μ = {MU}, restitution {REST} (LAMMPS `damping tsuji`; jostle's
ratio form, ζ = {ZETA:.5f}, ζt = {ZETA_T:.5f}, dashpot always on), the wall of
the beads' material, no rolling resistance, dt = {DT:g} s, {T_END:g} s a run. The angle
is the principal axis of the bed's cross-section, per frame (0.1 s apart),
averaged from {SKIP_T:g} s on (± its standard error; frames are correlated, so this
understates the uncertainty). LAMMPS {version} on 2 MPI ranks, `region cylinder
… side in rotate`, `fix wall/gran/region granular …`; jostle `cpu-grid`.

| turn (s) | Fr = ω²R/g | jostle | LAMMPS | jostle − LAMMPS |
|---|---|---|---|---|
{table}

The issue asks for agreement within 2°.

![angle against Froude number](drum-froude.png)
""")


if __name__ == "__main__":
    main()
