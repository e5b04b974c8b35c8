"""The domain database on SQLite (seed 000, 6.2: the DDB of figure 6.3).

>>> import tempfile, os
>>> from hephaestos.domain_db import DomainDB, bundled_fixture
>>> with tempfile.TemporaryDirectory() as tmp:
...     with DomainDB(os.path.join(tmp, "ddb.sqlite")) as db:
...         _ = db.import_fixture(bundled_fixture())
...         db.workpiece("WP-BUTT").parts[0].kind.value
'groundplate'
"""

from __future__ import annotations

import json
import os
import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from hephaestos.domain_db.models import (
    Box,
    CalibrationReport,
    Camera,
    Distortion,
    Fixture,
    Lighting,
    Part,
    PinholeIntrinsics,
    PotholeModel,
    Pose,
    RuleParameter,
    RuleParameterSet,
    Seam,
    ThesisCameraModel,
    Trajectory,
    Workpiece,
)
from hephaestos.domain_db.schema import migrate

__all__ = ["DomainDB", "default_db_path", "ENV_VAR", "RecordExists", "RecordNotFound"]

ENV_VAR = "HEPHAESTOS_DB"
"""Environment variable naming the database file."""

KINDS = ("workpieces", "cameras", "poses", "lighting", "pothole_models", "rule_parameter_sets", "trajectories")


class RecordNotFound(KeyError):
    """No record of that kind with that code or name."""

    def __str__(self) -> str:  # KeyError quotes its argument; we want the sentence
        return str(self.args[0])


class RecordExists(ValueError):
    """An import would overwrite a record and replacing was not asked for."""


def default_db_path() -> Path:
    """``$HEPHAESTOS_DB``, else ``$XDG_DATA_HOME/hephaestos/domain.sqlite`` (``~/.local/share`` by default)."""
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env)
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base) / "hephaestos" / "domain.sqlite"


def _j(value: object) -> str | None:
    # Floats are written with repr precision, so they come back bit for bit.
    return None if value is None else json.dumps(value)


def _pts(text: str | None) -> object:
    return None if text is None else json.loads(text)


class DomainDB:
    """The domain database: one SQLite file, created and migrated on first use.

    Parameters
    ----------
    path : path-like, optional
        The database file; default :func:`default_db_path`. Its folder is
        created when missing.

    Notes
    -----
    Every write (:meth:`import_fixture`, :meth:`put`, :meth:`delete`) is one
    transaction: when any record of an import fails, the file is unchanged.
    """

    def __init__(self, path: str | os.PathLike[str] | None = None) -> None:
        self.path = Path(path) if path is not None else default_db_path()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # Autocommit mode: transactions are opened explicitly in _transaction().
        self._conn = sqlite3.connect(self.path, isolation_level=None)
        self._conn.execute("PRAGMA foreign_keys = ON")
        self._conn.execute("PRAGMA busy_timeout = 5000")
        try:
            migrate(self._conn, source=str(self.path))
        except BaseException:
            self._conn.close()
            raise

    # -- life cycle -------------------------------------------------------

    def close(self) -> None:
        """Close the connection."""
        self._conn.close()

    def __enter__(self) -> "DomainDB":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        self._conn.execute("BEGIN IMMEDIATE")
        try:
            yield self._conn
        except BaseException:
            self._conn.execute("ROLLBACK")
            raise
        self._conn.execute("COMMIT")

    # -- writing ----------------------------------------------------------

    def import_fixture(self, fixture: Fixture, *, replace: bool = False) -> dict[str, int]:
        """Store every record of ``fixture`` in one transaction.

        Parameters
        ----------
        fixture : Fixture
        replace : bool, optional
            Replace records that exist already; otherwise such a record is an
            error and nothing is stored.

        Returns
        -------
        dict
            Number of records stored per kind.

        Raises
        ------
        RecordExists
            A record exists and ``replace`` is false (names every one).
        """
        with self._transaction() as conn:
            if not replace:
                clashes = [f"{kind.removesuffix('s')} {key!r}" for kind, key in self._clashes(fixture)]
                if clashes:
                    raise RecordExists(
                        f"{self.path}: already holds {', '.join(clashes)}; use replace (--replace) to overwrite"
                    )
            for wp in fixture.workpieces:
                self._put_workpiece(conn, wp)
            for cam in fixture.cameras:
                self._put_camera(conn, cam)
            for pose in fixture.poses:
                self._put_pose(conn, pose)
            for light in fixture.lighting:
                self._put_lighting(conn, light)
            for pot in fixture.pothole_models:
                self._put_pothole(conn, pot)
            for rps in fixture.rule_parameter_sets:
                self._put_rule_parameters(conn, rps)
            for traj in fixture.trajectories:
                conn.execute("DELETE FROM trajectories WHERE name = ?", (traj.name,))
                conn.execute("INSERT INTO trajectories (name, description, camera, record) VALUES (?, ?, ?, ?)",
                             (traj.name, traj.description, traj.camera, traj.model_dump_json()))
        return {kind: len(getattr(fixture, kind)) for kind in KINDS}

    def put(self, record: Workpiece | Camera | Pose | Lighting | PotholeModel | RuleParameterSet | Trajectory) -> None:
        """Store (insert or replace) one record."""
        field = _KIND_OF[type(record)]
        self.import_fixture(Fixture(**{field: [record]}), replace=True)

    def delete(self, kind: str, key: str) -> None:
        """Delete the record of ``kind`` (a :data:`KINDS` name) called ``key``."""
        table, column = _TABLES[kind]
        with self._transaction() as conn:
            cur = conn.execute(f"DELETE FROM {table} WHERE {column} = ?", (key,))
            if cur.rowcount == 0:
                raise RecordNotFound(f"{self.path}: no {kind} record {key!r}")

    def _clashes(self, fixture: Fixture) -> list[tuple[str, str]]:
        out = []
        for kind in KINDS:
            table, column = _TABLES[kind]
            key_field = "code" if kind == "workpieces" else "name"
            for record in getattr(fixture, kind):
                key = getattr(record, key_field)
                if self._conn.execute(f"SELECT 1 FROM {table} WHERE {column} = ?", (key,)).fetchone():
                    out.append((kind, key))
        return out

    def _put_workpiece(self, conn: sqlite3.Connection, wp: Workpiece) -> None:
        conn.execute("DELETE FROM workpieces WHERE code = ?", (wp.code,))
        wid = conn.execute(
            "INSERT INTO workpieces (code, description) VALUES (?, ?)", (wp.code, wp.description)
        ).lastrowid
        part_ids: dict[str, int] = {}
        for seq, part in enumerate(wp.parts):
            pid = conn.execute(
                "INSERT INTO parts (workpiece_id, seq, code, kind, description) VALUES (?, ?, ?, ?, ?)",
                (wid, seq, part.code, part.kind.value, part.description),
            ).lastrowid
            part_ids[part.code] = pid
            elements = (
                [("box", [list(b.min), list(b.max)]) for b in part.boxes]
                + [("face", [list(p) for p in f]) for f in part.faces]
                + [("edge", [list(p) for p in e]) for e in part.edges]
            )
            conn.executemany(
                "INSERT INTO part_elements (part_id, seq, element, points) VALUES (?, ?, ?, ?)",
                [(pid, i, kind, _j(points)) for i, (kind, points) in enumerate(elements)],
            )
        conn.executemany(
            "INSERT INTO seams (workpiece_id, seq, code, type, part_a, part_b, path, width_mm, description) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
            [
                (wid, seq, s.code, s.type.value, part_ids[s.parts[0]], part_ids[s.parts[1]],
                 _j([list(p) for p in s.path]), s.width_mm, s.description)
                for seq, s in enumerate(wp.seams)
            ],
        )

    def _put_camera(self, conn: sqlite3.Connection, cam: Camera) -> None:
        conn.execute("DELETE FROM cameras WHERE name = ?", (cam.name,))
        i, t, d = cam.intrinsics, cam.thesis, cam.distortion
        conn.execute(
            "INSERT INTO cameras (name, description, width, height, model, fx, fy, cx, cy, skew, "
            "focal_length_mm, object_distance_mm, kx_px_per_mm, ky_px_per_mm, axis_i0, axis_j0, k1, k2, p1, p2, "
            "calibration) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                cam.name, cam.description, cam.width, cam.height, "pinhole" if i else "thesis",
                *((i.fx, i.fy, i.cx, i.cy, i.skew) if i else (None,) * 5),
                *((t.focal_length_mm, t.object_distance_mm, t.kx_px_per_mm, t.ky_px_per_mm,
                   *t.optical_axis_px) if t else (None,) * 6),
                d.k1, d.k2, d.p1, d.p2,
                None if cam.calibration is None else cam.calibration.model_dump_json(),
            ),
        )

    def _put_pose(self, conn: sqlite3.Connection, pose: Pose) -> None:
        conn.execute("DELETE FROM poses WHERE name = ?", (pose.name,))
        rot = None if pose.rotation is None else [list(r) for r in pose.rotation]
        conn.execute(
            "INSERT INTO poses (name, description, x, y, z, look_at, up, rotation) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (pose.name, pose.description, *pose.position,
             _j(None if pose.look_at is None else list(pose.look_at)),
             _j(None if pose.up is None else list(pose.up)), _j(rot)),
        )

    def _put_lighting(self, conn: sqlite3.Connection, light: Lighting) -> None:
        conn.execute("DELETE FROM lighting WHERE name = ?", (light.name,))
        conn.execute(
            "INSERT INTO lighting (name, description, kind, azimuth_deg, elevation_deg, sharp_shadows, "
            "expected_contrast) VALUES (?, ?, ?, ?, ?, ?, ?)",
            (light.name, light.description, light.kind, light.azimuth_deg, light.elevation_deg,
             int(light.sharp_shadows), light.expected_contrast),
        )

    def _put_pothole(self, conn: sqlite3.Connection, pot: PotholeModel) -> None:
        conn.execute("DELETE FROM pothole_models WHERE name = ?", (pot.name,))
        conn.execute(
            "INSERT INTO pothole_models (name, description, shape, diameter_mm, colour, plane_z_mm, size_tolerance) "
            "VALUES (?, ?, ?, ?, ?, ?, ?)",
            (pot.name, pot.description, pot.shape, pot.diameter_mm, pot.colour, pot.plane_z_mm, pot.size_tolerance),
        )

    def _put_rule_parameters(self, conn: sqlite3.Connection, rps: RuleParameterSet) -> None:
        conn.execute("DELETE FROM rule_parameter_sets WHERE name = ?", (rps.name,))
        sid = conn.execute(
            "INSERT INTO rule_parameter_sets (name, description, rule_base) VALUES (?, ?, ?)",
            (rps.name, rps.description, rps.rule_base),
        ).lastrowid
        conn.executemany(
            "INSERT INTO rule_parameters (set_id, seq, name, value, unit, description) VALUES (?, ?, ?, ?, ?, ?)",
            [(sid, i, p.name, _j(p.value), p.unit, p.description) for i, p in enumerate(rps.parameters)],
        )

    # -- reading ----------------------------------------------------------

    def names(self, kind: str) -> list[tuple[str, str]]:
        """``(code or name, description)`` of every record of ``kind``, sorted."""
        table, column = _TABLES[kind]
        return [tuple(r) for r in self._conn.execute(f"SELECT {column}, description FROM {table} ORDER BY {column}")]

    def list(self) -> dict[str, list[tuple[str, str]]]:
        """:meth:`names` for every kind."""
        return {kind: self.names(kind) for kind in KINDS}

    def find(self, key: str) -> list[Workpiece | Camera | Pose | Lighting | PotholeModel | RuleParameterSet | Trajectory]:
        """Every record, of any kind, whose code or name is ``key``."""
        return [self.get(kind, key) for kind in KINDS if key in {k for k, _ in self.names(kind)}]

    def get(self, kind: str, key: str) -> Workpiece | Camera | Pose | Lighting | PotholeModel | RuleParameterSet | Trajectory:
        """The record of ``kind`` (a :data:`KINDS` name) called ``key``."""
        return getattr(self, _GETTERS[kind])(key)

    def _row(self, table: str, column: str, key: str, what: str) -> sqlite3.Row:
        cur = self._conn.cursor()
        cur.row_factory = sqlite3.Row  # named columns for this read only
        row = cur.execute(f"SELECT * FROM {table} WHERE {column} = ?", (key,)).fetchone()
        if row is None:
            known = [k for k, _ in self.names(_KIND_OF_TABLE[table])]
            raise RecordNotFound(f"{self.path}: no {what} {key!r}; known: {', '.join(known) or 'none'}")
        return row

    def workpiece(self, code: str) -> Workpiece:
        """The workpiece ``code`` with its parts and seams."""
        row = self._row("workpieces", "code", code, "workpiece")
        parts_rows = self._conn.execute(
            "SELECT id, code, kind, description FROM parts WHERE workpiece_id = ? ORDER BY seq", (row["id"],)
        ).fetchall()
        codes = {pid: pcode for pid, pcode, _, _ in parts_rows}
        parts = []
        for pid, pcode, kind, desc in parts_rows:
            geometry: dict[str, list] = {"box": [], "face": [], "edge": []}
            for element, points in self._conn.execute(
                "SELECT element, points FROM part_elements WHERE part_id = ? ORDER BY seq", (pid,)
            ):
                geometry[element].append(json.loads(points))
            parts.append(
                Part(code=pcode, kind=kind, description=desc, faces=geometry["face"], edges=geometry["edge"],
                     boxes=[Box(min=b[0], max=b[1]) for b in geometry["box"]])
            )
        seams = [
            Seam(code=c, type=t, parts=(codes[a], codes[b]), path=json.loads(p), width_mm=w, description=d)
            for c, t, a, b, p, w, d in self._conn.execute(
                "SELECT code, type, part_a, part_b, path, width_mm, description FROM seams "
                "WHERE workpiece_id = ? ORDER BY seq",
                (row["id"],),
            )
        ]
        return Workpiece(code=row["code"], description=row["description"], parts=parts, seams=seams)

    def camera(self, name: str) -> Camera:
        """The camera ``name``."""
        r = self._row("cameras", "name", name, "camera")
        intrinsics = thesis = None
        if r["model"] == "pinhole":
            intrinsics = PinholeIntrinsics(fx=r["fx"], fy=r["fy"], cx=r["cx"], cy=r["cy"], skew=r["skew"])
        else:
            thesis = ThesisCameraModel(
                focal_length_mm=r["focal_length_mm"], object_distance_mm=r["object_distance_mm"],
                kx_px_per_mm=r["kx_px_per_mm"], ky_px_per_mm=r["ky_px_per_mm"],
                optical_axis_px=(r["axis_i0"], r["axis_j0"]),
            )
        report = r["calibration"]
        return Camera(
            name=r["name"], description=r["description"], width=r["width"], height=r["height"],
            intrinsics=intrinsics, thesis=thesis, distortion=Distortion(k1=r["k1"], k2=r["k2"], p1=r["p1"], p2=r["p2"]),
            calibration=None if report is None else CalibrationReport.model_validate_json(report),
        )

    def pose(self, name: str) -> Pose:
        """The camera pose ``name``."""
        r = self._row("poses", "name", name, "pose")
        return Pose(
            name=r["name"], description=r["description"], position=(r["x"], r["y"], r["z"]),
            look_at=_pts(r["look_at"]), up=_pts(r["up"]), rotation=_pts(r["rotation"]),
        )

    def lighting(self, name: str) -> Lighting:
        """The lighting condition ``name``."""
        r = self._row("lighting", "name", name, "lighting condition")
        return Lighting(
            name=r["name"], description=r["description"], kind=r["kind"], azimuth_deg=r["azimuth_deg"],
            elevation_deg=r["elevation_deg"], sharp_shadows=bool(r["sharp_shadows"]),
            expected_contrast=r["expected_contrast"],
        )

    def pothole_model(self, name: str) -> PotholeModel:
        """The pothole model ``name``."""
        r = self._row("pothole_models", "name", name, "pothole model")
        return PotholeModel(**{k: r[k] for k in PotholeModel.model_fields})

    def rule_parameter_set(self, name: str) -> RuleParameterSet:
        """The rule-parameter set ``name``."""
        r = self._row("rule_parameter_sets", "name", name, "rule-parameter set")
        params = [
            RuleParameter(name=n, value=json.loads(v), unit=u, description=d)
            for n, v, u, d in self._conn.execute(
                "SELECT name, value, unit, description FROM rule_parameters WHERE set_id = ? ORDER BY seq", (r["id"],)
            )
        ]
        return RuleParameterSet(name=r["name"], description=r["description"], rule_base=r["rule_base"],
                                parameters=params)

    def trajectory(self, name: str) -> Trajectory:
        """The camera trajectory ``name``."""
        return Trajectory.model_validate_json(self._row("trajectories", "name", name, "trajectory")["record"])

    def export(self) -> Fixture:
        """Everything in the database, as one fixture (records sorted by code or name)."""
        return Fixture(**{kind: [self.get(kind, key) for key, _ in self.names(kind)] for kind in KINDS})


_TABLES = {
    "workpieces": ("workpieces", "code"),
    "cameras": ("cameras", "name"),
    "poses": ("poses", "name"),
    "lighting": ("lighting", "name"),
    "pothole_models": ("pothole_models", "name"),
    "rule_parameter_sets": ("rule_parameter_sets", "name"),
    "trajectories": ("trajectories", "name"),
}
_KIND_OF_TABLE = {table: kind for kind, (table, _) in _TABLES.items()}
_GETTERS = {
    "workpieces": "workpiece",
    "cameras": "camera",
    "poses": "pose",
    "lighting": "lighting",
    "pothole_models": "pothole_model",
    "rule_parameter_sets": "rule_parameter_set",
    "trajectories": "trajectory",
}
_KIND_OF = {
    Workpiece: "workpieces",
    Camera: "cameras",
    Pose: "poses",
    Lighting: "lighting",
    PotholeModel: "pothole_models",
    RuleParameterSet: "rule_parameter_sets",
    Trajectory: "trajectories",
}
