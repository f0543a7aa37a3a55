#!/usr/bin/python3
"""Participants on separate hosts, shown on one machine: cosim in this network namespace, the
DEM (LAMMPS) and the fluid each in a network namespace of its own, joined to this one by a
virtual ethernet pair, so each reaches cosim only over tcp to an address that is not loopback.
The link is CurveZMQ-encrypted with `cosim keys` (required beyond loopback); the participants
are started by hand (`[participants.*] attach = true`, the command cosim prints), as on a
cluster. The coupled seepage bed gives the same record as a run on one host.

Making namespaces needs root (CAP_SYS_ADMIN, CAP_NET_ADMIN). Where they cannot be made the test
runs the same run with the participants on distinct loopback addresses instead, and says so.
"""

import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "verification"))
import coupled_support as cs  # noqa: E402

CASE = cs.SOURCE / "cases" / "seepage_bed" / "case.toml"
TAG = f"sc{os.getpid() % 100000}"  # unique names: tests may run side by side


def sh(*args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True)


class Hosts:
    """Two namespaces <TAG>dem, <TAG>fluid, each with a veth pair to this namespace: cosim's
    side 198.18.<j>.1 (dem) or 198.19.<j>.1 (fluid), the participant's .2, j from the pid. The
    addresses are from 198.18.0.0/15, the block RFC 2544 sets aside for such tests, so they
    shadow no network the machine uses."""

    def __init__(self):
        self.names = {}
        self.made = []
        j = os.getpid() % 250
        self.cosim_address = None
        for i, role in enumerate(("dem", "fluid")):
            ns = f"{TAG}{role}"
            near, far = f"{TAG}{i}a", f"{TAG}{i}b"
            net = f"198.{18 + i}.{j}"
            steps = [("ip", "netns", "add", ns),
                     ("ip", "link", "add", near, "type", "veth", "peer", "name", far),
                     ("ip", "link", "set", far, "netns", ns),
                     ("ip", "addr", "add", f"{net}.1/24", "dev", near),
                     ("ip", "link", "set", near, "up"),
                     ("ip", "netns", "exec", ns, "ip", "addr", "add", f"{net}.2/24", "dev", far),
                     ("ip", "netns", "exec", ns, "ip", "link", "set", far, "up"),
                     ("ip", "netns", "exec", ns, "ip", "link", "set", "lo", "up"),
                     ("ip", "netns", "exec", ns, "ip", "route", "add", "default", "via",
                      f"{net}.1")]
            self.made.append((ns, near))
            for s in steps:
                r = sh(*s)
                if r.returncode != 0:
                    raise OSError(f"{' '.join(s)}: {r.stderr.strip()}")
            self.names[role] = ns
            if self.cosim_address is None:
                self.cosim_address = f"{net}.1"  # the fluid reaches it through its own veth

    def prefix(self, role):
        return ["ip", "netns", "exec", self.names[role]]

    def remove(self):
        for ns, near in self.made:
            sh("ip", "link", "del", near)
            sh("ip", "netns", "del", ns)


@unittest.skipIf(not (cs.BIN / "lammps_dem").exists(), f"lammps_dem not built in {cs.BIN}")
class SeparateHosts(unittest.TestCase):
    def test_seepage_bed_over_namespaces(self):
        try:
            hosts = Hosts()
            mode = "network namespaces"
        except OSError as e:
            hosts = None
            mode = f"distinct loopback addresses (no namespaces here: {e})"
        try:
            self.run_case(hosts, mode)
        finally:
            if hosts:
                hosts.remove()

    def run_case(self, hosts, mode):
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            keys = tmp / "keys"
            self.assertEqual(cs.run(["cosim", "keys", keys, "--names", "dem,fluid"]).returncode, 0)
            address = hosts.cosim_address if hosts else "127.0.0.2"
            port = 20000 + os.getpid() % 20000
            case = cs.write_variant(
                CASE.read_text(),
                [("[coupling]\n", f'[coupling]\ntransport = "tcp"\naddress = "{address}"\n'
                                  f'port = {port}\nkeys = "{keys}"\nattach_timeout = 60.0\n'),
                 ("[participants.fluid]\nprogram = \"flow_solver\"",
                  '[participants.dem]\nprogram = "lammps_dem"\nattach = true\n\n'
                  '[participants.fluid]\nprogram = "flow_solver"\nattach = true')],
                tmp / "case.toml")
            out = tmp / "out"
            cosim = subprocess.Popen([str(cs.BIN / "cosim"), "run", str(case), "--out", str(out),
                                      "--quiet", "--no-progress"], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
            endpoint = f"tcp://{address}:{port}"
            procs = []
            for role, program in (("dem", "lammps_dem"), ("fluid", "flow_solver")):
                cmd = [str(cs.BIN / program), "--cosim", endpoint, "--name", role, "--case",
                       str(case), "--out", str(out), "--keys", str(keys)]
                prefix = hosts.prefix(role) if hosts else []
                log = open(tmp / f"{role}_host.log", "w")
                procs.append((role, subprocess.Popen(prefix + cmd, stdout=log,
                                                     stderr=subprocess.STDOUT), log))
            try:
                text, _ = cosim.communicate(timeout=240)
            finally:
                for role, p, log in procs:
                    try:
                        p.wait(timeout=30)
                    except subprocess.TimeoutExpired:
                        p.kill()
                    log.close()
            logs = "".join(f"\n--- {role}:\n" + (tmp / f"{role}_host.log").read_text()
                           for role, _, _ in procs)
            print(f"\nseparate hosts ({mode}): cosim at {endpoint}")
            self.assertEqual(cosim.returncode, 0, text + logs)
            for role, p, _ in procs:
                self.assertEqual(p.returncode, 0, f"{role}: {logs}")
            with h5py.File(out / "coupling.h5", "r") as f:
                attr = {k: v.decode() if isinstance(v, bytes) else v for k, v in f.attrs.items()}
                self.assertEqual(attr["security"], "curve")
                self.assertIn(address, attr["endpoint"])
                flux = f["windows/flux"][0]
            cs.assert_checks_passed(self, out / "coupling.h5", 4)
            # The same bed on one host (ipc, dem_solver's grains, flow_solver): the same flux,
            # since both DEMs start from the same packing and the bed is at rest.
            one = tmp / "one_host"
            r = cs.cosim_run(CASE, one, dem="lammps")
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            with h5py.File(one / "coupling.h5", "r") as f:
                np.testing.assert_allclose(flux, f["windows/flux"][0], rtol=1e-12, atol=0)


if __name__ == "__main__":
    from strict_unittest import main
    main()
