"""The surveys: the engine, the domain database and vision together, for the welding supervisor.

- :class:`SeamSurvey`: weld-seam hypotheses of a workpiece in an image (``rules/seams.yaml``),
  with guided verification where the model says a seam is (:mod:`hephaestos.surveys.guided`);
- :class:`PotholeSurvey`: the pothole in view (seed 001, ``rules/potholes.yaml``);
- :func:`enhance_file`, :func:`survey_file`: the same from files to files (the commands);
- :func:`calibrate_camera`: a camera record, with its calibration report, from chessboard images
  (:mod:`hephaestos.surveys.calibration`);
- :func:`survey_sequence`: lines and seams in 3-D (mm) from an image sequence along a trajectory
  (:mod:`hephaestos.surveys.sequence`).

Every rule base is loaded and compiled once per process (:func:`engine_for`).
"""

import importlib

# Each name from the submodule that defines it, imported on first use (PEP 562): a command that
# needs one survey (``evaluate`` needs none of these) does not pay for the imports of the others,
# such as ezdxf's for the domain database's DXF import.
_SUBMODULE_OF = {
    "CalibrationRefused": "calibration",
    "calibrate_camera": "calibration",
    "engine_for": "engines",
    "enhance_file": "files",
    "save_survey_overlay": "files",
    "survey_file": "files",
    "PotholeSurvey": "potholes",
    "detect_potholes": "potholes",
    "SurveyResult": "result",
    "pick_pose": "result",
    "SEAM_DETECTOR_OPTIONS": "seams",
    "SeamSurvey": "seams",
    "survey_seams": "seams",
    "MeasuredSeam": "seams3d",
    "SequenceSurvey": "sequence",
    "survey_sequence": "sequence",
}

__all__ = sorted(_SUBMODULE_OF)


def __getattr__(name: str):
    if name not in _SUBMODULE_OF:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_SUBMODULE_OF[name]}"), name)
    globals()[name] = value  # the next lookup is a plain global
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
