"""Mesh names that make the same file name once unsafe characters are replaced (issue 38 item 5):
`a<b`, `a>b`, `a_b`, `a_b_1`, `a b`, `A:b`. The gallery's images, the viewer's data files and
the icons must be one file per mesh, and each viewer file must hold the mesh its index entry
names.
    gallery_names.py DISTINCT WORK_DIR
"""
import json
import os
import re
import shutil
import subprocess
import sys

cli, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(os.path.join(work, "meshes"))


def run(*args):
    r = subprocess.run([cli, *args], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("gallery_names: %s failed: %s" % (" ".join(args), r.stderr))
    return r.stdout


names = {"a<b": "mug", "a>b": "mug", "a_b": "mug", "a_b_1": "cup", "a b": "cup", "A:b": "cup"}
run("generate", "--database", os.path.join(work, "gen"), "--per-class", "3", "--seed", "3")
count = {"mug": 0, "cup": 0}
for name, shape in names.items():
    shutil.copy(os.path.join(work, "gen", "meshes", "%s_%02d.off" % (shape, count[shape])),
                os.path.join(work, "meshes", name + ".off"))
    count[shape] += 1
db = os.path.join(work, "names.db")
run("init", db)
run("ingest", db, os.path.join(work, "meshes"), "--points", "16", "--scales", "0.5,1")
stored = [line.split(",")[0] for line in run("sql", db, "SELECT name FROM meshes ORDER BY name", "-f", "csv").split("\n")[1:] if line]
if sorted(stored) != sorted(names):
    sys.exit("gallery_names: the meshes are %s" % stored)
for n, c in names.items():
    run("relabel", db, n, c, "--classification", "demo", "--create")
run("recompute", db)
gallery = os.path.join(work, "gallery")
run("gallery", db, "--out", gallery, "--size", "64", "--icon-size", "32", "--scale", "0.5")
run("icons", db, "--out", os.path.join(work, "icons"), "--size", "32")

problems = []
pngs = sorted(os.listdir(os.path.join(gallery, "img")))
renders = [p for p in pngs if not p.endswith(("-thumb.png", "-icon.png"))]
if len(renders) != len(names) or len(pngs) != 3 * len(names):
    problems.append("gallery images: %s" % pngs)
page = open(os.path.join(gallery, "index.html")).read()
shown = re.findall(r'<a href="img/([^"]+)\.png"><img src="img/\1-thumb\.png"', page)
if len(set(shown)) != len(names):
    problems.append("the page's cards show %s" % shown)
index = open(os.path.join(gallery, "viewer", "data", "index.js")).read()
entries = json.loads(index[index.index("(") + 1:index.rindex(")")])["meshes"]
files = [e["file"] for e in entries]
if len(set(files)) != len(names) or sorted(e["name"] for e in entries) != sorted(names):
    problems.append("viewer index: %s" % entries)
for e in entries:
    text = open(os.path.join(gallery, "viewer", "data", e["file"])).read()
    held = json.loads(text[text.index("(") + 1:text.rindex(")")])["name"]
    if held != e["name"]:
        problems.append("viewer file %s holds %s, its index entry names %s" % (e["file"], held, e["name"]))
icons = [p for p in os.listdir(os.path.join(work, "icons")) if p != "contact_sheet.png"]
if len(icons) != len(names):
    problems.append("icons: %s" % sorted(icons))
print("gallery names: %d meshes, %d gallery images, %d viewer files, %d icons" %
      (len(names), len(pngs), len(set(files)), len(icons)))
for p in problems:
    print("problem:", p)
print("gallery names: ok" if not problems else "gallery names: %d problems" % len(problems))
sys.exit(1 if problems else 0)
