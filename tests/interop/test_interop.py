"""Every file jostle writes, read back by the tools its users open it with.

jostle writes each format from a known frame (random ids, positions, radii,
velocities and types made here with NumPy), and from a short run saved as a
trajectory; each tool's own reader must then find the frame count, the
particle count, the ids and the positions (and, where the format carries
them, radii and velocities) that jostle wrote.

Run by scripts/interop.sh (part of scripts/test.sh, so CI), which makes the
pinned environment in requirements.txt. JOSTLE_BIN names the binary
(default target/debug/jostle). LAMMPS (`lmp`, Debian's `lammps`) is needed:
scripts/setup.sh --test installs it, and its tests fail, never skip, when it
is missing.

Tolerances: binary VTK/PLY arrays and text columns hold what jostle wrote
exactly (f64, shortest round-trip text), so they are compared to 1e-12
relative; MDAnalysis keeps float32 (1e-6); the run's own frames are float32
widened to f64 by jostle, compared across tools to 1e-6.
"""

import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
JOSTLE = Path(os.environ.get("JOSTLE_BIN", ROOT / "target" / "debug" / "jostle"))
N = 257
SEED = 20261215
STEPS = 20
EVERY = 5
FRAMES = STEPS // EVERY + 1  # the start, every EVERY steps, the end

EXACT = dict(rtol=1e-12, atol=1e-12)
F32 = dict(rtol=1e-6, atol=1e-6)


def jostle(*args):
    """Runs jostle; fails the test with its stderr when it fails."""
    r = subprocess.run([str(JOSTLE), *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"jostle {' '.join(map(str, args))}: {r.stderr}"
    return r


@pytest.fixture(scope="session")
def truth(tmp_path_factory):
    """The known frame: N spheres with shuffled, gappy ids, as a CSV jostle reads."""
    assert JOSTLE.is_file(), f"{JOSTLE} not built: run cargo build first (or set JOSTLE_BIN)"
    rng = np.random.default_rng(SEED)
    d = tmp_path_factory.mktemp("truth")
    t = {
        "id": rng.permutation(np.arange(1, 4 * N + 1))[:N],
        "type": rng.integers(1, 4, N),
        "pos": rng.uniform(-1.0, 1.0, (N, 3)) * [2.0, 1.0, 3.0],
        "radius": rng.uniform(0.01, 0.05, N),
        "vel": rng.normal(0.0, 1.0, (N, 3)),
    }
    csv = d / "truth.csv"
    with open(csv, "w") as f:
        f.write("id,type,x,y,z,radius,vx,vy,vz\n")
        for i in range(N):
            row = [t["id"][i], t["type"][i], *t["pos"][i], t["radius"][i], *t["vel"][i]]
            f.write(",".join(repr(float(v)) if isinstance(v, float) else str(v) for v in row) + "\n")
    t["csv"] = csv
    t["dir"] = d
    return t


@pytest.fixture(scope="session")
def single(truth):
    """The known frame converted to every format: {extension: path}."""
    out = {}
    for ext in ["dump", "xyz", "ply", "vtk", "vtu", "vtp", "csv"]:
        p = truth["dir"] / f"frame.{ext}"
        jostle("convert", truth["csv"], p, "--quiet")
        out[ext] = p
    return out


@pytest.fixture(scope="session")
def run(tmp_path_factory, truth):
    """One short run from the known frame (cpu-seq: the same frames every
    time), saved as each trajectory format: {extension: path}."""
    d = tmp_path_factory.mktemp("run")
    out = {}
    for ext in ["dump", "xyz", "pvd"]:
        p = d / f"run.{ext}"
        jostle(
            "run", "--init", truth["csv"], "--engine", "cpu-seq", "--response", "dem",
            "-s", STEPS, "--save-every", EVERY, "--out", p, "--quiet",
        )
        out[ext] = p
    return out


def by_id(ids, *arrays):
    """Arrays reordered by ascending id (one-component columns flattened:
    meshio gives them as N×1)."""
    ids = np.asarray(ids).reshape(-1)
    order = np.argsort(ids)
    flat = [np.asarray(a) for a in arrays]
    flat = [a.reshape(len(ids), -1).squeeze(axis=1) if a.size == len(ids) else a for a in flat]
    return [ids[order]] + [a[order] for a in flat]


def check_frame(truth, ids, pos, radius=None, vel=None, tol=EXACT):
    """A reader's frame against the known one, matched by id."""
    assert len(ids) == N, f"{len(ids)} particles, jostle wrote {N}"
    got = by_id(ids, pos, *(a for a in (radius, vel) if a is not None))
    want = by_id(truth["id"], truth["pos"], truth["radius"], truth["vel"])
    np.testing.assert_array_equal(got[0], want[0], err_msg="ids")
    np.testing.assert_allclose(got[1], want[1], err_msg="positions", **tol)
    k = 2
    if radius is not None:
        np.testing.assert_allclose(got[k], want[2], err_msg="radii", **tol)
        k += 1
    if vel is not None:
        np.testing.assert_allclose(got[k], want[3], err_msg="velocities", **tol)


# --- consensus over a run: every tool's frames, compared with each other ---

RUN_FRAMES = {}


def record_run(tool, frames):
    """frames: list of (ids, positions) per frame; all tools must agree."""
    assert len(frames) == FRAMES, f"{tool}: {len(frames)} frames, jostle wrote {FRAMES}"
    for ids, pos in frames:
        assert len(ids) == N, f"{tool}: {len(ids)} particles, jostle wrote {N}"
    RUN_FRAMES[tool] = [by_id(ids, pos) for ids, pos in frames]
    first = next(iter(RUN_FRAMES.values()))
    for k, ((ia, pa), (ib, pb)) in enumerate(zip(first, RUN_FRAMES[tool])):
        np.testing.assert_array_equal(ia, ib, err_msg=f"{tool} frame {k}: ids")
        np.testing.assert_allclose(pa, pb, err_msg=f"{tool} frame {k}: positions", **F32)


def check_run_start(frames):
    """A run's first frame holds the --init positions (float32), ids 1…N in file order."""
    ids, pos = frames[0]
    order = np.argsort(ids)
    np.testing.assert_array_equal(np.asarray(ids)[order], np.arange(1, N + 1))
    np.testing.assert_allclose(np.asarray(pos)[order], truth_positions_f32(), **F32)


_TRUTH = {}


def truth_positions_f32():
    return _TRUTH["pos"].astype(np.float32).astype(np.float64)


@pytest.fixture(autouse=True, scope="session")
def _remember(truth):
    _TRUTH.update(truth)


# --- OVITO -----------------------------------------------------------------


def ovito_frames(path):
    from ovito.io import import_file

    pipeline = import_file(str(path))
    out = []
    for k in range(pipeline.num_frames):
        data = pipeline.compute(k)
        p = data.particles
        out.append(p)
    return pipeline.num_frames, out


@pytest.mark.parametrize("ext", ["dump", "xyz", "vtp"])
def test_ovito_reads_the_frame(truth, single, ext):
    from ovito.io import import_file

    data = import_file(str(single[ext])).compute(0)
    p = data.particles
    check_frame(
        truth,
        np.array(p["Particle Identifier"]),
        np.array(p.positions),
        np.array(p["Radius"]),
        # OVITO maps a VTP's point arrays by name: `velocity` stays as it is.
        np.array(p["Velocity"] if ext != "vtp" else p["velocity"]),
        tol=F32,  # OVITO keeps radii and velocities as float32
    )


@pytest.mark.parametrize("ext", ["dump", "xyz", "pvd"])
def test_ovito_reads_the_run(run, ext):
    from ovito.io import import_file

    pipeline = import_file(str(run[ext]))
    frames = []
    for k in range(pipeline.num_frames):
        p = pipeline.compute(k).particles
        frames.append((np.array(p["Particle Identifier"]), np.array(p.positions)))
    check_run_start(frames)
    record_run(f"ovito-{ext}", frames)


# --- MDAnalysis --------------------------------------------------------------


def dump_box_lo(path, frame=0):
    """The lower box bounds of a dump's frame: MDAnalysis moves the box's
    lower corner to the origin, so its positions are x − xlo."""
    lines = Path(path).read_text().splitlines()
    starts = [i for i, l in enumerate(lines) if l.startswith("ITEM: BOX BOUNDS")]
    i = starts[frame]
    return np.array([float(lines[i + 1 + d].split()[0]) for d in range(3)])


def test_mdanalysis_reads_the_frame(truth, single):
    """Pins the defect: every frame began with ITEM: TIME, and MDAnalysis
    found "No id column"."""
    import MDAnalysis as mda

    u = mda.Universe(str(single["dump"]), format="LAMMPSDUMP")
    assert len(u.trajectory) == 1
    pos = u.atoms.positions.astype(np.float64) + dump_box_lo(single["dump"])
    check_frame(truth, u.atoms.ids, pos, vel=u.atoms.velocities, tol=F32)


def test_mdanalysis_reads_the_run(run):
    import MDAnalysis as mda

    u = mda.Universe(str(run["dump"]), format="LAMMPSDUMP")
    frames = [
        (u.atoms.ids.copy(), u.atoms.positions.astype(np.float64) + dump_box_lo(run["dump"], k))
        for k, _ in enumerate(u.trajectory)
    ]
    steps = [ts.data["step"] for ts in u.trajectory]
    assert steps == list(range(0, STEPS + 1, EVERY)), steps
    check_run_start(frames)
    record_run("mdanalysis", frames)


# --- ASE ---------------------------------------------------------------------


def test_ase_reads_the_frame(truth, single):
    import ase.io

    a = ase.io.read(str(single["xyz"]), format="extxyz")
    check_frame(truth, a.arrays["id"], a.positions, a.arrays["radius"], a.arrays["velo"])
    np.testing.assert_array_equal(by_id(a.arrays["id"], a.arrays["type"])[1],
                                  by_id(truth["id"], truth["type"])[1], err_msg="types")
    # Pins the defect: species held the type number, and ASE raised KeyError('1').
    assert set(a.get_chemical_symbols()) == {"X"}


def test_ase_reads_the_run(run):
    import ase.io

    images = ase.io.read(str(run["xyz"]), index=":", format="extxyz")
    frames = [(a.arrays["id"], a.positions) for a in images]
    check_run_start(frames)
    record_run("ase", frames)


# --- VTK's own readers -------------------------------------------------------


def vtk_points(dataset):
    from vtkmodules.util.numpy_support import vtk_to_numpy

    pd = dataset.GetPointData()
    arr = lambda name: vtk_to_numpy(pd.GetArray(name)) if pd.GetArray(name) else None
    return (
        arr("id"),
        vtk_to_numpy(dataset.GetPoints().GetData()).astype(np.float64),
        arr("radius"),
        arr("velocity") if arr("velocity") is not None else arr("v"),
    )


def vtk_read(reader_class, path):
    import vtkmodules.vtkIOLegacy  # noqa: F401 (registers readers)
    import vtkmodules.vtkIOXML  # noqa: F401

    r = reader_class()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def test_vtk_legacy_reader_reads_the_frame(truth, single):
    from vtkmodules.vtkIOLegacy import vtkGenericDataObjectReader

    ds = vtk_read(vtkGenericDataObjectReader, single["vtk"])
    ids, pos, radius, vel = vtk_points(ds)
    assert ds.GetNumberOfCells() == N, "one vertex cell per particle"
    check_frame(truth, ids, pos, radius, vel)


def test_vtk_xml_unstructured_grid_reader_reads_the_vtu(truth, single):
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    ds = vtk_read(vtkXMLUnstructuredGridReader, single["vtu"])
    ids, pos, radius, vel = vtk_points(ds)
    assert ds.GetNumberOfCells() == N, "one vertex cell per particle"
    check_frame(truth, ids, pos, radius, vel)


def test_vtk_xml_poly_data_reader_reads_the_vtp(truth, single):
    """Pins the defect: .vtp was an UnstructuredGrid, which this reader reads as 0 points."""
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    ds = vtk_read(vtkXMLPolyDataReader, single["vtp"])
    assert ds.GetNumberOfPoints() == N
    assert ds.GetNumberOfVerts() == N, "one vertex per particle"
    ids, pos, radius, vel = vtk_points(ds)
    check_frame(truth, ids, pos, radius, vel)


def pvd_datasets(path):
    """A .pvd as ParaView's reader (vtkPVDReader) takes it: DataSet elements
    of a Collection, `timestep` the time, `file` relative to the .pvd."""
    root = ET.parse(path).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    sets = root.findall("./Collection/DataSet")
    times = [float(s.get("timestep")) for s in sets]
    files = [path.parent / s.get("file") for s in sets]
    return times, files


def test_pvd_series_opens_as_a_time_series_with_vtk(run):
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLUnstructuredGridReader

    times, files = pvd_datasets(run["pvd"])
    assert len(times) == FRAMES
    assert times == sorted(times) and len(set(times)) == FRAMES, f"times must rise: {times}"
    frames = []
    for f in files:
        assert f.is_file(), f
        reader = {".vtp": vtkXMLPolyDataReader, ".vtu": vtkXMLUnstructuredGridReader}[f.suffix]
        ds = vtk_read(reader, f)
        assert ds.GetNumberOfPoints() == N, f"{f}: {ds.GetNumberOfPoints()} points"
        ids, pos, _, _ = vtk_points(ds)
        frames.append((ids, pos))
    check_run_start(frames)
    record_run("vtk-pvd", frames)


def test_pvd_in_pieces_from_two_processes_opens_with_vtk(truth, run, tmp_path):
    """A run over MPI writes its .pvd in pieces, ParaView's convention for
    parallel output: each frame a .pvtp over one .vtp a process. VTK's own
    parallel reader (ParaView's) must find every sphere of every frame."""
    from vtkmodules.vtkIOXML import vtkXMLPPolyDataReader

    par = tmp_path / "par.pvd"
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    r = subprocess.run(
        ["mpirun", "--oversubscribe", "-np", "2", str(JOSTLE), "run", "--init", truth["csv"],
         "--response", "dem", "-s", str(STEPS), "--save-every", str(EVERY), "--out", par,
         "--quiet"],
        capture_output=True, text=True, env=env,
    )
    assert r.returncode == 0, f"mpirun jostle: {r.stderr}"
    times, files = pvd_datasets(par)
    assert len(times) == FRAMES and times == sorted(times)
    serial_times, serial_files = pvd_datasets(run["pvd"])
    assert times == serial_times
    frames = []
    for f, g in zip(files, serial_files):
        assert f.suffix == ".pvtp", f
        ds = vtk_read(vtkXMLPPolyDataReader, f)
        assert ds.GetNumberOfPoints() == N, f"{f}: {ds.GetNumberOfPoints()} points"
        ids, pos, radius, vel = vtk_points(ds)
        assert radius is not None and vel is not None
        frames.append((ids, pos))
        # The serial run (cpu-seq) agrees sphere by sphere, to rounding.
        from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

        sids, spos, _, _ = vtk_points(vtk_read(vtkXMLPolyDataReader, g))
        a, b = by_id(ids, pos), by_id(sids, spos)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_allclose(a[1], b[1], rtol=1e-5, atol=1e-5)
    check_run_start(frames)


@pytest.mark.parametrize("ext", ["pvtu", "pvtp"])
def test_final_state_in_pieces_from_two_processes_opens_with_vtk(truth, tmp_path, ext):
    """`run --out x.pvtu` (or .pvtp) over MPI: the final state in pieces, one
    a process, under ParaView's parallel XML file. VTK's parallel readers
    must find every sphere, where one process's serial file has it."""
    from vtkmodules.vtkIOXML import (
        vtkXMLPPolyDataReader,
        vtkXMLPUnstructuredGridReader,
        vtkXMLPolyDataReader,
        vtkXMLUnstructuredGridReader,
    )

    readers = {
        "pvtu": (vtkXMLPUnstructuredGridReader, vtkXMLUnstructuredGridReader, "vtu"),
        "pvtp": (vtkXMLPPolyDataReader, vtkXMLPolyDataReader, "vtp"),
    }
    parallel, serial, serial_ext = readers[ext]
    out = tmp_path / f"final.{ext}"
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    r = subprocess.run(
        ["mpirun", "--oversubscribe", "-np", "2", str(JOSTLE), "run", "--init", truth["csv"],
         "-s", str(STEPS), "--out", out, "--quiet"],
        capture_output=True, text=True, env=env,
    )
    assert r.returncode == 0, f"mpirun jostle: {r.stderr}"
    one = tmp_path / f"one.{serial_ext}"
    jostle("run", "--init", truth["csv"], "-s", STEPS, "--out", one, "--quiet",
           "--engine", "cpu-grid")
    ds = vtk_read(parallel, out)
    assert ds.GetNumberOfPoints() == N, f"{out}: {ds.GetNumberOfPoints()} points"
    ids, pos, radius, vel = vtk_points(ds)
    assert radius is not None and vel is not None
    sids, spos, _, _ = vtk_points(vtk_read(serial, one))
    a, b = by_id(ids, pos), by_id(sids, spos)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_allclose(a[1], b[1], rtol=1e-5, atol=1e-5)


# --- meshio, plyfile, pandas --------------------------------------------------


@pytest.mark.parametrize("ext", ["vtk", "vtu"])
def test_meshio_reads_the_frame(truth, single, ext):
    import meshio

    m = meshio.read(str(single[ext]))
    pd = m.point_data
    vel = pd.get("velocity", pd.get("v"))
    check_frame(truth, pd["id"], m.points.astype(np.float64), pd["radius"], vel)
    assert sum(len(c.data) for c in m.cells) == N, "one vertex cell per particle"


def test_plyfile_reads_the_ply(truth, single):
    from plyfile import PlyData

    v = PlyData.read(str(single["ply"]))["vertex"]
    pos = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
    vel = np.stack([v["vx"], v["vy"], v["vz"]], axis=1).astype(np.float64)
    check_frame(truth, v["id"], pos, v["radius"], vel)


def test_pandas_reads_the_csv(truth, single):
    import pandas as pd

    df = pd.read_csv(single["csv"], comment="#")
    check_frame(
        truth,
        df["id"].to_numpy(),
        df[["x", "y", "z"]].to_numpy(),
        df["radius"].to_numpy(),
        df[["vx", "vy", "vz"]].to_numpy(),
    )


# --- LAMMPS ------------------------------------------------------------------


def lammps():
    exe = shutil.which("lmp") or shutil.which("lmp_serial")
    assert exe, "LAMMPS (lmp) not found: scripts/setup.sh --test installs Debian's lammps"
    return exe


def run_lammps(script, *options):
    """Runs LAMMPS on `script` in its folder; returns what it printed."""
    r = subprocess.run([lammps(), "-in", str(script), *options], cwd=script.parent,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def test_lammps_read_dump_reads_the_frame(truth, single, tmp_path):
    lo = truth["pos"].min(axis=0) - 1.0
    hi = truth["pos"].max(axis=0) + 1.0
    out = tmp_path / "back.dump"
    script = tmp_path / "in.read"
    script.write_text(
        f"""units si
atom_style sphere
region box block {lo[0]} {hi[0]} {lo[1]} {hi[1]} {lo[2]} {hi[2]}
create_box 3 box
read_dump {single['dump']} 0 x y z vx vy vz box no add keep
write_dump all custom {out} id x y z vx vy vz modify format float %.17g
"""
    )
    run_lammps(script, "-log", "none", "-echo", "none", "-screen", "none")
    rows = np.loadtxt(out, skiprows=9)
    check_frame(truth, rows[:, 0].astype(int), rows[:, 1:4], vel=rows[:, 4:7])


def test_lammps_rerun_reads_every_frame_of_the_run(run, tmp_path):
    script = tmp_path / "in.rerun"
    log = tmp_path / "log.rerun"
    script.write_text(
        f"""units si
atom_style sphere
region box block -10 10 -10 10 -10 10
create_box 1 box
thermo_style custom step atoms
thermo 1
rerun {run['dump']} dump x y z box yes add yes
"""
    )
    run_lammps(script, "-log", str(log), "-screen", "none")
    text = log.read_text()
    lines = text.splitlines()
    head = next(i for i, l in enumerate(lines) if l.split() == ["Step", "Atoms"])
    rows = [
        [int(x) for x in l.split()]
        for l in lines[head + 1:]
        if len(l.split()) == 2 and all(w.isdigit() for w in l.split())
    ]
    assert [r[0] for r in rows] == list(range(0, STEPS + 1, EVERY)), text[-2000:]
    assert all(r[1] == N for r in rows), rows


def test_a_dump_with_time_still_opens_in_ovito_and_lammps(truth, tmp_path):
    """--dump-time writes ITEM: TIME where LAMMPS does (dump_modify time
    yes): OVITO reads the times, LAMMPS' read_dump reads the frames."""
    from ovito.io import import_file

    p = tmp_path / "timed.dump"
    jostle(
        "run", "--init", truth["csv"], "--engine", "cpu-seq", "--dt", "0.001",
        "-s", STEPS, "--save-every", EVERY, "--dump-time", "--out", p, "--quiet",
    )
    assert p.read_text().startswith("ITEM: TIME\n")
    pipeline = import_file(str(p))
    assert pipeline.num_frames == FRAMES
    attrs = [pipeline.compute(k).attributes for k in range(FRAMES)]
    assert [a["Timestep"] for a in attrs] == list(range(0, STEPS + 1, EVERY))
    np.testing.assert_allclose([a["Time"] for a in attrs], [0.001 * s for s in range(0, STEPS + 1, EVERY)], **F32)
    script = tmp_path / "in.read"
    script.write_text(
        f"""units si
atom_style sphere
region box block -10 10 -10 10 -10 10
create_box 1 box
read_dump {p} {STEPS} x y z box no add keep
print "ATOMS $(atoms)"
"""
    )
    out = run_lammps(script, "-log", "none")
    assert f"ATOMS {N}" in out, out


@pytest.mark.parametrize("ext", ["dump", "xyz"])
def test_ovito_reads_a_periodic_runs_cell(tmp_path, ext):
    """A run periodic in x and z (--domain 20) writes its cell: x and z
    from −10 to 10 and periodic, y open around the spheres; OVITO reads it
    so (as LAMMPS' own dump of such a run has it, `pp ff pp`)."""
    from ovito.io import import_file

    p = tmp_path / f"periodic.{ext}"
    jostle(
        "run", "-n", 400, "--engine", "cpu-grid", "--response", "dem", "--periodic", "x,z",
        "--domain", 20, "-s", 5, "--out", p, "--quiet",
    )
    if ext == "dump":
        assert "ITEM: BOX BOUNDS pp ff pp\n-10 10\n" in p.read_text()
    data = import_file(str(p)).compute(0)
    cell = np.array(data.cell)
    assert tuple(data.cell.pbc) == (True, False, True)
    np.testing.assert_allclose(cell[0, 0], 20.0, **F32)
    np.testing.assert_allclose(cell[2, 2], 20.0, **F32)
    np.testing.assert_allclose(cell[[0, 2], 3], [-10.0, -10.0], **F32)
    y = np.array(data.particles.positions)[:, 1]
    assert cell[1, 3] <= y.min() and cell[1, 3] + cell[1, 1] >= y.max()


# --- walls' surfaces (run --walls-out) ------------------------------------------


def test_vtk_and_meshio_read_a_turning_drums_surfaces(tmp_path):
    """A run with walls writes NAME-walls.pvd beside its frames: VTK's PolyData
    reader finds triangles on the drum (radius 0.1 m about (0, 0.105) along
    z), a cell array `wall`, and the series' times rise with the frames'; the
    drum turns between frames (its points move), as ParaView would play it.
    (meshio reads no .vtp.)"""
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    from vtkmodules.util.numpy_support import vtk_to_numpy

    case = ROOT / "docs" / "src" / "cases" / "drum.toml"
    jostle("run", case, "-n", "40", "-s", "400", "--save-every", "200", "--out",
           tmp_path / "d.pvd", "-q")
    times, files = pvd_datasets(tmp_path / "d-walls.pvd")
    part_times, _ = pvd_datasets(tmp_path / "d.pvd")
    assert times == part_times and len(times) == 3
    points = []
    for f in files:
        ds = vtk_read(vtkXMLPolyDataReader, f)
        assert ds.GetNumberOfPolys() > 100
        assert all(ds.GetCell(k).GetNumberOfPoints() == 3 for k in range(ds.GetNumberOfCells()))
        wall = vtk_to_numpy(ds.GetCellData().GetArray("wall"))
        assert len(wall) == ds.GetNumberOfCells() and (wall == 0).all()
        p = vtk_to_numpy(ds.GetPoints().GetData()).astype(np.float64)
        r = np.hypot(p[:, 0], p[:, 1] - 0.105)
        assert r.max() <= 0.1 + 1e-6 and np.abs(p[:, 2]).max() <= 0.03 + 1e-6
        points.append(p)
    assert np.abs(points[1] - points[0]).max() > 1e-4, "the drum turns"


# --- contacts (run --contacts-out) -------------------------------------------


def test_ovito_reads_the_contacts_as_bonds_and_vtk_as_lines(tmp_path):
    """A settling bed's contacts every 2000 steps: OVITO attaches the dump
    local to the particle dump as bonds (Load trajectory, the ids mapped to
    Particle Identifiers.1 and .2), one bond per sphere–sphere contact with
    its force; VTK's PolyData reader finds a line per contact (walls
    included) with the force as cell data, the same forces as the dump."""
    from ovito.io import import_file
    from ovito.modifiers import LoadTrajectoryModifier
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    from vtkmodules.util.numpy_support import vtk_to_numpy

    common = ["run", "-n", 343, "--scene", "lattice", "--response", "dem", "--engine",
              "cpu-grid", "-s", 4000, "--tangential", "history", "--restitution-coeff", 0.6,
              "-q", "--contacts-every", 2000]
    jostle(*common, "--save-every", 2000, "--out", tmp_path / "bed.dump",
           "--contacts-out", tmp_path / "c.dump")
    jostle(*common, "--out", tmp_path / "bed.csv", "--contacts-out", tmp_path / "c.pvd")
    pipeline = import_file(str(tmp_path / "bed.dump"))
    load = LoadTrajectoryModifier()
    pipeline.modifiers.append(load)
    cols = ["Particle Identifiers.1", "Particle Identifiers.2", "px", "py", "pz", "nx", "ny",
            "nz", "overlap", "fnx", "fny", "fnz", "ftx", "fty", "ftz", "sliding"]
    load.source.load(str(tmp_path / "c.dump"), columns=cols)
    assert pipeline.source.num_frames == 3
    data = pipeline.compute(2)
    bonds = data.particles.bonds
    assert bonds.count > 20
    ends = np.array(bonds.topology)
    pos = np.array(data.particles.positions)
    radii = np.array(data.particles["Radius"])
    gap = np.linalg.norm(pos[ends[:, 0]] - pos[ends[:, 1]], axis=1)
    overlap = np.array(bonds["overlap"])
    np.testing.assert_allclose(gap, radii[ends[:, 0]] + radii[ends[:, 1]] - overlap, atol=1e-6)
    assert (overlap >= 0).all()
    _, files = pvd_datasets(tmp_path / "c.pvd")
    ds = vtk_read(vtkXMLPolyDataReader, files[-1])
    body = vtk_to_numpy(ds.GetCellData().GetArray("body"))
    force = vtk_to_numpy(ds.GetCellData().GetArray("force"))
    assert ds.GetNumberOfLines() == len(body) == len(force)
    assert (body == 0).sum() == bonds.count and (body == 1).sum() > 0, "pairs and the ground"
    fn = np.stack([np.array(bonds[c]) for c in ("fnx", "fny", "fnz")], axis=1)
    ft = np.stack([np.array(bonds[c]) for c in ("ftx", "fty", "ftz")], axis=1)
    np.testing.assert_allclose(np.sort(np.linalg.norm(force[body == 0], axis=1)),
                               np.sort(np.linalg.norm(fn + ft, axis=1)), rtol=1e-5)
