"""Matplotlib patches of a dem.h5 snapshot's grains: circles for discs, the true outline for
superquadric polygons (docs/OUTPUT.md: world vertex = position + R(theta) v for the body-frame
vertices v of row `polygon` of `polygons/`). Shared by plot_run.py and sand_report.py."""
import numpy as np
from matplotlib.patches import Circle, Polygon


def snapshot_shapes(g):
    """(positions, radii, theta, outlines) of an h5py snapshot group; outlines[i] is the
    body-frame vertex array of grain i, or None for a disc."""
    xy = g["position"][:].reshape(-1, 2)
    r = g["radius"][:]
    theta = g["theta"][:] if "theta" in g else np.zeros(len(r))
    outlines = [None] * len(r)
    if "polygon" in g and "polygons" in g:
        row = g["polygon"][:]
        off = g["polygons/offset"][:]
        verts = g["polygons/vertices"][:].reshape(-1, 2)
        for i, k in enumerate(row):
            if k >= 0:
                outlines[i] = verts[off[k]:off[k + 1]]
    return xy, r, theta, outlines


def grain_patches(xy, r, theta, outlines):
    """One patch per grain, in order; returns (patches, number of polygons)."""
    out, n_poly = [], 0
    for (x, y), rad, th, v in zip(xy, r, theta, outlines):
        if v is None:
            out.append(Circle((x, y), rad))
        else:
            c, s = np.cos(th), np.sin(th)
            world = np.column_stack([x + c * v[:, 0] - s * v[:, 1], y + s * v[:, 0] + c * v[:, 1]])
            out.append(Polygon(world, closed=True))
            n_poly += 1
    return out, n_poly
