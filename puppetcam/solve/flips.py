"""Per-limb flips: one camera leaves every limb marker two places on its ray; cycle one limb, keep the others.

A limb marker seen by one camera lies on that camera's ray at a known distance from the joint it hangs from
(its *anchor*: the parent joint, or the nearest ancestor whose place is known when the parent's marker is
missing). The ray meets that sphere twice, toward the camera (*near*, bit 0) and away from it (*far*, bit 1).
An arm or a leg is a chain of two such markers (elbow then wrist, knee then ankle), so it has up to four
configurations that project onto the same image; the rest of the figure does not care which one it takes.

A limb's configurations form a tree (the wrist's two depths depend on where the elbow went; a ray that
grazes its sphere gives one), enumerated in boustrophedon order (near-near, near-far, far-far, far-near) so
that neighbours differ in one marker; a pose's *code* is the index of the configuration nearest it, and a
click moves to the next one, so at most ``n_choices - 1`` clicks visit them all. A marker that is missing,
seen by two cameras or more (its depth is measured), or whose ray grazes its sphere (both depths the same
within a fraction of the height) does not branch: its limb has fewer choices, and :class:`LimbChoices`
says why. A configuration the polish does not keep (a knee that would bend backwards) is skipped.

A flip re-places the limb's markers on their rays, turns the limb's joints onto them
(:func:`puppetcam.solve.init.pose_from_points`), leaves every other joint where it was and polishes the whole
state with the LM solver, warm (a local fit of about a millisecond).

Examples
--------
>>> import numpy as np
>>> import puppetcam
>>> from puppetcam.solve.flips import LimbFlipper
>>> from puppetcam.synth.problems import make_problem
>>> puppet = puppetcam.default_puppet()
>>> pr = make_problem(puppet, np.random.default_rng(3), n_cameras=1, noise_px=0.5)
>>> result = puppetcam.solve(puppet, pr.points_px, pr.cameras)
>>> flipper = LimbFlipper(puppet, pr.points_px, pr.cameras)
>>> [limb.name for limb in flipper.limbs]
['left arm', 'right arm', 'left leg', 'right leg']
>>> flipped = flipper.flip(result, "left arm")
>>> bool(flipped), flipper.codes(flipped)[0] == flipper.next_code(result, 0)
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import init
from .fitter import Fitter
from .result import SolveResult, SolverOptions
from .init import joint_points
from .single_view import _limbs
from .solver import build_problem

SAME_DEPTH_FRACTION = 0.01  # both depths of a marker closer than this share of the height: no real choice
_SIDES = {"l": "left", "r": "right", "left": "left", "right": "right"}
_PARTS = (("arm", ("shoulder", "elbow", "wrist", "hand")), ("leg", ("hip", "knee", "ankle", "foot")))


@dataclass(frozen=True)
class Limb:
    """A group of joints hanging off the rigid torso.

    name : readable ("left arm"); joints : the joints whose rotation the limb's configuration sets (the ball
    at the torso first, tree order); markers : marker rows of the limb's joints below the torso, tree order
    """

    name: str
    joints: tuple
    markers: tuple


@dataclass(frozen=True)
class LimbChoices:
    """One limb's depth choices in one pose.

    code : which configuration the pose is in (index into ``labels``, the cycle's order); n_choices : how many
    configurations give the same image (1 to 4 for an arm or a leg); labels : each one described ("l_elbow
    near, l_wrist far"); reason : why the limb has fewer than two choices per marker (a marker not seen, seen
    by two cameras, or with its two depths nearly meeting), empty when it has them all
    """

    limb: Limb
    code: int
    n_choices: int
    labels: tuple
    reason: str


def limb_name(puppet, joints):
    """A readable name from the joints' names: "left arm" from l_shoulder/l_elbow/l_wrist; otherwise the top
    joint's name with spaces."""
    names = [puppet.joints[i].name.lower() for i in joints]
    head = names[0]
    side = next((_SIDES[p] for p in head.replace("-", "_").split("_") if p in _SIDES), None)
    part = next((label for label, words in _PARTS if any(w in n for n in names for w in words)), None)
    if side and part:
        return f"{side} {part}"
    return puppet.joints[joints[0]].name.replace("_", " ")


def limbs(puppet):
    """The puppet's limbs (tuple of :class:`Limb`), in tree order; names made unique with a number."""
    rigid = np.array(puppet.rigid_joints())
    row_of = {int(j): m for m, j in enumerate(puppet.marker_joints)}
    out, seen = [], {}
    for group in _limbs(puppet, rigid):
        top = puppet.joints[group[0]].parent
        joints = (top,) + tuple(group)
        name = limb_name(puppet, joints)
        seen[name] = seen.get(name, 0) + 1
        if seen[name] > 1:
            name = f"{name} {seen[name]}"
        out.append(Limb(name, joints, tuple(row_of[i] for i in group if i in row_of)))
    return tuple(out)


class LimbFlipper:
    """The flips of one frame-set: its puppet, measured points and cameras (as given to :func:`solve`).

    points_px : (C, M, 2) pixels, NaN where missing; cameras : C Intrinsics; rig : the locked rig, if any.
    """

    def __init__(self, puppet, points_px, cameras, *, rig=None, options: SolverOptions | None = None):
        self.puppet = puppet
        self.fitter = Fitter(puppet, build_problem(puppet, points_px, cameras, rig), options or SolverOptions())
        self.limbs = limbs(puppet)
        self._rigid = np.array(puppet.rigid_joints())
        self._row_of = {int(j): m for m, j in enumerate(puppet.marker_joints)}
        self._last = None

    def limb(self, which):
        """A limb by index, name or :class:`Limb`; ValueError naming the limbs otherwise."""
        if isinstance(which, Limb) and which in self.limbs:
            return which
        if isinstance(which, (int, np.integer)) and not isinstance(which, bool) and 0 <= which < len(self.limbs):
            return self.limbs[int(which)]
        for limb in self.limbs:
            if limb.name == which:
                return limb
        raise ValueError(f"limb must be an index 0..{len(self.limbs) - 1} or one of "
                         f"{', '.join(repr(lb.name) for lb in self.limbs)}, got {which!r}")

    # --- geometry ------------------------------------------------------------------------------------------------
    def _rays(self, result):
        """Per marker row seen by exactly one camera: (camera centre, unit direction) in the root frame."""
        problem = self.fitter.problem
        rays = {}
        for m in np.flatnonzero(problem.observed.sum(axis=0) == 1):
            c = int(np.flatnonzero(problem.observed[:, m])[0])
            view = result.views[c]
            if view is None:
                continue
            R, t = view.R_cam_from_root, view.t_cam_from_root
            d = R.T @ np.r_[problem.uv[c, m], 1.0]
            rays[int(m)] = (-R.T @ t, d / np.linalg.norm(d))
        return rays

    def _geometry(self, result):
        """(joint points (N, 3): centres, or the markers' centres off them (:func:`~.init.joint_points`),
        rays) of ``result``, kept for the last result asked about."""
        if self._last is None or self._last[0] is not result:
            skel = self.fitter.skel
            # a joint's point: its marker's centre when that sits off the centre (the ray goes through the marker)
            self._last = (result, joint_points(skel, *skel.forward(result.pose.R_local)), self._rays(result))
        return self._last[1], self._last[2]

    def _tree(self, result, limb):
        """The limb's configurations in ``result``'s view: (options, reasons, own) with options a list of
        (sides, {joint: root-frame point}) in cycle order (sides: (joint, 0 near / 1 far) per branching marker), reasons
        why markers do not branch, and own the index of the option nearest the pose's markers."""
        origin, rays = self._geometry(result)
        observed = self.fitter.problem.observed
        names = self.puppet.marker_names
        options, reasons = [((), {})], []
        for i in limb.joints[1:]:
            anchor = self.puppet.joints[i].parent
            # the nearest ancestor whose place is known: the torso, or a joint whose marker is seen
            while not self._rigid[anchor] and not (anchor in self._row_of
                                                   and observed[:, self._row_of[anchor]].any()):
                anchor = self.puppet.joints[anchor].parent
            m = self._row_of.get(i)
            seen = 0 if m is None else int(observed[:, m].sum())
            if m is not None and m not in rays:
                _note(reasons, f"{names[m]} {'not seen' if seen == 0 else f'seen by {seen} cameras'}")
            radius = float(np.linalg.norm(origin[i] - origin[anchor]))
            grown = []
            for sides, pos in options:
                at = pos.get(anchor, origin[anchor])
                if m is None or m not in rays:
                    # unseen: carried along with what it hangs from; seen by several cameras: measured, stays
                    grown.append((sides, {**pos, i: origin[i] if seen else origin[i] + at - origin[anchor]}))
                    continue
                centre, d = rays[m]
                roots = [centre + X for X in init.ray_sphere(d, at - centre, radius)]
                if len(roots) < 2 or np.linalg.norm(roots[1] - roots[0]) < SAME_DEPTH_FRACTION * self.puppet.height_m:
                    _note(reasons, f"{names[m]}'s two depths nearly meet (the bone is square to the camera)")
                    grown.append((sides, {**pos, i: roots[int(np.argmin([np.linalg.norm(X - origin[i]) for X in roots]))]}))
                    continue
                order = (1, 0) if sum(k for _, k in sides) % 2 else (0, 1)  # boustrophedon: neighbours differ in one marker
                grown += [(sides + ((i, k),), {**pos, i: roots[k]}) for k in order]
            options = grown
        rows = [(i, self._row_of[i]) for i in limb.joints[1:] if i in self._row_of]
        own = _nearest(options, [origin[i] for i, _ in rows], [i for i, _ in rows])
        return options, reasons, own

    def choices(self, result: SolveResult):
        """Each limb's :class:`LimbChoices` in ``result``'s pose (a tuple, in the order of :attr:`limbs`)."""
        _check(result)
        out = []
        for limb in self.limbs:
            options, reasons, own = self._tree(result, limb)
            out.append(LimbChoices(limb, own, len(options), tuple(_describe(self.puppet, sides)
                                                                   for sides, _ in options), "; ".join(reasons)))
        return tuple(out)

    def configurations(self, result: SolveResult, which):
        """Limb ``which``'s configurations in ``result``'s view, in cycle order (index = code): a tuple of
        ndarray (J, 3), the limb's joints (its ball at the torso first, tree order) in the first camera's frame,
        what a picker draws each choice from (x right, z the depth)."""
        _check(result)
        limb = self.limb(which)
        options, _, _ = self._tree(result, limb)
        origin, _ = self._geometry(result)
        view = result.views[0]
        out = []
        for _, pos in options:
            P = np.array([pos.get(i, origin[i]) for i in limb.joints])
            out.append(P @ view.R_cam_from_root.T + view.t_cam_from_root)
        return tuple(out)

    def codes(self, result: SolveResult):
        """The pose's configuration: one code (index into the limb's cycle) per limb, a tuple of int."""
        return tuple(c.code for c in self.choices(result))

    def next_code(self, result, which, *, back=False):
        """The code one click on limb ``which`` goes to (its own code when it has one choice)."""
        c = self.choices(result)[self.limbs.index(self.limb(which))]
        return (c.code + (-1 if back else 1)) % c.n_choices

    # --- flipping ------------------------------------------------------------------------------------------------
    def flip(self, result: SolveResult, which, *, to=None, back=False) -> SolveResult:
        """``result`` with limb ``which`` (index, name or Limb) moved to its next configuration in the cycle
        (the previous one with ``back``; or to code ``to``), the other limbs kept, polished warm.

        A configuration the polish does not keep (a hinge that would have to bend backwards: the fit slides
        back to another one) is skipped for the one after it, so cycling visits every configuration that fits.
        A limb with one choice, or none other that fits, comes back polished and unchanged, its message saying
        so."""
        limb = self.limb(which)
        if to is not None:
            return self.configure(result, {limb: to})
        c = self.choices(result)[self.limbs.index(limb)]
        options, _, _ = self._tree(result, limb)
        for n in range(1, c.n_choices):
            target = (c.code + (-n if back else n)) % c.n_choices
            out = self.configure(result, {limb: target})
            if out.pose is not None and self._landed(out, limb, options) == target:
                return out
        polished = self.configure(result, {})
        return replace(polished, message=polished.message + f"; {limb.name}: no other depth configuration fits"
                       + (f" ({c.reason})" if c.reason else ""))

    def _landed(self, result, limb, options):
        """Which of ``options`` (another pose's tree of the limb) ``result``'s limb is nearest."""
        skel = self.fitter.skel
        origin = joint_points(skel, *skel.forward(result.pose.R_local))
        joints = [i for i in limb.joints[1:] if i in self._row_of]
        return _nearest(options, [origin[i] for i in joints], joints)

    def configure(self, result: SolveResult, codes) -> SolveResult:
        """``result`` with the limbs' configurations set: ``codes`` a sequence of one code per limb, or a mapping
        {limb (index, name or Limb): code}; one polish for all. The result's ``method`` is "flip", its
        ``hypotheses`` empty (it is the pose to key), its message says which limbs moved."""
        _check(result)
        if not isinstance(codes, dict):
            codes = tuple(codes)
            if len(codes) != len(self.limbs):
                raise ValueError(f"codes must hold one code per limb ({len(self.limbs)}), got {len(codes)}")
            codes = dict(enumerate(codes))
        wanted = {self.limb(k): v for k, v in codes.items()}
        state = self.fitter.state(result.pose, *_view_arrays(result))
        skel = self.fitter.skel
        points = skel.marker_positions(result.pose.R_local)
        moved = []
        for limb, code in wanted.items():
            options, _, own = self._tree(result, limb)
            if not isinstance(code, (int, np.integer)) or isinstance(code, bool) or not 0 <= code < len(options):
                raise ValueError(f"code for {limb.name!r} must be an integer 0..{len(options) - 1}, got {code!r}")
            if code == own:
                continue
            for i, X in options[int(code)][1].items():
                if i in self._row_of:
                    points[self._row_of[i]] = X
            moved.append(limb)
        if moved:
            R_local, hinge = init.pose_from_points(skel, points)
            for limb in moved:
                joints = list(limb.joints)
                state.R_local[joints] = R_local[joints]
                state.hinge[joints] = hinge[joints]
        out = self.fitter.fit(state, max_iterations=self.fitter.options.warm_max_iterations)
        note = f"flipped {', '.join(lb.name for lb in moved)}" if moved else "no limb moved"
        return self.fitter.result(out, method="flip", extra_message=note)


def has_depth_choices(points_px) -> bool:
    """Whether any marker of ``points_px`` ((C, M, 2), NaN where missing) is seen by exactly one camera: only
    such a marker has two depths. Without one every limb has one configuration (code 0), which a caller reading
    codes per frame can know without building a :class:`LimbFlipper` (most frames of two cameras or more)."""
    uv = np.asarray(points_px, dtype=float)
    observed = ~np.isnan(uv[..., 0]) & ~np.isnan(uv[..., 1])
    return bool((observed.sum(axis=0) == 1).any())


def _note(reasons, text):
    if text not in reasons:
        reasons.append(text)


def _nearest(options, points, joints):
    """Index of the option whose points for ``joints`` lie nearest ``points`` (summed distances)."""
    if len(options) == 1 or not joints:
        return 0
    return int(np.argmin([sum(np.linalg.norm(pos[i] - X) for i, X in zip(joints, points)) for _, pos in options]))


def _describe(puppet, sides):
    """"l_elbow near, l_wrist far": the branching markers' sides of one configuration."""
    if not sides:
        return "as seen"
    return ", ".join(f"{puppet.joints[i].name} {'far' if k else 'near'}" for i, k in sides)


def flip_limb(puppet, points_px, cameras, result, limb, *, to=None, back=False, options=None):
    """``result`` with ``limb`` cycled to its next depth configuration: :meth:`LimbFlipper.flip` in one call."""
    return LimbFlipper(puppet, points_px, cameras, options=options).flip(result, limb, to=to, back=back)


def _check(result):
    if not isinstance(result, SolveResult) or result.pose is None or any(v is None for v in result.views):
        raise ValueError("result must be a SolveResult with a pose and a view for every camera")


def _view_arrays(result):
    return (np.stack([v.R_cam_from_root for v in result.views]), np.stack([v.t_cam_from_root for v in result.views]))


__all__ = ["Limb", "LimbChoices", "LimbFlipper", "flip_limb", "limb_name", "limbs"]
