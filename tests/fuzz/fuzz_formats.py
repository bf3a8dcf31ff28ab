"""The file formats the fuzz tests mutate: for each, seed documents, its public loader, checks on what it loads
and the command line that reads it.

Only public loaders that exist on main are used (the measuring script runs this against main's code too).
A loader's outcome is one of: a value that passes the format's checks ("ok"), a FileFormatError naming the file
on one line ("refused"), or a fault: another exception escaping, a FileFormatError that does not name the file
or runs over several lines, or a value that fails the checks ("accepted although invalid").
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
MANNEQUIN = ROOT / "calib" / "puppets" / "mannequin.toml"
SAMPLES = ROOT / "sample_videos"


@dataclass(frozen=True)
class Format:
    name: str
    kind: str  # "json", "toml" or "yaml": how structure-aware mutations are made and written
    filename: str  # the mutated file's name (a session manifest must be called session.json)
    seeds: object  # callable(folder, puppet) -> list of bytes
    load: object  # callable(path, puppet) -> value
    check: object  # callable(value, puppet): AssertionError when the value is invalid
    cli: object = None  # callable(path, out_folder) -> argv for puppetcam.cli.main, or None


# --- seeds -------------------------------------------------------------------------------------------------------

def _puppet_seeds(folder, puppet):
    from puppetcam.model import puppet_to_dict
    from puppetcam.model.puppet_writer import puppet_toml

    offset = puppet.with_marker_offsets({"l_elbow": [0.0, -0.004, 0.009]}).with_marker_radii({"head": 0.011})
    return [MANNEQUIN.read_bytes(), puppet_toml(puppet_to_dict(offset)).encode()]  # versions 1 and 2


def _calibration_seeds(folder, puppet):
    import cv2

    from puppetcam.calibration.board import BoardSpec
    from puppetcam.calibration.yaml_io import intrinsics_yaml
    from puppetcam.model.camera import Intrinsics, default_intrinsics

    K = np.array([[612.25, 0.0, 327.5], [0.0, 608.125, 236.5], [0.0, 0.0, 1.0]])
    dist = np.array([-0.28, 0.11, 0.0012, -0.0008, -0.02])
    texts = [(ROOT / "calib" / "samples" / "walk_cam0.yaml").read_text(),
             (SAMPLES / "keyframes" / "cam1.calib.yaml").read_text(),
             intrinsics_yaml(Intrinsics(K, dist, 640, 480), rms_px=0.137, board=BoardSpec(), camera_name="cam0",
                             views=25),
             intrinsics_yaml(default_intrinsics(1280, 720), board=BoardSpec(kind="chessboard", squares_x=9))]
    # what OpenCV's calibration sample writes (no format field; extra matrices, a two-channel one, a comment)
    fs = cv2.FileStorage("out_camera_data.yml", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    fs.write("calibration_time", "Mon 01 Jan 2026 10:00:00 UTC")
    fs.write("nframes", 3)
    fs.write("image_width", 1280)
    fs.write("image_height", 720)
    fs.write("board_width", 9)
    fs.write("board_height", 6)
    fs.write("square_size", 25.0)
    fs.writeComment("flags: +fix_aspectRatio +zero_tangent_dist")
    fs.write("flags", 14)
    fs.write("camera_matrix", K * [[2, 1, 2], [1, 1.5, 1.5], [1, 1, 1]])
    fs.write("distortion_coefficients", dist.reshape(5, 1))
    fs.write("avg_reprojection_error", 0.31)
    fs.write("per_view_reprojection_errors", np.array([[0.3], [0.25], [0.4]], np.float32))
    fs.write("extrinsic_parameters", np.arange(18, dtype=float).reshape(3, 6) / 7)
    fs.write("image_points", np.arange(24, dtype=np.float32).reshape(3, 4, 2))
    texts.append(fs.releaseAndGetString())
    return [t.encode("utf-8") for t in texts]


def _rig_seeds(folder, puppet):
    from puppetcam.calibration.board import BoardSpec
    from puppetcam.calibration.rig_file import RigCalibration, RigCamera, save_rig
    from puppetcam.model.rotations import matrix_from_axis_angle
    from puppetcam.synth.problems import pinhole

    R = matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), 0.6)
    cams = (RigCamera("cam0", np.eye(3), np.zeros(3), pinhole(640, 480, 600.0), 0.3, 20),
            RigCamera("cam1", R, np.array([-0.4, 0.0, 0.12]), pinhole(1280, 720, 900.0), 0.41, 18))
    save_rig(folder / "seed_rig.json", RigCalibration("cam0", cams, 0.35, 20, BoardSpec()))
    return [(folder / "seed_rig.json").read_bytes()]


def _board_seeds(folder, puppet):
    from puppetcam.calibration.board import BoardSpec, save_board_json

    out = []
    for n, spec in enumerate([BoardSpec(legacy=True), BoardSpec(kind="chessboard", squares_x=9, squares_y=6)]):
        save_board_json(spec, folder / f"seed_board{n}.json")
        out.append((folder / f"seed_board{n}.json").read_bytes())
    return out


def _problem_seeds(folder, puppet):
    from puppetcam.synth.problems import make_problem, save_problem

    out = []
    for n, missing in enumerate([0.0, 0.3]):
        problem = make_problem(puppet, np.random.default_rng(n), n_cameras=2, missing=missing)
        save_problem(folder / f"seed_problem{n}.json", puppet, problem)
        out.append((folder / f"seed_problem{n}.json").read_bytes())
    return out


def _truth_seeds(folder, puppet, frames=4):
    doc = json.loads((SAMPLES / "keyframes" / "truth.json").read_text())
    doc["frames"] = frames
    for key in ("angles_rad", "R_world_from_root", "t_world_from_root"):
        doc[key] = doc[key][:frames]
    for cam in doc["cameras"]:
        cam["projections_px"] = cam["projections_px"][:frames]
        cam["visible_fraction"] = cam["visible_fraction"][:frames]
    doc["cameras"][1]["projections_px"][0][3] = None  # a marker outside the picture
    return [json.dumps(doc, indent=1).encode("utf-8")]


def _profile_seeds(folder, puppet):
    from puppetcam.markers.profile import default_profile, save_profile

    save_profile(folder / "seed_profile.json", default_profile(puppet))
    return [(folder / "seed_profile.json").read_bytes()]


def _project_seeds(folder, puppet):
    from puppetcam.markers import default_profile
    from puppetcam.model.rotations import matrix_from_axis_angle
    from puppetcam.project import CameraEntry, Project, SourceEntry, save_project
    from puppetcam.synth.problems import pinhole, random_pose
    from puppetcam.timeline import Timeline, keyframe_from_pose

    rng = np.random.default_rng(7)
    keys = [keyframe_from_pose(0.4 * n, random_pose(puppet, rng), R_world_from_root=np.eye(3),
                               t_world_from_root=rng.normal(0, 0.3, 3), interpolation=("smooth", "linear")[n % 2],
                               source_frames=(3 * n,), rms_px=0.5 if n else float("nan"),
                               joint_std_deg=rng.uniform(0, 4, len(puppet.joints)) if n else None)
            for n in range(3)]
    keys[1] = keys[1].replace(shots=_seed_shots(puppet, rng, pinhole(640, 480, 610.0)))
    cams = [CameraEntry("cam0", pinhole(640, 480, 610.0), calibration_file="cam0.yaml"),
            CameraEntry("cam1", pinhole(640, 480, 600.0), matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), 0.7),
                        np.array([0.4, 0.0, 0.1]))]
    project = Project.for_puppet(puppet, name="fuzz", cameras=cams, rig_reference="cam0",
                                 sources=[SourceEntry("video", "cam1.avi", "cam1")], timeline=Timeline(puppet, keys),
                                 fps=24.0, colour_profile=default_profile(puppet))
    save_project(folder / "seed.puppetcam", project)
    return [(folder / "seed.puppetcam").read_bytes()]


def _seed_shots(puppet, rng, cam):
    """Two shots of a key (version 4): one frame of a video, one live camera's tiny PNG."""
    import cv2

    from puppetcam.shots import FrameSource, Shot, ShotSet

    pts = rng.uniform(50, 400, (len(puppet.marker_joints), 2))
    pts[2] = np.nan
    ok, png = cv2.imencode(".png", np.zeros((4, 4, 3), np.uint8))
    return ShotSet((Shot(pts, "cam0", cam, FrameSource("cam0.avi", 12)),
                    Shot(pts + 3.0, "cam0", cam, FrameSource(image=png.tobytes()))))


def _session_seeds(folder, puppet, sets=6):
    doc = json.loads((SAMPLES / "walk" / "session.json").read_text())
    doc["sets"] = sets
    for cam in doc["cameras"]:
        cam["timestamps_s"] = cam["timestamps_s"][:sets]
        cam["frames"] = sets
    doc["cameras"][1]["timestamps_s"][2] = None
    return [json.dumps(doc, indent=2).encode("utf-8")]


def _pose_prior_seeds(folder, puppet):
    return [(ROOT / "puppetcam" / "model" / "data" / "pose_prior.json").read_bytes()]


def _shot_manifest_seeds(folder, puppet):
    doc = json.loads((SAMPLES / "shots" / "shots.json").read_text())
    doc["poses"][1]["shots"][0]["frame"] = 212  # a video's frame
    rig = json.loads(json.dumps(doc))  # version 2: a locked rig of two cameras, two shots of one moment
    rig["version"] = 2
    rig["cameras"] = [{"id": "cam0", "calibration": "cam0.calib.yaml", "R_cam_from_rig": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                       "t_cam_from_rig": [0, 0, 0]},
                      {"id": "cam1", "R_cam_from_rig": [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], "t_cam_from_rig": [-0.3, 0, 0.2]}]
    rig["poses"][0]["shots"][0].update(moment="1")
    rig["poses"][0]["shots"][1].update(moment="1", camera="cam1")
    return [(SAMPLES / "shots" / "shots.json").read_bytes(), json.dumps(doc).encode("utf-8"),
            json.dumps(rig).encode("utf-8")]


# --- loaders and the checks of what they load --------------------------------------------------------------------

def _finite(*arrays):
    for a in arrays:
        assert np.all(np.isfinite(np.asarray(a, dtype=float))), "non-finite value loaded"


def _check_intrinsics(intr):
    _finite(intr.K, intr.dist)
    assert 0 < intr.K[0, 0] <= 1e6 and 0 < intr.K[1, 1] <= 1e6, "focal length out of range"
    assert np.all(np.abs(intr.dist) <= 1e3), "distortion out of range"
    assert 0 < intr.width <= 100_000 and 0 < intr.height <= 100_000, "image size out of range"


def _load_puppet(path, puppet):
    from puppetcam.model import load_puppet

    return load_puppet(path)


def _check_puppet(p, puppet):
    assert math.isfinite(p.height_m) and 0 < p.height_m <= 10, "height_m out of range"
    for i, j in enumerate(p.joints):
        _finite(j.offset_m, j.axis, j.limits, j.sigma)
        assert np.all(j.sigma > 0) and np.all(j.limits[:, 0] <= j.limits[:, 1])
        assert -1 <= j.parent < i and isinstance(j.name, str)
        assert j.dof != "hinge" or abs(np.linalg.norm(j.axis) - 1) < 1e-9
        _finite(j.marker_offset_m)
        assert np.linalg.norm(j.marker_offset_m) <= 0.5 * p.height_m and 0 < j.marker_radius_m <= 0.25 * p.height_m


def _load_calibration(path, puppet):
    from puppetcam.calibration.yaml_io import load_calibration

    return load_calibration(path)


def _check_calibration(c, puppet):
    _check_intrinsics(c.intrinsics)
    assert math.isnan(c.rms_px) or (math.isfinite(c.rms_px) and c.rms_px >= 0)


def _load_rig(path, puppet):
    from puppetcam.calibration.rig_file import load_rig

    return load_rig(path)


def _check_rig(rig, puppet):
    assert len(rig.cameras) >= 2 and rig.reference in rig.camera_ids
    for cam in rig.cameras:
        _check_intrinsics(cam.intrinsics)
        _finite(cam.R_cam_from_rig, cam.t_cam_from_rig)
        assert isinstance(cam.camera_id, str) and cam.observations >= 0
    assert isinstance(rig.sets, int) and rig.sets >= 0


def _load_board(path, puppet):
    from puppetcam.calibration.board import load_board_json

    return load_board_json(path)


def _check_board(spec, puppet):
    assert spec.kind in ("charuco", "chessboard") and 3 <= spec.squares_x and 3 <= spec.squares_y
    assert math.isfinite(spec.square_m) and isinstance(spec.legacy, bool)


def _load_problem(path, puppet):
    from puppetcam.synth.problems import load_problem

    return load_problem(path, puppet)


def _check_problem(pr, puppet):
    for cam in pr.cameras:
        _check_intrinsics(cam)
    for v in pr.views:
        _finite(v.R_cam_from_root, v.t_cam_from_root)
    pts = pr.points_px[np.isfinite(pr.points_px)]
    assert np.all(np.abs(pts) <= 1e6) and not np.any(np.isinf(pr.points_px)), "points out of range"
    assert pr.points_px.shape == (len(pr.cameras), len(puppet.marker_joints), 2)


def _load_truth(path, puppet):
    from puppetcam.synth.session import load_truth

    return load_truth(path)


def _check_truth(doc, puppet):
    frames = doc["frames"]
    assert isinstance(frames, int) and frames >= 0 and math.isfinite(doc["fps"]) and doc["fps"] > 0
    assert np.asarray(doc["angles_rad"], dtype=float).shape[0] == frames
    for cam in doc["cameras"]:
        assert cam["projections_px"].shape[:1] == (frames,) and not np.any(np.isinf(cam["projections_px"]))
        _finite(cam["visible_fraction"])


def _load_profile(path, puppet):
    from puppetcam.markers.profile import load_profile

    return load_profile(path)


def _numbers_of(value):
    """The float fields of a dataclass value (the profile's gates change between versions)."""
    import dataclasses

    return [getattr(value, f.name) for f in dataclasses.fields(value) if isinstance(getattr(value, f.name), float)]


def _check_profile(p, puppet):
    _finite(*_numbers_of(p))
    for c in p.colours:
        _finite(c.hue_deg, c.hue_tolerance_deg)


def _load_project(path, puppet):
    from puppetcam.project import load_project

    return load_project(path)


def _check_project(pr, puppet):
    assert math.isfinite(pr.fps) and pr.fps > 0
    for c in pr.cameras:
        _check_intrinsics(c.intrinsics)
    for k in pr.timeline.keys:
        _finite(k.time_s, k.q_wxyz, k.hinge_rad, k.root_q_wxyz, k.root_t_m)
        for shot in (k.shots or ()):
            _check_intrinsics(shot.intrinsics)
            assert shot.points_px.shape == (len(pr.puppet.marker_joints), 2) and not np.isinf(shot.points_px).any()
            assert shot.source is None or shot.source.live or shot.source.path


def _load_session(path, puppet):
    from puppetcam.capture import load_session

    return load_session(Path(path).parent)


def _load_pose_prior(path, puppet):
    from puppetcam.model.pose_prior import load_pose_prior

    return load_pose_prior(path)


def _check_pose_prior(prior, puppet):
    assert math.isfinite(prior.ranking_weight_px) and prior.ranking_weight_px >= 0
    for m in prior.limbs:
        _finite(m.weights, m.means, m.covariances)
        assert np.all(m.weights > 0) and abs(m.weights.sum() - 1) < 1e-3
        assert np.all(np.linalg.eigvalsh(m.covariances) > 0), "covariance not positive definite"
        assert np.all(np.isfinite(m.nll(m.means))), "density not finite at its own means"


def _load_shot_manifest(path, puppet):
    from puppetcam.shots.folder import read_manifest

    return read_manifest(path)


def _check_shot_manifest(folder, puppet):
    from puppetcam.shots import MAX_SHOTS

    assert folder.poses and folder.camera_ids, "no poses or no cameras"
    for pose in folder.poses:
        assert 1 <= len(pose.shots) <= MAX_SHOTS, "shots per pose"
        for s in pose.shots:
            assert s.path and s.frame >= 0 and s.camera in folder.camera_ids, "shot file, frame or camera"
            assert s.moment is None or (isinstance(s.moment, str) and s.moment), "shot moment"
    assert not folder.rig_poses or folder.rig is not None, "a rig of two or more cameras"


def _check_session(s, puppet):
    assert math.isfinite(s.fps) and s.fps > 0, "session fps"
    for cam in s.cameras:
        assert 0 < cam.width <= 100_000 and 0 < cam.height <= 100_000, "camera size"
        assert math.isfinite(cam.fps) and cam.fps > 0, "camera fps"
        assert not np.any(np.isinf(cam.timestamps_s)), "infinite timestamp"


# --- command lines -----------------------------------------------------------------------------------------------

def _cli_puppet(path, out):
    return ["colours", "default", "--puppet", str(path), "--out", str(out / "profile.json")]


def _cli_calibration(path, out):
    # the rig command reads both intrinsics before it opens any video; the videos do not exist
    return ["calibrate", "rig", "--video", f"cam0={out / 'none0.avi'}", "--video", f"cam1={out / 'none1.avi'}",
            "--calibration", f"cam0={path}", "--calibration", f"cam1={ROOT / 'calib' / 'samples' / 'walk_cam1.yaml'}",
            "--out", str(out / "rig.json"), "--quiet"]


def _cli_board(path, out):
    return ["calibrate", "intrinsics", "--source", str(out / "none.avi"), "--out", str(out / "cam.yaml"),
            "--board", str(path), "--quiet"]


def _cli_problem(path, out):
    return ["solve", "--problem", str(path), "--json", str(out / "result.json")]


def _cli_profile(path, out):
    return ["colours", "learn", str(out / "none.png"), str(out / "none.json"), "--base", str(path), "--out",
            str(out / "learned.json")]


def _cli_project(path, out):
    return ["export", str(path), "--json", str(out / "table.json"), "--fps", "10"]


def _cli_session(path, out):
    return ["calibrate", "rig", "--session", str(Path(path).parent), "--out", str(out / "rig.json"), "--quiet"]


FORMATS = {f.name: f for f in [
    Format("puppet", "toml", "puppet.toml", _puppet_seeds, _load_puppet, _check_puppet, _cli_puppet),
    Format("calibration", "yaml", "cam.yaml", _calibration_seeds, _load_calibration, _check_calibration,
           _cli_calibration),
    Format("rig", "json", "rig.json", _rig_seeds, _load_rig, _check_rig),  # no command reads a rig file yet
    Format("board", "json", "board.json", _board_seeds, _load_board, _check_board, _cli_board),
    Format("problem", "json", "problem.json", _problem_seeds, _load_problem, _check_problem, _cli_problem),
    # truth: only `bench replay` reads it, and a valid one starts a whole replay: no command-line fuzzing
    Format("truth", "json", "truth.json", _truth_seeds, _load_truth, _check_truth),
    Format("profile", "json", "profile.json", _profile_seeds, _load_profile, _check_profile, _cli_profile),
    Format("project", "json", "p.puppetcam", _project_seeds, _load_project, _check_project, _cli_project),
    Format("session", "json", "session.json", _session_seeds, _load_session, _check_session, _cli_session),
    # pose prior: no command reads one by path (the solver reads the bundled file)
    Format("pose_prior", "json", "pose_prior.json", _pose_prior_seeds, _load_pose_prior, _check_pose_prior),
    # shot manifest: `puppetcam shots` reads it, then every image it names: no command-line fuzzing
    Format("shots", "json", "shots.json", _shot_manifest_seeds, _load_shot_manifest, _check_shot_manifest),
]}
OWNED = ("puppet", "calibration", "rig", "board", "problem", "truth")  # readers on the hardened layer


def parse_seed(fmt, data):
    """The structure a structure-aware mutation changes: a parsed document, or the text for YAML."""
    text = data.decode("utf-8")
    if fmt.kind == "toml":
        return tomllib.loads(text)
    if fmt.kind == "json":
        return json.loads(text)
    return text


def mutated(fmt, seed, rnd, *, structure):
    """Bytes of one mutated file: structure-aware (``structure=True``) or byte-level, of the seed bytes."""
    from fuzz_mutate import encode, mutate_bytes, mutate_tree, mutate_yaml, to_json, to_toml

    if not structure:
        return mutate_bytes(seed, rnd)
    doc = parse_seed(fmt, seed)
    if fmt.kind == "yaml":
        return encode(mutate_yaml(doc, rnd))
    doc = mutate_tree(doc, rnd)
    return encode(to_toml(doc) if fmt.kind == "toml" else to_json(doc))


def outcome(fmt, path, puppet):
    """("ok" | "refused" | "fault", detail) of loading ``path`` with the format's public loader."""
    from puppetcam import FileFormatError

    try:
        value = fmt.load(path, puppet)
    except FileFormatError as exc:
        message = str(exc)
        if str(path) not in message:
            return "fault", f"FileFormatError not naming the file: {message[:200]}"
        if "\n" in message or len(message) > len(str(path)) + 400:
            return "fault", f"FileFormatError over several lines or too long: {message[:200]!r}"
        return "refused", message
    except Exception as exc:  # noqa: BLE001 - what escapes is what the fuzzing looks for
        return "fault", f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}"
    try:
        fmt.check(value, puppet)
    except Exception as exc:  # noqa: BLE001
        return "fault", f"accepted although invalid: {type(exc).__name__} {' '.join(str(exc).split())[:160]}"
    return "ok", ""
