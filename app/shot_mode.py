"""The window's shot mode: several frames of one held pose (one webcam moved between them) keyed as one key.

Shift+Space adds the live frame-set as shots (one :class:`~puppetcam.shots.Shot` per camera that sees markers);
while shots exist the 3D view and the status panel show the joint fit of the shots plus the live frame, and the
shots strip says which limbs another shot would settle (:func:`puppetcam.shots.shot_advice`) and what the
held-pose check found; Space keys the shots' joint fit (the key carries the shot set) and clears them, Esc
clears them without keying. The set itself lives in the view state (``ViewState.shots``).

When the live frame cannot join the fit (no single pose fits it with the shots) the view keeps showing the shots'
own joint fit, placed the same way (through the first shot), rather than jumping to the live fit alone. The
shots of one Shift+Space share a ``moment``: with a project whose cameras have rig poses (a calibrated rig) they
are solved as one block of the locked rig (:class:`~puppetcam.shots.ShotRig`).

Solving runs on the GUI thread, warm from the fit before: the shots alone once per change of the set (with the
held-pose check, a few ms), the shots plus the live frame at most every ``LIVE_PERIOD_S`` (1-3 ms for a few
shots, plus about 1 ms of advice); the costs are kept in :attr:`ShotMode.costs_ms` (docs/app.md has figures).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from puppetcam.pipeline import FrameFit
from puppetcam.pipeline.fit_keys import chosen_result
from puppetcam.shots import FrameSource, Shot, ShotRig, ShotSet, live_source, shot_advice, solve_shots
from puppetcam.solve import solve
from puppetcam.timeline import keyframe_from_solve

LIVE_PERIOD_S = 0.1  # the joint fit with the live frame is solved at most this often (10 Hz)



class ShotMode:
    """Shot taking for ``window`` (a MainWindow): its packet, live fit, project, view state and status panel."""

    def __init__(self, window):
        self.window = window
        self.out = None  # ShotsResult of the shots alone (what Space keys)
        self.joint = None  # SolveResult of the shots plus the live frame's cameras
        self.joint_fit = None  # that as a FrameFit, for the 3D view and the status panel
        self.advice = None  # ShotAdvice of the joint fit
        self._live_rows = ()  # the packet's camera indices that the joint fit's views after the shots are
        self._views = {}  # id(shot) -> its view in the last fit, for warm starts
        self._first_pose = None
        self._solved_at = -np.inf
        self.costs_ms = {"shots": [], "live": [], "advice": []}
        self._unsubscribe = None
        self._moments = 0  # presses of Shift+Space so far: each press's shots share a moment

    @property
    def puppet(self):
        return self.window.document.project.puppet

    @property
    def state(self):
        return self.window.view_state

    @property
    def shots(self):
        return self.state.shots

    def bind(self, state, strip):
        """Follow a (new) view state and its shots strip."""
        if self._unsubscribe is not None:
            self._unsubscribe()
        self._unsubscribe = state.subscribe(self._on_state)
        strip.add_requested.connect(self.add)
        strip.key_requested.connect(self.key)
        strip.clear_requested.connect(self.clear)
        self._reset()

    def _reset(self):
        self.out = self.joint = self.joint_fit = self.advice = None
        self._views, self._live_rows = {}, ()
        self._first_pose = None  # the live pose when the first shot was taken (its warm start)

    # --- taking shots --------------------------------------------------------------------------------------------
    def add(self):
        """Add the live frame-set as shots (one per camera that sees a marker). False, after telling the user why,
        when there is no frame or no camera sees a marker, or the set refuses the shots."""
        w = self.window
        packet, fit = w.packet, w.live_fit
        if packet is None or fit is None:
            w.inform("Cannot take a shot", "There is no frame yet to take as a shot.")
            w.show_message("no shot: no frame yet")
            return False
        files = w.spec.camera_files() if w.spec is not None else (None,) * len(packet.camera_ids)
        new, blind, views = [], [], {}
        start = self._live_start(packet, fit)
        # the cameras' frames of one press were taken together: one moment (a locked rig solves them as one)
        self._moments += 1
        moment = str(self._moments) if len(packet.camera_ids) > 1 else None
        for c, cid in enumerate(packet.camera_ids):
            pts = fit.points_px[c]
            if not np.isfinite(pts[:, 0]).any():
                blind.append(cid)
                continue
            frame = packet.frames[c] if c < len(packet.frames) else None
            image = packet.images[c] if c < len(packet.images) else None
            try:
                if c < len(files) and files[c] is not None and frame is not None:
                    source = FrameSource(files[c], frame)
                else:
                    source = None if image is None else live_source(image)  # a live camera: keep the frame
            except ValueError as exc:
                w.show_message(f"shot of {cid}: its frame is not kept ({exc})")
                source = None
            shot = Shot(pts, cid, packet.cameras[c], source, moment)
            new.append(shot)
            views[id(shot)] = start.get(c)
        if not new:
            text = "No camera sees a marker in this frame: there is nothing to take as a shot."
            w.inform("Cannot take a shot", text)
            w.show_message("no shot: no camera sees a marker")
            return False
        old = () if self.shots is None else self.shots.shots
        try:
            shot_set = ShotSet(old + tuple(new))
        except ValueError as exc:
            w.inform("Cannot take a shot", f"The shot was not taken: {exc}")
            w.show_message(f"no shot: {exc}")
            return False
        self._views.update(views)
        self.state.shots = shot_set  # -> _on_state solves the set
        n = len(shot_set)
        taken = ", ".join(s.camera_id for s in new)
        w.show_message(f"shot{'s' if len(new) > 1 else ''} {n - len(new) + 1}{f'-{n}' if len(new) > 1 else ''} "
                       f"taken ({taken})" + (f"; {', '.join(blind)} sees no marker" if blind else ""))
        return True

    def _live_start(self, packet, fit):
        """{packet camera index: view}: each live camera's view in the joint fit where it has one, else in the live
        fit (the picked alternative and limb configuration)."""
        out = {}
        try:
            r = chosen_result(fit, self.window.hypothesis, limbs=self.state.limbs, puppet=self.puppet,
                              cameras=packet.cameras) if fit.result is not None else None
        except ValueError:  # the limbs' codes are of another frame: the fit as solved
            r = chosen_result(fit, self.window.hypothesis)
        if r is not None and r.pose is not None:
            if self._first_pose is None or self.shots is None:
                self._first_pose = r.pose
            out.update(enumerate(r.views))
        if self.joint is not None and self.shots is not None:
            n = len(self.shots)
            out.update({c: self.joint.views[n + k] for k, c in enumerate(self._live_rows)
                        if n + k < len(self.joint.views)})
        return out

    def clear(self, message=True):
        """Leave shot mode without keying."""
        if self.shots is None:
            return False
        self.state.shots = None
        if message:
            self.window.show_message("shots cleared (no key made)")
        return True

    def rig(self):
        """The project's locked rig (its cameras with rig poses), or None when fewer than two have one."""
        cams = self.window.document.project.cameras
        if sum(c.R_cam_from_rig is not None for c in cams) < 2:
            return None
        return ShotRig.from_cameras(cams)

    def _on_state(self, change):
        if change.attribute != "shots":
            return
        if change.new is None:
            self._reset()
            self.window.view3d.set_live(self.window.live_fit)
            return
        self._solve_shots(change.new)

    def _start(self, shot_set, pose):
        views = [self._views.get(id(s)) for s in shot_set]
        return None if pose is None or any(v is None for v in views) else (pose, tuple(views))

    def _solve_shots(self, shot_set):
        candidates = (None if self.joint is None else self.joint.pose,
                      None if self.out is None else self.out.result.pose, self._first_pose)
        pose = next((p for p in candidates if p is not None), None)
        t = time.perf_counter()
        self.out = solve_shots(self.puppet, shot_set, start=self._start(shot_set, pose), rig=self.rig())
        self.costs_ms["shots"].append((time.perf_counter() - t) * 1e3)
        if self.out.result.pose is not None:
            self._views = {id(s): v for s, v in zip(shot_set, self.out.result.views)}
        self.joint = None
        self._solved_at = -np.inf
        if self.window.packet is not None:
            self.on_frame(self.window.packet)
        self.show_text()

    # --- the live joint fit --------------------------------------------------------------------------------------
    def on_frame(self, packet):
        """Solve the shots plus the live frame (at most every LIVE_PERIOD_S) and show it in the 3D view."""
        if self.shots is None or self.out is None:
            return
        now = time.monotonic()
        if now - self._solved_at < LIVE_PERIOD_S:
            self.window.view3d.set_live(self.joint_fit or self._shots_fit(packet))
            return
        self._solved_at = now
        fit = self.window.live_fit
        rows = tuple(c for c in range(len(packet.camera_ids)) if np.isfinite(fit.points_px[c][:, 0]).any())
        points = np.concatenate([self.shots.points_px, fit.points_px[list(rows)]]) if rows else self.shots.points_px
        cameras = self.shots.cameras + tuple(packet.cameras[c] for c in rows)
        start = None
        base = self.joint if self.joint is not None and rows == self._live_rows else None
        if base is not None and base.pose is not None:
            start = base
        elif self.out.result.pose is not None:
            live = self._live_start(packet, fit)
            views = tuple(self.out.result.views) + tuple(live.get(c) for c in rows)
            start = (self.out.result.pose, views) if all(v is not None for v in views) else None
        t = time.perf_counter()
        joint = solve(self.puppet, points, cameras, start=start)
        self.costs_ms["live"].append((time.perf_counter() - t) * 1e3)
        if not joint or joint.pose is None:
            self.joint, self.joint_fit = None, None
            self.window.view3d.set_live(self._shots_fit(packet))
            return
        self.joint, self._live_rows = joint, rows
        self.joint_fit = FrameFit(packet.index, packet.time_s, points, joint, False)
        t = time.perf_counter()
        self.advice = shot_advice(self.puppet, points, cameras, joint)
        self.costs_ms["advice"].append((time.perf_counter() - t) * 1e3)
        self.window.view3d.set_live(self.joint_fit)

    def _shots_fit(self, packet):
        """The shots' own joint fit as a FrameFit (placed through the first shot), when the live frame is not in
        it; the live fit when the shots have none."""
        if self.out is None or self.out.result.pose is None:
            return self.window.live_fit
        return FrameFit(packet.index, packet.time_s, self.shots.points_px, self.out.result, False)

    def panel_packet(self, packet):
        """The packet the status panel shows: in shot mode, with the joint fit in place of the live one."""
        if self.shots is None or self.joint_fit is None:
            return packet
        return replace(packet, fit=self.joint_fit)

    def show_text(self):
        strip = self.window.status_panel.shots
        if self.shots is None or self.out is None:
            strip.set_advice("", "")
            return
        n = len(self.shots)
        head = f"{n} shot{'s' if n > 1 else ''}"
        if not self.out:
            strip.set_advice(f"{head}: {self.out.message}", "")
            return
        if self.advice is None:
            advice = f"{head}, RMS {self.out.result.rms_px:.2f} px"
        else:
            live = " with the live frame" if self._live_rows else ""
            advice = f"{head}{live}: {self.advice.text}"
        strip.set_advice(advice, "; ".join(m.message for m in self.out.moved) if self.out.moved else "")

    # --- keying --------------------------------------------------------------------------------------------------
    def key(self):
        """Key the shots' joint fit at the playhead (the key carries the shot set) and clear the shots."""
        w = self.window
        out, shot_set = self.out, self.shots
        if shot_set is None:
            return False
        if out is None or not out or out.result.pose is None:
            text = out.message if out is not None else "not solved"
            w.inform("Cannot key the shots", f"The shots could not be fitted together:\n{text}")
            w.show_message(f"no key: {text}")
            return False
        note = ""
        if out.moved:
            moved = "; ".join(m.message for m in out.moved)
            if not w.confirm("Key the shots anyway?", f"{moved}.\n\nRetake or remove the shot, or key anyway?"):
                w.show_message("key not made: the puppet moved between shots")
                return False
            note = moved
        ids = shot_set.camera_ids
        world = w.document.project.world
        ref = ids.index(world.reference_camera) if world.reference_camera in ids else 0
        frames = tuple(dict.fromkeys(s.source.frame for s in shot_set if s.source is not None and not s.source.live))
        key = keyframe_from_solve(w.timeline.playhead, out.result, reference_camera=ref,
                                  R_world_from_cam=world.R_world_from_cam, t_world_from_cam=world.t_world_from_cam,
                                  source_frames=frames)
        key = key.replace(shots=shot_set, review=note)
        w.key_at_playhead(key)
        self.clear(message=False)
        w.show_message(f"key at {key.time_s:.2f} s from {len(shot_set)} shots (RMS {key.rms_px:.2f} px)")
        return True
