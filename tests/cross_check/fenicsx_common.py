"""Shared pieces of the FEniCSx cross-check and verification tests: locating the programs,
skipping (exit 77) when DOLFINx or a program is missing, a heterogeneous porosity field and a
case writer."""

import os
import shutil
import subprocess
import sys
import unittest

SKIP = 77
SOURCE_DIR = os.environ.get("SANDCOSIM_SOURCE_DIR",
                            os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
BINARY_DIR = os.environ.get("SANDCOSIM_BINARY_DIR", os.path.join(SOURCE_DIR, "build"))
FENICSX_DIR = os.path.join(SOURCE_DIR, "flow_solver", "fenicsx")
FLOW_FENICSX = os.path.join(BINARY_DIR, "bin", "flow_fenicsx")
FLOW_SOLVER = os.path.join(BINARY_DIR, "bin", "flow_solver")
MPIRUN = shutil.which("mpirun") or "mpirun"

for p in (FENICSX_DIR, os.path.join(SOURCE_DIR, "coupler", "python")):
    if p not in sys.path:
        sys.path.insert(0, p)

# Containers: root, more ranks than cores, no ptrace-based shared-memory copies.
MPI_ENV = dict(os.environ, OMPI_MCA_btl_vader_single_copy_mechanism="none",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")


def dolfinx_missing():
    """None when dolfinx imports, else the reason."""
    try:
        import dolfinx  # noqa: F401
        import petsc4py  # noqa: F401
        import gmsh  # noqa: F401
    except ImportError as e:
        return str(e)
    return None


def skip_unless(*programs):
    """Exit 77 (ctest: skipped, never passed) when dolfinx or a program is missing."""
    why = dolfinx_missing()
    if why:
        print(f"SKIPPED: dolfinx cannot be imported ({why})")
        sys.exit(SKIP)
    for prog in programs:
        if not os.access(prog, os.X_OK):
            print(f"SKIPPED: {prog} is not built")
            sys.exit(SKIP)


def mpirun(n, argv, **kw):
    return subprocess.run([MPIRUN, "--allow-run-as-root", "--oversubscribe", "-n", str(n)] + argv,
                          env=MPI_ENV, capture_output=True, text=True, **kw)


def run(argv, **kw):
    return subprocess.run(argv, env=MPI_ENV, capture_output=True, text=True, **kw)


def heterogeneous_porosity(centroids, seed=5):
    """A porosity field with strong contrasts: bands at exactly 0 (floor: k = 0 -> floor) and
    exactly 1 (cap: k = inf -> cap), a smooth short-wavelength part (a wrong index map shows)
    and random noise."""
    import numpy as np

    rng = np.random.default_rng(seed)
    x, y = centroids[:, 0], centroids[:, 1]
    r = np.hypot(x, y)
    rmax = r.max()
    phi = 0.35 + 0.25 * np.sin(37.0 * x / rmax) * np.cos(23.0 * y / rmax)
    phi += 0.1 * rng.uniform(-1.0, 1.0, size=len(x))
    theta = np.arctan2(y, x)
    phi = np.where((theta > 0.3) & (theta < 0.9), 0.0, phi)  # a sector of grains: floor
    phi = np.where((theta > -2.0) & (theta < -1.4) & (r < 0.6 * rmax), 1.0, phi)  # empty: cap
    return np.clip(phi, 0.0, 1.0)


def write_case(path, mesh_lines, porosity_lines="", solver="direct", extra=""):
    with open(path, "w") as f:
        f.write(f"""schema = 1
[case]
name = "fenicsx_check"
[coupling]
windows = 2
[flow]
viscosity = 1.0e-3
thickness = 0.25
{extra}
[flow.mesh]
{mesh_lines}
[flow.boundary.outer]
pressure = 2.0e6
[flow.boundary.well]
pressure = 1.0e5
[flow.permeability]
law = "kozeny_carman"
coefficient = 1.0e-10
floor = 1.0e-18
cap = 1.0e-8
[flow.porosity]
{porosity_lines}
[flow.solver]
type = "{solver}"
rtol = 1.0e-13
""")


class Case(unittest.TestCase):
    maxDiff = None
