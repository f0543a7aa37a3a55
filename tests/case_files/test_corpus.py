"""The bad-case corpus against the Python reader (the C++ twin is corpus_test.cpp)."""

import subprocess
import sys
import unittest

from corpus_common import CORPORA, HERE, REAL_SCHEMA, SOURCE_DIR, TYPES_SCHEMA, cases, expectation

from sandcosim import case_file
from sandcosim.case_file import CaseError, load_case, parse_case, scan_lines


class Corpus(unittest.TestCase):
    def test_bad_cases_raise_the_expected_error(self):
        n = 0
        for folder, schema, bad in CORPORA:
            if not bad:
                continue
            for path in cases(folder):
                code, key, line = expectation(path)
                with self.subTest(case=path.name):
                    with self.assertRaises(CaseError) as cm:
                        load_case(path, schema_dir=schema)
                    e = cm.exception
                    self.assertEqual((e.code, e.key, e.line), (code, key, line), str(e))
                    self.assertEqual(e.file, str(path))
                    self.assertTrue(str(e).startswith(f"{path}:{line}: "), str(e))
                    if key:
                        self.assertIn(f"key '{key}': ", str(e))
                    if code not in ("syntax", "unknown_key"):
                        self.assertIn("expected ", e.message)
                    n += 1
        self.assertGreaterEqual(n, 25)

    def test_each_bad_case_is_bad_in_one_way(self):
        # Only one thing wrong per file, so a file tests the rule its name says (a file that
        # means to have more says so on its second line: "# errors: N").
        for folder, schema, bad in CORPORA:
            if not bad:
                continue
            for path in cases(folder):
                # invalid UTF-8 (a case of its own) is one error by construction
                text = path.read_bytes().decode("utf-8", errors="replace")
                second = (text.split("\n") + [""])[1]
                want = int(second.split(":")[1]) if second.startswith("# errors:") else 1
                with self.subTest(case=path.name):
                    _, errors = case_file.check_case(text, str(path), schema)
                    self.assertEqual(len(errors), want, [str(e) for e in errors])

    def test_good_cases_load(self):
        for folder, schema, bad in CORPORA:
            if bad:
                continue
            for path in cases(folder):
                with self.subTest(case=path.name):
                    self.assertEqual(load_case(path, schema_dir=schema)["schema"], 1)

    def test_corpus_covers_every_error_code(self):
        seen = {expectation(p)[0] for f, _, bad in CORPORA if bad for p in cases(f)}
        want = set(case_file.ERROR_CODES) - {"invalid_schema"}
        self.assertEqual(want - seen, set())

    def test_types_corpus_uses_every_key_type(self):
        schema = case_file.load_schema(TYPES_SCHEMA)
        used = {s.type for s in schema.sections["t"].keys}
        self.assertEqual(set(case_file.TYPES) - used, set())


class Filling(unittest.TestCase):
    def test_defaults_and_conversions(self):
        c = load_case(HERE / "good" / "minimal.toml")
        self.assertEqual(c["coupling"]["exchange_every"], 10)
        self.assertIsInstance(c["coupling"]["peer_timeout"], float)
        self.assertEqual(c["participants"]["fluid"]["program"], "flow_solver")
        self.assertNotIn("shadow", c["participants"])  # optional table: absent = not set
        self.assertEqual(set(c["checks"]), {"solid_volume", "clamped_solid", "fluid_mass",
                                            "action_reaction", "boundary_force", "inventory",
                                            "shadow_pressure"})
        self.assertEqual(c["checks"]["fluid_mass"]["tolerance"], 1e-8)  # exact entry beats "*"
        self.assertEqual(c["checks"]["solid_volume"]["tolerance"], 1e-12)

    def test_integer_given_for_float_becomes_float(self):
        c = load_case(HERE / "good" / "full.toml")
        self.assertIsInstance(c["coupling"]["heartbeat_interval"], float)
        self.assertEqual(c["coupling"]["heartbeat_interval"], 1.0)

    def test_default_follows_another_key(self):
        text = (HERE / "types" / "good" / "defaults.toml").read_text()
        self.assertEqual(parse_case(text, "d.toml", TYPES_SCHEMA)["t"]["label"], "L1")
        text2 = text.replace("[t]\n", '[t]\nmodel = "two"\n', 1)
        self.assertEqual(parse_case(text2, "d.toml", TYPES_SCHEMA)["t"]["label"], "L2")
        text3 = text.replace("[t]\n", '[t]\nlabel = "mine"\n', 1)
        self.assertEqual(parse_case(text3, "d.toml", TYPES_SCHEMA)["t"]["label"], "mine")

    def test_fluid_program_follows_flow_model_when_flow_schema_has_it(self):
        schema = case_file.load_schema(REAL_SCHEMA)
        if "flow" not in schema.sections or schema.sections["flow"].lookup(["model"]) is None:
            self.skipTest("coupler/case/schema/flow.toml has no flow.model yet")
        text = (HERE / "good" / "minimal.toml").read_text() + '\n[flow]\nmodel = "fenicsx"\n'
        try:
            c = parse_case(text, "m.toml")
        except CaseError as e:  # the flow schema may require keys the minimal case lacks
            self.skipTest(str(e))
        self.assertEqual(c["participants"]["fluid"]["program"], "flow_fenicsx")

    def test_get_by_dotted_key(self):
        c = load_case(HERE / "types" / "good" / "defaults.toml", schema_dir=TYPES_SCHEMA)
        self.assertEqual(case_file.get(c, "t.groups[0].force"), [0.0, -1e6])
        self.assertEqual(case_file.get(c, "t.groups[1].name"), "bottom")
        self.assertIsNone(case_file.get(c, "t.groups[2].name", None))
        with self.assertRaises(KeyError):
            case_file.get(c, "t.optional")

    def test_resolve_is_relative_to_the_case_folder(self):
        p = case_file.resolve("/a/b/case.toml", "../mesh.msh")
        self.assertEqual(str(p), "/a/mesh.msh")
        self.assertEqual(str(case_file.resolve("/a/b/case.toml", "/abs/x")), "/abs/x")


class Lines(unittest.TestCase):
    """The line finder must agree with toml++ on the layouts a case may use."""

    def test_layouts(self):
        text = "\n".join([
            "# c",                                   # 1
            "a.b.c = 1",                             # 2
            "s = '''",                               # 3
            "[not.a.table]",                         # 4
            "'''",                                   # 5
            "[x.y.z]",                               # 6
            'k = "a\\"b" # [fake]',                  # 7
            "[x]",                                   # 8
            "[[g.h]]",                               # 9
            "[[g.h]]",                               # 10
            "q = [1,",                               # 11
            "  { r = 2 }]",                          # 12
            '"quoted key".v = { w = [ {u = 1} ] }',  # 13
            "[g.h.sub]",                             # 14
            "m = 1979-05-27 07:32:00",               # 15
            "",
        ])
        lines = scan_lines(text)
        want = {
            ("a",): 2, ("a", "b"): 2, ("a", "b", "c"): 2, ("s",): 3,
            ("x",): 8, ("x", "y"): 6, ("x", "y", "z"): 6, ("x", "y", "z", "k"): 7,
            ("g", "h"): 9, ("g", "h", 0): 9, ("g", "h", 1): 10,
            ("g", "h", 1, "q"): 11, ("g", "h", 1, "q", 1): 12, ("g", "h", 1, "q", 1, "r"): 12,
            ("g", "h", 1, "quoted key", "v", "w", 0, "u"): 13,
            ("g", "h", 1, "sub"): 14, ("g", "h", 1, "sub", "m"): 15,
        }
        for path, line in want.items():
            self.assertEqual(lines.get(path), line, path)
        self.assertNotIn(("not",), lines)


class Cli(unittest.TestCase):
    def run_cli(self, *args):
        env = {"PYTHONPATH": str(SOURCE_DIR / "coupler" / "python"), "PATH": "/usr/bin:/bin"}
        return subprocess.run([sys.executable, "-m", "sandcosim.case_file", *map(str, args)],
                              capture_output=True, text=True, env=env, timeout=30)

    def test_ok_and_error_exit_codes(self):
        ok = self.run_cli(HERE / "good" / "minimal.toml")
        self.assertEqual((ok.returncode, ok.stdout.strip()), (0, "OK"), ok.stderr)
        bad = self.run_cli(HERE / "bad" / "transport_udp.toml")
        self.assertEqual(bad.returncode, 2)
        self.assertIn("transport_udp.toml:7: key 'coupling.transport': expected one of", bad.stderr)


class Schema(unittest.TestCase):
    def test_broken_schema_entries_are_refused(self):
        import tempfile
        from pathlib import Path
        for body, key in [
            ('[keys.a]\ntype = "integer"\nmaximum = 3\n', "keys.a.maximum"),
            ('[keys.a]\ntype = "int"\n', "keys.a.type"),
            ('[keys.a]\ntype = "integer"\ndefault = "x"\n', "keys.a.default"),
            ('[keys.a]\ntype = "integer"\nmin = 1\ndefault = 0\n', "keys.a.default"),
        ]:
            with self.subTest(key=key), tempfile.TemporaryDirectory() as d:
                Path(d, "s.toml").write_text('[section]\nname = "s"\n' + body)
                with self.assertRaises(CaseError) as cm:
                    case_file.Schema(Path(d))
                self.assertEqual((cm.exception.code, cm.exception.key), ("invalid_schema", key))

    def test_every_real_schema_file_loads(self):
        schema = case_file.Schema(REAL_SCHEMA)
        for name in ("", "case", "coupling", "participants", "checks", "output"):
            self.assertIn(name, schema.sections)


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
