#!/usr/bin/python3
"""The polydisperse bed with side walls for run.sh's `poly` mode: the same discs for both codes.

    /usr/bin/python3 poly_scene.py --n 20000 --spread 0.2 --dem build/bin/dem_solver --out DIR

Radii uniform in r (1 +- spread), r = 0.5 mm, in a square box whose area gives them a solid
fraction of 0.80 (below jamming, so the bed still settles under gravity in the timed steps);
dem_solver's compression packing (radius growth in the closed box, no gravity, seed 1) places
them, and that one state is what both codes start from: DIR/case.toml (dem_solver, particles
from DIR/packing.h5) and DIR/poly.data (LAMMPS read_data, atom_style sphere). The timed scene
is the shared scene's contact law (Hooke kn = 1e4 N/m, gamma_n = 50 1/s, tangential history kt
= 2/7 kn, gamma_t = 25 1/s, mu = 0.5) on the discs and on three walls (the floor and both
sides; the top is open), gravity 9.81, dt = 1e-6 s, skin 0.1 mm, mass 2.65 kg/m^2 x pi r^2
(dem_solver: density 2650 x thickness 1 mm; LAMMPS: set density/disc 2.65), disc inertia.
Prints the box width (m) for the LAMMPS input's side wall.
"""
from __future__ import annotations

import argparse
import math
import subprocess
import sys
from pathlib import Path

LAW = """[dem.contact]
normal = "hooke"
kn = 1.0e4
damping = "gamma"
gamma_n = 50.0
tangential = "linear_history"
kt = 2857.142857142857
gamma_t = 25.0
mu = 0.5
"""


def walls(w: float, h: float | None) -> str:
    out = ['[[dem.walls]]\nkind = "line"\npoint = [0.0, 0.0]\nnormal = [0.0, 1.0]\n',
           '[[dem.walls]]\nkind = "line"\npoint = [0.0, 0.0]\nnormal = [1.0, 0.0]\n',
           f'[[dem.walls]]\nkind = "line"\npoint = [{w!r}, 0.0]\nnormal = [-1.0, 0.0]\n']
    if h is not None:  # the lid, for the packing only
        out.append(f'[[dem.walls]]\nkind = "line"\npoint = [0.0, {h!r}]\nnormal = [0.0, -1.0]\n')
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--spread", type=float, required=True, help="radii in r (1 +- spread)")
    ap.add_argument("--dem", type=Path, required=True, help="the dem_solver program")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--steps", type=int, default=2500, help="steps of the timed case")
    a = ap.parse_args()
    if not (0.0 <= a.spread < 1.0) or a.n < 100:
        sys.exit(f"poly_scene: --spread {a.spread} must be in [0, 1) and --n {a.n} at least 100")
    r = 5.0e-4
    mean_r2 = r * r * (1.0 + a.spread ** 2 / 3.0)
    side = math.sqrt(a.n * math.pi * mean_r2 / 0.80)
    a.out.mkdir(parents=True, exist_ok=True)
    common = f"""schema = 1
[coupling]
windows = 1

[dem]
thickness = 1.0e-3
density = 2650.0
gravity = [0.0, GRAVITY]
threads = 1

[dem.domain]
xmin = 0.0
xmax = {side!r}
ymin = 0.0
ymax = {side!r}

{LAW}
[dem.time]
dt = 1.0e-6
skin = 1.0e-4
"""
    pack = a.out / "packing_case.toml"
    pack.write_text(common.replace("GRAVITY", "0.0") + f"""steps = 1

[case]
name = "poly_packing"

[dem.particles]
source = "packing"

[dem.packing]
n = {a.n}
radius_min = {r * (1.0 - a.spread)!r}
radius_max = {r * (1.0 + a.spread)!r}
region = "box"
method = "compression"
seed = 1
settle_steps = 4000
output = "packing.h5"

{walls(side, side)}
[dem.output]
every = 100000000
progress = false
""")
    run = subprocess.run([str(a.dem), "--standalone", str(pack), "--out", str(a.out / "pack")],
                         capture_output=True, text=True)
    if run.returncode != 0:
        sys.exit(f"poly_scene: the packing failed:\n{run.stderr[-2000:]}")
    packing = a.out / "pack" / "packing.h5"
    # The packing ends with the overlaps its settling left (about 1 % of r): accepted, as
    # LAMMPS accepts them.
    (a.out / "case.toml").write_text(common.replace("GRAVITY", "-9.81") + f"""steps = {a.steps}
energy_check_every = 100
overlap_tolerance = 0.5

[case]
name = "dem_vs_lammps_poly"

[dem.particles]
source = "file"
file = "{packing}"

{walls(side, None)}
[dem.output]
every = 100000000
contacts = false
progress = false
""")
    import h5py
    with h5py.File(packing, "r") as f:
        snaps = f["snapshots"]
        g = snaps[sorted(snaps.keys())[-1]]
        ids = g["id"][...]
        xy = g["position"][...].reshape(-1, 2)
        rad = g["radius"][...]
    lines = ["LAMMPS data file: poly_scene.py (the discs of packing.h5)", "",
             f"{len(ids)} atoms", "1 atom types", "",
             f"0.0 {side!r} xlo xhi", f"0.0 {2.0 * side!r} ylo yhi", "-5.0e-4 5.0e-4 zlo zhi",
             "", "Atoms # sphere", ""]
    # atom-ID type diameter density x y z (the density is replaced by set density/disc)
    lines += [f"{int(i) + 1} 1 {2.0 * float(q)!r} 2650.0 {float(p[0])!r} {float(p[1])!r} 0.0"
              for i, q, p in zip(ids, rad, xy)]
    (a.out / "poly.data").write_text("\n".join(lines) + "\n")
    print(f"{side!r}")


if __name__ == "__main__":
    main()
