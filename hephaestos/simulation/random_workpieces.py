"""Random ship-panel workpieces as domain-database records, with the camera views to render them (issue 9).

:func:`random_workpiece` draws, from one seed, a panel of the kind the
bundled fixtures describe one at a time (seed 000, 7.1): two groundplates
``G1`` and ``G2`` edge to edge along ``x = L1`` with butt seams between them;
2 to 5 flat-bar stiffeners ``S1..`` running along x across that joint, each
fillet-welded to both plates along both feet; optionally a wall ``W1`` along
the plates' far edge (``y = W``), either covering the plates' edge faces
(corner seams in the inside corner, as the bundled L-strut) or standing on
the plates (fillet seams along both feet); and, with a wall, optionally a
triangular bracket ``K1`` between the wall and a plate (fillet seams to both).

The butt seam ``B1`` runs the joint's whole length; the stiffeners (and a
standing wall) stand on it and hide pieces of it. A stiffener's or a standing
wall's foot runs across both plates, but a seam record joins two parts and
the mesh of :mod:`hephaestos.domain_db.expected` gives each model edge one
seam (a foot's seam cut at the joint would lose its second half), so each
foot is one fillet seam, naming the plate that carries most of it.

Frame and units are those of the database (:mod:`hephaestos.domain_db.models`):
millimetres, z up, the plates' top faces at z = 0. Sizes are drawn from
plausible ship-part ranges (:data:`RANGES_MM`).

The views (:func:`generated_views`): a 640 x 480 camera of f = 800 px
(``gen-vga-f800``) 2.5 m above the panel looking straight down and tilted
by 8 degrees, and the bundled ``thesis-mx`` camera straight down from 1 m and
1.5 m, all looking at the butt joint among the stiffeners, each turned about
its optical axis by a random angle.

Examples
--------
>>> wp, views = random_workpiece(3)
>>> wp.code, [p.kind.value for p in wp.parts][:2]
('GEN-0003', ['groundplate', 'groundplate'])
>>> sorted({s.type.value for s in wp.seams}) >= ['butt', 'fillet']
True
>>> [(cam.name, pose.name) for cam, pose in views][:2]
[('gen-vga-f800', 'GEN-0003-vga-2500-t0'), ('gen-vga-f800', 'GEN-0003-vga-2500-t8')]
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from hephaestos.domain_db import bundled_fixture
from hephaestos.domain_db.models import Box, Camera, Part, PartKind, PinholeIntrinsics, Pose, Seam, SeamType, Workpiece

__all__ = ["RANGES_MM", "VGA_CAMERA", "random_workpiece", "generated_views"]

RANGES_MM = {
    "plate_length": (500.0, 900.0),  # each groundplate along x, across the butt joint
    "plate_width": (600.0, 1100.0),  # along y, the joint's length
    "plate_thickness": (8.0, 20.0),
    "stiffener_height": (80.0, 250.0),
    "stiffener_thickness": (8.0, 15.0),
    "stiffener_spacing": (130.0, 400.0),
    "wall_height": (150.0, 400.0),
    "wall_thickness": (8.0, 15.0),
    "bracket_leg": (100.0, 200.0),
    "bracket_thickness": (8.0, 12.0),
}
"""Ranges (min, max) of the drawn dimensions, millimetres."""

BUTT_WIDTH_MM = 4.0  # the bundled fixtures' bead widths
FILLET_WIDTH_MM = 6.0

VGA_CAMERA = Camera(name="gen-vga-f800", description="640 x 480 pinhole, f = 800 px (issue 9).", width=640,
                    height=480, intrinsics=PinholeIntrinsics(fx=800.0, fy=800.0, cx=319.5, cy=239.5))
"""The 640 x 480, f = 800 px camera of the generated views."""

VIEWS = (("vga", 2500.0, 0.0), ("vga", 2500.0, 8.0), ("mx", 1000.0, 0.0), ("mx", 1500.0, 0.0))
"""(camera, distance along the optical axis mm, tilt from straight down degrees) of each view."""


def random_workpiece(seed: int, *, n_stiffeners: int | None = None, wall: str | None = None,
                     bracket: bool | None = None) -> tuple[Workpiece, list[tuple[Camera, Pose]]]:
    """A random panel workpiece record and the camera views of it, both reproducible from ``seed``.

    Parameters
    ----------
    seed : int
        Seed of every draw (dimensions, options, view jitter).
    n_stiffeners : int, optional
        2 to 5; drawn when None.
    wall : {"none", "edge", "standing"}, optional
        No wall, a wall covering the plates' edge faces at ``y = W`` (corner seams) or one
        standing on the plates there (fillet seams); drawn when None (half of them without).
    bracket : bool, optional
        A bracket between the wall and a plate (only with a wall); drawn when None.

    Returns
    -------
    Workpiece, list of (Camera, Pose)
        The validated record and its views (:func:`generated_views`).

    Raises
    ------
    ValueError
        When ``n_stiffeners`` is outside 2-5 or ``wall`` is not one of the three.
    """
    rng = np.random.default_rng(np.random.SeedSequence([9, seed]))
    n = int(rng.integers(2, 6)) if n_stiffeners is None else n_stiffeners
    if not 2 <= n <= 5:
        raise ValueError(f"random_workpiece: n_stiffeners must be 2 to 5, got {n}")
    wall_kind = str(rng.choice(["none", "none", "edge", "standing"])) if wall is None else wall
    if wall_kind not in ("none", "edge", "standing"):
        raise ValueError(f"random_workpiece: wall must be 'none', 'edge' or 'standing', got {wall!r}")
    with_bracket = (bool(rng.random() < 0.6) if bracket is None else bracket) and wall_kind != "none"
    d = _dimensions(rng, n, wall_kind, with_bracket)
    room = d["bracket_leg"] if with_bracket else 0.0  # the bracket's foot at least 40 mm clear of a stiffener
    parts, seams = _plates(d)
    wall_at = _wall_face(d, wall_kind)
    ys = _stiffener_positions(rng, n, d, wall_at - room)
    for i, y in enumerate(ys, 1):
        _add_stiffener(parts, seams, i, y, rng, d)
    _add_butt(seams, d)
    if wall_kind != "none":
        _add_wall(parts, seams, d, wall_kind)
        if with_bracket:  # room was left for it
            _add_bracket(parts, seams, rng, d, wall_at, ys[-1] + d["stiffener_thickness"] / 2)
    kinds = ", ".join(f"{sum(p.kind == k for p in parts)} {k.value}" for k in PartKind
                      if any(p.kind == k for p in parts))
    wp = Workpiece(code=f"GEN-{seed:04d}", description=f"Generated panel (seed {seed}): {kinds}.",
                   parts=parts, seams=seams)
    return wp, generated_views(wp, rng)


# ---------------------------------------------------------------- parts and seams


def _dimensions(rng: np.random.Generator, n: int, wall_kind: str, with_bracket: bool) -> dict[str, float]:
    """The drawn sizes (whole millimetres, as a drawing gives them), the plate wide enough for what stands on it."""
    d = {k: float(round(rng.uniform(*r))) for k, r in RANGES_MM.items()}
    d["plate_length_2"] = float(round(rng.uniform(*RANGES_MM["plate_length"])))
    d["bracket_leg"] = min(d["bracket_leg"], d["wall_height"] - 20.0)
    # the stiffeners at their spacing (+15 %), 80 mm clear of the edge and of a wall, and the bracket's room
    beside = (d["wall_thickness"] + 60.0 if wall_kind == "standing" else 0.0) + (d["bracket_leg"] if with_bracket
                                                                                 else 0.0)
    d["plate_width"] = max(d["plate_width"], float(np.ceil((n - 1) * d["stiffener_spacing"] * 1.15 + 160 + beside)))
    return d


def _plates(d: dict) -> tuple[list[Part], list[Seam]]:
    l1, l2, w, t = d["plate_length"], d["plate_length_2"], d["plate_width"], d["plate_thickness"]
    d["joint_x"], d["length"] = l1, l1 + l2
    plates = [Part(code="G1", kind=PartKind.groundplate, boxes=[Box(min=(0.0, 0.0, -t), max=(l1, w, 0.0))]),
              Part(code="G2", kind=PartKind.groundplate, boxes=[Box(min=(l1, 0.0, -t), max=(l1 + l2, w, 0.0))])]
    return plates, []


def _wall_face(d: dict, kind: str) -> float:
    """The y of the wall's face toward the stiffeners (the plates' edge when there is no wall)."""
    if kind == "standing":
        return d["plate_width"] - 60.0 - d["wall_thickness"]  # 60 mm of plate beyond its outer foot
    return d["plate_width"]


def _stiffener_positions(rng: np.random.Generator, n: int, d: dict, limit: float) -> list[float]:
    """Centre lines (y) of n stiffeners: the drawn spacing +-15 %, the set placed at random on the plate."""
    room = limit - 2 * 80.0  # 80 mm clear of the plate's edge and of the wall (the plate is wide enough)
    gaps = d["stiffener_spacing"] * rng.uniform(0.85, 1.15, n - 1)
    start = 80.0 + rng.uniform(0.0, room - gaps.sum())
    return [round(float(y)) for y in start + np.concatenate([[0.0], np.cumsum(gaps)])]


def _fillet(code: str, parts: tuple[str, str], path) -> Seam:
    return Seam(code=code, type=SeamType.fillet, parts=parts, path=[tuple(map(float, p)) for p in path],
                width_mm=FILLET_WIDTH_MM)


def _under(a: float, b: float, d: dict) -> str:
    """The plate that carries most of a foot from x = a to x = b."""
    return "G1" if d["joint_x"] - a >= b - d["joint_x"] else "G2"


def _add_stiffener(parts: list[Part], seams: list[Seam], i: int, y: float, rng, d: dict) -> None:
    """Flat bar S<i> along x across the joint, fillet-welded along both feet."""
    h, t, x0 = d["stiffener_height"], d["stiffener_thickness"], float(round(rng.uniform(0.0, 80.0)))
    x1 = d["length"] - float(round(rng.uniform(0.0, 80.0)))
    code = f"S{i}"
    parts.append(Part(code=code, kind=PartKind.stiffener, description=f"Flat bar {h:.0f} x {t:.0f} mm.",
                      boxes=[Box(min=(x0, y - t / 2, 0.0), max=(x1, y + t / 2, h))]))
    for side, ys in (("a", y - t / 2), ("b", y + t / 2)):
        seams.append(_fillet(f"F{i}{side}", (code, _under(x0, x1, d)), [(x0, ys, 0.0), (x1, ys, 0.0)]))


def _add_butt(seams: list[Seam], d: dict) -> None:
    """The butt seam B1 along the whole joint at x = L1 (stiffeners standing on it hide pieces of it)."""
    xj = d["joint_x"]
    seams.append(Seam(code="B1", type=SeamType.butt, parts=("G1", "G2"),
                      path=[(xj, 0.0, 0.0), (xj, d["plate_width"], 0.0)], width_mm=BUTT_WIDTH_MM))


def _add_wall(parts: list[Part], seams: list[Seam], d: dict, kind: str) -> None:
    """Wall W1 along x at the plates' far edge: corner seams (edge) or fillets on both feet (standing)."""
    h, t, w, pt, xj, length = (d["wall_height"], d["wall_thickness"], d["plate_width"], d["plate_thickness"],
                               d["joint_x"], d["length"])
    if kind == "edge":
        box = Box(min=(0.0, w, -pt), max=(length, w + t, h))
        for k, (plate, a, b) in enumerate((("G1", 0.0, xj), ("G2", xj, length)), 1):
            seams.append(Seam(code=f"C{k}", type=SeamType.corner, parts=(plate, "W1"),
                              path=[(a, w, 0.0), (b, w, 0.0)], width_mm=FILLET_WIDTH_MM))
    else:
        y0 = _wall_face(d, kind)
        box = Box(min=(0.0, y0, 0.0), max=(length, y0 + t, h))
        for side, ys in (("a", y0), ("b", y0 + t)):
            seams.append(_fillet(f"FW{side}", ("W1", _under(0.0, length, d)), [(0.0, ys, 0.0), (length, ys, 0.0)]))
    parts.append(Part(code="W1", kind=PartKind.wall, description=f"Wall {h:.0f} mm high, {t:.0f} mm thick ({kind}).",
                      boxes=[box]))


def _add_bracket(parts: list[Part], seams: list[Seam], rng, d: dict, wall_y: float, stiffener_y: float) -> None:
    """Triangular bracket K1 in a plane x = const, its foot on one plate toward -y from the wall's face."""
    leg = d["bracket_leg"]
    assert wall_y - stiffener_y - leg >= 40.0 - 1e-9, "random_workpiece left no room for the bracket"
    t, xj, length = d["bracket_thickness"], d["joint_x"], d["length"]
    plate = str(rng.choice(["G1", "G2"]))
    lo, hi = (60.0, xj - 60.0) if plate == "G1" else (xj + 60.0, length - 60.0)
    xk = float(round(rng.uniform(lo, hi)))
    xa, xb, y0, y1 = xk - t / 2, xk + t / 2, wall_y - leg, wall_y
    faces = [[(xa, y0, 0.0), (xa, y1, 0.0), (xa, y1, leg)], [(xb, y0, 0.0), (xb, y1, leg), (xb, y1, 0.0)],
             [(xa, y0, 0.0), (xb, y0, 0.0), (xb, y1, 0.0), (xa, y1, 0.0)],
             [(xa, y0, 0.0), (xa, y1, leg), (xb, y1, leg), (xb, y0, 0.0)],
             [(xa, y1, 0.0), (xb, y1, 0.0), (xb, y1, leg), (xa, y1, leg)]]
    parts.append(Part(code="K1", kind=PartKind.bracket, description=f"Triangular gusset {leg:.0f} x {leg:.0f} x "
                      f"{t:.0f} mm.", faces=faces))
    for k, x in enumerate((xa, xb), 1):
        seams.append(_fillet(f"FK{k}", ("K1", plate), [(x, y0, 0.0), (x, y1, 0.0)]))
        seams.append(_fillet(f"FK{k + 2}", ("K1", "W1"), [(x, y1, 0.0), (x, y1, leg)]))


# ---------------------------------------------------------------- views


@lru_cache(maxsize=1)
def _thesis_camera() -> Camera:
    # Loading the bundled fixture takes about a second; the record is copied out for each caller.
    return next(c for c in bundled_fixture().cameras if c.name == "thesis-mx")


def generated_views(wp: Workpiece, rng: np.random.Generator) -> list[tuple[Camera, Pose]]:
    """The (camera, pose) of each of :data:`VIEWS` of ``wp``, aimed at its butt joint among the stiffeners.

    Each view looks at a point of the joint (x of the butt seams, y within the
    stiffeners' span, jittered), from along a direction tilted from straight down
    by the view's tilt toward a random azimuth, turned about its axis at random.
    """
    mx = _thesis_camera().model_copy(deep=True)
    joint_x = wp.seams[[s.type for s in wp.seams].index(SeamType.butt)].path[0][0]
    feet = [b.min[1] for p in wp.parts if p.kind == PartKind.stiffener for b in p.boxes]
    out = []
    for cam_key, distance, tilt in VIEWS:
        target = np.array([joint_x + rng.uniform(-40.0, 40.0), rng.uniform(min(feet), max(feet)), 0.0])
        azimuth, turn = np.radians(rng.uniform(0.0, 360.0, 2))
        t = np.radians(tilt)
        axis = np.array([np.sin(t) * np.cos(azimuth), np.sin(t) * np.sin(azimuth), -np.cos(t)])
        position = target - distance * axis
        up = np.array([-np.sin(turn), np.cos(turn), 0.0])
        up -= (up @ axis) * axis  # perpendicular to the axis: the image's up, turned by `turn`
        name = f"{wp.code}-{cam_key}-{distance:.0f}-t{tilt:.0f}"
        pose = Pose(name=name, description=f"{distance:.0f} mm from the joint, tilted {tilt:.0f} degrees.",
                    position=tuple(float(v) for v in position), look_at=tuple(float(v) for v in target),
                    up=tuple(float(v) for v in up))
        out.append((VGA_CAMERA if cam_key == "vga" else mx, pose))
    return out
