#!/usr/bin/python3
"""Bad input to flow_fenicsx ends with exit status 2 and a message naming the file, the key and
the value (or the triangle), on 1 and 2 MPI ranks, never with a hang or a traceback:
a porosity outside [0, 1], a boundary the mesh lacks, an unknown case key, a missing mesh file.
Skipped (77) when dolfinx cannot be imported or flow_fenicsx is not built.
"""

import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "cross_check"))
import fenicsx_common as fc  # noqa: E402

MESH = 'kind = "rectangle"\nnx = 4\nny = 4'


class BadInput(fc.Case):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="fxinputs")
        self.case = os.path.join(self.tmp, "case.toml")

    def _fails(self, args, *needles, n=1):
        r = fc.run([fc.FLOW_FENICSX, "--np", str(n), "--standalone", self.case, "--out",
                    os.path.join(self.tmp, "out")] + args, timeout=120)
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        for needle in needles:
            self.assertIn(needle, r.stderr)

    def _rectangle_case(self, **kw):
        fc.write_case(self.case, MESH, 'source = "uniform"', **kw)
        with open(self.case) as f:
            text = f.read()
        # the rectangle's boundaries are left/right/bottom/top
        text = text.replace("[flow.boundary.outer]", "[flow.boundary.left]")
        text = text.replace("[flow.boundary.well]", "[flow.boundary.right]")
        with open(self.case, "w") as f:
            f.write(text)

    def test_porosity_out_of_range(self):
        import numpy as np

        self._rectangle_case()
        phi = np.full(32, 0.3)
        phi[7] = 1.5
        path = os.path.join(self.tmp, "phi.npy")
        np.save(path, phi)
        for n in (1, 2):
            self._fails(["--porosity", path], "triangle 7", "1.5", n=n)

    def test_boundary_not_in_mesh(self):
        fc.write_case(self.case, MESH, 'source = "uniform"')  # outer / well: not on a rectangle
        for n in (1, 2):
            self._fails([], self.case, "boundary 'outer'", n=n)

    def test_unknown_key(self):
        self._rectangle_case(extra="visocsity = 2.0")
        self._fails([], self.case, "visocsity")

    def test_missing_mesh_file(self):
        fc.write_case(self.case, 'kind = "file"\nfile = "nowhere.msh"', 'source = "uniform"')
        self._fails([], "nowhere.msh")


if __name__ == "__main__":
    fc.skip_unless(fc.FLOW_FENICSX)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
