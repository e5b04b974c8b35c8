"""The detector's keyword parameters checked and made plain Python values (`hephaestos.vision.detector.detect_lines`).

A bad value is a ValueError naming the parameter and what it must be, before
any work is done; the checked values are what the drawing's provenance records.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["checked_parameters"]


def checked_parameters(**parameters: Any) -> dict[str, Any]:
    """The parameters as plain Python values; ValueError naming a bad one."""
    n_sectors = parameters["n_sectors"]
    if not _is_int(n_sectors) or not 2 <= n_sectors <= 63:
        raise ValueError(f"n_sectors must be an integer from 2 to 63, got {n_sectors!r}")
    min_pixels = parameters["min_region_pixels"]
    if not _is_int(min_pixels) or min_pixels < 1:
        raise ValueError(f"min_region_pixels must be an integer of at least 1, got {min_pixels!r}")
    bridge = parameters["bridge"]
    if not _is_int(bridge) or not 0 <= bridge <= 32:
        raise ValueError(f"bridge must be an integer from 0 to 32 (px), got {bridge!r}")
    min_gradient = parameters["min_gradient"]
    if min_gradient is not None:
        min_gradient = _non_negative(min_gradient, "min_gradient", "a number >= 0 (grey levels per pixel) or None")
    floor_factor = _non_negative(parameters["floor_factor"], "floor_factor", "a number >= 0")
    bridge_factor = _non_negative(parameters["bridge_factor"], "bridge_factor", "a number >= 0")
    rotation = _finite(parameters["rotation"], "rotation", "a finite number of degrees")
    end_extension = _non_negative(parameters["end_extension"], "end_extension", "a number >= 0 (px)")
    split_rms = _non_negative(parameters["split_rms"], "split_rms", "a number >= 0 (px; 0 = never split)")
    nfa_spacing = _finite(parameters["nfa_spacing"], "nfa_spacing", "a number > 0 (px)")
    if not nfa_spacing > 0:
        raise ValueError(f"nfa_spacing must be a number > 0 (px), got {nfa_spacing!r}")
    return {
        "n_sectors": int(n_sectors),
        "rotation": rotation % 360.0,
        "min_gradient": min_gradient,
        "floor_factor": floor_factor,
        "min_region_pixels": int(min_pixels),
        "two_schemes": bool(parameters["two_schemes"]),
        "ridges": bool(parameters["ridges"]),
        "bridge": int(bridge),
        "bridge_factor": bridge_factor,
        "weighted_fit": bool(parameters["weighted_fit"]),
        "end_extension": end_extension,
        "split_rms": split_rms,
        "nfa_spacing": nfa_spacing,
        **{key: None if parameters[key] is None else bool(parameters[key]) for key in ("coarse", "bars", "ends", "bridges")},
    }


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _finite(value: Any, name: str, what: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {what}, got {value!r}") from None
    if not np.isfinite(number):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return number


def _non_negative(value: Any, name: str, what: str) -> float:
    """`_finite`, and ValueError naming ``name`` when the number is negative."""
    if (number := _finite(value, name, what)) < 0:
        raise ValueError(f"{name} must be {what}, got {number!r}")
    return number
