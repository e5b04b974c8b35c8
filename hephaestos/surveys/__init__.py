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

from hephaestos.surveys.calibration import CalibrationRefused, calibrate_camera
from hephaestos.surveys.engines import engine_for
from hephaestos.surveys.files import enhance_file, save_survey_overlay, survey_file
from hephaestos.surveys.potholes import PotholeSurvey, detect_potholes
from hephaestos.surveys.result import SurveyResult, pick_pose
from hephaestos.surveys.seams import SEAM_DETECTOR_OPTIONS, SeamSurvey, survey_seams
from hephaestos.surveys.sequence import MeasuredSeam, SequenceSurvey, survey_sequence

__all__ = [
    "CalibrationRefused",
    "MeasuredSeam",
    "SEAM_DETECTOR_OPTIONS",
    "PotholeSurvey",
    "SeamSurvey",
    "SequenceSurvey",
    "SurveyResult",
    "calibrate_camera",
    "detect_potholes",
    "engine_for",
    "enhance_file",
    "pick_pose",
    "save_survey_overlay",
    "survey_file",
    "survey_seams",
    "survey_sequence",
]
