"""``pgs eval``: the learned PGS models vs the analytic baselines on a data set's test split.

Writes ``metrics.json`` (and ``table.txt``) under ``--out`` and prints one table: grasp AP / AP0.8 /
AP0.4 (GraspNet-1Billion), suction AP (SuctionNet-1Billion), segmentation overlap P / R / F (UOIS),
for the learned models (default: the shipped weights) and the analytic methods on the same scenes.
The figures are on our synthetic data (``perception.pgsnet.evaluate``).
"""

from __future__ import annotations

from pathlib import Path

from executive.commands.common import UsageError, add_common, config_from_args


def cmd_eval(args) -> int:
    from perception.pgsnet.builder import SPLITS, DatasetError
    from perception.pgsnet.dataset import SampleFormatError
    from perception.pgsnet.evaluate import evaluate, format_table, write_metrics
    from perception.pgsnet.scorer import ModelLoadError

    cfg = config_from_args(args)
    if not args.data.is_dir():
        raise UsageError(f"--data: {args.data} is not a directory (build one with pgs dataset)")
    if args.split not in SPLITS:
        raise UsageError(f"--split: {args.split!r} is not valid (valid: {', '.join(SPLITS)})")
    if args.scenes is not None and args.scenes < 1:
        raise UsageError(f"--scenes: must be at least 1, got {args.scenes}")
    if args.model is not None and not args.model.is_dir():
        raise UsageError(f"--model: {args.model} is not a directory (it holds prehensile.pt and segmentation.pt)")
    try:
        result = evaluate(cfg, args.data, args.model, split=args.split, max_scenes=args.scenes, progress=not args.quiet,
                          device=args.device)
    except (DatasetError, SampleFormatError, ModelLoadError) as e:
        raise UsageError(str(e)) from None
    path = write_metrics(result, args.out)
    print(format_table(result))
    print(f"wrote {path}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("eval", help="evaluate the learned models against the analytic baselines",
                       description=__doc__.splitlines()[0])
    add_common(p, out=True, out_required=True)
    p.add_argument("--data", type=Path, required=True, help="a data set directory built by pgs dataset")
    p.add_argument("--model", type=Path, default=None, help="model directory (default: the shipped weights)")
    p.add_argument("--split", default="test", help="train | test (default test)")
    p.add_argument("--scenes", type=int, default=None, help="evaluate only the first N scenes of the split")
    p.add_argument("--device", default=None, help="cpu | cuda (default: network.device)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_eval)
