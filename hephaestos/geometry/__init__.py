"""Segment geometry in numpy: distances, angles and overlaps of line pairs, joins, and the spatial grid.

Segments are float arrays ``[x1, y1, x2, y2]`` in pixel coordinates (x right, y down);
angles are in degrees. Everything above this layer that measures segments does it here:
``pairs`` (distances and the relations of line pairs), ``joins`` (the join and connect
actions), ``frames`` (a segment's length, direction and normal, and the segments parallel beside it) and ``grid`` (the one
spatial index over segments, for segment pairs and for points near segments).
"""

from hephaestos.geometry.frames import parallel_beside, segment_frames
from hephaestos.geometry.grid import SegmentGrid
from hephaestos.geometry.joins import connect_segments, join_segments, segment_moments
from hephaestos.geometry.pairs import candidate_pairs, candidate_relations, pair_relations, segment_distance

__all__ = [
    "candidate_pairs",
    "candidate_relations",
    "pair_relations",
    "segment_distance",
    "segment_moments",
    "join_segments",
    "connect_segments",
    "segment_frames",
    "parallel_beside",
    "SegmentGrid",
]
