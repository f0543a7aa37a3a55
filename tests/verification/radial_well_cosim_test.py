#!/usr/bin/python3
"""cases/radial_well through cosim: the `make run` case, checked.

1. The case as it is (2200 discs, exact maps, overlap forces, Kozeny-Carman permeability,
   flow_solver primary and the FEniCSx model as shadow): cosim exits 0 and coupling.h5 shows
   every conservation check passing at every window (status ok, or n/a only where the check has no
   data: action_reaction in window 0, fluid_mass and shadow_pressure in the final state). The
   force per grain is radial and, binned in r, equals the FEM pressure gradient the grains sit
   in; its departure from Thiem is that of the FEM gradient itself (the mapped porosity is not
   uniform enough for Thiem under Kozeny-Carman, see cases/radial_well/README.md).
2. The same case with a uniform permeability (flow.permeability.law = "constant", so the
   pressure is Thiem's whatever the packing): binned in r, the inward radial force per unit
   grain volume F_r / (pi r_p^2 t) matches (p_e - p_w) / (r ln(r_e/r_w)).

Without dolfinx the shadow is dropped (--shadow none is not a switch: the case is copied
without [participants.shadow]) and the shadow check is reported n/a.
"""

import os
import re
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SKIP = 77
SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BINARY = Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build"))
COSIM = BINARY / "bin" / "cosim"
CASE = SOURCE / "cases" / "radial_well" / "case.toml"

R_W, R_E, P_E, P_W, T = 0.01, 0.03, 1.0e6, 0.0, 1.0  # m, m, Pa, Pa, m: the case's values
N_BINS = 10  # 2 mm rings, each holding 120-300 grains and 40-140 triangles


def have_dolfinx():
    try:
        import dolfinx  # noqa: F401
    except ImportError:
        return False
    return True


def case_text(constant_k=False, shadow=True):
    text = CASE.read_text()
    if constant_k:
        # k of phi = 0.3 under the case's law: the standalone value (README).
        text, n = re.subn(r'(?m)^law = "kozeny_carman".*$',
                          'law = "constant"\nvalue = 5.5102e-12', text)
        assert n == 1
    if not shadow:
        text, n = re.subn(r'(?ms)^\[participants\.shadow\]\n.*?(?=^\[)', "", text)
        assert n == 1
    return text


def run_case(text, windows, tmp):
    case = Path(tmp) / "case.toml"
    case.write_text(text)
    out = Path(tmp) / "out"
    # SANDCOSIM_DEM names the DEM engine (cpp: dem_solver; lammps: dem_solver/lammps).
    args = [str(COSIM), "run", str(case), "--no-progress", "--out", str(out),
            "--dem", os.environ.get("SANDCOSIM_DEM", "cpp")]
    if windows:
        args += ["--windows", str(windows)]
    r = subprocess.run(args, capture_output=True, text=True, timeout=500)
    return r, out


def pressure_gradients(xy, tri, p):
    import numpy as np
    x = xy[tri]
    pp = p[tri]
    a = x[:, 1] - x[:, 0]
    c = x[:, 2] - x[:, 0]
    det = a[:, 0] * c[:, 1] - a[:, 1] * c[:, 0]
    r1 = pp[:, 1] - pp[:, 0]
    r2 = pp[:, 2] - pp[:, 0]
    return np.stack([(r1 * c[:, 1] - a[:, 1] * r2) / det, (a[:, 0] * r2 - c[:, 0] * r1) / det], 1)


def binned(out, window):
    """Per ring: mean inward radial force per grain volume / Thiem, mean |tangential| / Thiem,
    and the solid-weighted mean radial FEM gradient of the triangles / Thiem."""
    import h5py
    import numpy as np
    with h5py.File(out / "dem.h5", "r") as f:
        with_force = [g for _, g in sorted(f["snapshots"].items()) if "fluid_force" in g]
        g = with_force[window]
        pos, rad, force = g["position"][...], g["radius"][...], g["fluid_force"][...]
    with h5py.File(out / "coupling.h5", "r") as f:
        xy, tri, area = f["mesh/xy"][...], f["mesh/triangles"][...], f["mesh/areas"][...]
        phi, p = f["windows/porosity"][window], f["windows/pressure"][window]
    log = np.log(R_E / R_W)
    r = np.hypot(pos[:, 0], pos[:, 1])
    er = pos / r[:, None]
    vol = np.pi * rad**2 * T
    f_in = -(force * er).sum(1) / vol  # Pa/m, inward: dp/dr > 0 pushes grains to the well
    f_t = (-force[:, 0] * er[:, 1] + force[:, 1] * er[:, 0]) / vol
    thiem = (P_E - P_W) / (r * log)
    cen = xy[tri].mean(1)
    rc = np.hypot(cen[:, 0], cen[:, 1])
    g = pressure_gradients(xy, tri, p)
    g_r = (g * cen / rc[:, None]).sum(1)
    solid = (1.0 - phi) * area
    edges = np.linspace(R_W, R_E, N_BINS + 1)
    rows = []
    for i in range(N_BINS):
        m = (r >= edges[i]) & (r < edges[i + 1])
        mt = (rc >= edges[i]) & (rc < edges[i + 1])
        fem = (g_r[mt] * solid[mt]).sum() / (((P_E - P_W) / (rc[mt] * log)) * solid[mt]).sum()
        rows.append((edges[i], int(m.sum()), float(np.mean(f_in[m] / thiem[m])),
                     float(np.mean(np.abs(f_t[m])) / np.mean(thiem[m])), float(fem)))
    return rows


def print_rows(title, rows):
    print(title)
    print("  r_in [mm]  grains  F_r/V / Thiem  |F_t|/V / Thiem  FEM grad / Thiem")
    for r0, n, fr, ft, fem in rows:
        print(f"  {1e3 * r0:8.1f}  {n:6d}  {fr:13.4f}  {ft:15.4f}  {fem:16.4f}")


class RadialWell(unittest.TestCase):
    def test_case_checks_every_window_and_force_follows_the_fem_gradient(self):
        import h5py
        import numpy as np
        shadow = have_dolfinx()
        with tempfile.TemporaryDirectory(prefix="radial_well") as tmp:
            r, out = run_case(case_text(shadow=shadow), None, tmp)
            self.assertEqual(r.returncode, 0, r.stdout[-3000:] + r.stderr[-3000:])
            with h5py.File(out / "coupling.h5", "r") as f:
                n = int(f.attrs["windows"])
                self.assertEqual(len(f["windows/index"]), n + 1)
                for name in ["solid_volume", "fluid_mass", "action_reaction", "inventory",
                             "shadow_pressure"]:
                    g = f["checks"][name]
                    self.assertEqual(g.attrs["action"].decode() if isinstance(
                        g.attrs["action"], bytes) else g.attrs["action"], "fail", name)
                    status = g["status"][...]
                    rel = g["rel_error"][...]
                    tol = float(g.attrs["tolerance"])
                    # n/a where the check has no data: no previous window (action_reaction,
                    # window 0), no PRESSURE (final state), no shadow (dolfinx missing).
                    allowed_na = set()
                    if name == "action_reaction":
                        allowed_na = {0}
                    if name in ("fluid_mass", "shadow_pressure"):
                        allowed_na = {n}
                    if name == "shadow_pressure" and not shadow:
                        allowed_na = set(range(n + 1))
                    for k in range(n + 1):
                        if k in allowed_na:
                            self.assertEqual(status[k], -1, f"{name} window {k}")
                            continue
                        self.assertEqual(status[k], 0, f"{name} window {k}: rel {rel[k]}")
                        self.assertLessEqual(rel[k], tol, f"{name} window {k}")
                    print(f"{name}: max rel error {np.nanmax(rel) if np.isfinite(rel).any() else float('nan'):.2e} (tolerance {tol:.0e})")
            rows = binned(out, 0)
            print_rows("radial_well (Kozeny-Carman), window 0:", rows)
            for r0, n_grains, fr, ft, fem in rows:
                self.assertGreater(n_grains, 50)
                # The overlap force is -t sum_e |P ∩ T_e| grad p_e: binned, it is the solid-
                # weighted FEM gradient of the ring up to the grains and triangles that straddle
                # the ring's edges (measured within 6.3 %, 1-4 % in most rings).
                self.assertAlmostEqual(fr / fem, 1.0, delta=0.15, msg=f"ring at {r0}")
                # Inward and mostly radial: the tangential part is the triangle-to-triangle
                # scatter of the gradient in a heterogeneous porosity (measured <= 0.25).
                self.assertGreater(fr, 0.3)
                self.assertLess(ft, 0.4 * fr)

    def test_uniform_permeability_force_is_thiem(self):
        shadow = have_dolfinx()
        with tempfile.TemporaryDirectory(prefix="radial_well_k") as tmp:
            r, out = run_case(case_text(constant_k=True, shadow=shadow), 2, tmp)
            self.assertEqual(r.returncode, 0, r.stdout[-3000:] + r.stderr[-3000:])
            for window in (0, 1):
                rows = binned(out, window)
                print_rows(f"radial_well, uniform k, window {window}:", rows)
                for r0, n_grains, fr, ft, fem in rows:
                    # P1 gradients of ln r on triangles of h/r = 0.1-0.25 scatter 3-6 % grain to
                    # grain (measured); a ring averages >= 40 triangles, so its mean is within
                    # 2.2 % of Thiem (measured) and within 5 % asserted. The FEM gradient itself
                    # is within 2.8 % (measured).
                    self.assertAlmostEqual(fr, 1.0, delta=0.05, msg=f"ring at {r0}")
                    self.assertAlmostEqual(fem, 1.0, delta=0.05, msg=f"FEM, ring at {r0}")
                    # Radial: the tangential scatter is the same P1 error (measured <= 0.04).
                    self.assertLess(ft, 0.08)


if __name__ == "__main__":
    if not COSIM.exists():
        print("cosim not built:", COSIM)
        sys.exit(SKIP)
    res = unittest.main(exit=False, verbosity=2).result
    sys.exit(0 if res.wasSuccessful() else 1)
