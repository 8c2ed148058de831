"""Each class's most distinctive regions, and one mesh coloured by its distinction.

    PYTHONPATH=build/python /usr/bin/python3 examples/distinctive_regions.py [DB] [MESH] [OUT.ply]

DB defaults to the demo database (`distinct demo` writes distinct-demo/demo.db).
"""
import sys

import numpy as np

import distinct

path = sys.argv[1] if len(sys.argv) > 1 else "distinct-demo/demo.db"
with distinct.open(path, read_only=True) as db:
    scale = 0.25
    best = {}  # class -> (score, mesh, point)
    for row in db.query("SELECT mesh, class FROM mesh_classes"):
        scores = db.region_scores(row[0], scale=scale)
        if np.all(np.isnan(scores)):
            continue
        point = int(np.nanargmax(scores))
        best[row[1]] = max(best.get(row[1], (-1, "", 0)), (float(scores[point]), row[0], point))
    for cls, (score, mesh, point) in sorted(best.items()):
        print(f"{cls:12s} {mesh:15s} region {point:3d}  distinction {score:.3f} at scale {scale}")
    mesh = sys.argv[2] if len(sys.argv) > 2 else best[sorted(best)[0]][1]
    vertices, triangles, _ = db.mesh(mesh)
    values = np.nan_to_num(db.vertex_map(mesh, scale=scale), nan=0.0)
    t = (values - values.min()) / max(float(np.ptp(values)), 1e-9)  # this mesh's range: blue .. red
    colours = (np.stack([t, 0.2 * np.ones_like(t), 1 - t], axis=1) * 255).astype(np.uint8)
    out = sys.argv[3] if len(sys.argv) > 3 else f"{mesh}_distinction.ply"
    with open(out, "w") as f:
        f.write(f"ply\nformat ascii 1.0\nelement vertex {len(vertices)}\nproperty float x\nproperty float y\n"
                f"property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
                f"element face {len(triangles)}\nproperty list uchar int vertex_indices\nend_header\n")
        for v, c in zip(vertices, colours):
            f.write(f"{v[0]:.6g} {v[1]:.6g} {v[2]:.6g} {c[0]} {c[1]} {c[2]}\n")
        for tri in triangles:
            f.write(f"3 {tri[0]} {tri[1]} {tri[2]}\n")
    print(f"wrote {out}: {mesh} coloured by distinction at scale {scale} (blue low, red high)")
