#!/usr/bin/python3
"""The FEniCSx side's .msh reader (flow_solver/fenicsx/coupling_mesh.py read_msh): gmsh reads in
a child process, so a file that crashes gmsh 4.8 is a ValueError naming the file and this process
lives on; a file gmsh refuses is a ValueError with gmsh's reason; a good file comes back through
the child exactly as gmsh gives it in-process."""

import sys
import tempfile
import unittest
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(SOURCE / "flow_solver" / "fenicsx"))
from coupling_mesh import _read_msh_here, read_msh  # noqa: E402

# tests/hard_cases/sliver.msh with its node count 5 turned into 4 (found by tests/fuzz/fuzz_msh).
SLIVER = (SOURCE / "tests" / "hard_cases" / "sliver.msh").read_text()
MISCOUNTED = SLIVER.replace("$Nodes\n5\n", "$Nodes\n4\n")


class FenicsxMeshRead(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.tmp.cleanup()

    def file(self, name, text):
        p = Path(self.tmp.name) / name
        p.write_text(text)
        return str(p)

    def test_a_file_that_crashes_gmsh_is_an_error(self):
        self.assertNotEqual(MISCOUNTED, SLIVER)
        path = self.file("miscounted.msh", MISCOUNTED)
        with self.assertRaises(ValueError) as e:
            read_msh(path)
        self.assertIn(path, str(e.exception))
        self.assertIn("gmsh crashed reading it (SIGSEGV)", str(e.exception))

    def test_a_file_gmsh_refuses_says_why(self):
        path = self.file("garbage.msh", "this is not a mesh\n")
        with self.assertRaises(ValueError) as e:
            read_msh(path)
        self.assertIn(path + ": gmsh cannot read it", str(e.exception))

    def test_a_good_file_comes_back_as_gmsh_gives_it(self):
        path = str(SOURCE / "tests" / "hard_cases" / "untagged.msh")
        child, here = read_msh(path), _read_msh_here(path)
        for name in ("xy", "triangles", "boundary_edges", "edge_tags"):
            a, b = getattr(child, name), getattr(here, name)
            self.assertEqual(a.dtype, b.dtype, name)
            np.testing.assert_array_equal(a, b, name)
        self.assertEqual(child.tag_names, here.tag_names)
        self.assertEqual(child.hash_hex(), here.hash_hex())


if __name__ == "__main__":
    from strict_unittest import main
    main()
