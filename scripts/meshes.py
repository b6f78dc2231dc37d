#!/usr/bin/env python3
"""Writes the meshes the ready cases in docs/src/cases/ use, as Wavefront
OBJ (small, text, diffable), with nothing but the standard library:

  silo-floor.obj   the flat floor of docs/src/cases/silo*.toml: an annulus
                   in the y = 0 plane from the orifice (radius 6 mm) to
                   26 mm (past the silo's 24 mm wall), 48 segments round.
  drum.obj         the drum of docs/src/cases/drum.toml as a mesh (for
                   drum-mesh.toml): radius 10 cm about the z axis from
                   z = -3 cm to 3 cm, 96 facets round, 4 rows along,
                   both ends closed.

Run it from anywhere: python3 scripts/meshes.py. The case files move and
scale the meshes on load (translate, scale), so these are in their own
frame.
"""
import math
import pathlib

CASES = pathlib.Path(__file__).resolve().parent.parent / "docs" / "src" / "cases"


def annulus(inner, outer, around):
    """Vertices and triangles of a flat ring in y = 0, normal +y."""
    verts, faces = [], []
    for k in range(around):
        a = 2 * math.pi * k / around
        for r in (inner, outer):
            verts.append((r * math.cos(a), 0.0, -r * math.sin(a)))
    for k in range(around):
        i0, o0 = 2 * k, 2 * k + 1
        i1, o1 = (2 * k + 2) % (2 * around), (2 * k + 3) % (2 * around)
        faces.append((i0, o0, o1))
        faces.append((i0, o1, i1))
    return verts, faces


def drum(radius, lo, hi, around, along):
    """A capped cylinder about the z axis, normals out."""
    verts, faces = [], []

    def ring(j):
        z = lo + (hi - lo) * j / along
        return [(radius * math.cos(2 * math.pi * k / around),
                 radius * math.sin(2 * math.pi * k / around), z) for k in range(around)]

    for j in range(along + 1):
        verts += ring(j)
    at = lambda k, j: j * around + k % around
    for j in range(along):
        for k in range(around):
            a, b, c, d = at(k, j), at(k + 1, j), at(k + 1, j + 1), at(k, j + 1)
            faces += [(a, b, c), (a, c, d)]
    for z, j, flip in ((lo, 0, True), (hi, along, False)):
        verts.append((0.0, 0.0, z))
        centre = len(verts) - 1
        for k in range(around):
            a, b = at(k, j), at(k + 1, j)
            faces.append((centre, b, a) if flip else (centre, a, b))
    return verts, faces


def write_obj(path, verts, faces, comment):
    lines = [f"# {comment}", "# written by scripts/meshes.py"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path} ({len(faces)} triangles)")


if __name__ == "__main__":
    v, f = annulus(0.006, 0.026, 48)
    write_obj(CASES / "silo-floor.obj", v, f, "a silo's floor: a ring from r = 6 mm to 26 mm")
    v, f = drum(0.1, -0.03, 0.03, 96, 4)
    write_obj(CASES / "drum.obj", v, f, "a drum: r = 10 cm, z from -3 to 3 cm, capped")
