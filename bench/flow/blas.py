#!/usr/bin/python3
"""The direct solver (CHOLMOD) by factorisation and BLAS, side by side in one run: flow_bench
--solvers direct on the same cached meshes, simplicial (no BLAS: the project's default) and
supernodal (dense blocks through the BLAS) with the reference BLAS and with OpenBLAS, each BLAS
chosen for the process with LD_LIBRARY_PATH (Debian's libblas.so.3 / liblapack.so.3
alternatives), runs interleaved, one thread each (OPENBLAS_NUM_THREADS=1).

    bench/flow/blas.py [--sizes 1e4,1e5,1e6] [--repeat 3] [--out DIR]

Needs Debian's libopenblas0-serial (scripts/install-deps installs it). Prints, per size and
BLAS, the first exchange (symbolic analysis + factorisation) and the mean later exchange
(refactorisation + solve), best of the repeats, and the ratio reference / OpenBLAS.
"""
import argparse
import csv
import os
import subprocess
import sys
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[2]
LIB = Path("/usr/lib/x86_64-linux-gnu")
BLAS = {
    "reference": [LIB / "blas", LIB / "lapack"],
    "openblas": [LIB / "openblas-serial"],
}
# (label, factorisation, BLAS)
VARIANTS = [("simplicial", "simplicial", "reference"),
            ("supernodal+reference", "supernodal", "reference"),
            ("supernodal+openblas", "supernodal", "openblas")]


def resolved_blas(bench, env):
    """The libblas.so.3 the loader picks for flow_bench under env (ldd), so a run says which."""
    out = subprocess.run(["ldd", str(bench)], capture_output=True, text=True, env=env).stdout
    for line in out.splitlines():
        if "libblas.so.3" in line:
            return line.split("=>")[1].split("(")[0].strip()
    return "?"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e4,1e5,1e6")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--exchanges", type=int, default=4)
    ap.add_argument("--build", default=os.environ.get("BUILD_DIR", str(SOURCE / "build")))
    ap.add_argument("--out", default=str(SOURCE / "out" / "bench" / "blas"))
    a = ap.parse_args()
    bench = Path(a.build) / "bin" / "flow_bench"
    if not bench.exists():
        sys.exit(f"{bench} not built: make build")
    missing = [str(d) for dirs in BLAS.values() for d in dirs if not (d / "libblas.so.3").exists()
               and not (d / "liblapack.so.3").exists()]
    if missing:
        sys.exit("blas.py: missing " + ", ".join(missing) + " (apt-get install libopenblas0-serial)")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    best = {}
    for rep in range(a.repeat):
        for name, factorisation, blas in VARIANTS:
            env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
                       LD_LIBRARY_PATH=":".join(str(d) for d in BLAS[blas]))
            f = out / f"{name}_{rep}.csv"
            subprocess.run([str(bench), "--sizes", a.sizes, "--solvers", "direct", "--exchanges",
                            str(a.exchanges), "--csv", str(f), "--mesh-cache", str(out / "meshes"),
                            "--factorisation", factorisation],
                           env=env, check=True, stdout=subprocess.DEVNULL)
            print(f"repeat {rep + 1}/{a.repeat} {name}: {resolved_blas(bench, env)}",
                  file=sys.stderr)
            for r in csv.DictReader(open(f)):
                key = (int(r["n_unknowns"]), name)
                row = (float(r["total_s"]), float(r["first_total_s"]), float(r["l2_error"]))
                if key not in best or row[0] < best[key][0]:
                    best[key] = row
    print(f"{'unknowns':>9} {'CHOLMOD':<22} {'first (s)':>10} {'per exchange (s)':>17} "
          f"{'L2 err':>10} {'simplicial / this':>18}")
    for n in sorted({k[0] for k in best}):
        base = best[(n, "simplicial")][0]
        for name, _, _ in VARIANTS:
            per, first, l2 = best[(n, name)]
            print(f"{n:>9} {name:<22} {first:>10.4f} {per:>17.4f} {l2:>10.3e} "
                  f"{base / per:>17.2f}x")


if __name__ == "__main__":
    main()
