#!/usr/bin/env python3
"""Writes the meshes the ready cases in docs/src/cases/ use, as Wavefront
OBJ (small, text, diffable), with nothing but the standard library:

  silo-floor.obj   the flat floor of docs/src/cases/silo*.toml: an annulus
                   in the y = 0 plane from the orifice (radius 6 mm) to
                   26 mm (past the silo's 24 mm wall), 48 segments round.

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


def write_obj(path, verts, faces, comment):
    lines = [f"# {comment}", "# written by scripts/meshes.py"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path} ({len(faces)} triangles)")


if __name__ == "__main__":
    v, f = annulus(0.006, 0.026, 48)
    write_obj(CASES / "silo-floor.obj", v, f, "a silo's floor: a ring from r = 6 mm to 26 mm")
