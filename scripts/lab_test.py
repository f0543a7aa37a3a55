#!/usr/bin/python3
"""Predicts the sand-production threshold from a virtual laboratory test of the bonded
material (cases/sand_production/lab.toml, dem_solver's [dem.lab]): the peak axial stress q_f
(axial less lateral stress) the sample carries on the hole wall's path (bonded under sigma_0,
sides released, then loaded along its axis), against the bond strength, and the strengths where
q_f meets the two stresses of the hole's wall.

    /usr/bin/python3 scripts/lab_test.py [cases/sand_production/lab.toml] [--out out/lab]
        [--strengths 1000,1700,...] [--seeds 1,2,3] [--case cases/sand_production/case.toml]

* collapse: the formation cannot hold the in-situ stress at a free face once q_f(S) < sigma_0
  (the sample fails while its sides are released);
* first breaks at the hole: the thick-walled cylinder's hoop stress at a free hole,
  2 sigma_0 b^2 / (b^2 - a^2), exceeds q_f(S).
Writes OUT/lab.csv (strength, seed, q_f), OUT/lab_summary.json (the predictions, which
scripts/sand_study.py --lab OUT draws on its plot) and OUT/lab.png, and prints both predicted
strengths (linear interpolation of the seed mean). a, b and sigma_0 come from --case.
"""
import argparse
import concurrent.futures as cf
import csv
import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parent
sys.path.insert(0, str(SOURCE / "coupler" / "python"))
from sandcosim.case_variant import write_variant  # noqa: E402


def bin_dir() -> Path:
    return Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build")) / "bin"


def run_one(lab: Path, out: Path, strength: float, seed: int) -> float:
    d = out / f"S{strength:g}_seed{seed}"
    case = write_variant(lab, {"dem.bonds.tensile_strength": strength,
                               "dem.bonds.shear_strength": strength,
                               "dem.packing.seed": seed}, d / "case.toml")
    r = subprocess.run([str(bin_dir() / "dem_solver"), "--standalone", str(case), "--out",
                        str(d)], capture_output=True, text=True)
    m = re.search(r"at deviator q_f = (\S+) Pa", r.stdout)
    if r.returncode != 0 or not m:
        raise RuntimeError(f"S = {strength:g} N, seed {seed}: exit {r.returncode}\n"
                           f"{r.stdout[-800:]}{r.stderr[-800:]}")
    return float(m.group(1))


def crossing(strengths, values, level):
    """The strength where the (increasing) curve reaches `level`, by linear interpolation."""
    pts = list(zip(strengths, values))
    for (s0, v0), (s1, v1) in zip(pts, pts[1:]):
        if (v0 - level) * (v1 - level) <= 0 and v1 != v0:
            return s0 + (level - v0) * (s1 - s0) / (v1 - v0)
    return float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "),
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("lab", type=Path, nargs="?",
                    default=SOURCE / "cases" / "sand_production" / "lab.toml",
                    help="the laboratory case (a [dem.lab] table)")
    ap.add_argument("--case", type=Path, default=SOURCE / "cases" / "sand_production" / "case.toml",
                    help="the scene whose hole is predicted (a, b, sigma_0)")
    ap.add_argument("--out", type=Path, default=Path("out/lab"), help="output folder")
    ap.add_argument("--strengths", default="1000,1300,1700,2100,2500,3000,4000,6000",
                    help="bond strengths to test, N, comma-separated")
    ap.add_argument("--seeds", default="1,2,3", help="packing seeds, comma-separated")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="runs at once")
    a = ap.parse_args()
    try:
        strengths = [float(s) for s in a.strengths.split(",")]
        seeds = [int(s) for s in a.seeds.split(",")]
    except ValueError as e:
        ap.error(f"--strengths takes numbers (N) and --seeds integers, comma-separated: {e}")
    if not all(s > 0 for s in strengths):
        ap.error(f"--strengths {a.strengths}: every strength must be > 0 N")
    for path in (a.lab, a.case):
        if not path.is_file():
            ap.error(f"{path}: no such file")
    with open(a.case, "rb") as f:
        case = tomllib.load(f)
    def key(dotted, default=None):  # the scene's hole: an annulus packing under a stress
        v = case
        for part in dotted.split("."):
            if not isinstance(v, dict) or part not in v:
                if default is not None:
                    return default
                ap.error(f"--case {a.case}: no key '{dotted}': the scene whose hole is predicted "
                         "needs dem.packing.inner_radius, outer_radius, radius_max and "
                         "dem.confinement.stress")
            v = v[part]
        return float(v)

    sigma0 = key("dem.confinement.stress")
    r_a = key("dem.packing.inner_radius")
    layer = key("dem.confinement.layer", 2.5 * key("dem.packing.radius_max"))
    r_b = key("dem.packing.outer_radius") - layer
    hoop = 2.0 * sigma0 * r_b ** 2 / (r_b ** 2 - r_a ** 2)

    a.out.mkdir(parents=True, exist_ok=True)
    jobs = {}
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        for s in strengths:
            for seed in seeds:
                jobs[pool.submit(run_one, a.lab, a.out, s, seed)] = (s, seed)
        q = {}
        for fut in cf.as_completed(jobs):
            q[jobs[fut]] = fut.result()
    with open(a.out / "lab.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["strength_N", "seed", "q_f_Pa", "q_f_over_sigma0"])
        for (s, seed), v in sorted(q.items()):
            w.writerow([s, seed, v, v / sigma0])
    mean = [sum(q[(s, k)] for k in seeds) / len(seeds) for s in strengths]
    s_collapse = crossing(strengths, mean, sigma0)
    s_onset = crossing(strengths, mean, hoop)
    print(f"lab_test: q_f / sigma_0 (mean of seeds {seeds}):")
    for s, m in zip(strengths, mean):
        spread = [q[(s, k)] / sigma0 for k in seeds]
        print(f"  S = {s:6.0f} N: {m / sigma0:.3f}  ({min(spread):.3f} .. {max(spread):.3f})")
    print(f"lab_test: predicted collapse below S = {s_collapse:.0f} N (q_f = sigma_0 = "
          f"{sigma0:.4g} Pa)")
    print(f"lab_test: predicted first breaks at the hole below S = {s_onset:.0f} N (q_f = "
          f"2 sigma_0 b^2/(b^2 - a^2) = {hoop:.4g} Pa, a = {r_a:g} m, b = {r_b:g} m)")

    (a.out / "lab_summary.json").write_text(json.dumps(
        {"sigma0": sigma0, "hoop_at_hole": hoop, "collapse_below": s_collapse,
         "first_breaks_below": s_onset, "strengths": strengths,
         "q_f_mean": mean}, indent=1))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for seed in seeds:
        ax.plot(strengths, [q[(s, seed)] / sigma0 for s in strengths], ".", color="0.6")
    ax.plot(strengths, [m / sigma0 for m in mean], "o-", label="q_f, mean of seeds")
    ax.axhline(1.0, color="C3", ls="--", label=f"sigma_0: collapse below {s_collapse:.0f} N")
    ax.axhline(hoop / sigma0, color="C2", ls="--",
               label=f"hoop stress at the hole: breaks below {s_onset:.0f} N")
    ax.set_xlabel("bond strength (N)")
    ax.set_ylabel("q_f / sigma_0 (peak deviator)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(a.out / "lab.png", dpi=110)
    print(f"lab_test: wrote {a.out / 'lab.csv'} and {a.out / 'lab.png'}")


if __name__ == "__main__":
    main()
