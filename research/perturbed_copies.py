#!/usr/bin/env python3
"""Perturbed copies of real classified meshes, for stores larger than the data we have
(docs/scale.md "Growth"): each copy is the mesh rigidly moved (a uniform random rotation and a
translation) with every vertex displaced by Gaussian noise of NOISE x its bounding-box diagonal,
so that no two descriptors coincide; a copy keeps its original's class.

  research/perturbed_copies.py OUT_DIR COPIES SEED DIR:CLA:PREFIX ...

DIR holds .off or .obj files named by the model ids of the PSB-format CLA file (SHREC07:
"17.off" is model 17; PSB: "m1298.obj" is model 1298); PREFIX is put before the class names.
Writes OUT_DIR/meshes/<name>_c<k>.off and OUT_DIR/order.txt: "<file> <class>" per line, the
originals shuffled once (SEED) and then copy 0 of each, copy 1 of each, ...; a store of N
meshes is made from the first N lines (so each size is a prefix of the next)."""
import math
import os
import random
import re
import sys
import zlib

NOISE = 0.001


def read_cla(path):
    """model id -> class (leaf classes of a PSB-format .cla)."""
    out, cls = {}, None
    with open(path) as f:
        lines = [l.split() for l in f]
    for parts in lines[2:]:
        if len(parts) == 3 and parts[2].isdigit() and not parts[0].isdigit():
            cls = parts[0]
        elif len(parts) == 1 and cls is not None:
            out[parts[0]] = cls
    return out


def read_mesh(path):
    verts, faces = [], []
    with open(path) as f:
        if path.endswith(".off"):
            tokens = f.read().split()
            if tokens[0] == "OFF":
                tokens = tokens[1:]
            elif tokens[0].startswith("OFF"):
                tokens[0] = tokens[0][3:]
            nv, nf = int(tokens[0]), int(tokens[1])
            at = 3
            for _ in range(nv):
                verts.append([float(t) for t in tokens[at:at + 3]])
                at += 3
            for _ in range(nf):
                n = int(tokens[at])
                faces.append([int(t) for t in tokens[at + 1:at + 1 + n]])
                at += 1 + n
        else:
            for line in f:
                if line.startswith("v "):
                    verts.append([float(t) for t in line.split()[1:4]])
                elif line.startswith("f "):
                    faces.append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
    return verts, faces


def rotation(rng):
    # Uniform random rotation from a unit quaternion (Shoemake).
    u1, u2, u3 = rng.random(), rng.random(), rng.random()
    a, b = math.sqrt(1 - u1), math.sqrt(u1)
    w, x, y, z = a * math.sin(2 * math.pi * u2), a * math.cos(2 * math.pi * u2), b * math.sin(2 * math.pi * u3), b * math.cos(2 * math.pi * u3)
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def write_copy(verts, faces, rng, path):
    lo = [min(v[i] for v in verts) for i in range(3)]
    hi = [max(v[i] for v in verts) for i in range(3)]
    diag = math.sqrt(sum((h - l) ** 2 for h, l in zip(hi, lo))) or 1.0
    r = rotation(rng)
    t = [rng.uniform(-diag, diag) for _ in range(3)]
    s = NOISE * diag
    with open(path + ".part", "w") as f:
        f.write("OFF\n%d %d 0\n" % (len(verts), len(faces)))
        for v in verts:
            p = [v[i] + rng.gauss(0, s) for i in range(3)]
            q = [r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i] for i in range(3)]
            f.write("%.7g %.7g %.7g\n" % tuple(q))
        for face in faces:
            f.write("%d %s\n" % (len(face), " ".join(map(str, face))))
    os.replace(path + ".part", path)


def main():
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    out, copies, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    originals = []  # (path, name, class)
    for spec in sys.argv[4:]:
        d, cla, prefix = spec.split(":")
        classes = read_cla(cla)
        for name in sorted(os.listdir(d)):
            m = re.fullmatch(r"m?(\d+)\.(off|obj)", name)
            if m and m.group(1) in classes:
                originals.append((os.path.join(d, name), name.rsplit(".", 1)[0], prefix + classes[m.group(1)]))
    rng = random.Random(seed)
    rng.shuffle(originals)
    os.makedirs(os.path.join(out, "meshes"), exist_ok=True)
    lines = []
    for k in range(copies):
        for path, name, cls in originals:
            lines.append((f"{name}_c{k}", cls, path))
    cache = {}
    with open(os.path.join(out, "order.txt"), "w") as order:
        for i, (name, cls, path) in enumerate(lines):
            target = os.path.join(out, "meshes", name + ".off")
            if not os.path.exists(target):
                if path not in cache:
                    cache.clear()
                    cache[path] = read_mesh(path)
                verts, faces = cache[path]
                write_copy(verts, faces, random.Random(zlib.crc32(f"{seed}:{name}".encode())), target)
            order.write(f"{target} {cls}\n")
            if (i + 1) % 500 == 0:
                print(f"{i + 1} of {len(lines)} copies", file=sys.stderr)


if __name__ == "__main__":
    main()
