"""The study scripts refuse input they cannot run before they start a run. scripts/sand_study.py
names the file, the key and the value: an unknown (misspelt) key, a missing one, a strength
that is not positive, a seed that is not an integer, a fluid setting it does not know, a base
case that does not exist. scripts/lab_test.py names the option or the scene's missing key."""
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ["SANDCOSIM_SOURCE_DIR"])
STUDY = SOURCE / "scripts" / "sand_study.py"
LAB = SOURCE / "scripts" / "lab_test.py"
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


class LabInput(unittest.TestCase):
    def refused(self, args, expected):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "out"
            r = subprocess.run([sys.executable, str(LAB), "--out", str(out), *args],
                               capture_output=True, text=True, timeout=60)
            self.assertEqual(r.returncode, 2, r.stdout)  # argparse's usage error
            self.assertIn(expected, r.stderr)
            self.assertFalse(out.exists(), "a run was started")

    def test_bad_options_and_a_scene_without_a_hole_are_refused(self):
        self.refused(["--strengths", "1000,x"], "--strengths takes numbers (N)")
        self.refused(["--strengths", "-1"], "every strength must be > 0 N")
        self.refused(["--seeds", "1.5"], "--seeds integers")
        self.refused([str(SOURCE / "nonexistent.toml")], "nonexistent.toml: no such file")
        radial = SOURCE / "cases" / "radial_well" / "case.toml"
        self.refused(["--case", str(radial)], "no key 'dem.confinement.stress'")


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
