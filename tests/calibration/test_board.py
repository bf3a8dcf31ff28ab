"""Board definitions, printable drawings and board description files."""

import struct

import cv2
import numpy as np
import pytest

from puppetcam import FileFormatError
from puppetcam.calibration.board import BoardSpec, draw_board, load_board_json, save_board_json, save_board_png
from puppetcam.calibration.intrinsics import BoardDetector


def test_charuco_png_is_true_size_detectable_and_records_its_dpi(tmp_path):
    spec = BoardSpec()  # 7x5 squares of 35 mm, DICT_5X5_100
    path = tmp_path / "board.png"
    image = save_board_png(spec, path, dpi=150, margin_m=0.01)
    square_px = round(35 / 25.4 * 150)
    margin_px = round(10 / 25.4 * 150)
    assert image.shape == (5 * square_px + 2 * margin_px, 7 * square_px + 2 * margin_px)
    # the pHYs chunk says 150 dpi, so printing at 100 % gives 35 mm squares
    data = path.read_bytes()
    at = data.index(b"pHYs")
    ppm_x, ppm_y, unit = struct.unpack(">IIB", data[at + 4: at + 13])
    assert unit == 1 and ppm_x == ppm_y == round(150 / 0.0254)
    reread = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    assert np.array_equal(reread, image)
    view = BoardDetector(spec).detect(reread)
    assert view.n == spec.n_corners == 24


def test_chessboard_drawing_is_detectable():
    spec = BoardSpec(kind="chessboard", squares_x=9, squares_y=6, square_m=0.025)
    image = draw_board(spec, dpi=100)
    view = BoardDetector(spec).detect(image)
    assert view.n == 8 * 5
    np.testing.assert_allclose(view.object_points[1] - view.object_points[0], [0.025, 0, 0])


def test_object_points_match_opencv_charuco_corners():
    spec = BoardSpec(squares_x=6, squares_y=4, square_m=0.04, marker_m=0.03)
    np.testing.assert_allclose(spec.object_points(), spec.cv_board().getChessboardCorners())
    assert spec.inner_corners == (5, 3) and spec.size_m == pytest.approx((0.24, 0.16))


@pytest.mark.parametrize("kwargs,match", [
    (dict(kind="circles"), "kind"),
    (dict(squares_x=2), "squares_x"),
    (dict(marker_m=0.04), "marker_m"),
    (dict(dictionary="DICT_9X9_1"), "dictionary"),
    (dict(squares_x=20, squares_y=20, dictionary="DICT_4X4_50"), "needs 200 markers, DICT_4X4_50 has 50"),
    (dict(square_m=35), "square_m"),
])
def test_bad_boards_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BoardSpec(**kwargs)


def test_board_json_round_trip_and_errors(tmp_path):
    spec = BoardSpec(squares_x=9, squares_y=6, square_m=0.03, marker_m=0.021, dictionary="DICT_4X4_50", legacy=True)
    save_board_json(spec, tmp_path / "b.json")
    assert load_board_json(tmp_path / "b.json") == spec
    chess = BoardSpec(kind="chessboard", squares_x=8, squares_y=6)
    save_board_json(chess, tmp_path / "c.json")
    assert load_board_json(tmp_path / "c.json") == chess
    (tmp_path / "bad.json").write_text('{"format": "puppetcam.board", "version": 1, "squares_x": 2}')
    with pytest.raises(FileFormatError, match=r"bad.json: squares_x: must be an integer in \[3, 1000\]"):
        load_board_json(tmp_path / "bad.json")
    (tmp_path / "v.json").write_text('{"format": "puppetcam.board", "version": 9}')
    with pytest.raises(FileFormatError, match="version"):
        load_board_json(tmp_path / "v.json")
    with pytest.raises(FileFormatError, match="no such board file"):
        load_board_json(tmp_path / "none.json")


def test_drawing_options_are_checked():
    with pytest.raises(ValueError, match="dpi"):
        draw_board(BoardSpec(), dpi=5)
    with pytest.raises(ValueError, match="raise dpi"):
        draw_board(BoardSpec(square_m=0.002, marker_m=0.001), dpi=50)
