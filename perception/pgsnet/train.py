"""Training loops of the two PGS models, for ``pgs train prehensile|segmentation --data DIR --out DIR``.

Both run Adam with the learning rate divided by ``lr_decay`` when the validation loss (the training
loss without a validation split) stops improving for ``plateau_patience`` epochs, for ``iterations``
optimizer steps. Files written under ``out_dir``:

- ``checkpoint_<kind>.pt``: model, optimizer, scheduler, step, epoch, RNG states (every
  ``checkpoint_every`` steps and each epoch); a later call with the same ``out_dir`` resumes from it.
  Without a checkpoint, ``init`` (a ``<kind>.pt`` model file, e.g. the shipped weights) gives the
  starting weights instead of a random initialization: fine-tuning, with a fresh optimizer and
  step count. ``only`` trains some top-level modules (e.g. the suction head) and keeps the rest.
- ``metrics_<kind>.csv``: one row per epoch (step, lr, each loss term on train and validation, time).
- ``loss_<kind>.png``: the loss curves.
- ``<kind>.pt``: the trained model (weights + the network config that shapes it), what
  :func:`perception.pgsnet.scorer.load_models` reads.

Data: ``data_dir`` holds ``*.npz`` samples (:mod:`perception.pgsnet.dataset`), split into training
and validation by a hash of the file names.
"""

from __future__ import annotations

import csv
import dataclasses
import pickle
import random
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

from executive.config import NetworkConfig, PgsConfig, build, to_dict

from .bins import PrehensileCoding
from .dataset import (PrehensileDataset, SegmentationDataset, collate_prehensile, list_samples, split_files)
from .losses import prehensile_loss, segmentation_loss
from .prehensile import PrehensileNet
from .unet import SegmentationUNet

MODEL_FORMAT = 1
KINDS = ("prehensile", "segmentation")


class TrainingError(RuntimeError):
    """Training cannot start (bad device, no data); the message is one line."""


def network_config(cfg) -> NetworkConfig:
    """The network section of a PgsConfig, or the NetworkConfig itself."""
    if isinstance(cfg, PgsConfig):
        return cfg.network
    if isinstance(cfg, NetworkConfig):
        return cfg
    raise TypeError(f"expected PgsConfig or NetworkConfig, got {type(cfg).__name__}")


def resolve_device(device: str | None, ncfg: NetworkConfig) -> torch.device:
    name = device or ncfg.device
    if name not in ("cpu", "cuda"):
        raise TrainingError(f"device {name!r} is not valid (valid: cpu, cuda)")
    if name == "cuda" and not torch.cuda.is_available():
        raise TrainingError("device cuda: this torch build sees no CUDA device (valid here: cpu)")
    return torch.device(name)


def seed_everything(seed: int) -> None:
    """Seed torch's and Python's generators (numpy randomness is passed as explicit Generators)."""
    random.seed(seed)
    torch.manual_seed(seed)
    if torch.cuda.is_available():
        torch.cuda.manual_seed_all(seed)


# ------------------------------------------------------------------------------------------------
# Models on disk
# ------------------------------------------------------------------------------------------------
def build_model(kind: str, ncfg: NetworkConfig) -> torch.nn.Module:
    if kind == "prehensile":
        return PrehensileNet(ncfg.prehensile, PrehensileCoding.from_config(ncfg.bins))
    if kind == "segmentation":
        return SegmentationUNet(ncfg.segmentation)
    raise ValueError(f"unknown model kind {kind!r} (valid: {', '.join(KINDS)})")


def save_model(path: str | Path, kind: str, model: torch.nn.Module, ncfg: NetworkConfig, info: dict | None = None) -> Path:
    """Weights + the network config that shapes them (+ free-form ``info``: data, seed, metrics)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu() for k, v in model.state_dict().items()}
    torch.save({"format": MODEL_FORMAT, "kind": kind, "network": to_dict(ncfg), "state_dict": state,
                "info": info or {}}, path)
    return path


def _with_defaults(stored: dict) -> dict:
    """A stored network config with the sections and keys it predates taken from the shipped defaults
    (a model trained before a setting existed still loads; its own values always win)."""
    from executive.config import _merge, load_config

    return _merge(to_dict(load_config().network), stored)


def read_model_file(path: str | Path) -> dict:
    """The stored dict of a file written by :func:`save_model` (``format``, ``kind``, ``network``,
    ``state_dict``, ``info``); ``ValueError`` (one line) for anything else."""
    try:
        blob = torch.load(Path(path), map_location="cpu", weights_only=True)
    except (OSError, RuntimeError, pickle.UnpicklingError, EOFError) as e:
        raise ValueError(f"{path}: not a PGS model file ({type(e).__name__})") from None
    if not isinstance(blob, dict) or blob.get("format") != MODEL_FORMAT or blob.get("kind") not in KINDS:
        got = (blob.get("format"), blob.get("kind")) if isinstance(blob, dict) else (None, None)
        raise ValueError(f"{path}: not a PGS model file (format {got[0]}, kind {got[1]})")
    return blob


def load_model(path: str | Path, device: str | torch.device = "cpu") -> tuple[torch.nn.Module, NetworkConfig, dict]:
    """(model in eval mode, its NetworkConfig, info) of a file written by :func:`save_model`."""
    blob = read_model_file(path)
    ncfg = build(NetworkConfig, _with_defaults(blob["network"]), "network")
    model = build_model(blob["kind"], ncfg)
    model.load_state_dict(blob["state_dict"])
    return model.to(device).eval(), ncfg, blob.get("info", {})


# ------------------------------------------------------------------------------------------------
# The loop
# ------------------------------------------------------------------------------------------------
def _to_device(batch, kind: str, device: torch.device):
    if kind == "prehensile":
        plan, targets = batch
        return plan.to(device), {h: {k: v.to(device) for k, v in t.items()} for h, t in targets.items()}
    inputs = {k: v.to(device) for k, v in batch.items()}
    return inputs["input"], inputs


def _loss(kind: str, model, x, targets, loss_cfg) -> dict[str, torch.Tensor]:
    out = model(x)
    return prehensile_loss(out, targets, loss_cfg) if kind == "prehensile" else segmentation_loss(out, targets, loss_cfg)


@torch.no_grad()
def evaluate_loss(kind: str, model, loader, loss_cfg, device) -> dict[str, float]:
    """Mean loss terms over a loader, the model in eval mode."""
    model.eval()
    sums: dict[str, float] = {}
    n = 0
    for batch in loader:
        x, t = _to_device(batch, kind, device)
        terms = _loss(kind, model, x, t, loss_cfg)
        for k, v in terms.items():
            sums[k] = sums.get(k, 0.0) + float(v)
        n += 1
    model.train()
    return {k: v / max(n, 1) for k, v in sums.items()}


def plot_losses(csv_path: Path, png_path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    step = [int(r["step"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    for key in rows[0]:
        if key.endswith("total") and (key.startswith("train_") or key.startswith("val_")):
            vals = [float(r[key]) if r[key] not in ("", "nan") else np.nan for r in rows]
            ax.plot(step, vals, marker="o", ms=3, label=key)
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss")
    ax.set_yscale("log")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(png_path, dpi=100)
    plt.close(fig)


def trainable_modules(model: torch.nn.Module, kind: str, only: Sequence[str] | None) -> list[str]:
    """The top-level modules of ``model`` that train: all, or those named in ``only``
    (:class:`TrainingError`, one line, for a name the model does not have)."""
    names = [n for n, _ in model.named_children()]
    if not only:
        return names
    bad = [n for n in only if n not in names]
    if bad:
        raise TrainingError(f"--only: {bad[0]!r} is not a part of the {kind} model (valid: {', '.join(names)})")
    return list(only)


def fit(kind: str, model: torch.nn.Module, train_ds, val_ds, collate, tcfg, loss_cfg, out_dir: Path,
        device: torch.device, seed: int, progress: bool = True, ncfg: NetworkConfig | None = None,
        info: dict | None = None, only: Sequence[str] | None = None) -> dict:
    """Train ``model`` for ``tcfg.iterations`` steps (resuming from ``out_dir``'s checkpoint); returns a
    summary. With ``only`` (top-level module names, e.g. ``suction_head``) the other modules stay as
    they are: no gradient, and their normalization layers keep their statistics (eval mode)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    ckpt_path = out_dir / f"checkpoint_{kind}.pt"
    csv_path = out_dir / f"metrics_{kind}.csv"
    live = set(trainable_modules(model, kind, only))
    frozen = [m for n, m in model.named_children() if n not in live]
    for m in frozen:
        m.requires_grad_(False)

    def train_mode():
        model.train()
        for m in frozen:
            m.eval()

    model.to(device)
    train_mode()
    opt = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=tcfg.lr, weight_decay=tcfg.weight_decay)
    sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt, mode="min", factor=tcfg.lr_decay,
                                                       patience=tcfg.plateau_patience, min_lr=tcfg.min_lr)
    step, epoch = 0, 0
    if ckpt_path.exists():
        ck = torch.load(ckpt_path, map_location="cpu", weights_only=False)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        sched.load_state_dict(ck["scheduler"])
        step, epoch = ck["step"], ck["epoch"]
        torch.set_rng_state(ck["torch_rng"])
        random.setstate(ck["py_rng"])

    def save_checkpoint():
        tmp = ckpt_path.with_suffix(".tmp")
        torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                    "step": step, "epoch": epoch, "torch_rng": torch.get_rng_state(), "py_rng": random.getstate()}, tmp)
        tmp.replace(ckpt_path)

    def loader(ds, shuffle: bool, ep: int):
        g = torch.Generator()
        g.manual_seed(seed * 100003 + ep)
        return DataLoader(ds, batch_size=tcfg.batch_size, shuffle=shuffle, num_workers=tcfg.num_workers,
                          collate_fn=collate, generator=g, drop_last=shuffle and len(ds) > tcfg.batch_size,
                          pin_memory=device.type == "cuda")

    try:
        from tqdm import tqdm
        bar = tqdm(total=tcfg.iterations, initial=step, desc=f"train {kind}", disable=not progress, dynamic_ncols=True)
    except ImportError:  # pragma: no cover - tqdm is a dependency
        bar = None
    t0 = time.perf_counter()
    fields = None
    while step < tcfg.iterations:
        train_ds.epoch = epoch
        sums: dict[str, float] = {}
        n = 0
        for batch in loader(train_ds, True, epoch):
            x, t = _to_device(batch, kind, device)
            terms = _loss(kind, model, x, t, loss_cfg)
            opt.zero_grad(set_to_none=True)
            terms["total"].backward()
            opt.step()
            step += 1
            n += 1
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + float(v.detach())
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f"{float(terms['total'].detach()):.4f}", lr=f"{opt.param_groups[0]['lr']:.1e}")
            if step % tcfg.checkpoint_every == 0:
                save_checkpoint()
            if step >= tcfg.iterations:
                break
        if n == 0:
            raise TrainingError(f"{kind}: the training split yields no batch (valid: at least one sample)")
        epoch += 1
        train_terms = {k: v / max(n, 1) for k, v in sums.items()}
        val_terms = evaluate_loss(kind, model, loader(val_ds, False, 0), loss_cfg, device) if val_ds is not None and len(val_ds) else {}
        train_mode()
        monitor = val_terms.get("total", train_terms.get("total", 0.0))
        sched.step(monitor)
        row = {"epoch": epoch, "step": step, "lr": opt.param_groups[0]["lr"], "time_s": round(time.perf_counter() - t0, 3)}
        row.update({f"train_{k}": v for k, v in train_terms.items()})
        row.update({f"val_{k}": v for k, v in val_terms.items()} or {f"val_{k}": "" for k in train_terms})
        new_file = not csv_path.exists()
        if fields is None:
            if new_file:
                fields = list(row)
            else:  # resuming: keep the existing header
                with open(csv_path) as f:
                    fields = next(csv.reader(f))
        with open(csv_path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
            if new_file:
                w.writeheader()
            w.writerow(row)
        save_checkpoint()
        plot_losses(csv_path, out_dir / f"loss_{kind}.png", f"PGS {kind}")
    if bar is not None:
        bar.close()
    final = evaluate_loss(kind, model, loader(val_ds, False, 0), loss_cfg, device) if val_ds is not None and len(val_ds) else {}
    summary = {"kind": kind, "iterations": step, "epochs": epoch, "seed": seed, "val": final,
               "train_files": len(train_ds), "val_files": len(val_ds) if val_ds is not None else 0}
    if ncfg is not None:
        save_model(out_dir / f"{kind}.pt", kind, model, ncfg, {**(info or {}), **summary})
    return summary


def _datasets(kind: str, data_dir, ncfg: NetworkConfig, tcfg, seed: int):
    files = list_samples(data_dir)
    train_files, val_files = split_files(files, tcfg.val_fraction)
    if kind == "prehensile":
        coding = PrehensileCoding.from_config(ncfg.bins)
        mk = lambda fs, aug: PrehensileDataset(fs, ncfg.prehensile, coding, augment=aug, seed=seed)  # noqa: E731
        return mk(train_files, tcfg.augment), (mk(val_files, False) if val_files else None), collate_prehensile
    mk = lambda fs: SegmentationDataset(fs, ncfg.segmentation)  # noqa: E731
    return mk(train_files), (mk(val_files) if val_files else None), None


def init_weights(model: torch.nn.Module, kind: str, path: str | Path) -> None:
    """Load the weights of the model file ``path`` (:func:`save_model`) into ``model`` of ``kind``;
    :class:`TrainingError` (one line) when the file is not such a model or its tensors do not fit."""
    path = Path(path)
    if not path.is_file():
        raise TrainingError(f"--init: {path} is not a file (valid: a {kind}.pt written by pgs train)")
    try:
        blob = read_model_file(path)
    except ValueError as e:
        raise TrainingError(f"--init: {e}") from None
    if blob["kind"] != kind:
        raise TrainingError(f"--init: {path} is not a {kind} model (kind {blob['kind']!r}; valid: a {kind}.pt written by pgs train)")
    try:
        model.load_state_dict(blob["state_dict"])
    except RuntimeError as e:
        first = str(e).splitlines()[1].strip() if len(str(e).splitlines()) > 1 else str(e)
        raise TrainingError(f"--init: {path} does not fit the configured {kind} network ({first.rstrip('.')})") from None


def _train(kind: str, data_dir, out_dir, cfg, device, seed, progress, iterations, init=None, only=None):
    ncfg = network_config(cfg)
    tcfg = ncfg.train_prehensile if kind == "prehensile" else ncfg.train_segmentation
    if iterations is not None:
        tcfg = dataclasses.replace(tcfg, iterations=int(iterations))
    dev = resolve_device(device, ncfg)
    seed_everything(seed)
    train_ds, val_ds, collate = _datasets(kind, data_dir, ncfg, tcfg, seed)
    model = build_model(kind, ncfg)
    info = {"data": str(data_dir), "device": dev.type}
    if init is not None:
        init_weights(model, kind, init)  # a checkpoint in out_dir, if any, then overrides it (resume)
        info["init"] = str(init)
    if only:
        info["only"] = list(only)
    return fit(kind, model, train_ds, val_ds, collate, tcfg, ncfg.loss, Path(out_dir), dev, seed, progress,
               ncfg, info, only)


def train_prehensile(data_dir, out_dir, cfg, device: str | None = None, seed: int = 0, progress: bool = True,
                     iterations: int | None = None, init: str | Path | None = None,
                     only: Sequence[str] | None = None) -> dict:
    """Train the grasp + suction PointNet++ on ``data_dir``'s samples (from ``init``'s weights, if
    given; only the parts named in ``only``, if given: ``backbone``, ``grasp_head``,
    ``suction_head``); writes ``out_dir/prehensile.pt``."""
    return _train("prehensile", data_dir, out_dir, cfg, device, seed, progress, iterations, init, only)


def train_segmentation(data_dir, out_dir, cfg, device: str | None = None, seed: int = 0, progress: bool = True,
                       iterations: int | None = None, init: str | Path | None = None,
                       only: Sequence[str] | None = None) -> dict:
    """Train the segmentation U-Net on ``data_dir``'s samples (from ``init``'s weights, if given; only
    the top-level parts named in ``only``, if given); writes ``out_dir/segmentation.pt``."""
    return _train("segmentation", data_dir, out_dir, cfg, device, seed, progress, iterations, init, only)
