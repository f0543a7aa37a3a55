"""What the FEniCSx fluid writes: flow_fenicsx.h5 (the fields in the coupling mesh's original
order, rank 0) and an XDMF of the DOLFINx function (all ranks). Used by the standalone program
(darcy_fenicsx.py) and the participant (fenicsx_participant.py)."""


def write_h5(path, problem, porosity, permeability, pressure, stats, source):
    """Rank 0: everything in original mesh order."""
    import h5py

    cm = problem.coupling_mesh
    with h5py.File(path, "w") as f:
        f["xy"] = cm.xy
        f["triangles"] = cm.triangles
        f["boundary_edges"] = cm.boundary_edges
        f["edge_tags"] = cm.edge_tags
        f["porosity"] = porosity
        f["permeability"] = permeability
        f["pressure"] = pressure
        f["flux"] = problem.flux
        # Units as attributes, as flow_solver's flow.h5 (docs/OUTPUT.md).
        for name, units in (("xy", "m"), ("porosity", "1"), ("permeability", "m^2"),
                            ("pressure", "Pa"), ("flux", "m^3/s")):
            f[name].attrs["units"] = units
        f.attrs["tag_names"] = ",".join(cm.tag_names)
        f.attrs["mesh_hash"] = cm.hash_hex()
        f.attrs["mesh_source"] = source
        f.attrs["solver"] = problem.solver_kind
        f.attrs["n_ranks"] = problem.comm.size
        for k, v in stats.items():
            f.attrs["stats." + k] = v


def write_xdmf(path, problem):
    from dolfinx.io import XDMFFile

    with XDMFFile(problem.comm, path, "w") as xdmf:
        xdmf.write_mesh(problem.mesh)
        xdmf.write_function(problem.p)
