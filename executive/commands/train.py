"""``pgs train prehensile|segmentation``: train one of the PGS models on a data set.

Wraps ``perception.pgsnet.train``: a progress bar, checkpoints every ``checkpoint_every`` steps and
each epoch (a second call with the same ``--out`` resumes), ``metrics_<kind>.csv``, ``loss_<kind>.png``
and the model ``<kind>.pt`` that ``--scorer learned --model DIR`` and ``pgs eval --model DIR`` load.
``--data`` is a directory built by ``pgs dataset`` (its ``train/`` split is used) or any directory of
``.npz`` samples. ``--init FILE`` starts from a trained model's weights instead of random ones
(``--init shipped``: the shipped weights), to fine-tune on one's own scenes; a checkpoint in ``--out``
still wins, so an interrupted fine-tuning resumes. ``--only suction_head`` trains that part alone
(the backbone and the grasp head, and so the grasps, stay exactly as they were).
"""

from __future__ import annotations

from pathlib import Path

from executive.commands.common import UsageError, add_common, config_from_args

KINDS = ("prehensile", "segmentation")


def training_files_dir(data: Path) -> Path:
    """The directory whose samples train a model: ``DATA/train`` of a built data set, else ``DATA``."""
    if not data.is_dir():
        raise UsageError(f"--data: {data} is not a directory (build one with pgs dataset)")
    if (data / "manifest.json").exists():
        train = data / "train"
        if not any(train.glob("*.npz")):
            raise UsageError(f"--data: {data} has no training scenes in train/ (its scenes are all in test/; build more)")
        return train
    if not any(data.rglob("*.npz")):
        raise UsageError(f"--data: {data} holds no .npz samples (build a data set with pgs dataset)")
    return data


def cmd_train(args) -> int:
    from perception.pgsnet.dataset import SampleFormatError
    from perception.pgsnet.train import TrainingError, train_prehensile, train_segmentation

    cfg = config_from_args(args)
    if args.kind not in KINDS:
        raise UsageError(f"model {args.kind!r} is not valid (valid: {', '.join(KINDS)})")
    if args.iterations is not None and args.iterations < 1:
        raise UsageError(f"--iterations: must be at least 1, got {args.iterations}")
    if args.device is not None and args.device not in ("cpu", "cuda"):
        raise UsageError(f"--device: {args.device!r} is not valid (valid: cpu, cuda)")
    data = training_files_dir(args.data)
    init = args.init
    if init == "shipped":
        from perception.pgsnet.scorer import SHIPPED_WEIGHTS

        init = Path(SHIPPED_WEIGHTS) / f"{args.kind}.pt"
    fn = train_prehensile if args.kind == "prehensile" else train_segmentation
    try:
        summary = fn(data, args.out, cfg, device=args.device, seed=args.seed, progress=not args.quiet,
                     iterations=args.iterations, init=init, only=[x for x in (args.only or "").split(",") if x] or None)
    except (TrainingError, SampleFormatError) as e:
        raise UsageError(str(e)) from None
    val = summary.get("val", {})
    val_s = f", validation loss {val['total']:.4f}" if "total" in val else ""
    print(f"{args.kind}: {summary['iterations']} iterations, {summary['epochs']} epochs on {summary['train_files']} scenes "
          f"({summary['val_files']} for validation){val_s}; model {Path(args.out) / (args.kind + '.pt')}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("train", help="train the PGS prehensile or segmentation model", description=__doc__.splitlines()[0])
    p.add_argument("kind", metavar="MODEL", help=f"one of {', '.join(KINDS)}")
    add_common(p, out=True, out_required=True)
    p.add_argument("--data", type=Path, required=True, help="data set directory (pgs dataset) or a directory of .npz samples")
    p.add_argument("--device", default=None, help="cpu | cuda (default: network.device)")
    p.add_argument("--iterations", type=int, default=None, help="optimizer steps in all (default: the config's)")
    p.add_argument("--init", default=None, metavar="FILE",
                   help="start from this model file's weights (shipped: the shipped weights); default random")
    p.add_argument("--only", default=None, metavar="PARTS",
                   help="train only these comma-separated parts and keep the rest (prehensile: backbone, grasp_head, suction_head)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)
