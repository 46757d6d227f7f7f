"""sdfbake: exact signed distance fields from triangle meshes, from Python.

Distances are float32 in mesh units, negative inside. Every call releases the GIL while it
works (several Python threads run in parallel) and raises a Python exception with the message
the ``sdfbake`` CLI prints on bad input: ``FileNotFoundError``/``OSError`` for files,
``ValueError``/``TypeError`` for bad arrays, meshes and arguments, ``MemoryError`` for a
refused size.

>>> import sdfbake
>>> mesh = sdfbake.load_mesh("data/bunny.obj")
>>> grid = sdfbake.bake(mesh, res=64)
>>> grid.values.shape            # (nz, ny, nx), float32, shares the grid's memory
>>> d = sdfbake.query(mesh, [[0.0, 0.1, 0.0]], sign="winding")
>>> sdf = sdfbake.MeshSdf(mesh)  # prepared once, for batch after batch of queries
>>> d = sdf.query([[0.0, 0.1, 0.0]])
"""

from ._sdfbake import (
    Grid,
    Mesh,
    MeshSdf,
    __version__,
    bake,
    evaluate,
    load_grid,
    load_mesh,
    query,
    sample_near_surface,
)
from ._sdfbake import render_rgb as render

__all__ = [
    "Grid",
    "Mesh",
    "MeshSdf",
    "__version__",
    "bake",
    "evaluate",
    "load_grid",
    "load_mesh",
    "query",
    "render",
    "sample_near_surface",
]
