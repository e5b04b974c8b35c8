"""The SQL schema of the domain database and its migrations.

The database records its version in ``schema_version``; opening a file with
an older version applies the missing migrations, in order, in one
transaction. A migration is never edited once released: a change to the
schema is a new entry at the end of :data:`MIGRATIONS`.

Tables (seed 000, figure 6.3: "database of object models", "camera
calibration parameters", and the DDB parameters of 7.1):

- ``workpieces`` (code, description) own ``parts`` (code, kind) and
  ``seams`` (code, type, the two parts joined, path).
- ``part_elements`` holds a part's geometry, one row per box, face or edge;
  its points are a JSON array of [x, y, z] in millimetres.
- ``cameras`` (image size; pinhole intrinsics or the thesis model of 2.2;
  distortion k1 k2 p1 p2 since version 2), ``poses``, ``lighting``,
  ``pothole_models``, ``rule_parameter_sets`` and ``rule_parameters``
  (version 2); the seams' ``width_mm`` since version 3; the cameras'
  ``calibration`` report (JSON, NULL for a record typed in) since version 4;
  ``trajectories`` (a camera's pose per frame of an image sequence) since version 5.
"""

from __future__ import annotations

import sqlite3

__all__ = ["MIGRATIONS", "SCHEMA_VERSION", "current_version", "migrate"]

_V1 = """
CREATE TABLE schema_version (version INTEGER NOT NULL);
INSERT INTO schema_version (version) VALUES (0);

CREATE TABLE workpieces (
    id          INTEGER PRIMARY KEY,
    code        TEXT NOT NULL UNIQUE,
    description TEXT NOT NULL DEFAULT ''
);
CREATE TABLE parts (
    id           INTEGER PRIMARY KEY,
    workpiece_id INTEGER NOT NULL REFERENCES workpieces(id) ON DELETE CASCADE,
    seq          INTEGER NOT NULL,
    code         TEXT NOT NULL,
    kind         TEXT NOT NULL CHECK (kind IN
                 ('groundplate', 'plate', 'stiffener', 't_strut', 'l_strut', 'bracket', 'wall')),
    description  TEXT NOT NULL DEFAULT '',
    UNIQUE (workpiece_id, code)
);
CREATE TABLE part_elements (
    id      INTEGER PRIMARY KEY,
    part_id INTEGER NOT NULL REFERENCES parts(id) ON DELETE CASCADE,
    seq     INTEGER NOT NULL,
    element TEXT NOT NULL CHECK (element IN ('box', 'face', 'edge')),
    points  TEXT NOT NULL  -- JSON [[x, y, z], ...] in mm; a box is [min, max]
);
CREATE TABLE seams (
    id           INTEGER PRIMARY KEY,
    workpiece_id INTEGER NOT NULL REFERENCES workpieces(id) ON DELETE CASCADE,
    seq          INTEGER NOT NULL,
    code         TEXT NOT NULL,
    type         TEXT NOT NULL CHECK (type IN ('fillet', 'butt', 'corner')),
    part_a       INTEGER NOT NULL REFERENCES parts(id),
    part_b       INTEGER NOT NULL REFERENCES parts(id),
    path         TEXT NOT NULL,  -- JSON [[x, y, z], ...] in mm
    description  TEXT NOT NULL DEFAULT '',
    UNIQUE (workpiece_id, code),
    CHECK (part_a <> part_b)
);
CREATE TABLE cameras (
    id                 INTEGER PRIMARY KEY,
    name               TEXT NOT NULL UNIQUE,
    description        TEXT NOT NULL DEFAULT '',
    width              INTEGER NOT NULL CHECK (width > 0),
    height             INTEGER NOT NULL CHECK (height > 0),
    model              TEXT NOT NULL CHECK (model IN ('pinhole', 'thesis')),
    fx REAL, fy REAL, cx REAL, cy REAL, skew REAL,
    focal_length_mm    REAL,
    object_distance_mm REAL,
    kx_px_per_mm       REAL,
    ky_px_per_mm       REAL,
    axis_i0            REAL,
    axis_j0            REAL
);
CREATE TABLE poses (
    id          INTEGER PRIMARY KEY,
    name        TEXT NOT NULL UNIQUE,
    description TEXT NOT NULL DEFAULT '',
    x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,
    look_at     TEXT,  -- JSON [x, y, z] or NULL
    up          TEXT,  -- JSON [x, y, z] or NULL
    rotation    TEXT   -- JSON 3x3 world-to-camera rows or NULL
);
"""

# Version 2: lens distortion for calibrated cameras (seed 002), and the rest
# of the DDB parameters of seed 000, 7.1: lighting, pothole models (seed 001)
# and named rule-parameter sets.
_V2 = """
ALTER TABLE cameras ADD COLUMN k1 REAL NOT NULL DEFAULT 0;
ALTER TABLE cameras ADD COLUMN k2 REAL NOT NULL DEFAULT 0;
ALTER TABLE cameras ADD COLUMN p1 REAL NOT NULL DEFAULT 0;
ALTER TABLE cameras ADD COLUMN p2 REAL NOT NULL DEFAULT 0;

CREATE TABLE lighting (
    id                INTEGER PRIMARY KEY,
    name              TEXT NOT NULL UNIQUE,
    description       TEXT NOT NULL DEFAULT '',
    kind              TEXT NOT NULL,
    azimuth_deg       REAL,
    elevation_deg     REAL,
    sharp_shadows     INTEGER NOT NULL DEFAULT 0,
    expected_contrast REAL
);
CREATE TABLE pothole_models (
    id             INTEGER PRIMARY KEY,
    name           TEXT NOT NULL UNIQUE,
    description    TEXT NOT NULL DEFAULT '',
    shape          TEXT NOT NULL CHECK (shape IN ('circle')),
    diameter_mm    REAL NOT NULL CHECK (diameter_mm > 0),
    colour         TEXT NOT NULL,
    plane_z_mm     REAL NOT NULL DEFAULT 0,
    size_tolerance REAL NOT NULL
);
CREATE TABLE rule_parameter_sets (
    id          INTEGER PRIMARY KEY,
    name        TEXT NOT NULL UNIQUE,
    description TEXT NOT NULL DEFAULT '',
    rule_base   TEXT NOT NULL
);
CREATE TABLE rule_parameters (
    id          INTEGER PRIMARY KEY,
    set_id      INTEGER NOT NULL REFERENCES rule_parameter_sets(id) ON DELETE CASCADE,
    seq         INTEGER NOT NULL,
    name        TEXT NOT NULL,
    value       TEXT NOT NULL,  -- JSON scalar, so its type survives
    unit        TEXT NOT NULL DEFAULT '',
    description TEXT NOT NULL DEFAULT '',
    UNIQUE (set_id, name)
);
"""

# Version 3: the width of a weld seam, so that its expected width in pixels
# can be checked (issue 4: seam hypotheses checked for length and width).
_V3 = """
ALTER TABLE seams ADD COLUMN width_mm REAL CHECK (width_mm IS NULL OR width_mm > 0);
"""

# Version 4: the report of a chessboard calibration kept with the camera it made
# (issue 13). One JSON document: it is read and written whole, never queried by field.
_V4 = """
ALTER TABLE cameras ADD COLUMN calibration TEXT;
"""

# Version 5: camera trajectories of image sequences (issue 11). The record (a start pose and its moves,
# or a pose per frame) is one JSON document, read and written whole like the calibration report.
_V5 = """
CREATE TABLE trajectories (
    id          INTEGER PRIMARY KEY,
    name        TEXT NOT NULL UNIQUE,
    description TEXT NOT NULL DEFAULT '',
    camera      TEXT,
    record      TEXT NOT NULL
);
"""

MIGRATIONS: tuple[str, ...] = (_V1, _V2, _V3, _V4, _V5)
"""Migration scripts; script ``i`` (0-based) takes the schema to version ``i + 1``."""

SCHEMA_VERSION = len(MIGRATIONS)
"""The version this code writes and reads."""


def current_version(conn: sqlite3.Connection) -> int:
    """The schema version of an open database; 0 for a new, empty file."""
    row = conn.execute("SELECT name FROM sqlite_master WHERE type = 'table' AND name = 'schema_version'").fetchone()
    if row is None:
        return 0
    (version,) = conn.execute("SELECT version FROM schema_version").fetchone()
    return int(version)


def migrate(conn: sqlite3.Connection, *, target: int = SCHEMA_VERSION, source: str = "database") -> int:
    """Bring the schema of ``conn`` to ``target``, all steps in one transaction.

    Parameters
    ----------
    conn : sqlite3.Connection
        Open in autocommit mode (``isolation_level=None``), so that this
        function controls the transaction.
    target : int, optional
        Version to reach (default: the latest).
    source : str, optional
        Name of the file, for error messages.

    Returns
    -------
    int
        The version before migrating.

    Raises
    ------
    RuntimeError
        When the file is newer than this code.
    """
    version = current_version(conn)
    if version > SCHEMA_VERSION:
        raise RuntimeError(
            f"{source}: schema version {version} is newer than this program's {SCHEMA_VERSION}; upgrade hephaestos"
        )
    if version >= target:
        return version
    conn.execute("BEGIN IMMEDIATE")
    try:
        # Another process may have migrated between the read above and the lock.
        version = current_version(conn)
        for step in range(version, target):
            for statement in _statements(MIGRATIONS[step]):
                conn.execute(statement)
            conn.execute("UPDATE schema_version SET version = ?", (step + 1,))
        conn.execute("COMMIT")
    except BaseException:
        conn.execute("ROLLBACK")
        raise
    return version


def _statements(script: str) -> list[str]:
    # executescript() would commit the open transaction; split and run one by one.
    lines = [line.split("--", 1)[0] for line in script.splitlines()]
    return [s.strip() for s in "\n".join(lines).split(";") if s.strip()]
