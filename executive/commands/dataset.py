"""``pgs dataset``: build (or resume) a training / test data set for the PGS network.

Random settled library scenes, noisy captures of the overhead depth sensor, dense grasp and suction
labels from the object meshes, instance masks and object centres (``perception.pgsnet.builder``), in
the sample format of ``perception.pgsnet.dataset``; split into ``train/`` and ``test/`` by seed, with
``manifest.json``.
"""

from __future__ import annotations

from pathlib import Path

from executive.commands.common import UsageError, add_common, config_from_args


def cmd_dataset(args) -> int:
    from perception.pgsnet.builder import DatasetError, build_dataset

    cfg = config_from_args(args)
    if args.scenes < 1:
        raise UsageError(f"--scenes: must be at least 1, got {args.scenes}")
    if args.workers < 1:
        raise UsageError(f"--workers: must be at least 1, got {args.workers}")
    objects = None
    if args.objects is not None:
        if len(args.objects) not in (1, 2):
            raise UsageError(f"--objects: give N or MIN MAX, got {len(args.objects)} values")
        lo, hi = (args.objects[0], args.objects[0]) if len(args.objects) == 1 else tuple(args.objects)
        if not 1 <= lo <= hi <= 60:
            raise UsageError(f"--objects: needs 1 <= MIN <= MAX <= 60, got {lo} {hi}")
        objects = (lo, hi)
    try:
        manifest = build_dataset(cfg, args.out, args.scenes, seed=args.seed, workers=args.workers, objects=objects,
                                 progress=not args.quiet)
    except DatasetError as e:
        raise UsageError(str(e)) from None
    c = manifest["counts"]
    scenes = manifest["scenes"]
    g = sum(e.get("grasp_positive", 0) for e in scenes)
    s = sum(e.get("suction_positive", 0) for e in scenes)
    print(f"{args.out}: {c['train']} train + {c['test']} test scenes (seed {args.seed}, objects "
          f"{manifest['dataset']['objects'][0]}-{manifest['dataset']['objects'][1]}, config {manifest['config_hash']}); "
          f"{g} grasp-positive and {s} suction-positive points; manifest {Path(args.out) / 'manifest.json'}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("dataset", help="build a PGS-network data set (scenes, captures, dense labels)",
                       description=__doc__.splitlines()[0])
    add_common(p, out=True, out_required=True)
    p.add_argument("--scenes", type=int, required=True, help="number of scenes (a larger N extends an existing set)")
    p.add_argument("--workers", type=int, default=1, help="processes building scenes in parallel (default 1)")
    p.add_argument("--objects", type=int, nargs="+", default=None, metavar="N",
                   help="objects per scene: N, or MIN MAX drawn uniformly (default: network.dataset.objects)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_dataset)
