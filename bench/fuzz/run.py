#!/usr/bin/python3
"""Coverage-guided fuzzing of the three readers that take outside input (tests/fuzz):

  fuzz_codec  the protocol codec and the message checks behind it (frames from any peer)
  fuzz_case   the case-file reader with every component's schema (a user's case.toml)
  fuzz_msh    the .msh reader and the mesh validation (a user's mesh file)

Each runs under libFuzzer with AddressSanitizer and UBSan (clang, the `fuzz` CMake preset), from
seed corpora made here out of the project's own inputs (the protocol transcripts, every case
file of cases/ and tests/case_files, the hard-case meshes and a small mesh gmsh writes in each
format this reader takes), with a dictionary of each format's words. A finding (a crash, a
sanitizer report, an exception the reader does not document, a message that does not survive
encode + decode) stops the target; its input is kept in OUT/findings/ and the script exits 1.

    bench/fuzz/run.py                          # 1e6 inputs per target (about 10 min on 2 cores)
    bench/fuzz/run.py --runs 30000             # the short run the test suite does (fuzz.short)
    bench/fuzz/run.py --targets msh --runs 1e7 --out out/fuzz_msh
    bench/fuzz/run.py --replay OUT/findings/fuzz_msh-crash-...   # re-run one input

The corpus grows in OUT/corpus/<target> and is reused by the next run with the same OUT.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(SOURCE / "tests" / "protocol"))
TARGETS = ("codec", "case", "msh")
MAX_LEN = {"codec": 16384, "case": 8192, "msh": 32768}  # bytes; seeds fit, mutations can grow


def build(jobs):
    for cmd in (["cmake", "--preset", "fuzz", "-Wno-dev"],
                ["cmake", "--build", "--preset", "fuzz", "-j", str(jobs)]):
        r = subprocess.run(cmd, cwd=SOURCE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
        if r.returncode != 0:
            sys.exit("fuzz: %s failed:\n%s" % (" ".join(cmd), r.stdout[-4000:]))


def frames_input(frames):
    """The codec target's input: each frame as a 2-byte little-endian length and its bytes."""
    out = bytearray()
    for f in frames:
        f = f[:0xFFFF]
        out += len(f).to_bytes(2, "little") + f
    return bytes(out)


def codec_seeds(folder):
    from transcript_format import read
    words = {b"SCP/1", b"\n", b"=", b" f64 ", b" i32 ", b" i64 ", b" u8 ", b"nan", b"inf",
             b"-0", b"1e308", b"-1", b"9223372036854775807"}
    n = 0
    for name in ("good.scpt", "bad.scpt"):
        for e in read(SOURCE / "tests" / "protocol" / "transcripts" / name):
            (folder / ("%s_%03d" % (name[:-5], n))).write_bytes(frames_input(e.frames))
            n += 1
            for f in e.frames[1:2]:  # the header: its keys and whole lines
                for line in f.split(b"\n"):
                    if b"=" in line:
                        words.add(line.split(b"=", 1)[0] + b"=")
                        words.add(line)
    return words


def case_seeds(folder):
    files = sorted(SOURCE.glob("cases/*/*.toml")) + sorted(
        SOURCE.glob("tests/case_files/*/*.toml"))
    for i, f in enumerate(files):
        data = f.read_bytes()
        if len(data) <= MAX_LEN["case"]:
            (folder / ("%03d_%s" % (i, f.name))).write_bytes(data)
    words = {b"schema = 1", b"[case]", b"name = ", b"true", b"false", b"[[", b"]]", b"=",
             b'"', b"'''", b'"""', b"1e400", b"-inf", b"nan", b"0x", b"\xef\xbb\xbf"}
    for s in sorted((SOURCE / "coupler" / "case" / "schema").glob("*.toml")):
        for m in re.finditer(r'^\[keys\."?([^"\]]+)"?\]', s.read_text(), re.M):
            for part in m.group(1).split("."):
                words.add(part.encode())
        words.add(("[" + s.stem + "]").encode())
    return words


def msh_seeds(folder):
    for f in sorted((SOURCE / "tests" / "hard_cases").glob("*.msh")):
        shutil.copy(f, folder / f.name)
    # A small mesh gmsh writes in every format the reader takes (gmsh's Python API, in a child:
    # it must not share this process).
    script = """
import gmsh, sys
gmsh.initialize(readConfigFiles=False)
gmsh.option.setNumber("General.Terminal", 0)
r = gmsh.model.occ.addRectangle(0, 0, 0, 1, 0.5)
gmsh.model.occ.synchronize()
b = gmsh.model.getBoundary([(2, r)], oriented=False)
gmsh.model.addPhysicalGroup(1, [b[0][1]], 1); gmsh.model.setPhysicalName(1, 1, "left")
gmsh.model.addPhysicalGroup(1, [b[1][1], b[2][1]], 2); gmsh.model.setPhysicalName(1, 2, "rest")
gmsh.model.addPhysicalGroup(2, [r], 3); gmsh.model.setPhysicalName(2, 3, "domain")
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.3)
gmsh.model.mesh.generate(2)
for name, version, binary in (("v41", 4.1, 0), ("v22", 2.2, 0), ("v41_binary", 4.1, 1)):
    gmsh.option.setNumber("Mesh.MshFileVersion", version)
    gmsh.option.setNumber("Mesh.Binary", binary)
    gmsh.write(sys.argv[1] + "/gmsh_" + name + ".msh")
gmsh.finalize()
"""
    r = subprocess.run(["/usr/bin/python3", "-c", script, str(folder)], capture_output=True,
                       text=True)
    if r.returncode != 0:
        sys.exit("fuzz: gmsh could not write the mesh seeds:\n" + r.stderr)
    return {b"$MeshFormat", b"$EndMeshFormat", b"$Nodes", b"$EndNodes", b"$Elements",
            b"$EndElements", b"$PhysicalNames", b"$EndPhysicalNames", b"$Entities",
            b"$EndEntities", b"2.2 0 8", b"4.1 0 8", b"4.1 1 8", b"$NodeData", b"$EndNodeData",
            b"\x01\x00\x00\x00", b"\xff\xff\xff\xff\xff\xff\xff\xff", b'"', b" 0 ", b" 1 ",
            b" 2 ", b"-1", b"1e308", b"nan"}


SEEDS = {"codec": codec_seeds, "case": case_seeds, "msh": msh_seeds}


def write_dict(path, words):
    def escape(w):
        return "".join(chr(b) if 32 <= b < 127 and b not in (34, 92) else "\\x%02x" % b
                       for b in w)
    path.write_text("".join('"%s"\n' % escape(w) for w in sorted(words) if w))


def stat(text, name):
    m = re.findall(r"stat::%s:\s*(\d+)" % name, text)
    return int(m[-1]) if m else None


def fuzz(target, binary, out, runs, seed, jobs_env):
    seeds = out / "seeds" / target
    corpus = out / "corpus" / target
    findings = out / "findings"
    for d in (seeds, corpus, findings):
        d.mkdir(parents=True, exist_ok=True)
    for f in seeds.iterdir():
        f.unlink()
    words = SEEDS[target](seeds)
    dictionary = out / ("%s.dict" % target)
    write_dict(dictionary, words)
    cmd = [str(binary), str(corpus), str(seeds), "-runs=%d" % runs, "-seed=%d" % seed,
           "-max_len=%d" % MAX_LEN[target], "-dict=%s" % dictionary, "-timeout=10",
           "-rss_limit_mb=2048", "-print_final_stats=1",
           "-artifact_prefix=%s/fuzz_%s-" % (findings, target)]
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, env=jobs_env,
                       errors="replace")
    seconds = time.monotonic() - t0
    log = out / ("%s.log" % target)
    log.write_text(r.stderr)
    cov = re.findall(r"cov: (\d+) ft: (\d+)", r.stderr)
    row = {"target": target, "inputs": stat(r.stderr, "number_of_executed_units"),
           "per_s": stat(r.stderr, "average_exec_per_sec"),
           "rss_mb": stat(r.stderr, "peak_rss_mb"), "seconds": seconds,
           "edges": int(cov[-1][0]) if cov else None, "corpus": len(list(corpus.iterdir())),
           "seeds": len(list(seeds.iterdir())), "status": r.returncode, "log": log}
    if r.returncode != 0:
        found = re.findall(r"Test unit written to (\S+)", r.stderr)
        row["finding"] = found[-1] if found else "(see %s)" % log
        tail = [line for line in r.stderr.splitlines() if "ERROR" in line or "finding" in line]
        row["why"] = tail[0] if tail else r.stderr.strip().splitlines()[-1]
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=float, default=1e6, help="inputs per target (default 1e6)")
    ap.add_argument("--targets", default=",".join(TARGETS), help="codec,case,msh")
    ap.add_argument("--out", type=Path, default=SOURCE / "out" / "fuzz")
    ap.add_argument("--seed", type=int, default=1, help="libFuzzer's random seed")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2, help="build jobs")
    ap.add_argument("--no-build", action="store_true", help="use build-fuzz as it is")
    ap.add_argument("--replay", type=Path, help="run the targets' binary on one input and stop")
    a = ap.parse_args()
    targets = [t.strip() for t in a.targets.split(",") if t.strip()]
    for t in targets:
        if t not in TARGETS:
            ap.error("--targets: unknown target '%s' (expected %s)" % (t, ", ".join(TARGETS)))
    if not shutil.which("clang++"):
        sys.exit("fuzz: clang++ is not installed (make deps installs it)")
    if not a.no_build:
        print("fuzz: building the fuzz preset (clang, ASan + UBSan) in build-fuzz ...",
              flush=True)
        build(a.jobs)
    bin_dir = SOURCE / "build-fuzz" / "bin"
    env = dict(os.environ)
    env["ASAN_OPTIONS"] = "detect_leaks=1:abort_on_error=0:symbolize=1"
    env["UBSAN_OPTIONS"] = "halt_on_error=1:print_stacktrace=1"
    env["LSAN_OPTIONS"] = "suppressions=%s" % (SOURCE / "tests" / "lsan.supp")
    if a.replay:
        name = re.match(r"fuzz_(\w+?)-", a.replay.name)
        if not name or name.group(1) not in TARGETS:
            sys.exit("fuzz: --replay: the file name does not say its target (fuzz_<target>-...)")
        return subprocess.run([str(bin_dir / ("fuzz_" + name.group(1))), str(a.replay)],
                              env=env).returncode
    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for t in targets:
        print("fuzz: %s, %d inputs ..." % (t, int(a.runs)), flush=True)
        rows.append(fuzz(t, bin_dir / ("fuzz_" + t), a.out, int(a.runs), a.seed, env))
    lines = ["| target | inputs | inputs/s | s | edges covered | corpus (seeds) | peak RSS MB "
             "| result |", "|---|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        result = "no finding" if r["status"] == 0 else "FINDING: %s (%s)" % (r["finding"],
                                                                             r["why"])
        lines.append("| %s | %s | %s | %.0f | %s | %d (%d) | %s | %s |" % (
            r["target"], r["inputs"], r["per_s"], r["seconds"], r["edges"], r["corpus"],
            r["seeds"], r["rss_mb"], result))
    table = "\n".join(lines)
    command = "bench/fuzz/run.py --runs %d --targets %s --seed %d" % (int(a.runs),
                                                                      ",".join(targets), a.seed)
    (a.out / "report.md").write_text("%s\n\n%s\n" % (command, table))
    print(table)
    print("fuzz: report in %s" % (a.out / "report.md"))
    bad = [r for r in rows if r["status"] != 0]
    short = [r for r in rows if r["status"] == 0 and (r["inputs"] or 0) < int(a.runs)]
    for r in short:
        print("fuzz: %s ran %s inputs of %d" % (r["target"], r["inputs"], int(a.runs)))
    return 1 if bad or short else 0


if __name__ == "__main__":
    sys.exit(main())
