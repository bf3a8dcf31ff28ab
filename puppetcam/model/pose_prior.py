"""A pose prior learned from real human motion: per limb, a Gaussian mixture over where its two bones point.

Each limb is a ball joint with its hinge child and the fixed end below (shoulder, elbow, wrist; hip, knee,
ankle). Its feature is the unit direction of the upper bone and of the lower bone in the root (pelvis) frame,
6 numbers. Directions rather than Euler angles or rotation vectors because they are what a camera sees: a
straight limb's twist moves no marker and gets no say, there is no wrap at +-180 degrees, and the two depth
choices of a one-view problem differ exactly in them. As in SMPLify's mixture over CMU poses, the negative
log-likelihood is a plausibility score; the limbs are independent blocks (their sum is the pose's score).

The fitted prior ships as ``puppetcam/model/data/pose_prior.json`` (format ``puppetcam.pose_prior``, version
1), rebuilt by ``scripts/build_pose_prior.py`` from the clips in ``../shared/motion`` (see docs/solver.md).
It is learned for the bundled mannequin's limbs, named as there (``l_shoulder``/``l_elbow``/``l_wrist``...),
in the root frame every puppet file uses (x left, y up, z forward): a puppet with those joints gets it
whatever its proportions (the features are directions); a puppet without them gets no prior from
:func:`pose_prior_for` (the solver then ranks by the limits alone), and :meth:`PosePrior.check_puppet` says
which joint is missing, because a prior for joints the puppet does not have would score nothing it can do.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..fields import FieldReader
from ..fileio import atomic_write_json, read_json
from . import gmm
from .puppet import Puppet

log = logging.getLogger(__name__)

FORMAT = "puppetcam.pose_prior"
VERSION = 1
FEATURE = "unit directions of the upper and lower bone in the root frame (x left, y up, z forward)"
FEATURE_DIM = 6
MAX_FILE_BYTES = 2**20
MAX_LIMBS = 32
MAX_COMPONENTS = 64
MAX_NAMES = 256
BUNDLED_PATH = Path(__file__).resolve().parent / "data" / "pose_prior.json"

# the mannequin's limbs (ball, hinge, end) and their mirror twins
LIMBS = (("l_shoulder", "l_elbow", "l_wrist"), ("r_shoulder", "r_elbow", "r_wrist"),
         ("l_hip", "l_knee", "l_ankle"), ("r_hip", "r_knee", "r_ankle"))
MIRROR = {"l_shoulder": "r_shoulder", "r_shoulder": "l_shoulder", "l_hip": "r_hip", "r_hip": "l_hip"}


@dataclass(frozen=True)
class LimbMixture:
    """The mixture of one limb. names : (ball, hinge, end) joint names; weights : (K,); means : (K, 6);
    covariances : (K, 6, 6), symmetric positive definite."""

    names: tuple
    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    _factors: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self):
        for arr in (self.weights, self.means, self.covariances):
            arr.setflags(write=False)
        object.__setattr__(self, "_factors", gmm._precision_cholesky(self.covariances))

    def nll(self, features):
        """Negative log-density of feature rows (n, 6): ndarray, shape (n,)."""
        return -gmm.log_density(features, self.weights, self.means, self.covariances, factors=self._factors)


@dataclass(frozen=True)
class PosePrior:
    """Per-limb mixtures plus what ranks with them.

    ranking_weight_px : pixels of RMS reprojection error one nat of negative log-likelihood is worth when
        one-view hypotheses are ranked (chosen on training poses by the build script)
    training_clips, held_out_clips : names of the clips it was (not) fitted on; credits : the data's sources
    """

    limbs: tuple
    ranking_weight_px: float
    training_clips: tuple = ()
    held_out_clips: tuple = ()
    credits: tuple = ()
    source: str = ""

    @property
    def limb_names(self):
        return tuple(m.names for m in self.limbs)

    def check_puppet(self, puppet: Puppet):
        """The (ball, hinge, end) joint indices of every limb on ``puppet``: tuple of 3-tuples. ValueError
        naming the joint when the puppet lacks one or it has another kind of joint there."""
        out = []
        for ball, hinge, end in self.limb_names:
            idx = []
            for name, dof, parent in ((ball, "ball", None), (hinge, "hinge", ball), (end, None, hinge)):
                if name not in puppet.joint_names:
                    raise ValueError(f"the pose prior is for puppets with a joint {name!r}; puppet "
                                     f"{puppet.name!r} has none (its joints: {', '.join(puppet.joint_names)})")
                j = puppet.joints[puppet.index(name)]
                if dof is not None and j.dof != dof:
                    raise ValueError(f"the pose prior needs {name!r} to be a {dof} joint; on puppet "
                                     f"{puppet.name!r} it is {j.dof}")
                if parent is not None and (j.parent < 0 or puppet.joints[j.parent].name != parent):
                    raise ValueError(f"the pose prior needs {name!r} to hang from {parent!r} on puppet "
                                     f"{puppet.name!r}")
                if parent is not None and not np.linalg.norm(j.offset_m) > 0:
                    raise ValueError(f"the pose prior needs a bone from {parent!r} to {name!r}; on puppet "
                                     f"{puppet.name!r} they are at the same point")
                idx.append(puppet.index(name))
            out.append(tuple(idx))
        return tuple(out)

    def matches(self, puppet: Puppet):
        try:
            self.check_puppet(puppet)
        except ValueError:
            return False
        return True

    def features(self, puppet: Puppet, R_local):
        """Limb features of poses: R_local (N, 3, 3) or (n, N, 3, 3) -> ndarray, shape (n, L, 6)."""
        return limb_features(puppet, self.check_puppet(puppet), R_local)

    def limb_nll(self, puppet: Puppet, R_local):
        """Negative log-likelihood per pose and limb: ndarray, shape (n, L) (n = 1 for one pose)."""
        F = self.features(puppet, R_local)
        return np.stack([m.nll(F[:, k]) for k, m in enumerate(self.limbs)], axis=1)

    def nll(self, puppet: Puppet, R_local):
        """Negative log-likelihood of poses (the sum over limbs): ndarray, shape (n,)."""
        return self.limb_nll(puppet, R_local).sum(axis=1)


def limb_features(puppet: Puppet, limb_index, R_local):
    """Bone directions (see the module docstring). limb_index : (ball, hinge, end) index triples;
    R_local : (N, 3, 3) or (n, N, 3, 3). Returns ndarray, shape (n, L, 6)."""
    R = np.asarray(R_local, dtype=float)
    if R.ndim == 3:
        R = R[None]
    # forward kinematics of all poses at once, joint by joint (parents come first)
    R_world = np.empty_like(R)
    origin = np.zeros(R.shape[:2] + (3,))
    for i, j in enumerate(puppet.joints):
        if j.parent < 0:
            R_world[:, i] = R[:, i]
        else:
            R_world[:, i] = R_world[:, j.parent] @ R[:, i]
            origin[:, i] = origin[:, j.parent] + R_world[:, j.parent] @ j.offset_m
    idx = np.array(limb_index, dtype=int).reshape(-1, 3)
    upper = origin[:, idx[:, 1]] - origin[:, idx[:, 0]]
    lower = origin[:, idx[:, 2]] - origin[:, idx[:, 1]]
    return np.concatenate([upper / np.linalg.norm(upper, axis=2, keepdims=True),
                           lower / np.linalg.norm(lower, axis=2, keepdims=True)], axis=2)


def mirrored(features, limb_names):
    """The features of the mirror-image poses (left and right swapped, x negated): same shape (n, L, 6)."""
    order = [limb_names.index(next(n for n in limb_names if n[0] == MIRROR.get(b[0], b[0]))) for b in limb_names]
    out = features[:, order].copy()
    out[..., [0, 3]] *= -1.0
    return out


def fit_pose_prior(puppet: Puppet, R_local, rng, *, components=6, mirror=True, reg=0.01, limbs=LIMBS,
                   ranking_weight_px=0.0, training_clips=(), held_out_clips=(), credits=()):
    """Fit the per-limb mixtures to training poses R_local (n, N, 3, 3) of ``puppet``.

    mirror : add every pose's mirror image (a kick with the left leg is as human as one with the right);
    rng : numpy Generator seeding the EM; reg : added to every covariance's diagonal; training_clips,
    held_out_clips, credits : carried into the file.
    """
    shell = PosePrior(tuple(LimbMixture(tuple(n), np.ones(1), np.zeros((1, 6)), np.eye(6)[None]) for n in limbs),
                      ranking_weight_px)
    F = shell.features(puppet, R_local)
    if mirror:
        F = np.concatenate([F, mirrored(F, shell.limb_names)])
    mixtures = []
    for k, names in enumerate(shell.limb_names):
        w, mu, cov, ll, it = gmm.fit_gmm(F[:, k], components, rng, reg=reg)
        log.info("limb %s: %d components, mean log-likelihood %.3f after %d EM iterations", names[0],
                 components, ll, it)
        mixtures.append(LimbMixture(names, w, mu, cov))
    return PosePrior(tuple(mixtures), float(ranking_weight_px), tuple(training_clips), tuple(held_out_clips),
                     tuple(credits))


# ---------------------------------------------------------------- file

def pose_prior_document(prior: PosePrior):
    """The file-shaped dictionary of a prior (what :func:`save_pose_prior` writes)."""
    def rounded(a):
        return np.vectorize(lambda v: float(f"{v:.7g}"))(np.asarray(a)).tolist()

    return {
        "format": FORMAT, "version": VERSION, "feature": FEATURE,
        "ranking_weight_px": prior.ranking_weight_px,
        "training_clips": list(prior.training_clips), "held_out_clips": list(prior.held_out_clips),
        "credits": list(prior.credits),
        "limbs": [{"ball": m.names[0], "hinge": m.names[1], "end": m.names[2], "weights": rounded(m.weights),
                   "means": rounded(m.means), "covariances": rounded(m.covariances)} for m in prior.limbs],
    }


def save_pose_prior(path, prior: PosePrior):
    """Write the prior as JSON, atomically."""
    atomic_write_json(path, pose_prior_document(prior))


_LIMB_FIELDS = {"ball", "hinge", "end", "weights", "means", "covariances"}
_FIELDS = {"format", "version", "feature", "ranking_weight_px", "training_clips", "held_out_clips", "credits", "limbs"}


def _names(r, doc, key):
    items = r.list(doc, key, default=[], max_len=MAX_NAMES)
    return tuple(r.string(items, i, key, max_len=1000) for i in range(len(items)))


def pose_prior_from_dict(doc, *, source="<dict>"):
    """Build a :class:`PosePrior` from a parsed file; FileFormatError naming ``source`` and the field."""
    r = FieldReader(source)
    r.header(doc, FORMAT, VERSION, what="pose prior")
    r.known(doc, _FIELDS)
    feature = r.string(doc, "feature")
    if feature != FEATURE:
        raise r.fail("feature", f"this puppetcam reads priors over {FEATURE!r}, got {feature!r}")
    weight = r.number(doc, "ranking_weight_px", lo=0.0, hi=1e3)
    limbs = []
    for n, entry in enumerate(r.list(doc, "limbs", min_len=1, max_len=MAX_LIMBS)):
        where = f"limbs[{n}]"
        r.object(entry, None, where)
        r.known(entry, _LIMB_FIELDS, where)
        names = tuple(r.string(entry, key, where, nonempty=True, max_len=200) for key in ("ball", "hinge", "end"))
        w = r.array(entry, "weights", where, shape=(None,), lo=0.0, hi=1.0)
        k = len(w)
        if not 1 <= k <= MAX_COMPONENTS:
            raise r.fail(f"{where}.weights", f"must hold 1 to {MAX_COMPONENTS} weights, got {k}")
        if not (np.all(w > 0) and abs(w.sum() - 1.0) < 1e-4):
            raise r.fail(f"{where}.weights", f"must be positive and sum to 1, sum {w.sum():.6g}")
        mu = r.array(entry, "means", where, shape=(k, FEATURE_DIM), lo=-2.0, hi=2.0)
        cov = r.array(entry, "covariances", where, shape=(k, FEATURE_DIM, FEATURE_DIM), lo=-10.0, hi=10.0)
        for c in range(k):
            S = cov[c]
            if not np.allclose(S, S.T, atol=1e-6) or np.any(np.linalg.eigvalsh(0.5 * (S + S.T)) <= 1e-9):
                raise r.fail(f"{where}.covariances[{c}]", "must be symmetric positive definite")
        limbs.append(LimbMixture(names, w, mu, 0.5 * (cov + cov.transpose(0, 2, 1))))
    balls = [m.names[0] for m in limbs]
    if len(set(balls)) != len(balls):
        raise r.fail("limbs", "two limbs share a ball joint")
    return PosePrior(tuple(limbs), float(weight), _names(r, doc, "training_clips"), _names(r, doc, "held_out_clips"),
                     _names(r, doc, "credits"), str(source))


def load_pose_prior(path=None) -> PosePrior:
    """Read a pose prior file (default: the bundled ``puppetcam/model/data/pose_prior.json``).

    Raises
    ------
    puppetcam.FileFormatError
        The file is malformed or of a version this puppetcam does not read; the message names file and field.

    Examples
    --------
    >>> from puppetcam.model.pose_prior import load_pose_prior
    >>> prior = load_pose_prior()
    >>> [m.names[0] for m in prior.limbs]
    ['l_shoulder', 'r_shoulder', 'l_hip', 'r_hip']
    """
    path = BUNDLED_PATH if path is None else Path(path)
    doc = read_json(path, what="pose prior", max_bytes=MAX_FILE_BYTES)
    return pose_prior_from_dict(doc, source=str(path))


@functools.lru_cache(maxsize=1)
def default_pose_prior() -> PosePrior:
    """The bundled prior, read once (it is an immutable value)."""
    return load_pose_prior()


def pose_prior_for(puppet: Puppet, prior=True):
    """The prior a solve of ``puppet`` uses: ``True`` gives the bundled prior when the puppet has its limbs
    and None (logged) when it does not; ``False`` or None gives None; a :class:`PosePrior` is returned after
    :meth:`PosePrior.check_puppet` (ValueError when it does not fit: it was asked for by name)."""
    if prior is None or prior is False:
        return None
    if prior is True:
        bundled = default_pose_prior()
        if bundled.matches(puppet):
            return bundled
        log.debug("puppet %r lacks the limbs of the bundled pose prior: ranking without it", puppet.name)
        return None
    if not isinstance(prior, PosePrior):
        raise ValueError(f"pose_prior must be True, False or a PosePrior, got {type(prior).__name__}")
    prior.check_puppet(puppet)
    return prior
