"""Camera calibration: boards, intrinsics from board views (OpenCV FileStorage YAML), and multi-camera rigs.

With no calibration at all, :func:`puppetcam.model.camera.default_intrinsics` is the documented guess
(principal point at the centre, focal length from a 60 degree horizontal field of view or a given one).
"""

from .board import BoardSpec, draw_board, load_board_json, save_board_json, save_board_png
from .intrinsics import BoardDetector, BoardView, CalibrationResult, calibrate_views, collect_views, select_views
from .rig import collect_rig_views, estimate_rig
from .rig_file import RigCalibration, RigCamera, load_rig, save_rig
from .yaml_io import CalibrationFile, load_calibration, load_intrinsics, save_calibration_result, save_intrinsics

__all__ = [
    "BoardDetector", "BoardSpec", "BoardView", "CalibrationFile", "CalibrationResult", "RigCalibration", "RigCamera",
    "calibrate_views", "collect_rig_views", "collect_views", "draw_board", "estimate_rig", "load_board_json",
    "load_calibration", "load_intrinsics", "load_rig", "save_board_json", "save_board_png",
    "save_calibration_result", "save_intrinsics", "save_rig", "select_views",
]
