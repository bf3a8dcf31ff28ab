"""``puppetcam bench ...``: benchmarks that print a table and write JSON."""

from __future__ import annotations

import argparse

from ..bench.report import write_json
from ..model.puppet import default_puppet_path, load_puppet
from .plugins import BENCHMARKS, register_plugins


def register(sub):
    parser = sub.add_parser(
        "bench", help="measure speed and accuracy (prints a table, writes JSON)",
        description="Benchmarks. Quote their figures as medians and ratios from one run: the machines are "
                    "shared and absolute times vary from run to run.")
    kinds = parser.add_subparsers(dest="bench", metavar="BENCH", required=True)
    parser.set_defaults(compiles=True)

    p = kinds.add_parser(
        "solver", help="pose solver on seeded synthetic problems",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Runs puppetcam's cold and warm solves, the paper's plain method from a neutral pose, "
                    "scipy's least_squares(method='lm') with finite differences, and a fit started at the "
                    "truth (the noise floor), all on the same seeded problems: random poses within the joint "
                    "limits seen by cameras at random azimuths and elevations. Success means a mean 3D joint "
                    "error under 1% of the figure's height.")
    p.add_argument("--json", metavar="FILE", help="write the full report as JSON here")
    p.add_argument("--problems", "-n", type=int, default=500, help="number of problems")
    p.add_argument("--seed", type=int, default=0, help="random seed of the problem set")
    p.add_argument("--cameras", type=int, default=2, help="cameras per problem (1 gives ranked hypotheses)")
    p.add_argument("--noise-px", type=float, default=0.5, help="Gaussian pixel noise (standard deviation)")
    p.add_argument("--missing", type=float, default=0.0, help="fraction of markers dropped at random")
    p.add_argument("--no-scipy", action="store_true", help="skip the (slow) scipy baselines")
    p.add_argument("--puppet", metavar="FILE", default=None, help="puppet definition (default: the bundled mannequin)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_solver)

    p = kinds.add_parser(
        "single", help="one camera, one shot: how often the right configuration is ranked first / offered",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="One camera at a random azimuth, 640x480, 0.5 px noise, poses from the held-out real-motion "
                    "clips (kick, punch, walk, bundled with puppetcam) and, beside them, uniform random poses "
                    "within the limits; each solved with and without the pose prior learned from real motion. "
                    "Right: every marker within 5% of the figure's height of the truth in the pelvis frame. "
                    "See puppetcam/bench/single.py.")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON here")
    p.add_argument("--problems", "-n", type=int, default=200, help="problems per population")
    p.add_argument("--seed", type=int, default=0, help="random seed of the problem set")
    p.add_argument("--noise-px", type=float, default=0.5, help="Gaussian pixel noise (standard deviation)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_single)

    p = kinds.add_parser(
        "capture", help="decoding two videos in lockstep, capture-thread overhead, session writing",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Writes two webcam-like 640x480 test videos, then measures (best of --repeats runs) a bare "
                    "decode loop, MultiCapture in lockstep with and without a capture thread per camera, the "
                    "thread's own overhead per frame-set, and writing a two-camera session.")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON here")
    p.add_argument("--frames", type=int, default=300, help="frames per test video")
    p.add_argument("--codec", default="MJPG", choices=["MJPG", "FFV1"], help="codec of the test videos")
    p.add_argument("--repeats", type=int, default=3, help="runs per measurement (the best is kept)")
    p.set_defaults(func=_capture)

    p = kinds.add_parser(
        "detect", help="marker detector on seeded synthetic renders (speed, centroid error, recall)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Renders seeded scenes (random poses and cameras, cluttered rooms with marker-coloured "
                    "distractors, an animator's hand, webcam noise, blur, exposure and white-balance shifts, "
                    "JPEG) at 640x480 and 1280x720 and runs the detector single-threaded with predicted "
                    "positions (truth + 2 px noise) and a 30 px region of interest around them; whole-frame "
                    "times are shown too. See puppetcam/bench/detect.py for the definitions.")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON here")
    p.add_argument("--frames", type=int, default=60, help="frames per image size")
    p.add_argument("--seed", type=int, default=0, help="random seed of the scenes")
    p.add_argument("--puppet", metavar="FILE", default=None, help="puppet definition (default: the bundled mannequin)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_detect)

    p = kinds.add_parser(
        "replay", help="end-to-end replay of a bundled session: speed, memory, error against ground truth",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Replays a sample session from sample_videos/ (decode, detect, solve, a key every frame) and "
                    "compares every solved frame with the session's ground truth. See puppetcam/bench/replay.py.")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON here")
    p.add_argument("--sample", default="walk", help="bundled session name (or a session folder with truth.json)")
    p.add_argument("--puppet", metavar="FILE", default=None, help="puppet definition (default: the bundled mannequin)")
    p.set_defaults(func=_replay)

    p = kinds.add_parser(
        "robust", help="the tracking pipeline on stress scenarios (recall, wrong joints, frames solved, pose error)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Renders seeded stress scenarios with ground truth (another puppet's thick rods over the "
                    "markers, markers of 3-40 px, top and side light with shadows, independent random poses, "
                    "real motion at 5/10/30 fps, torso markers hidden from all but one or two cameras, hands over "
                    "markers, motion blur, drifting white balance and exposure, JPEG 60, 1280x720, 1-4 cameras) "
                    "and runs the tracker on each as replay does: calibrated intrinsics, the rig estimated on the "
                    "way, each camera's colours learned from its first frame. Prints one row per scenario and the "
                    "pooled figures; one-camera scenarios are reported apart. See puppetcam/bench/robust.py.")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON here")
    p.add_argument("--frames", type=int, default=60, help="frame-sets per scenario")
    p.add_argument("--seed", type=int, default=0, help="shifts every scenario's seed")
    p.add_argument("--scenario", action="append", metavar="NAME",
                   help="run only this scenario (repeatable); default: all")
    p.add_argument("--puppet", metavar="FILE", default=None, help="puppet definition (default: the bundled mannequin)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_robust)

    p = kinds.add_parser(
        "shots", help="one camera, several shots of a held pose: accuracy, speed, the held-pose check",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Seeded synthetic shot sets (docs/shots.md): one camera moved around a held pose (2 shots "
                    "20, 45 and 90 degrees apart, 3 shots 45 apart) and a turntable (the figure turned, the "
                    "camera fixed), 640x480, f = 600 px. Per geometry: the right pose first time (every marker "
                    "within 5% of the height), the median error, the solve time alone and with the held-pose "
                    "check, the share of sets where a limb moved by 5% and 10% of the height between two shots "
                    "is caught by name, and false alarms on held poses. The check's thresholds were tuned on "
                    "seeds 0-149: the default seeds start at 1000. See puppetcam/bench/shots.py.")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON here")
    p.add_argument("--problems", "-n", type=int, default=200, help="shot sets per geometry")
    p.add_argument("--seed", type=int, default=1000, help="first seed of the shot sets")
    p.add_argument("--noise-px", type=float, default=0.5, help="Gaussian pixel noise (standard deviation)")
    p.add_argument("--rendered", type=int, default=40,
                   help="orbit shot sets per row drawn as images and detected (0: none)")
    p.add_argument("--puppet", metavar="FILE", default=None, help="puppet definition (default: the bundled mannequin)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_shots)

    p = kinds.add_parser(
        "stream", help="the live pose stream into the Blender add-on: publisher cost, latency, drops, poses/s",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Streams the 'walk' sample's solved frames from a publisher in this process to the Blender "
                    "add-on running in real Blender (bpy, Blender as a Python module, in a subprocess: python3 -m venv "
                    ".venv-blender && .venv-blender/bin/pip install -e '.[blender]'), first at --rate poses/s for --seconds, then at --fast-rate for "
                    "--fast-seconds. Prints the publisher's cost per frame, the latency from a solved frame to "
                    "its pose applied in bpy, drops, and the poses per second delivered and applied. See "
                    "puppetcam/bench/stream.py.")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON here")
    p.add_argument("--seconds", type=float, default=10.0, help="length of the paced phase")
    p.add_argument("--rate", type=float, default=60.0, help="poses per second of the paced phase")
    p.add_argument("--fast-seconds", type=float, default=3.0, help="length of the fast phase")
    p.add_argument("--fast-rate", type=float, default=500.0, help="poses per second of the fast phase")
    p.add_argument("--python", default=None,
                   help="the Python with bpy (default: $PUPPETCAM_BPY_PYTHON, the checkout's .venv-blender, or this one)")
    p.set_defaults(func=_stream)

    p = kinds.add_parser(
        "selfcal", help="measuring the puppet and the cameras from the puppet itself (bundle adjustment)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Seeded synthetic sessions of held poses of random puppets (bones +-20 %, markers off-centre, "
                    "50-85 degree cameras, 0.5 px noise): 2 cameras, and 1 camera with 3 shots per pose, 10, 20 and "
                    "30 frame-sets, calibrated from the mannequin and the 60 degree guess. Bone, marker offset, "
                    "focal and rig errors, the time, and a replay of held-out poses with the measured, the true "
                    "and the template puppet. See puppetcam/bench/selfcal.py.")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON here")
    p.add_argument("--puppets", "-n", type=int, default=5, help="random puppets per row")
    p.add_argument("--seed", type=int, default=2000, help="first seed (developed on 1-6; 1000-1004 seen once)")
    p.add_argument("--no-replay", action="store_true", help="skip the replay of held-out poses")
    p.add_argument("--rendered", action="store_true",
                   help="draw every frame-set as images and detect the markers (hidden ones missing, the detector's "
                        "errors) instead of Gaussian noise on every marker; slower")
    p.add_argument("--renderer", choices=("drawn", "blender"), default="drawn",
                   help="who draws the images with --rendered (blender implies it): our rasteriser, or Blender's "
                        "Cycles path tracer, which the detector was not developed beside (needs a Python with bpy: "
                        ".venv-blender or $PUPPETCAM_BPY_PYTHON; 1-2 s an image)")
    p.add_argument("--rows", metavar="C:S:N,...", type=_selfcal_rows, default=None,
                   help="the rows to run, each cameras:shots:frame-sets (default: 2:1:10,2:1:20,2:1:30,1:3:10,"
                        "1:3:20,1:3:30)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_selfcal)

    p = kinds.add_parser(
        "batch", help="a batch of takes sequential, on local processes and on Dask; simulated scaling",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Copies the bundled sessions (keyframes and walk in turn) into --takes takes in a temporary "
                    "folder and replays them as 'puppetcam batch' does: in this process, on --jobs local worker "
                    "processes and on a Dask LocalCluster of --jobs workers. Each of the two has --rounds rounds of "
                    "its own, each beside a sequential one (the first cold, reported apart), the processes first, "
                    "then the cluster, up only for its rounds. Prints each executor's time and its speed-up over "
                    "the sequential rounds beside it (the median of the rounds' ratios), Dask's per-task "
                    "overhead, and a simulated scaling table for "
                    "1-64 workers from the measured take costs (list scheduling: docs/batch.md); then one take (the "
                    "walk sample) replayed with --workers 1 and --jobs threads, interleaved, with the check that "
                    "both give the same result to the last bit. See puppetcam/bench/batch.py.")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON here")
    p.add_argument("--takes", type=int, default=8, help="takes in the batch")
    p.add_argument("--jobs", type=int, default=2, help="worker processes of the parallel executors")
    p.add_argument("--rounds", type=int, default=3, help="rounds of every executor (the first is cold)")
    p.add_argument("--no-dask", action="store_true", help="leave Dask out (it is not installed)")
    p.add_argument("--within-rounds", type=int, default=5, metavar="N",
                   help="rounds of the within-one-take part (the walk sample replayed with --workers 1 and --jobs, "
                        "interleaved); 0 leaves it out")
    p.add_argument("--quiet", action="store_true", help="no line per round")
    p.set_defaults(func=_batch)

    register_plugins(kinds, BENCHMARKS)  # installed packages' benchmarks: the app adds `bench app`


def _batch(args):
    from ..bench import batch as bench

    if not 1 <= args.takes <= 1000:
        raise ValueError(f"--takes must be from 1 to 1000, got {args.takes}")
    if args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    if args.rounds < 2:
        raise ValueError(f"--rounds must be at least 2 (the first is cold), got {args.rounds}")
    if args.within_rounds < 0:
        raise ValueError(f"--within-rounds must be 0 or more, got {args.within_rounds}")
    report = bench.run(takes=args.takes, jobs=args.jobs, rounds=args.rounds, dask=not args.no_dask,
                       progress=not args.quiet, within_rounds=args.within_rounds)
    return show_report(bench, report, args.json)


def _replay(args):
    from pathlib import Path

    from ..bench import replay as bench
    from ..data import sample_session

    session = Path(args.sample) if Path(args.sample).is_dir() else sample_session(args.sample)
    if not (session / "truth.json").is_file():
        raise FileNotFoundError(f"{session}: no session with ground truth (truth.json) there")
    report = bench.run(load_puppet(args.puppet or default_puppet_path()), session)
    return show_report(bench, report, args.json)


def _robust(args):
    from ..bench import robust as bench

    if args.frames < 2:
        raise ValueError(f"--frames must be at least 2, got {args.frames}")
    puppet = load_puppet(args.puppet or default_puppet_path())
    report = bench.run(puppet, frames=args.frames, seed=args.seed, scenarios=args.scenario, progress=not args.quiet)
    return show_report(bench, report, args.json)


def _detect(args):
    from ..bench import detect as bench

    if args.frames < 1:
        raise ValueError(f"--frames must be at least 1, got {args.frames}")
    puppet = load_puppet(args.puppet or default_puppet_path())
    report, extra = bench.run(puppet, bench.DetectBenchConfig(frames=args.frames, seed=args.seed),
                              progress=not args.quiet)
    print(bench.format_table(report, extra))
    if args.json:
        write_json(report, args.json)
        print(f"wrote {args.json}")
    return 0


def _solver(args):
    from ..bench import solver as bench

    if args.problems < 1:
        raise ValueError(f"--problems must be at least 1, got {args.problems}")
    if args.cameras < 1:
        raise ValueError(f"--cameras must be at least 1, got {args.cameras}")
    if not 0.0 <= args.missing < 1.0:
        raise ValueError(f"--missing must be in [0, 1), got {args.missing}")
    puppet = load_puppet(args.puppet or default_puppet_path())
    config = bench.BenchConfig(problems=args.problems, seed=args.seed, cameras=args.cameras,
                               noise_px=args.noise_px, missing=args.missing, scipy=not args.no_scipy)
    report = bench.run(puppet, config, progress=not args.quiet)
    return show_report(bench, report, args.json)


def _single(args):
    from ..bench import single as bench
    from ..model.puppet import default_puppet

    if args.problems < 1:
        raise ValueError(f"--problems must be at least 1, got {args.problems}")
    if not args.noise_px >= 0:
        raise ValueError(f"--noise-px must be >= 0, got {args.noise_px}")
    # the prior and the held-out clips are for the bundled puppet's limbs: no --puppet here
    report = bench.run(default_puppet(), problems=args.problems, seed=args.seed, noise_px=args.noise_px,
                       progress=not args.quiet)
    return show_report(bench, report, args.json)


def _shots(args):
    from ..bench import shots as bench

    if args.problems < 1:
        raise ValueError(f"--problems must be at least 1, got {args.problems}")
    if not args.noise_px > 0:
        raise ValueError(f"--noise-px must be positive, got {args.noise_px}")
    puppet = load_puppet(args.puppet or default_puppet_path())
    if args.rendered < 0:
        raise ValueError(f"--rendered must be 0 or more, got {args.rendered}")
    report = bench.run(puppet, bench.ShotsBenchConfig(problems=args.problems, seed=args.seed, noise_px=args.noise_px,
                                                      rendered=args.rendered), progress=not args.quiet)
    return show_report(bench, report, args.json)


def _selfcal_rows(text):
    """'2:1:20,1:3:20' as ((2, 1, 20), (1, 3, 20)); argparse reports the ValueError as a bad --rows."""
    rows = []
    for item in text.split(","):
        try:
            cameras, shots, sets = (int(v) for v in item.split(":"))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{item!r} is not cameras:shots:frame-sets, e.g. 2:1:20") from None
        if cameras < 1 or shots < 1 or sets < 1:
            raise argparse.ArgumentTypeError(f"{item!r}: cameras, shots and frame-sets must be at least 1")
        rows.append((cameras, shots, sets))
    return tuple(rows)


def _selfcal(args):
    from ..bench import selfcal as bench
    from ..model.puppet import default_puppet

    if args.puppets < 1:
        raise ValueError(f"--puppets must be at least 1, got {args.puppets}")
    config = bench.SelfcalBenchConfig(puppets=args.puppets, seed=args.seed, replay=not args.no_replay,
                                      rendered=args.rendered or args.renderer == "blender", renderer=args.renderer)
    report = bench.run(default_puppet(), config, progress=not args.quiet, rows=args.rows or bench.ROWS)
    return show_report(bench, report, args.json)


def _capture(args):
    from ..bench import capture as bench

    if args.frames < 10:
        raise ValueError(f"--frames must be at least 10, got {args.frames}")
    if args.repeats < 1:
        raise ValueError(f"--repeats must be at least 1, got {args.repeats}")
    report = bench.run(bench.CaptureBenchConfig(frames=args.frames, codec=args.codec, repeats=args.repeats))
    return show_report(bench, report, args.json)


def _stream(args):
    from ..bench import stream as bench

    if not (args.seconds > 0 and args.fast_seconds > 0 and 1 <= args.rate <= 1000 and 1 <= args.fast_rate <= 5000):
        raise ValueError("--seconds and --fast-seconds must be positive, --rate in [1, 1000], --fast-rate in [1, 5000]")
    report = bench.run(load_puppet(default_puppet_path()), seconds=args.seconds, rate_hz=args.rate,
                       fast_seconds=args.fast_seconds, fast_rate_hz=args.fast_rate, python=args.python)
    return show_report(bench, report, args.json)


def show_report(bench, report, json_path):
    """Every benchmark ends the same way: its table on stdout, its report as JSON when asked."""
    print(bench.format_table(report))
    if json_path:
        write_json(report, json_path)
        print(f"wrote {json_path}")
    return 0
