"""scripts/sand_study.py refuses a study file it cannot run before it starts any run, naming the
file, the key and the value: an unknown (misspelt) key, a missing one, a strength that is not
positive, a seed that is not an integer, a fluid setting it does not know, a base case that
does not exist."""
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ["SANDCOSIM_SOURCE_DIR"])
STUDY = SOURCE / "scripts" / "sand_study.py"
BASE = SOURCE / "cases" / "sand_production" / "case.toml"
GOOD = {"base": f'"{BASE}"', "strengths": "[1700.0]", "seeds": "[1]", "fluid": '["off"]'}


class StudyInput(unittest.TestCase):
    def refused(self, changes, expected):
        keys = {**GOOD, **changes}
        with tempfile.TemporaryDirectory() as tmp:
            study = Path(tmp) / "study.toml"
            study.write_text("".join(f"{k} = {v}\n" for k, v in keys.items() if v is not None))
            out = Path(tmp) / "out"
            r = subprocess.run([sys.executable, str(STUDY), str(study), "--out", str(out)],
                               capture_output=True, text=True, timeout=60)
            self.assertNotEqual(r.returncode, 0, r.stdout)
            self.assertIn(f"sand_study: {study}: {expected}", r.stderr)
            self.assertFalse(out.exists() and any(out.iterdir()), "a run was started")

    def test_each_bad_study_is_refused_naming_key_and_value(self):
        self.refused({"strength": "[1700.0]"}, "unknown key 'strength'")
        self.refused({"seeds": None}, "missing key 'seeds'")
        self.refused({"strengths": "[-5.0]"}, "key 'strengths' = -5.0: expected > 0 N")
        self.refused({"strengths": "[]"}, "key 'strengths' must be a non-empty list")
        self.refused({"seeds": "[1.5]"}, "key 'seeds' = 1.5: expected an integer >= 0")
        self.refused({"fluid": '["of"]'}, "key 'fluid' = 'of': expected one of")
        self.refused({"base": '"nonexistent.toml"'}, "key 'base' = ")


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
