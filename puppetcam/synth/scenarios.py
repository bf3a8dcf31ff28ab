"""Stress scenarios: seeded synthetic takes with ground truth, each changing one thing the pipeline was not
tuned on (another puppet's thick rods, marker sizes, light and shadows, frame rates, independent poses, hidden
torso markers, an animator's hands, motion blur, drifting white balance, heavy JPEG, HD, 1-4 cameras), plus
one that mixes the hardest of them.

``render_scenario(puppet, scenario, frames, seed=...)`` returns the fixed cameras and an iterator of
:class:`ScenarioFrame` (per camera the BGR image a webcam would deliver and its :class:`FrameTruth`, plus the
true pose). The benchmark ``puppetcam bench robust`` and the tests run the tracker on them;
``puppetcam synth --scenario NAME`` writes one as a session folder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..markers.profile import hue_of_hex
from ..model.kinematics import Pose, Skeleton, angles_from_pose, pose_from_angles
from ..model.puppet import Puppet
from ..model.rotations import matrix_from_axis_angle
from .disturb import Degradation, clutter_background, degrade, random_degradation
from .motion import PuppetMotion, clip_to_limits, keyframe_motion
from .problems import look_at, pinhole, random_pose
from .raster import Light, Raster
from .render import FrameTruth, Hand, Look, render_figure, rod_look
from .session import SynthCamera, view_of_root

LIGHTS = {  # world-fixed lights (towards the light, y up): ambient, diffuse
    "top": ((0.15, 1.0, 0.25), 0.28, 0.85),
    "side": ((1.0, 0.25, 0.15), 0.25, 0.9),
}


@dataclass(frozen=True)
class Scenario:
    """One kind of take. Distances in metres, angles in degrees.

    motion : "keyframes" (held poses and eased moves), "random" (an independent random pose every frame), "real"
        (real human motion clips one after another, sampled at ``fps``)
    light : "front" (the renderer's default light, from near each camera), "top" or "side" (one light fixed in
        the room); shadows : cast them on the figure
    hands : up to this many markers covered by the animator's hands in every frame (0: the motion's own hand)
    hide_torso : each torso marker is hidden (taped over) from every camera but one or two
    blur_subframes : motion blur, the frame averaged over this many instants of a half-frame exposure (0: none)
    drift : white balance and exposure drifting through the take: the relative amplitude of the gain's swing (the
        channels' white balance swings by 0.4 of it), over a period of DRIFT_PERIOD_S
    """

    name: str
    summary: str
    cameras: int = 2
    width: int = 640
    height: int = 480
    hfov_deg: float = 60.0
    distance_m: tuple = (0.62, 0.8)
    spread_deg: float = 80.0
    elevation_deg: tuple = (5.0, 25.0)
    motion: str = "keyframes"
    fps: float = 30.0
    speed: float = 1.0
    marker_radius_m: float | None = 0.008  # None: each marker at the puppet's own marker_radius_m
    rods: bool = False
    light: str = "front"
    shadows: bool = False
    hands: int = 0
    hide_torso: bool = False
    blur_subframes: int = 0
    drift: float = 0.0
    jpeg_quality: int | None = 85
    clutter: bool = True

    def __post_init__(self):
        if self.motion not in ("keyframes", "random", "real"):
            raise ValueError(f"scenario {self.name}: motion must be keyframes, random or real, got {self.motion!r}")
        if self.light not in ("front",) + tuple(LIGHTS):
            raise ValueError(f"scenario {self.name}: light must be front, top or side, got {self.light!r}")
        if not 1 <= self.cameras <= 8:
            raise ValueError(f"scenario {self.name}: cameras must be 1..8, got {self.cameras}")

    @property
    def focal_px(self):
        return 0.5 * self.width / math.tan(math.radians(self.hfov_deg) / 2.0)

    def look(self):
        if self.rods:  # rods are sized by the marker radius (the bundled 8 mm when each marker has its own)
            return rod_look(self.marker_radius_m if self.marker_radius_m is not None else 0.008)
        return Look(marker_radius_m=self.marker_radius_m)


SCENARIOS = {s.name: s for s in (
    Scenario("baseline", "the bundled samples' kind of take: held poses, the mannequin, front light"),
    Scenario("rods", "another puppet: thick rods from joint to joint crossing the markers they join",
             rods=True),
    Scenario("small_markers", "markers 3-5 px in radius (the figure far away)", distance_m=(1.15, 1.5),
             marker_radius_m=0.0095),
    Scenario("large_markers", "markers 25-40 px in radius at 1280x720 (big balls, a close camera)",
             width=1280, height=720, hfov_deg=52.0, distance_m=(0.55, 0.7), marker_radius_m=0.014),
    Scenario("top_light", "one light from above with shadows", light="top", shadows=True),
    Scenario("side_light", "one light from the side with shadows", light="side", shadows=True),
    Scenario("random_poses", "an independent random pose every frame (no temporal continuity)",
             motion="random"),
    Scenario("real_5fps", "real human motion sampled at 5 fps (large moves between frames)", motion="real",
             fps=5.0),
    Scenario("real_10fps", "real human motion sampled at 10 fps", motion="real", fps=10.0),
    Scenario("real_30fps", "real human motion at 30 fps", motion="real", fps=30.0),
    Scenario("hidden_torso", "each torso marker hidden from every camera but one or two", hide_torso=True,
             cameras=3),
    Scenario("hands", "the animator's hands over 1-4 markers in every frame", hands=4),
    Scenario("motion_blur", "real motion (kicks, punches) with motion blur (half-frame exposure)", motion="real",
             blur_subframes=9),
    Scenario("drift", "white balance and exposure drifting through the take", drift=0.3),
    Scenario("jpeg60", "JPEG quality 60", jpeg_quality=60),
    Scenario("hd", "1280x720", width=1280, height=720),
    Scenario("cameras1", "one camera", cameras=1, spread_deg=0.0),
    Scenario("cameras3", "three cameras", cameras=3, spread_deg=100.0),
    Scenario("cameras4", "four cameras", cameras=4, spread_deg=140.0),
    Scenario("stress_mix", "rods, top light and shadows, real motion at 5 fps then random poses, hands",
             rods=True, light="top", shadows=True, motion="real", fps=5.0, hands=2),
)}


@dataclass(frozen=True)
class ScenarioFrame:
    """One frame-set of a scenario: ``images`` (C,) uint8 BGR, ``truths`` (C,) :class:`FrameTruth`, the true
    ``pose`` and the root's placement in the world (R (3, 3), t (3,))."""

    index: int
    time_s: float
    images: tuple
    truths: tuple
    pose: Pose
    R_world_from_root: np.ndarray
    t_world_from_root: np.ndarray


def scenario_cameras(scenario: Scenario, rng) -> tuple:
    """The take's fixed cameras: on an arc ``spread_deg`` wide in front of the figure, each jittered a little."""
    n = scenario.cameras
    az = np.linspace(-scenario.spread_deg / 2, scenario.spread_deg / 2, n) if n > 1 else np.zeros(1)
    az = az + rng.uniform(-6.0, 6.0, n) + (rng.uniform(-20.0, 20.0) if n == 1 else 0.0)
    cams = []
    for k in range(n):
        a = math.radians(az[k])
        e = math.radians(rng.uniform(*scenario.elevation_deg))
        d = rng.uniform(*scenario.distance_m)
        target = np.array([0.0, 0.0, 0.0]) + rng.normal(0.0, 0.01, 3)
        pos = target + d * np.array([math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a)])
        cams.append(SynthCamera(f"cam{k}", pinhole(scenario.width, scenario.height, scenario.focal_px),
                                look_at(pos, target)))
    return tuple(cams)


def _random_motion(puppet, frames, rng, fps):
    poses, Rs, ts = [], [], []
    for _ in range(frames):
        angles = angles_from_pose(puppet, random_pose(puppet, rng, scale=0.8))
        poses.append(pose_from_angles(puppet, clip_to_limits(puppet, angles)))
        yaw, pitch = math.radians(rng.uniform(-60, 60)), math.radians(rng.uniform(-15, 15))
        Rs.append(matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), yaw) @ matrix_from_axis_angle(np.array([1.0, 0, 0]), pitch))
        ts.append(rng.normal(0.0, 0.02, 3))
    return PuppetMotion(tuple(poses), np.array(Rs), np.array(ts), fps, (None,) * frames, "random")


def _real_motion(puppet, frames, rng, fps):
    """Real human motion: clips one after another (a cut between clips), each turned to face the cameras."""
    from .clips import real_clips

    parts, total = [], 0
    clips = real_clips(puppet, fps)
    order = rng.permutation(len(clips))
    k = 0
    while total < frames:
        clip = clips[order[k % len(clips)]]
        k += 1
        # face the cameras (+z) on average, with a random turn, and stand at the origin
        fwd = clip.R_world_from_root[:, :, 2].mean(axis=0)
        yaw = -math.atan2(fwd[0], fwd[2]) + math.radians(rng.uniform(-30, 30))
        R = matrix_from_axis_angle(np.array([0.0, 1.0, 0.0]), yaw)
        parts.append((clip.poses, R @ clip.R_world_from_root,
                      (clip.t_world_from_root - clip.t_world_from_root.mean(axis=0)) @ R.T))
        total += clip.frames
    poses = tuple(p for part in parts for p in part[0])[:frames]
    Rs = np.concatenate([p[1] for p in parts])[:frames]
    ts = np.concatenate([p[2] for p in parts])[:frames]
    return PuppetMotion(poses, Rs, ts, fps, (None,) * frames, "real")


def scenario_motion(puppet: Puppet, scenario: Scenario, frames, rng, *, fps=None) -> PuppetMotion:
    """``frames`` frames of the scenario's motion at ``fps`` (default the scenario's)."""
    fps = float(fps or scenario.fps)
    if scenario.motion == "random":
        return _random_motion(puppet, frames, rng, fps)
    if scenario.motion == "real":
        return _real_motion(puppet, frames, rng, fps / scenario.speed)
    per_key = int(round(0.85 * fps))
    motion = keyframe_motion(puppet, rng, keys=max(2, frames // per_key + 2), fps=fps, hand=scenario.hands == 0)
    return PuppetMotion(motion.poses[:frames], motion.R_world_from_root[:frames], motion.t_world_from_root[:frames],
                        fps, motion.hands[:frames], motion.label)


def _hands(puppet, skel, pose, cameras, view_of, rng, n_markers):
    """One or two hands over up to ``n_markers`` markers: a palm just in front of a limb marker (toward a random
    camera), fingers along the limb, as when the animator holds a limb to move it."""
    origin = skel.forward(pose.R_local)[1]
    marker_joints = list(puppet.marker_joints)
    hands = []
    left = int(rng.integers(1, n_markers + 1))
    while left > 0 and len(hands) < 2:
        m = int(rng.integers(len(marker_joints)))
        i = marker_joints[m]
        kids = puppet.children(i)
        other = kids[0] if kids else puppet.joints[i].parent
        along = origin[other] - origin[i] if other >= 0 else np.array([1.0, 0.0, 0.0])
        along /= max(np.linalg.norm(along), 1e-9)
        c = cameras[int(rng.integers(len(cameras)))]
        view = view_of(c)
        eye_root = view.R_cam_from_root.T @ (-view.t_cam_from_root)
        toward = eye_root - origin[i]
        toward /= np.linalg.norm(toward)
        side = np.cross(toward, along)
        side /= max(np.linalg.norm(side), 1e-9)
        fwd = np.cross(side, toward)
        R = np.stack([fwd, side, np.cross(fwd, side)], axis=1)
        span = min(left, 2)
        centre = origin[i] + (0.028 + 0.004 * rng.standard_normal()) * toward - (0.045 if span == 1 else 0.02) * fwd
        hands.append(Hand(centre, R, scale=float(rng.uniform(0.85, 1.1))))
        left -= span
    return hands


def render_scenario(puppet: Puppet, scenario: Scenario, frames, *, seed=0):
    """Render ``frames`` frame-sets of ``scenario``. Returns (cameras, iterator of :class:`ScenarioFrame`);
    cameras : tuple of :class:`~puppetcam.synth.session.SynthCamera`. Deterministic for a seed."""
    if frames < 1:
        raise ValueError(f"frames must be at least 1, got {frames}")
    rng = np.random.default_rng(seed)
    cameras = scenario_cameras(scenario, rng)
    sub = max(int(scenario.blur_subframes), 1)
    motion = scenario_motion(puppet, scenario, frames * sub, rng, fps=scenario.fps * sub)
    if scenario.name == "stress_mix":  # the second half: independent random poses
        half = frames * sub // 2
        rand = _random_motion(puppet, frames * sub - half, rng, scenario.fps * sub)
        motion = PuppetMotion(motion.poses[:half] + rand.poses, np.concatenate([motion.R_world_from_root[:half],
                              rand.R_world_from_root]), np.concatenate([motion.t_world_from_root[:half],
                              rand.t_world_from_root]), motion.fps, motion.hands[:half] + rand.hands, "mix")
    return cameras, _frames(puppet, scenario, cameras, motion, frames, sub, rng)


def _camera_looks(scenario, cameras, rng):
    looks = []
    for _ in cameras:
        d = random_degradation(rng, strength=0.3)
        looks.append((d.gain, np.array(d.white_balance_rgb), rng.uniform(0, 2 * np.pi, 4)))
    return looks


def _frames(puppet, scenario, cameras, motion, frames, sub, rng):
    skel = Skeleton(puppet)
    look = scenario.look()
    rasters = [Raster(c.intrinsics.K, c.intrinsics.width, c.intrinsics.height) for c in cameras]
    hues = sorted({hue_of_hex(puppet.joints[i].colour_hex) for i in puppet.marker_joints})
    backgrounds = [clutter_background(c.intrinsics.width, c.intrinsics.height, rng, clutter=scenario.clutter,
                                      distractor_hues_deg=list(rng.choice(hues, 3, replace=False)), texture=True)
                   for c in cameras]
    looks = _camera_looks(scenario, cameras, rng)
    rigid = puppet.rigid_joints()
    torso_rows = [m for m, i in enumerate(puppet.marker_joints) if rigid[i]]
    lights = []
    for c in cameras:
        if scenario.light == "front":
            lights.append(Light())
        else:
            d, ambient, diffuse = LIGHTS[scenario.light]
            d = np.asarray(d, float) / np.linalg.norm(d)
            lights.append(Light(tuple(c.world_view.R_cam_from_root @ d), ambient, diffuse))
    for f in range(frames):
        centre = f * sub + sub // 2
        pose = motion.poses[centre]
        R_w, t_w = motion.R_world_from_root[centre], motion.t_world_from_root[centre]
        hands = motion.hands[centre]
        if scenario.hands:
            hands = _hands(puppet, skel, pose, cameras,
                           lambda c: view_of_root(c, R_w, t_w), rng, scenario.hands)
        hidden = [set() for _ in cameras]
        if scenario.hide_torso and len(cameras) > 1:
            for m in torso_rows:
                keep = rng.choice(len(cameras), size=int(rng.integers(1, min(2, len(cameras) - 1) + 1)),
                                  replace=False)
                for c in range(len(cameras)):
                    if c not in keep:
                        hidden[c].add(m)
        images, truths = [], []
        for c, cam in enumerate(cameras):
            acc, truth, ends = None, None, []
            for s in range(sub):
                k = f * sub + s
                view = view_of_root(cam, motion.R_world_from_root[k], motion.t_world_from_root[k])
                t = render_figure(rasters[c], puppet, motion.poses[k], view, cam.intrinsics, look=look,
                                  light=lights[c], hand=hands, background_rgb=backgrounds[c], hidden=hidden[c],
                                  shadows=scenario.shadows)
                acc = rasters[c].colour.copy() if acc is None else acc + rasters[c].colour
                if s in (0, sub - 1):
                    ends.append(t.projections_px)
                if k == centre:
                    truth = t
            if sub > 1:  # how far each marker smeared during the exposure
                smear = np.linalg.norm(ends[-1] - ends[0], axis=1)
                truth = replace(truth, smear_px=smear,
                                visible=truth.visible & (np.nan_to_num(smear, nan=np.inf) <= 2.0 * truth.radius_px))
            images.append(degrade(acc / sub, rng, _degradation(scenario, looks[c], f, frames, rng)))
            truths.append(truth)
        yield ScenarioFrame(f, f / scenario.fps, tuple(images), tuple(truths), pose, R_w, t_w)


DRIFT_PERIOD_S = 4.0  # auto white balance and exposure swing about this slowly (a webcam re-adapting to the room)


def _degradation(scenario, camera_look, f, frames, rng):
    gain, wb, phase = camera_look
    if scenario.drift:
        x = 2 * np.pi * f / (scenario.fps * DRIFT_PERIOD_S)
        gain = gain * (1.0 + scenario.drift * math.sin(1.3 * x + phase[0]))
        wb = wb * (1.0 + 0.4 * scenario.drift * np.sin(x + phase[1:]))
    return Degradation(gain=float(gain), white_balance_rgb=tuple(float(v) for v in wb),
                       blur_sigma_px=float(rng.uniform(0.4, 0.8)), noise_sigma=float(rng.uniform(0.004, 0.008)),
                       jpeg_quality=scenario.jpeg_quality)


def write_scenario_session(folder, puppet: Puppet, scenario: Scenario, frames, *, seed=0, codec="mjpg",
                           overwrite=False):
    """Render ``frames`` frame-sets of ``scenario`` into a session folder with its ``truth.json`` (as
    ``puppetcam synth --scenario`` does); returns the folder."""
    from .session import write_rendered_session

    cameras, stream = render_scenario(puppet, scenario, frames, seed=seed)
    rendered = ((f.images, f.truths, f.pose, f.R_world_from_root, f.t_world_from_root) for f in stream)
    return write_rendered_session(folder, puppet, cameras, rendered, fps=scenario.fps, frames=frames,
                                  label=scenario.motion if scenario.name != "stress_mix" else "mix", codec=codec,
                                  overwrite=overwrite, session_name=scenario.name)


def scenario_names():
    return tuple(SCENARIOS)


def get_scenario(name, **changes) -> Scenario:
    """A scenario by name, optionally with fields changed (``cameras=3``, say)."""
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; scenarios are {', '.join(SCENARIOS)}")
    return replace(SCENARIOS[name], **changes) if changes else SCENARIOS[name]


__all__ = ["Scenario", "ScenarioFrame", "SCENARIOS", "get_scenario", "render_scenario", "scenario_cameras",
           "scenario_motion", "scenario_names", "write_scenario_session", "FrameTruth"]
