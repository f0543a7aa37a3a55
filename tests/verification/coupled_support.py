"""Shared pieces of the coupled verification tests (coupled_seepage_bed_test.py,
coupled_heave_onset_test.py): where the programs are, running a case through cosim, and reading
coupling.h5 / dem.h5 the way docs/OUTPUT.md describes them."""

import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

BIN = Path(os.environ.get("SANDCOSIM_BINARY_DIR",
                          Path(__file__).resolve().parents[2] / "build")) / "bin"
SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(SOURCE / "coupler" / "python"))

from sandcosim.case_file import load_case  # noqa: E402  (needs the path above)

# The conservation checks the cases must pass ("ok" = status 0) whenever they apply.
CHECKS = ("solid_volume", "fluid_mass", "action_reaction", "inventory")
STATUS_NA = -1


def programs_missing():
    dem = "lammps_dem" if DEM_ENGINE == "lammps" else "dem_solver"
    return [p for p in ("cosim", dem, "flow_solver") if not (BIN / p).exists()]


def run(args, timeout=300):
    """Runs a program of the build; returns the CompletedProcess (stdout, stderr as text)."""
    return subprocess.run([str(BIN / args[0])] + [str(a) for a in args[1:]], capture_output=True,
                          text=True, timeout=timeout)


#: The DEM engine the coupled cases run with: "cpp" (dem_solver) unless SANDCOSIM_DEM names
#: another (lammps: the LAMMPS participant), so one test file checks both engines.
DEM_ENGINE = os.environ.get("SANDCOSIM_DEM", "cpp")


def cosim_run(case, out, timeout=300, dem=None):
    return run(["cosim", "run", case, "--out", out, "--quiet", "--dem", dem or DEM_ENGINE], timeout)


def write_variant(text, replacements, path, extra=""):
    """The case text with each (old, new) replaced exactly once (a missing one is an error, so a
    changed case file cannot silently make a variant equal to the original), plus extra."""
    for old, new in replacements:
        if text.count(old) != 1:
            raise AssertionError(f"expected {old!r} once in the case, found {text.count(old)}")
        text = text.replace(old, new)
    Path(path).write_text(text + extra)
    return Path(path)


def check_status(coupling_h5):
    """{check: status per row} from /checks (0 ok, 1 warn, 2 fail, -1 n/a, -2 off)."""
    with h5py.File(coupling_h5, "r") as f:
        return {c: f["checks"][c]["status"][:] for c in CHECKS}


def assert_checks_passed(test, coupling_h5, windows, label=""):
    """Every conservation check ok in every row of a run of `windows` windows; n/a only where
    the figures cannot exist: no force before window 1, no PRESSURE in the final row."""
    status = check_status(coupling_h5)
    rows = len(status["solid_volume"])
    test.assertEqual(rows, windows + 1)
    for check, s in status.items():
        applicable = s != STATUS_NA
        expected_na = {"action_reaction": {0}, "fluid_mass": {rows - 1}}.get(check, set())
        test.assertEqual(set(np.flatnonzero(~applicable)), expected_na, check)
        test.assertTrue(np.all(s[applicable] == 0), f"{label} {check}: {s}")


def dem_figure(f, name):
    """Column `totals.<name>` of /participants/dem/fields, one value per row."""
    names = [n.decode() if isinstance(n, bytes) else n
             for n in f["participants/dem/field_names"][:]]
    return f["participants/dem/fields"][:, names.index("totals." + name)]


def p1_gradients(xy, tri, p):
    """grad p per triangle of the linear interpolant (the gradient the DEM and cosim use)."""
    x = xy[tri]
    a, b = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]
    r1, r2 = p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]]
    det = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return (r1 * b[:, 1] - a[:, 1] * r2) / det, (a[:, 0] * r2 - b[:, 0] * r1) / det


def permeability(phi, case):
    """The case's [flow.permeability] law per triangle, floor and cap included (as flow_solver)."""
    k = case["flow"]["permeability"]
    assert k["law"] == "kozeny_carman", "these tests use the paper's law"
    with np.errstate(divide="ignore", invalid="ignore"):
        e = phi / (1.0 - phi)
        raw = np.where(phi >= 1.0, np.inf, k["coefficient"] * e**3 / (1.0 + e))
    return np.clip(raw, k["floor"], k["cap"])


def snapshots(dem_h5):
    """[(time, positions sorted by id, radii sorted by id)] of every snapshot in dem.h5."""
    out = []
    with h5py.File(dem_h5, "r") as g:
        for name in sorted(g["snapshots"]):
            s = g["snapshots"][name]
            order = np.argsort(s["id"][:])
            out.append((float(s.attrs["time"]), s["position"][:][order], s["radius"][:][order]))
    return out
