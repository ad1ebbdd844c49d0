"""A real scan given vertex colours computed from its positions (so every value is known without
storing it), written through skinbank.write_mesh: the shared scans carry none."""
import numpy as np

import skinbank


def colours_of(vertices):
    """8-bit RGB from the positions' fractional parts, different for nearly every vertex."""
    scaled = vertices.astype(np.float64) * np.array([0.37, 0.53, 0.71])
    return ((scaled - np.floor(scaled)) * 255).astype(np.uint8)


def coloured_copy(source, target):
    """Writes `source` with colours_of its vertices to `target`; returns the colours."""
    scan = skinbank.read_mesh(str(source))
    colours = colours_of(scan.vertices)
    skinbank.write_mesh(str(target), skinbank.Mesh(scan.vertices, scan.faces, colors=colours))
    return colours
