"""Tests of the jostle Python package (python/): every public function, the
arrays in and out, agreement with the CLI, errors, threads and Ctrl-C.

Run by scripts/python.sh (so by scripts/test.sh and CI) in a fresh virtual
environment where `pip install ./python` installed the package. GPU engines
run on whatever adapter wgpu finds (lavapipe in CI, which scripts/setup.sh
installs); as in the Rust tests, a missing adapter fails the GPU tests. Only
JOSTLE_SKIP_GPU=1, set by hand, skips them (reported as skipped).
"""

import json
import os
import signal
import struct
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import jostle

ROOT = Path(__file__).resolve().parents[2]
JOSTLE_BIN = Path(os.environ.get("JOSTLE_BIN", ROOT / "target" / "debug" / "jostle"))


def have_gpu():
    return any(a.get("chosen") for a in jostle.adapters())


HAVE_GPU = have_gpu()
SKIP_GPU = os.environ.get("JOSTLE_SKIP_GPU") == "1"
if not SKIP_GPU:
    assert HAVE_GPU, (
        "the GPU tests need a wgpu adapter and jostle.adapters() found none: run "
        "scripts/setup.sh (it installs Mesa's lavapipe), or set JOSTLE_SKIP_GPU=1 to skip them"
    )
needs_gpu = pytest.mark.skipif(SKIP_GPU, reason="JOSTLE_SKIP_GPU=1")


def cli(*args, check=True):
    assert JOSTLE_BIN.exists(), f"{JOSTLE_BIN} is not built: run cargo build, or set JOSTLE_BIN"
    r = subprocess.run([str(JOSTLE_BIN), *map(str, args)], capture_output=True, text=True)
    if check:
        assert r.returncode == 0, r.stderr
    return r


def cli_error(*args):
    """The message the CLI prints for invalid options (exit 2)."""
    r = cli(*args, check=False)
    assert r.returncode == 2, (r.returncode, r.stderr)
    line = [l for l in r.stderr.splitlines() if l.startswith("jostle: error: ")][-1]
    return line[len("jostle: error: "):]


# --- building and stepping -------------------------------------------------


def test_scene_steps_and_counts():
    sim = jostle.Simulation(n=512, scene="random", engine="cpu-seq", seed=3)
    assert sim.n == len(sim) == 512
    assert sim.engine == "cpu-seq" and sim.steps_done == 0 and sim.time == 0.0
    stats = sim.step(20)
    assert set(stats) == {"colliding", "integrate", "detect"}
    assert stats["colliding"].dtype == np.uint32 and stats["colliding"].shape == (20,)
    assert stats["integrate"].dtype == np.float64 and (stats["detect"] > 0).all()
    assert sim.steps_done == 20
    assert sim.time == pytest.approx(20 * 0.005)
    # The last step's count is the spheres flagged now.
    assert stats["colliding"][-1] == sim.collided.sum()
    assert "random" in sim.origin and "Simulation(n=512" in repr(sim)


def test_state_arrays_have_the_documented_shapes_and_types():
    sim = jostle.Simulation(n=300, scene="lattice", response="dem", engine="cpu-grid", dt=2e-5)
    for name, shape in [("positions", (300, 3)), ("velocities", (300, 3)), ("omega", (300, 3)),
                        ("radii", (300,)), ("masses", (300,))]:
        a = getattr(sim, name)
        assert a.dtype == np.float32 and a.shape == shape, name
    assert sim.collided.dtype == np.bool_
    assert (sim.radii == np.float32(0.05)).all()
    assert sim.params["response"] == "dem" and sim.params["dt"] == pytest.approx(2e-5)
    assert sim.params["gravity"] == pytest.approx((0.0, -9.81, 0.0))


def test_auto_follows_the_cli_rule():
    sim = jostle.Simulation(n=64)
    software = [a for a in jostle.adapters() if a.get("chosen")]
    if software and not software[0]["software"]:
        assert sim.engine == "gpu-grid"
    else:
        assert sim.engine == "cpu-grid"
        if software:
            assert "software" in sim.note


def test_step_is_the_same_whatever_the_chunks():
    a = jostle.Simulation(n=2000, scene="lattice", response="dem", tangential="history",
                          engine="cpu-grid", dt=2e-5)
    b = jostle.Simulation(n=2000, scene="lattice", response="dem", tangential="history",
                          engine="cpu-grid", dt=2e-5)
    a.step(60)
    for k in (1, 7, 52):
        b.step(k)
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.omega, b.omega)


@needs_gpu
@pytest.mark.parametrize("engine", ["gpu-brute", "gpu-grid", "cpu-grid"])
def test_engines_agree_with_cpu_seq(engine):
    ref = jostle.Simulation(n=1024, scene="random", engine="cpu-seq", seed=5)
    sim = jostle.Simulation(n=1024, scene="random", engine=engine, seed=5)
    r, s = ref.step(30), sim.step(30)
    assert np.array_equal(r["colliding"], s["colliding"])
    np.testing.assert_allclose(sim.positions, ref.positions, atol=1e-4)
    assert np.array_equal(sim.collided, ref.collided)


# --- the same run as the CLI ------------------------------------------------


def test_python_state_matches_the_cli_bit_for_bit(tmp_path):
    rng = np.random.default_rng(11)
    n = 400
    start = {
        "positions": rng.uniform([-1, 0.1, -1], [1, 1.5, 1], (n, 3)).astype(np.float32).astype(np.float64),
        "radii": rng.uniform(0.03, 0.06, n).astype(np.float32).astype(np.float64),
        "velocities": rng.uniform(-1, 1, (n, 3)).astype(np.float32).astype(np.float64),
    }
    init = tmp_path / "start.dump"
    jostle.write(init, start)
    opts = {"response": "dem", "tangential": "history", "rolling_friction": 0.1, "dt": 5e-6,
            "walls": 1.2, "seed": 4}
    out = tmp_path / "cli.dump"
    cli("run", "--init", init, "--engine", "cpu-seq", "-s", 40, "-q", "--out", out,
        "--response", "dem", "--tangential", "history", "--rolling-friction", 0.1,
        "--dt", 5e-6, "--walls", 1.2, "--seed", 4)
    theirs = jostle.read(out)
    for sim in [
        jostle.Simulation.from_file(init, engine="cpu-seq", **opts),
        jostle.Simulation.from_arrays(start["positions"], start["radii"], start["velocities"],
                                      engine="cpu-seq", **opts),
    ]:
        sim.step(40)
        assert np.array_equal(sim.positions, theirs["positions"].astype(np.float32))
        assert np.array_equal(sim.velocities, theirs["velocities"].astype(np.float32))
        omega = np.stack([theirs["omegax"], theirs["omegay"], theirs["omegaz"]], axis=1)
        assert np.array_equal(sim.omega, omega.astype(np.float32))
        assert np.abs(sim.omega).max() > 0  # they did rotate


MIXTURE_CASE = """
[run]
engine = "cpu-seq"
steps = 30
init = "start.dump"

[model]
response = "dem"
tangential = "history"
dt = 5e-6

[boundaries]
walls = 1.2
wall_material = "steel"

[[materials]]
name = "glass"
density = 2500.0
restitution = 0.9
friction = 0.4

[[materials]]
name = "steel"
density = 7800.0
stiffness = 20000.0
restitution = 0.6
rolling_friction = 0.1

[[pairs]]
materials = ["glass", "steel"]
friction = 0.2
"""


def test_a_case_file_runs_the_same_in_python_and_the_cli(tmp_path):
    rng = np.random.default_rng(5)
    n = 300
    start = {
        "positions": rng.uniform([-1, 0.1, -1], [1, 1.2, 1], (n, 3)),
        "radii": rng.uniform(0.04, 0.06, n),
        "velocities": rng.uniform(-1, 1, (n, 3)),
        "type": rng.integers(1, 3, n),
    }
    jostle.write(tmp_path / "start.dump", start)
    case = tmp_path / "mix.toml"
    case.write_text(MIXTURE_CASE)
    out = tmp_path / "cli.dump"
    cli("run", case, "-q", "--out", out)
    theirs = jostle.read(out)
    sim = jostle.Simulation.from_case(case)
    assert sim.n == n
    sim.step(30)
    assert np.array_equal(sim.positions, theirs["positions"].astype(np.float32))
    assert np.array_equal(sim.velocities, theirs["velocities"].astype(np.float32))
    # A keyword replaces the file's key, as a CLI option does.
    other = jostle.Simulation.from_case(case, dt=2.5e-6)
    other.step(30)
    assert not np.array_equal(other.positions, sim.positions)
    bad = tmp_path / "bad.toml"
    bad.write_text(MIXTURE_CASE.replace("friction = 0.4", "frction = 0.4"))
    line = MIXTURE_CASE.split("\n").index("friction = 0.4") + 1
    with pytest.raises(jostle.InvalidInputError, match=rf"bad.toml, line {line}: .*did you mean friction"):
        jostle.Simulation.from_case(bad)
    r = cli("run", bad, check=False)
    assert r.returncode == 2 and "did you mean friction" in r.stderr


def test_a_case_with_walls_gives_the_forces_on_them_as_the_cli_does(tmp_path):
    # The drum of the guide's geometry chapter, 150 beads, 300 steps.
    drum = (ROOT / "docs" / "src" / "cases" / "drum.toml").read_text()
    assert "spheres = 2000" in drum
    case = tmp_path / "drum.toml"
    case.write_text(drum.replace("spheres = 2000", "spheres = 150"))
    out = tmp_path / "end.csv"
    forces = tmp_path / "f.csv"
    cli("run", case, "-q", "-s", "300", "--out", out,
        "--wall-forces", forces, "--wall-forces-every", "300")
    sim = jostle.Simulation.from_case(case, engine="cpu-grid")
    assert sim.wall_forces[0]["contacts"] == 0
    sim.step(300)
    (drum,) = sim.wall_forces
    assert drum["name"] == "drum" and drum["about"] == pytest.approx((0, 0.105, 0))
    row = forces.read_text().splitlines()[1].split(",")
    assert row[2] == "drum" and int(row[12]) == drum["contacts"]
    assert [float(x) for x in row[3:9]] == pytest.approx(
        list(drum["force"]) + list(drum["torque"]), rel=1e-6, abs=1e-12)
    # gpu-grid runs the same drum: the same contacts, the same load (the
    # cross-engine tolerance).
    gpu = jostle.Simulation.from_case(case, engine="gpu-grid")
    gpu.step(300)
    (gdrum,) = gpu.wall_forces
    assert gdrum["contacts"] == drum["contacts"]
    assert list(gdrum["force"]) == pytest.approx(list(drum["force"]), rel=1e-3, abs=1e-9)
    assert jostle.Simulation(n=10).wall_forces == []
    # render draws the drum where it stands, framed with its bed: the
    # picture differs from the one without it (the same camera) in more
    # than a twentieth of its pixels.
    with_walls = sim.render(width=160, height=120)
    without = sim.render(width=160, height=120, walls=False)
    changed = int(np.any(with_walls != without, axis=2).sum())
    assert changed > 160 * 120 // 20, changed


def test_a_case_with_outlets_counts_what_leaves_as_the_cli_does_and_restarts(tmp_path):
    # The default scene's 60 spheres fall onto a thin outlet over the
    # ground, looked at every 20 steps: the same looks as `jostle run`'s
    # --outlet-log, what left is what N lacks, and a checkpoint half way
    # goes on with the looks so far.
    case = tmp_path / "outlet.toml"
    case.write_text("[run]\nspheres = 60\noutlet_every = 20\n[model]\nresponse = 'dem'\n"
                    "[[outlets]]\nname = 'floor'\nshape = 'block'\n"
                    "lo = [-10, -1, -10]\nhi = [10, 0.2, 10]\n")
    log = tmp_path / "left.csv"
    cli("run", case, "-q", "-e", "cpu-grid", "-s", "3000", "--outlet-log", log,
        "--out", tmp_path / "end.csv")
    rows = [r.split(",") for r in log.read_text().splitlines()[1:]]
    sim = jostle.Simulation.from_case(case, engine="cpu-grid")
    assert [o["name"] for o in sim.outlets] == ["floor"] and len(sim.outlets[0]["step"]) == 0
    sim.step(3000)
    (floor,) = sim.outlets
    assert floor["step"].tolist() == [int(r[0]) for r in rows]
    assert floor["removed"].tolist() == [int(r[3]) for r in rows]
    assert floor["mass"].tolist() == pytest.approx([float(r[4]) for r in rows], rel=1e-12)
    assert floor["removed"].dtype == np.uint32 and floor["reinserted"].sum() == 0
    assert floor["removed"].sum() > 0 and sim.n + floor["removed"].sum() == 60
    half = jostle.Simulation.from_case(case, engine="cpu-grid")
    half.step(1510)
    half.checkpoint(tmp_path / "h.ckpt")
    again = jostle.Simulation.restart(tmp_path / "h.ckpt")
    again.step(1490)
    (resumed,) = again.outlets
    for key in ("step", "removed", "mass", "reinserted"):
        assert resumed[key].tolist() == floor[key].tolist(), key
    assert np.array_equal(again.positions, sim.positions)
    assert jostle.Simulation(n=10).outlets == []


def test_thermo_gives_the_cli_time_series_and_keeps_the_books_through_a_restart(tmp_path):
    # The same run as `jostle run --thermo 200 --thermo-out`: the same
    # columns and numbers; the books go on across a checkpoint and through
    # a change of the state (what it brought is in `exchanged`).
    flags = dict(scene="lattice", response="dem", tangential="history",
                 restitution_coeff=0.6, seed=4)
    out = tmp_path / "energy.csv"
    cli("run", "-q", "-e", "cpu-grid", "-n", 125, "-s", 600, "--scene", "lattice",
        "--response", "dem", "--tangential", "history", "--restitution-coeff", 0.6,
        "--seed", 4, "--thermo", 200, "--thermo-out", out, "--out", tmp_path / "end.csv")
    lines = out.read_text().splitlines()
    names = lines[0].split(",")
    sim = jostle.Simulation(n=125, engine="cpu-grid", **flags)
    assert sim.thermo == {}
    sim.step(600, thermo=200)
    t = sim.thermo
    assert list(t) == names
    assert t["step"].tolist() == [0, 200, 400, 600] and t["step"].dtype == np.int64
    for k, name in enumerate(names):
        want = [float(r.split(",")[k]) for r in lines[1:]]
        assert t[name].tolist() == pytest.approx(want, rel=1e-8, abs=1e-300), name
    assert t["dissipated_normal"][-1] > 0
    assert abs(t["balance"][-1] - t["balance"][0]) < 0.01 * t["balance"][0]
    with pytest.raises(jostle.InvalidInputError):
        sim.step(1, thermo=0)
    # A checkpoint half way: the books go on to the same numbers.
    half = jostle.Simulation(n=125, engine="cpu-grid", **flags)
    half.step(400, thermo=200)
    half.checkpoint(tmp_path / "h.ckpt")
    again = jostle.Simulation.restart(tmp_path / "h.ckpt")
    again.step(200, thermo=200)
    assert again.thermo["step"].tolist() == [400, 600]
    for name in ("dissipated_normal", "dissipated_friction", "balance"):
        assert again.thermo[name][-1] == t[name][-1], name
    # Spheres made to move: their kinetic energy comes in through
    # `exchanged`, and the balance holds.
    before = again.thermo["balance"][-1]
    v = again.velocities
    v[:, 0] += 0.5
    again.velocities = v
    again.step(200, thermo=200)
    assert again.thermo["exchanged"][-1] > 0
    assert abs(again.thermo["balance"][-1] - before) < 0.01 * before


def test_contacts_and_sphere_sums_of_a_settled_bed_carry_its_weight():
    # A bed settled on the ground: the ground's contacts carry the weight,
    # each sphere's contact forces its own, and the contacts and the sums
    # agree with each other.
    sim = jostle.Simulation(n=64, engine="cpu-grid", scene="lattice", response="dem",
                            tangential="history", restitution_coeff=0.2, rolling_friction=0.3,
                            radius=0.01, density=2500, stiffness=5000, dt=2e-5, seed=6)
    sim.step(100000)
    assert np.abs(sim.velocities).max() < 5e-3, "settled"
    c = sim.contacts()
    k = len(c["a"])
    assert k > 50 and c["point"].shape == (k, 3) and c["sliding"].dtype == bool
    weight = sim.masses.astype(np.float64).sum() * 9.81
    ground = c["body"] == 1
    assert (c["b"][ground] == -1).all() and (c["b"][c["body"] == 0] > c["a"][c["body"] == 0]).all()
    held = (c["normal_force"][ground, 1].astype(np.float64)
            + c["tangential_force"][ground, 1]).sum()
    assert held == pytest.approx(weight, rel=1e-3)
    s = sim.sphere_sums()
    assert s["force"].shape == (64, 3) and s["stress"].shape == (64, 6)
    np.testing.assert_allclose(s["force"][:, 1], sim.masses * 9.81, rtol=0.02)
    counts = np.bincount(np.concatenate([c["a"], c["b"][c["b"] >= 0]]), minlength=64)
    assert (counts == s["contacts"]).all()
    assert (s["stress"][:, 1] < 0).mean() > 0.9


@pytest.mark.parametrize("kwargs,flags", [
    ({"dt": -1}, ["--dt", "-1"]),
    ({"stiffness": -1}, ["--stiffness", "-1"]),
    ({"restitution": 2}, ["--restitution", "2"]),
    ({"poisson": 0.7}, ["--poisson", "0.7"]),
    ({"contact_slots": 0}, ["--contact-slots", "0"]),
    ({"radius": 0}, ["--radius", "0"]),
    ({"workgroup_size": 100}, ["--workgroup-size", "100"]),
    ({"restitution_coeff": 1.5, "response": "dem"}, ["--restitution-coeff", "1.5", "--response", "dem"]),
    ({"radius_range": (0.05, 0.01)}, ["--radius-range", "0.05,0.01"]),
    ({"box": -2}, ["--box", "-2"]),
])
def test_invalid_settings_raise_the_cli_message(kwargs, flags):
    expected = cli_error("run", "-n", 10, "-s", 1, "-q", "--engine", "cpu-seq", *flags)
    with pytest.raises(ValueError) as e:
        jostle.Simulation(n=10, engine="cpu-seq", **kwargs)
    assert str(e.value) == expected
    assert isinstance(e.value, jostle.InvalidInputError)


def test_every_keyword_is_accepted_with_a_valid_value():
    values = {
        "scene": "lattice", "box": 3.0, "dt": 1e-5, "response": "dem", "normal": "hertz",
        "tangential": "history", "stiffness": 9000, "tangential_stiffness": 2000, "youngs": 5e6,
        "poisson": 0.25, "damping": None, "tangential_damping": None, "damping_form": "ratio",
        "damping_mode": "always", "restitution_coeff": 0.7, "rolling_friction": 0.1,
        "rolling_stiffness": 0.0, "rolling_damping": 0.0, "twisting_friction": 0.05,
        "twisting_stiffness": 0.0, "twisting_damping": 0.0, "cohesion": "jkr",
        "surface_energy": 0.01, "cohesion_energy_density": 0.0, "periodic": "x,z", "domain": (2.0, 2.0),
        "contact_slots": 20, "pour_rate": None, "pour_width": None, "radius_range": (0.04, 0.05),
        "friction": 0.4, "density": 2500, "walls": 0.0, "strict": False, "radius": 0.05,
        "restitution": 0.5, "gravity": (0, -9.81, 0), "ground": 0.0, "workgroup_size": 64, "seed": 9,
    }
    assert set(values) == set(jostle.KEYWORDS)
    sim = jostle.Simulation(n=200, engine="cpu-grid", **values)
    p = sim.params
    assert p["normal_model"] == "hertz" and p["tangential_model"] == "history"
    assert p["periodic"] == 3 and p["contact_slots"] == 20 and p["seed"] == 9
    assert p["damping_form"] == "ratio"  # set by restitution_coeff
    assert p["cohesion_model"] == "jkr" and p["surface_energy"] == 0.01
    sim.step(2)
    # SimParams names are accepted where they differ from the CLI's.
    alias = jostle.Simulation(n=10, engine="cpu-seq", ground_height=0.5, wall_half_extent=0.0)
    assert alias.params["ground_height"] == 0.5


def test_unknown_and_doubled_keywords_are_type_errors():
    with pytest.raises(TypeError, match=r"'stifness' \(did you mean stiffness=\?\)"):
        jostle.Simulation(n=10, stifness=1)
    with pytest.raises(TypeError, match="twice"):
        jostle.Simulation(n=10, ground=1, ground_height=1)
    with pytest.raises(ValueError, match="give a number"):
        jostle.Simulation(n=10, stiffness="hard")
    with pytest.raises(ValueError, match="one of none, dem"):
        jostle.Simulation(n=10, response="springy")
    with pytest.raises(ValueError, match="engine"):
        jostle.Simulation(n=10, engine="quantum")
    with pytest.raises(ValueError, match="N = 0"):
        jostle.Simulation(n=0)


def test_dt_above_the_dem_bound_warns_and_strict_refuses():
    with pytest.warns(RuntimeWarning, match="stability bound"):
        jostle.Simulation(n=50, scene="lattice", response="dem", dt=1e-3, engine="cpu-seq")
    with pytest.raises(ValueError, match="stability bound"):
        jostle.Simulation(n=50, scene="lattice", response="dem", dt=1e-3, strict=True, engine="cpu-seq")


# --- arrays in and out --------------------------------------------------------


def test_from_arrays_round_trips_every_array():
    rng = np.random.default_rng(2)
    n = 100
    p = rng.uniform(0.1, 2, (n, 3)).astype(np.float32)
    r = rng.uniform(0.01, 0.02, n).astype(np.float32)
    v = rng.normal(size=(n, 3)).astype(np.float32)
    w = rng.normal(size=(n, 3)).astype(np.float32)
    m = rng.uniform(1, 2, n).astype(np.float32)
    sim = jostle.Simulation.from_arrays(p, r, v, w, m, engine="cpu-seq")
    for name, a in [("positions", p), ("radii", r), ("velocities", v), ("omega", w), ("masses", m)]:
        assert np.array_equal(getattr(sim, name), a), name
    # float64 (NumPy's default) is rounded to float32; lists work too.
    sim64 = jostle.Simulation.from_arrays(p.astype(np.float64), radii=r.tolist(), engine="cpu-seq")
    assert np.array_equal(sim64.positions, p) and np.array_equal(sim64.radii, r)
    # Default masses follow the density.
    d = jostle.Simulation.from_arrays(p, r, engine="cpu-seq", density=1000.0)
    np.testing.assert_allclose(d.masses, 1000 * 4 / 3 * np.pi * r.astype(np.float64) ** 3, rtol=1e-6)


def test_setters_write_the_whole_array():
    sim = jostle.Simulation(n=50, scene="lattice", engine="cpu-grid")
    p = sim.positions + np.float32(1.0)
    sim.positions = p
    assert np.array_equal(sim.positions, p)
    sim.velocities = np.zeros((50, 3), np.float32)
    sim.step(1)
    assert (sim.velocities[:, 1] < 0).all()  # gravity acted, from rest
    sim.radii = np.full(50, 0.02, np.float32)
    sim.masses = np.full(50, 0.5, np.float32)
    sim.omega = np.ones((50, 3), np.float32)
    assert (sim.radii == np.float32(0.02)).all() and (sim.masses == 0.5).all()
    assert (sim.omega == 1).all()


@pytest.mark.parametrize("name,value,match", [
    ("positions", np.zeros((49, 3), np.float32), r"shape \[49, 3\]: it must be \(50, 3\)"),
    ("positions", np.zeros((50, 2), np.float32), "it must be"),
    ("positions", np.zeros((50, 3), np.complex64), "dtype complex64"),
    ("positions", np.full((50, 3), np.nan, np.float32), "non-finite"),
    ("velocities", np.full((50, 3), np.inf, np.float32), "non-finite"),
    ("radii", -np.ones(50, np.float32), "radius -1"),
    ("radii", np.ones(3, np.float32), "shape"),
    ("omega", "fast", "dtype"),
])
def test_bad_arrays_raise_and_leave_the_simulation_unchanged(name, value, match):
    sim = jostle.Simulation(n=50, scene="lattice", engine="cpu-grid", response="dem", dt=2e-5)
    sim.step(3)
    before = {k: getattr(sim, k).copy() for k in ["positions", "velocities", "radii", "omega"]}
    with pytest.raises(ValueError, match=match):
        setattr(sim, name, value)
    for k, a in before.items():
        assert np.array_equal(getattr(sim, k), a), k
    assert sim.steps_done == 3


def test_from_arrays_refuses_bad_input():
    good = np.ones((4, 3), np.float32) + np.arange(4, dtype=np.float32)[:, None]
    with pytest.raises(ValueError, match="N = 0"):
        jostle.Simulation.from_arrays(np.zeros((0, 3), np.float32))
    with pytest.raises(ValueError, match="shape"):
        jostle.Simulation.from_arrays(np.zeros((4, 4), np.float32))
    with pytest.raises(ValueError, match="non-finite"):
        jostle.Simulation.from_arrays(np.array([[0, np.nan, 0]], np.float32))
    with pytest.raises(ValueError, match="radius"):
        jostle.Simulation.from_arrays(good, radii=[0.1, -0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match="mass"):
        jostle.Simulation.from_arrays(good, masses=[1, 0, 1, 1], response="dem")


@needs_gpu
def test_gpu_state_round_trips_and_setters_rebuild():
    sim = jostle.Simulation(n=256, scene="lattice", response="dem", engine="gpu-grid", dt=2e-5)
    sim.step(5)
    p = sim.positions.copy()
    p[:, 1] += 0.5
    sim.positions = p
    assert np.array_equal(sim.positions, p)
    sim.step(5)
    assert sim.steps_done == 10 and np.isfinite(sim.positions).all()


# --- checkpoints ---------------------------------------------------------------


def test_checkpoint_and_restart_are_exact(tmp_path):
    kw = dict(n=1500, scene="lattice", response="dem", tangential="history", engine="cpu-grid", dt=2e-5)
    whole = jostle.Simulation(**kw)
    whole.step(80)
    half = jostle.Simulation(**kw)
    half.step(40)
    assert half.checkpoint(tmp_path / "run.ckpt") > 0
    again = jostle.Simulation.restart(tmp_path / "run.ckpt")
    assert again.steps_done == 40 and again.engine == "cpu-grid"
    again.step(40)
    assert np.array_equal(again.positions, whole.positions)
    assert np.array_equal(again.omega, whole.omega)
    (tmp_path / "bad.ckpt").write_bytes(b"JOSTLE-CHECKPOINT\n" + b"\0" * 64)
    with pytest.raises(ValueError):
        jostle.Simulation.restart(tmp_path / "bad.ckpt")


# --- drawing ----------------------------------------------------------------------


@needs_gpu
def test_render_draws_the_spheres():
    sim = jostle.Simulation(n=400, scene="lattice", engine="cpu-grid")
    img = sim.render(width=160, height=120)
    assert img.shape == (120, 160, 4) and img.dtype == np.uint8
    assert (img[..., 3] == 255).all()
    # The spheres' own colour (steel blue) appears: blue over red.
    blue = (img[..., 2].astype(int) - img[..., 0]) > 40
    assert blue.sum() > 200
    by_height = sim.render(width=160, height=120, color_by="height")
    assert not np.array_equal(by_height, img)
    with pytest.raises(ValueError, match="mode"):
        sim.render(mode="ascii")
    with pytest.raises(ValueError, match="image size"):
        sim.render(width=0)


@needs_gpu
def test_repr_png_is_a_png_of_the_default_size():
    sim = jostle.Simulation(n=100, scene="lattice", engine="gpu-brute")
    png = sim._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", png[16:24])
    assert (width, height) == (640, 480)


# --- files --------------------------------------------------------------------------


def test_write_read_and_trajectory(tmp_path):
    sim = jostle.Simulation(n=120, scene="random", engine="cpu-seq")
    frames = []
    for _ in range(3):
        frames.append(sim.frame())
        sim.step(5)
    path = jostle.write(tmp_path / "t.dump", frames)
    assert Path(path) == tmp_path / "t.dump"
    t = jostle.Trajectory(tmp_path / "t.dump")
    assert len(t) == 3 and t.format == "lammps"
    assert [f["timestep"] for f in t] == [0, 5, 10]
    last = t[-1]
    assert np.array_equal(last["positions"].astype(np.float32), frames[2]["positions"].astype(np.float32))
    assert last["id"].dtype == np.int64 and (np.sort(last["id"]) == np.arange(1, 121)).all()
    with pytest.raises(IndexError):
        t[3]
    with pytest.raises(IndexError):
        t[-4]
    one = jostle.read(tmp_path / "t.dump", frame=1)
    assert one["timestep"] == 5 and one["positions"].shape == (120, 3)


def test_columns_box_and_formats_round_trip(tmp_path):
    n = 10
    frame = {
        "positions": np.arange(3 * n, dtype=np.float64).reshape(n, 3) / 10,
        "radii": np.full(n, 0.05),
        "velocities": np.ones((n, 3)),
        "type": np.arange(n) % 3 + 1,
        "species": ["Ar" if i % 2 else "Ne" for i in range(n)],
        "c_pe": np.linspace(-1, 1, n),
        "box": {"origin": np.zeros(3), "cell": np.eye(3) * 4, "pbc": np.array([True, False, True])},
        "timestep": 7,
        "time": 0.5,
    }
    for ext in ["xyz", "dump", "vtp", "vtu", "csv"]:
        path = tmp_path / f"f.{ext}"
        jostle.write(path, frame)
        back = jostle.read(path)
        np.testing.assert_allclose(back["positions"], frame["positions"], err_msg=ext)
        np.testing.assert_allclose(back["c_pe"], frame["c_pe"], err_msg=ext)
        assert list(back["type"]) == list(frame["type"]), ext
    xyz = jostle.read(tmp_path / "f.xyz")
    assert xyz["species"] == frame["species"]
    assert list(xyz["box"]["pbc"]) == [True, False, True]
    np.testing.assert_allclose(xyz["box"]["cell"], np.eye(3) * 4)


def test_write_refuses_bad_frames_and_leaves_nothing(tmp_path):
    good = {"positions": np.zeros((3, 3))}
    with pytest.raises(ValueError, match="positions"):
        jostle.write(tmp_path / "a.dump", {"radii": np.ones(3)})
    with pytest.raises(ValueError, match="holds one"):
        jostle.write(tmp_path / "a.vtp", [good, good])
    with pytest.raises(ValueError):
        jostle.write(tmp_path / "a.dump", [good, {"positions": np.full((3, 3), np.nan)}])
    with pytest.raises(ValueError, match="format"):
        jostle.write(tmp_path / "a.dump", good, format="word")
    with pytest.raises(OSError):
        jostle.write(tmp_path / "missing" / "a.dump", good)
    assert not list(tmp_path.glob("a.*"))


def test_reading_a_malformed_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.dump"
    bad.write_text("ITEM: TIMESTEP\nzero\n")
    with pytest.raises(ValueError, match="bad.dump"):
        jostle.read(bad)
    with pytest.raises(OSError):
        jostle.read(tmp_path / "nowhere.dump")


def test_adapters_is_what_jostle_info_lists():
    adapters = jostle.adapters()
    info = cli("info").stdout
    assert f"adapters found: {len(adapters)}" in info
    for a in adapters:
        assert a["name"] in info
        assert {"name", "backend", "device_type", "driver", "software", "chosen"} <= set(a)
    chosen = [a for a in adapters if a["chosen"]]
    if chosen:
        assert f"{chosen[0]['max_spheres']}" in info


# --- threads and Ctrl-C -------------------------------------------------------------


def test_the_gil_is_released_while_stepping():
    sim = jostle.Simulation(n=3000, scene="random", engine="cpu-seq")
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    started = time.perf_counter()
    t = threading.Thread(target=tick)
    t.start()
    try:
        sim.step(40)
    finally:
        ended = time.perf_counter()
        stop.set()
        t.join()
    during = [x for x in ticks if started < x < ended]
    # About one tick a millisecond while the step ran: the thread was not
    # blocked for the duration of a chunk.
    assert ended - started > 0.05
    assert len(during) > 0.2 * (ended - started) * 1000


CTRL_C_SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    import jostle
    sim = jostle.Simulation(n=2000, scene="random", engine="cpu-seq")
    print("ready", flush=True)
    try:
        sim.step(10**6)
        result = {"interrupted": False}
    except KeyboardInterrupt:
        done = sim.steps_done
        finite = bool(np.isfinite(sim.positions).all())
        sim.step(3)
        result = {"interrupted": True, "done": done, "finite": finite, "after": sim.steps_done}
    print(json.dumps(result), flush=True)
""")


def test_ctrl_c_stops_a_long_step_and_leaves_a_usable_simulation():
    p = subprocess.Popen([sys.executable, "-c", CTRL_C_SCRIPT], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    result = json.loads(out.strip().splitlines()[-1])
    assert result["interrupted"], result
    assert 0 < result["done"] < 10**6
    assert result["finite"] and result["after"] == result["done"] + 3


# --- the documentation ---------------------------------------------------------------


def test_every_python_block_in_the_readme_and_the_guide_runs(tmp_path, monkeypatch):
    # The docs' Python cannot rot either (tests/docs.rs runs their shell
    # blocks): each ```python block runs as it is, in a fresh folder.
    import re

    files = [ROOT / "README.md", *sorted((ROOT / "docs" / "src").rglob("*.md"))]
    blocks = [
        (f.name, code)
        for f in files
        for code in re.findall(r"^```python\n(.*?)^```", f.read_text(), re.S | re.M)
    ]
    assert len(blocks) >= 2, blocks
    for k, (name, code) in enumerate(blocks):
        folder = tmp_path / f"block{k}"
        folder.mkdir()
        monkeypatch.chdir(folder)
        try:
            exec(compile(code, f"{name} block {k}", "exec"), {})
        except Exception as e:
            raise AssertionError(f"{name}: a Python block fails: {e!r}\n{code}") from e


def test_the_guide_api_section_is_what_the_stubs_declare():
    import ast

    stubs = ast.parse((ROOT / "python" / "jostle" / "_jostle.pyi").read_text())
    guide = (ROOT / "docs" / "src" / "python.md").read_text()
    api = guide.split("<!-- python-api -->")[1].split("<!-- /python-api -->")[0]
    declared = []
    for node in stubs.body:
        if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            declared.append(node.name)
            if node.name in ("Simulation", "Trajectory"):
                declared += [f.name for f in node.body if isinstance(f, ast.FunctionDef)
                             and (not f.name.startswith("_") or f.name == "_repr_png_")]
        elif isinstance(node, ast.FunctionDef):
            declared.append(node.name)
        elif isinstance(node, ast.AnnAssign) and not node.target.id.startswith("_"):
            declared.append(node.target.id)
    declared.append("__version__")
    missing = sorted({d for d in declared if d not in api})
    assert not missing, f"in the stubs but not in the guide's API section: {missing}"
    # And the other way: every public name the module has is in the stubs.
    public = {n for n in dir(jostle._jostle) if not n.startswith("_")}
    assert public <= set(declared), public - set(declared)
