"""The C++ and the Python case readers agree, file by file, on the whole corpus: the same
filled-in values (byte-identical canonical JSON) for good cases; the same code, key, line and
message for bad ones (syntax errors: the same line; the two TOML parsers word them differently).

usage: cross_check.py PATH/TO/case_dump
"""

import json
import os
import subprocess
import sys
import unittest

from corpus_common import CORPORA, REAL_SCHEMA, SOURCE_DIR, cases

from sandcosim.case_file import CaseError, load_case, scan_lines, to_json

CASE_DUMP = None


def run_cpp(path, schema):
    env = dict(os.environ, SANDCOSIM_SCHEMA_DIR=str(schema))
    r = subprocess.run([CASE_DUMP, str(path)], capture_output=True, text=True, env=env,
                       timeout=30)
    if r.returncode not in (0, 2):
        raise AssertionError(f"case_dump {path}: exit {r.returncode}: {r.stderr}")
    return r.returncode, r.stdout.strip()


class CrossCheck(unittest.TestCase):
    def both_refuse(self, path, schema):
        """(C++ reader's error as a dict, Python reader's CaseError) for a file both refuse."""
        rc, out = run_cpp(path, schema)
        self.assertEqual(rc, 2, out)
        with self.assertRaises(CaseError) as cm:
            load_case(path, schema_dir=schema)
        return json.loads(out), cm.exception

    def test_good_cases_fill_identically(self):
        n = 0
        for folder, schema, bad in CORPORA:
            if bad:
                continue
            for path in cases(folder):
                with self.subTest(case=str(path)):
                    rc, out = run_cpp(path, schema)
                    self.assertEqual(rc, 0, out)
                    py = to_json(load_case(path, schema_dir=schema))
                    self.assertEqual(out, py)
                    # And it is real JSON.
                    self.assertEqual(json.loads(out), json.loads(py))
                    n += 1
        self.assertGreaterEqual(n, 4)

    def test_bad_cases_fail_identically(self):
        n = 0
        for folder, schema, bad in CORPORA:
            if not bad:
                continue
            for path in cases(folder):
                with self.subTest(case=str(path)):
                    cpp, e = self.both_refuse(path, schema)
                    self.assertEqual((cpp["code"], cpp["key"], cpp["line"], cpp["file"]),
                                     (e.code, e.key, e.line, e.file))
                    if e.code != "syntax":
                        self.assertEqual(cpp["message"], e.message)
                        self.assertEqual(cpp["what"], str(e))
                    n += 1
        self.assertGreaterEqual(n, 25)

    def test_paths_that_are_not_case_files_fail_identically(self):
        # A folder, and a file that does not exist: code, line and message the same in both.
        import tempfile
        from pathlib import Path

        with tempfile.TemporaryDirectory() as d:
            for path in (Path(d), Path(d) / "missing.toml"):
                with self.subTest(path=str(path)):
                    cpp, e = self.both_refuse(path, REAL_SCHEMA)
                    self.assertEqual((cpp["code"], cpp["line"], cpp["message"]),
                                     (e.code, e.line, e.message))
                    self.assertIn("cannot read the file", e.message)
                    if path.is_dir():
                        self.assertIn("it is a folder", e.message)

    def test_repository_cases_agree(self):
        # The project's own cases (cases/**): whatever the readers say about them (a case may be
        # mid-edit), they must say the same thing.
        for path in sorted((SOURCE_DIR / "cases").glob("**/*.toml")):
            with self.subTest(case=str(path)):
                rc, out = run_cpp(path, REAL_SCHEMA)
                try:
                    py = to_json(load_case(path, schema_dir=REAL_SCHEMA))
                except CaseError as e:
                    self.assertEqual(rc, 2, f"C++ accepted what Python refused: {e}")
                    cpp = json.loads(out)
                    self.assertEqual((cpp["code"], cpp["key"], cpp["line"]),
                                     (e.code, e.key, e.line))
                    if e.code != "syntax":
                        self.assertEqual(cpp["what"], str(e))
                    continue
                self.assertEqual(rc, 0, f"Python accepted what C++ refused: {out}")
                self.assertEqual(out, py)

    def test_repository_cases_with_a_case_table_fill_identically(self):
        # The solver sections ([dem], [flow]) of the project's cases, filled by both readers:
        # cases written before [case] existed get one appended, so their solver sections are
        # compared too.
        import tempfile
        from pathlib import Path

        for path in sorted((SOURCE_DIR / "cases").glob("**/*.toml")):
            text = path.read_text(encoding="utf-8")
            try:
                tomllib_doc = __import__("tomllib").loads(text)
            except Exception:
                continue
            if "case" not in tomllib_doc:
                text += '\n[case]\nname = "cross_check"\n'
            with self.subTest(case=str(path)), tempfile.TemporaryDirectory() as d:
                tmp = Path(d) / path.name
                tmp.write_text(text, encoding="utf-8")
                rc, out = run_cpp(tmp, REAL_SCHEMA)
                try:
                    py = to_json(load_case(tmp, schema_dir=REAL_SCHEMA))
                except CaseError as e:
                    self.assertEqual(rc, 2, f"C++ accepted what Python refused: {e}")
                    self.assertEqual(json.loads(out)["what"], str(e))
                    continue
                self.assertEqual(rc, 0, f"Python accepted what C++ refused: {out}")
                self.assertEqual(out, py)

    def test_line_finder_agrees_with_toml_plus_plus(self):
        # tomllib gives no positions, so the Python reader finds lines itself; on every valid
        # TOML file of the corpus, the schemas and cases/, it must give toml++'s line for every
        # table, key and array element.
        import tomllib

        files = [p for folder, _, _ in CORPORA for p in cases(folder)]
        files += sorted((SOURCE_DIR / "cases").glob("**/*.toml"))
        files += sorted(REAL_SCHEMA.glob("*.toml"))
        n = 0
        for path in files:
            try:
                text = path.read_text(encoding="utf-8")
                tomllib.loads(text)
                load_case(path, schema_dir=REAL_SCHEMA)
            except (UnicodeDecodeError, tomllib.TOMLDecodeError):
                continue
            except CaseError as e:
                if e.code == "syntax":  # beyond int64 or the double range: not TOML to toml++
                    continue
            with self.subTest(file=str(path)):
                r = subprocess.run([CASE_DUMP, "--lines", str(path)], capture_output=True,
                                   text=True, timeout=30)
                self.assertEqual(r.returncode, 0, r.stderr)
                ours = scan_lines(text)
                for p, line in json.loads(r.stdout):
                    self.assertEqual(ours.get(tuple(p)), line, p)
                    n += 1
        self.assertGreater(n, 500)


if __name__ == "__main__":
    if len(sys.argv) < 2 or not os.access(sys.argv[1], os.X_OK):
        print("usage: cross_check.py PATH/TO/case_dump (built by the case_dump target)",
              file=sys.stderr)
        sys.exit(1)
    CASE_DUMP = sys.argv.pop(1)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
