"""The README's tour ("A tour of the commands") run as written (issue 38 item 9): every line of
its shell blocks, read from README.md itself, in order, in an empty directory, with the built
`distinct` (and `distinct-mpi`, `mpirun`) first on PATH; nothing made by hand. A line that
fails stops the run and is named. `mpirun` lines are skipped where distinct-mpi is not built.
    tour_check.py README.md DISTINCT WORK_DIR [DISTINCT_MPI MPIEXEC] [--python PYTHON PYTHONPATH]
With --python, the README's Python example (the command after "From a fresh clone") then
runs on the tour's build/demo database and must print the output the README shows under it
(issue 38 item 10).
"""
import os
import re
import shutil
import subprocess
import sys
import time

args = sys.argv[1:]
python = pythonpath = None
if "--python" in args:
    at = args.index("--python")
    python, pythonpath = args[at + 1], args[at + 2]
    del args[at:at + 3]
readme, distinct, work = args[0], args[1], args[2]
distinct_mpi = args[3] if len(args) > 3 else ""
mpiexec = args[4] if len(args) > 4 else ""
text = open(readme, encoding="utf-8").read()
m = re.search(r"^## A tour of the commands\s*$(.*?)(?=^## |\Z)", text, re.M | re.S)
if not m:
    sys.exit("tour_check: README.md has no section 'A tour of the commands'")
lines, inside = [], False
for line in m.group(1).split("\n"):
    if re.match(r"^```", line):
        inside = not inside
        continue
    if inside and line.strip() and not line.lstrip().startswith("#"):
        lines.append(line)

shutil.rmtree(work, ignore_errors=True)
bin_dir = os.path.join(work, "bin")
os.makedirs(bin_dir)
os.symlink(os.path.abspath(distinct), os.path.join(bin_dir, "distinct"))
have_mpi = bool(distinct_mpi and mpiexec and os.path.exists(distinct_mpi))
if have_mpi:
    os.symlink(os.path.abspath(distinct_mpi), os.path.join(bin_dir, "distinct-mpi"))
    # mpirun as the README writes it; as root OpenMPI also wants --allow-run-as-root, and on
    # a machine with fewer cores than ranks --oversubscribe.
    extra = "--oversubscribe" + (" --allow-run-as-root" if os.getuid() == 0 else "")
    with open(os.path.join(bin_dir, "mpirun"), "w") as f:
        f.write('#!/bin/sh\nexec "%s" %s "$@"\n' % (mpiexec, extra))
    os.chmod(os.path.join(bin_dir, "mpirun"), 0o755)
env = dict(os.environ, PATH=bin_dir + os.pathsep + os.environ.get("PATH", ""))

ran = skipped = 0
for line in lines:
    command = line.split("  #")[0].strip()
    if command.startswith("mpirun") and not have_mpi:
        print("skipped (no distinct-mpi): " + command)
        skipped += 1
        continue
    start = time.time()
    r = subprocess.run(["bash", "-c", "set -eo pipefail; " + line], cwd=work, env=env, capture_output=True, text=True)
    took = time.time() - start
    if r.returncode != 0:
        print("tour: FAILED (exit %d): %s\n%s%s" % (r.returncode, command, r.stdout[-1500:], r.stderr[-1500:]))
        sys.exit(1)
    print("%6.1f s  %s" % (took, command))
    ran += 1
if python:
    # The example's command block and the output block after it.
    m = re.search(r"```sh\n(PYTHONPATH=build/python \S+ (examples/\S+) ([^\n]*))\n```\s*\n```\n(.*?)\n```", text, re.S)
    if not m:
        sys.exit("tour_check: no Python example with its output in README.md")
    script = os.path.join(os.path.dirname(os.path.abspath(readme)), m.group(2))
    r = subprocess.run([python, script, *m.group(3).split()], cwd=work, env=dict(env, PYTHONPATH=pythonpath),
                       capture_output=True, text=True)
    expected = m.group(4).strip().split("\n")
    got = r.stdout.strip().split("\n")
    if r.returncode != 0 or got != expected:
        print("tour: the README's Python example printed (exit %d):\n%s%s\nnot what the README shows:\n%s"
              % (r.returncode, r.stdout, r.stderr, "\n".join(expected)))
        sys.exit(1)
    print("python example: the %d lines the README shows" % len(expected))
print("tour: ok, %d lines run as written%s" % (ran, ", %d skipped" % skipped if skipped else ""))
