"""distinct: distinctive regions of 3D surfaces (Shilane & Funkhouser, ACM TOG 2007).

The Python face of the distinct library (README "The library: use it from Python")::

    import distinct
    db = distinct.open("shapes.db")
    vertices, triangles, frame = db.mesh("mug_03")
    scores = db.region_scores("mug_03", scale=0.25)     # NaN where a region cannot be ranked
    values = db.vertex_map("mug_03", scale=0.25)        # one float per vertex

Arrays are numpy arrays the caller owns. Errors are exceptions carrying the library's
ErrorCode name in ``.code``: ``distinct.Error`` and its subclasses, which also derive from the
built-in a Python user expects: ``InvalidArgumentError`` and ``ParseError`` are ValueErrors,
``NotFoundError`` is a FileNotFoundError, ``IOError`` an OSError; ``StaleError`` is raised for
scores of a run that is out of date (pass ``allow_stale=True`` to read them anyway).
"""
from ._distinct import (  # noqa: F401
    CorruptionError,
    Database,
    Error,
    InternalError,
    InvalidArgumentError,
    IOError,
    NotFoundError,
    NotSupportedError,
    ParseError,
    ResourceLimitError,
    StaleError,
    describe,
    open,
    read_mesh,
)
from ._version import __version__  # noqa: F401
