"""The sand-production study (cases/sand_production) at the paper's size, through the
project's own sweep (scripts/sand_study.py): the paper's trend and what the scene must hold.

* A (1000 N) collapses, B (1700 N) produces sand and then stops, C (3000 N) produces less
  than B, for each of three packing seeds; at B's strength the fluid produces more sand than
  the DEM alone; the produced sand falls with the strength within the spread of the seeds.
* The in-situ stress: before the hole's support is released, the mean radial stress in the
  packing (contacts, Love-Weber, in rings) is sigma_0 within 10 %; after the release, in the
  intact bonded state (C, no fluid), the hoop stress next to the hole follows the thick-walled
  cylinder, sigma_tt(r) = sigma_0 b^2 / (b^2 - a^2) (1 + a^2 / r^2), within 15 %.
* The drawdown's ramp goes from no flow to its full value; every conservation check of case B passes
  (the seepage identity closes to round-off); the DEM's energy ledger closes in every run.
"""
import json
import os
import subprocess
import sys
import tempfile
import tomllib
import unittest
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import coupled_support as cs  # noqa: E402

CASE = cs.SOURCE / "cases" / "sand_production" / "case.toml"
STUDY = cs.SOURCE / "scripts" / "sand_study.py"
SEEDS = (1, 2, 3)
A, B, C = 1000.0, 1700.0, 3000.0


def study(tmp: Path, name: str, strengths, fluid, only=None):
    spec = tmp / f"{name}.toml"
    spec.write_text(f'base = "{CASE}"\nstrengths = {list(strengths)}\nseeds = {list(SEEDS)}\n'
                    f'fluid = {list(fluid)}\n'.replace("'", '"'))
    out = tmp / name
    cmd = [sys.executable, str(STUDY), str(spec), "--out", str(out)]
    if only:
        cmd += ["--only", ",".join(only)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900,
                       env={**os.environ, "SANDCOSIM_BINARY_DIR": str(cs.BIN.parent)})
    if r.returncode != 0:
        raise AssertionError(f"sand_study {name}: exit {r.returncode}\n{r.stdout}\n{r.stderr}")
    return out


def summary(out: Path, strength: float, seed: int, fluid: str) -> dict:
    return json.loads((out / f"S{strength:g}_seed{seed}_{fluid}" / "summary.json").read_text())


class SandProduction(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="sand_production_")
        tmp = Path(cls.tmp.name)
        cls.coupled = study(tmp, "coupled", (A, B, C), ["every_window"])
        cls.dry = study(tmp, "dry", (B, C), ["off"],
                        only=[f"S{B:g}_seed{s}_off" for s in SEEDS] + [f"S{C:g}_seed1_off"])
        with open(CASE, "rb") as f:
            cls.case = tomllib.load(f)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def s(self, strength, seed, fluid="every_window"):
        return summary(self.coupled if fluid != "off" else self.dry, strength, seed, fluid)

    def test_a_collapses(self):
        for seed in SEEDS:
            s = self.s(A, seed)
            self.assertTrue(s["produced_fraction"] >= 0.9 or s["cavity_reached_ring"],
                            f"seed {seed}: {s['produced_fraction']:.3f} produced")

    def test_b_produces_sand_and_then_stops(self):
        for seed in SEEDS:
            s = self.s(B, seed)
            fifths = s["produced_per_fifth"]
            # Sand: at least a few grains (a loose grain or two is not production); not a
            # collapse (under a fifth of the formation); stopped: the last two fifths of the
            # run add under a tenth of the total.
            self.assertGreaterEqual(s["produced_grains"], 5, f"seed {seed}")
            self.assertLess(s["produced_fraction"], 0.2, f"seed {seed}")
            self.assertLessEqual(fifths[3] + fifths[4], 0.1 * sum(fifths), f"seed {seed}: {fifths}")
            self.assertFalse(s["cavity_reached_ring"])

    def test_c_produces_less_than_b(self):
        for seed in SEEDS:
            self.assertLess(self.s(C, seed)["produced_grains"], self.s(B, seed)["produced_grains"],
                            f"seed {seed}")

    def test_fluid_produces_more_than_the_dry_run_at_b(self):
        for seed in SEEDS:
            wet, dry = self.s(B, seed), self.s(B, seed, "off")
            self.assertGreater(wet["produced_grains"], dry["produced_grains"], f"seed {seed}")

    def test_production_falls_with_strength_within_the_seed_spread(self):
        strengths = (A, B, C)
        produced = {k: np.array([self.s(k, s)["produced_grains"] for s in SEEDS])
                    for k in strengths}
        for weak, strong in zip(strengths, strengths[1:]):
            spread = produced[weak].max() - produced[weak].min()
            self.assertLessEqual(produced[strong].mean(), produced[weak].mean() + spread,
                                 f"{strong} N against {weak} N: {produced}")

    def test_energy_ledger_closes_in_every_run(self):
        # The DEM's ledger (dem.h5 /energy, last row): kinetic + elastic against initial +
        # work of the loads and the fluid - dissipated - removed. Measured |balance| <= 5.1e-3
        # of the flows over these nine runs, bonds breaking and grains leaving included; 1e-2
        # leaves room for another machine's round-off in the chaotic runs. Charging the
        # constant rolling torque and Cundall damping other than as Verlet applies them left
        # 0.86 of case B's flows unaccounted.
        for strength in (A, B, C):
            for seed in SEEDS:
                with h5py.File(self.coupled / f"S{strength:g}_seed{seed}_every_window" / "dem.h5",
                               "r") as f:
                    e = {k: float(f["energy"][k][-1]) for k in f["energy"]}
                lost = sum(v for k, v in e.items() if k.startswith("dissipated")) + e["removed"]
                total = e["kinetic"] + e["elastic_normal"] + e["elastic_tangential"] + \
                    e["elastic_bond"]
                initial = total - e["balance"] - e["external_work"] + lost
                scale = initial + abs(e["external_work"]) + lost
                self.assertGreater(e["dissipated_rolling"], 0.0)
                self.assertLess(abs(e["balance"]) / scale, 1e-2,
                                f"{strength:g} N, seed {seed}: balance {e['balance']:.4g} J of "
                                f"{scale:.4g} J")

    def stress(self, run):
        with h5py.File(run / "dem.h5", "r") as f:
            g = f["stress"]
            n = len(g["r_min"])
            return (g["time"][:], g["r_min"][:], g["r_max"][:],
                    np.array([g[f"radial_{k}"][:] for k in range(n)]),
                    np.array([g[f"hoop_{k}"][:] for k in range(n)]))

    def test_in_situ_stress_is_sigma_0_before_the_release(self):
        sigma0 = self.case["dem"]["confinement"]["stress"]
        for seed in SEEDS:
            _, lo, hi, radial, _ = self.stress(self.dry / f"S{B:g}_seed{seed}_off")
            area = hi ** 2 - lo ** 2
            mean = float(np.sum(radial[:, 0] * area) / np.sum(area))
            # 10 %: the figure; a ring of ~200-400 grains averages the force chains.
            self.assertLess(abs(mean / sigma0 - 1.0), 0.10, f"seed {seed}: {mean / sigma0:.3f}")

    def test_hoop_stress_at_the_hole_follows_the_thick_walled_cylinder(self):
        dem = self.case["dem"]
        sigma0 = dem["confinement"]["stress"]
        a = dem["packing"]["inner_radius"]
        b = dem["packing"]["outer_radius"] - 2.5 * dem["packing"]["radius_max"]
        run = self.dry / f"S{C:g}_seed1_off"
        self.assertEqual(summary(self.dry, C, 1, "off")["bonds_broken_shear"], 0)
        t, lo, hi, radial, hoop = self.stress(run)
        r1, r2 = lo[0], hi[0]
        # Lame, averaged over the ring's area: 1 + 2 a^2 ln(r2/r1) / (r2^2 - r1^2).
        mean_term = 2 * a * a * np.log(r2 / r1) / (r2 * r2 - r1 * r1)
        lame_hoop = sigma0 * b * b / (b * b - a * a) * (1 + mean_term)
        lame_radial = sigma0 * b * b / (b * b - a * a) * (1 - mean_term)
        ratio = hoop[0, -1] / lame_hoop
        print(f"\nsand_production: hoop stress in {1e3 * r1:.1f}-{1e3 * r2:.1f} mm = "
              f"{hoop[0, -1] / sigma0:.3f} sigma_0, thick-walled cylinder {lame_hoop / sigma0:.3f}"
              f" (ratio {ratio:.3f}); radial {radial[0, -1] / sigma0:.3f} against "
              f"{lame_radial / sigma0:.3f}")
        # 15 %: a bonded granular ring of ~200 grains is an elastic solid only on average, and
        # its stiffness falls where the release unloads it (measured ratios 0.88-1.05, seeds 1-3).
        self.assertLess(abs(ratio - 1.0), 0.15)
        # The release unloads the hole's wall: the radial stress there falls well below sigma_0.
        self.assertLess(radial[0, -1], 0.8 * sigma0)

    def test_drawdown_ramp_reaches_its_full_value_and_every_check_passes(self):
        run = self.coupled / f"S{B:g}_seed1_every_window"
        flow = self.case["flow"]
        ramp = flow["ramp"]
        with h5py.File(run / "coupling.h5", "r") as f:
            names = [n.decode() for n in f["participants/fluid/field_names"][:]]
            share = f["participants/fluid/fields"][:, names.index("stats.ramp")]
            t = f["windows/time"][:]
            p = f["windows/pressure"][:]
        solved = np.isfinite(share)
        expect = np.clip((t - ramp["start"]) / ramp["duration"], 0.0, 1.0)
        np.testing.assert_allclose(share[solved], expect[solved], atol=1e-12)
        self.assertEqual(share[solved][-1], 1.0)
        self.assertEqual(share[solved][0], 0.0)
        # Before the ramp: no flow (the pressure is the reservoir's everywhere).
        p_e = max(b["pressure"] for b in flow["boundary"].values())
        np.testing.assert_allclose(p[0], p_e, rtol=0, atol=1e-6 * p_e)
        cs.assert_checks_passed(self, run / "coupling.h5", self.case["coupling"]["windows"], "B")


if __name__ == "__main__":
    if cs.programs_missing():
        print(f"skipped: not built in {cs.BIN}: {cs.programs_missing()}")
        raise SystemExit(77)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
