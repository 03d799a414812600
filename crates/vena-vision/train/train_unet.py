#!/usr/bin/env python3
"""Trains vena's vein segmentation network (a small U-Net) and exports it to ONNX.

One command, deterministic (fixed seeds, deterministic kernels, a fixed thread count):

    nice -n 15 python3 crates/vena-vision/train/train_unet.py ../shared/veins \
        --out crates/vena-vision/data/unet

(`--only 0 --only 1 ...` trains some of the models; two such processes on disjoint models
give the same files, each model's training being independent of the others.)

It trains one model per cross-validation fold (on the other four folds only) and one on all
the pairs, writes `fold0.onnx` .. `fold4.onnx`, `all.onnx`, `manifest.json` (each model's
training images, SHA-256 and mask threshold, fitted on its training pairs) and `train.log`
into `--out`. Never run in CI: `vena target-eval`
scores the committed models, it does not retrain them.

The input is what `vena_vision::unet::prepare` makes in Rust, to the same float: the grey
level (the mean of the colour channels / 255), 2 x 2 box-averaged to 256 x 256, its contrast
normalised locally (`standardise_local`: `unet::local_contrast`). The output is the vein logit
at 256 x 256. The recipe (`Recipe`) was chosen by `tune_fold0.py` on fold 0's training pairs
only, before the fold models were trained (docs/vision.md).
"""

import argparse
import dataclasses
import hashlib
import json
import math
import os
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image

FOLDS = 5
SIDE = 256  # the network's input side, px (the dataset's 512 px images halved)
SEED = 24
THREADS = 1


NORMS = {
    "crop": "standardised over the crop after augmenting",
    "image": "standardised over the whole augmented image",
    "local": "contrast normalised locally (25 px box)",  # LOCAL_RADIUS 12
}


@dataclasses.dataclass(frozen=True)
class Recipe:
    """The training's hyper-parameters. The defaults are the shipped models' recipe, chosen
    by `tune_fold0.py` on fold 0's training pairs only (docs/vision.md, "Why it learnt slowly, and choosing the recipe")."""

    steps: int = 400  # optimiser steps
    batch: int = 8  # crops a step
    crop: int = 128  # crop side, network px
    lr: float = 3e-3  # Adam's step, decayed by a cosine to 0
    width: int = 8  # channels of the first level; x2 per level
    norm: str = "local"  # standardise over the "crop" (after augmenting), the whole "image" (as at inference) or "local"ly
    dice: float = 1.0  # weight of the soft Dice in the loss (BCE weight 1)
    pos_weight: float = 1.0  # BCE weight of the vein pixels
    batchnorm: bool = True
    aug: float = 1.0  # strength of the grey-level changes (gamma, gain, noise): 0 none, 1 the full ranges
    loss: str = "dice_crop"  # the overlap term: soft Dice of each "dice_crop", of the whole "dice_batch", or "tversky" (batch)

    def describe(self):
        return (f"{self.steps} steps x {self.batch} crops of {self.crop} px, Adam {self.lr} cosine, "
                f"width {self.width}, {NORMS[self.norm]}, BCE (vein weight "
                f"{self.pos_weight}) + {self.dice} {LOSSES[self.loss]}, {'batch norm' if self.batchnorm else 'no norm'}, "
                f"grey-level augmentation x{self.aug}")


LOSSES = {
    "dice_crop": "soft Dice of each crop",
    "dice_batch": "soft Dice of the whole batch",
    "tversky": "Tversky (batch; false negatives 0.7, false positives 0.3)",
}


def fold_of(i, n):
    """Fold of the i-th pair (sorted by name) of n: contiguous blocks (vena_vision::eval)."""
    return i * FOLDS // n


def pairs(root):
    names = []
    for f in os.listdir(os.path.join(root, "images")):
        if f.startswith("Image_") and f.endswith(".png"):
            names.append(f[len("Image_"):-len(".png")])
    names.sort()
    return names


def gray(path):
    a = np.asarray(Image.open(path)).astype(np.float32)
    if a.ndim == 3:
        a = a[:, :, :3].mean(axis=2) if a.shape[2] >= 3 else a[:, :, 0]
    return a / 255.0


def half(a):
    h, w = a.shape
    return a[: h // 2 * 2, : w // 2 * 2].reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))


def standardise(g):
    return (g - g.mean()) / max(float(g.std()), 0.01)


LOCAL_RADIUS = 12  # px at 256: the classic model's 24 px box at 512 (features::CONTRAST_RADIUS)


def box_mean(a, r):
    """The mean over a (2r+1) x (2r+1) box around each pixel, the edges clamped (replicated):
    `vena_vision::filter::box_mean`."""
    p = np.pad(a.astype(np.float64), r, mode="edge")
    c = np.cumsum(np.cumsum(p, axis=0), axis=1)
    c = np.pad(c, ((1, 0), (1, 0)))
    k = 2 * r + 1
    s = c[k:, k:] - c[:-k, k:] - c[k:, :-k] + c[:-k, :-k]
    return s / (k * k)


def standardise_local(g, r=LOCAL_RADIUS):
    """z = (g - local mean) / max(local std, 0.01) over a (2r+1)^2 box: the classic model's
    contrast normalisation (`features`), at the network's scale."""
    mean = box_mean(g, r)
    var = np.maximum(box_mean(np.square(g.astype(np.float64)), r) - mean * mean, 0.0)
    return ((g - mean) / np.maximum(np.sqrt(var), 0.01)).astype(np.float32)


def normalise(g, norm):
    """The network's input from a 256 px grey image: over the whole image or locally."""
    return standardise_local(g) if norm == "local" else standardise(g)


def load(root, names):
    xs, ys = [], []
    for n in names:
        g = half(gray(os.path.join(root, "images", f"Image_{n}.png")))
        m = half((gray(os.path.join(root, "masks", f"mask_{n}.png")) > 0.5).astype(np.float32))
        assert g.shape == (SIDE, SIDE) and m.shape == (SIDE, SIDE), n
        xs.append(g.astype(np.float32))
        ys.append(m.astype(np.float32))
    return np.stack(xs), np.stack(ys)


def block(cin, cout, bn=True):
    def conv(a, b):
        if bn:
            return [nn.Conv2d(a, b, 3, padding=1, bias=False), nn.BatchNorm2d(b), nn.ReLU(inplace=True)]
        return [nn.Conv2d(a, b, 3, padding=1), nn.ReLU(inplace=True)]

    return nn.Sequential(*conv(cin, cout), *conv(cout, cout))


class UNet(nn.Module):
    """Ronneberger et al. 2015's shape, small: 4 levels of w * 2^k channels."""

    def __init__(self, w=8, bn=True):
        super().__init__()
        c = [w, 2 * w, 4 * w, 8 * w]
        self.e0, self.e1 = block(1, c[0], bn), block(c[0], c[1], bn)
        self.e2, self.e3 = block(c[1], c[2], bn), block(c[2], c[3], bn)
        self.u2 = nn.ConvTranspose2d(c[3], c[2], 2, stride=2)
        self.d2 = block(2 * c[2], c[2], bn)
        self.u1 = nn.ConvTranspose2d(c[2], c[1], 2, stride=2)
        self.d1 = block(2 * c[1], c[1], bn)
        self.u0 = nn.ConvTranspose2d(c[1], c[0], 2, stride=2)
        self.d0 = block(2 * c[0], c[0], bn)
        self.out = nn.Conv2d(c[0], 1, 1)

    def forward(self, x):
        x0 = self.e0(x)
        x1 = self.e1(F.max_pool2d(x0, 2))
        x2 = self.e2(F.max_pool2d(x1, 2))
        x3 = self.e3(F.max_pool2d(x2, 2))
        y = self.d2(torch.cat([self.u2(x3), x2], 1))
        y = self.d1(torch.cat([self.u1(y), x1], 1))
        y = self.d0(torch.cat([self.u0(y), x0], 1))
        return self.out(y)


def augment(g, m, rng, r):
    """One training crop: a random rotation (any angle) and flip, a gain and a gamma on the
    grey level, Gaussian noise, the standardisation (over the crop after augmenting, or over
    the whole augmented image as `vena_vision::unet::prepare` does) and an r.crop window."""
    angle = rng.uniform(-math.pi, math.pi)
    flip = rng.random() < 0.5
    gain = math.exp(r.aug * rng.uniform(math.log(0.7), math.log(1.3)))
    gamma = math.exp(r.aug * rng.uniform(math.log(0.6), math.log(1.6)))
    sigma = r.aug * rng.uniform(0.0, 0.04)
    cx, cy = rng.uniform(-0.5, 0.5, size=2)
    if r.norm in ("image", "local"):
        g = np.clip(gain * np.power(np.clip(g, 0, 1), gamma), 0, 1)
        g = normalise(g + rng.normal(0, sigma, size=g.shape).astype(np.float32), r.norm)
    s = r.crop / SIDE
    cos, sin = math.cos(angle) * s, math.sin(angle) * s
    theta = torch.tensor([[cos * (-1 if flip else 1), -sin, cx], [sin * (-1 if flip else 1), cos, cy]], dtype=torch.float32)
    grid = F.affine_grid(theta[None], [1, 1, r.crop, r.crop], align_corners=False)
    both = torch.from_numpy(np.stack([g, m]).astype(np.float32))[None]
    out = F.grid_sample(both, grid, mode="bilinear", padding_mode="reflection", align_corners=False)[0]
    gc, mc = out[0].numpy(), out[1].numpy()
    if r.norm == "crop":
        gc = np.clip(gain * np.power(np.clip(gc, 0, 1), gamma), 0, 1)
        gc = standardise(gc + rng.normal(0, sigma, size=gc.shape).astype(np.float32))
    return gc.astype(np.float32), mc.astype(np.float32)


def loss_fn(logit, target, r):
    pw = torch.tensor(r.pos_weight)
    bce = F.binary_cross_entropy_with_logits(logit, target, pos_weight=pw)
    p = torch.sigmoid(logit)
    if r.loss == "dice_crop":
        # Each crop's own Dice: a crop without vein asks for p = 0 everywhere, as hard as a
        # crop full of it asks for its veins.
        inter = (p * target).sum(dim=(1, 2, 3))
        dice = 1 - (2 * inter + 1) / (p.sum(dim=(1, 2, 3)) + target.sum(dim=(1, 2, 3)) + 1)
        return bce + r.dice * dice.mean()
    tp, fp, fn = (p * target).sum(), (p * (1 - target)).sum(), ((1 - p) * target).sum()
    a, b = (0.5, 0.5) if r.loss == "dice_batch" else (0.3, 0.7)
    return bce + r.dice * (1 - (tp + 1) / (tp + a * fp + b * fn + 1))


def train(xs, ys, seed, log, key, r, every=25):
    """Trains one model on the pairs (xs, ys) by the recipe r, logging the mean loss of every
    `every` steps."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = UNet(r.width, r.batchnorm)
    opt = torch.optim.Adam(model.parameters(), lr=r.lr)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: 0.5 * (1 + math.cos(math.pi * s / r.steps)))
    model.train()
    t0 = time.time()
    t_data = 0.0
    running = 0.0
    for step in range(r.steps):
        t1 = time.time()
        idx = rng.integers(0, len(xs), size=r.batch)
        batch = [augment(xs[i], ys[i], rng, r) for i in idx]
        x = torch.from_numpy(np.stack([b[0] for b in batch]))[:, None]
        y = torch.from_numpy(np.stack([b[1] for b in batch]))[:, None]
        t_data += time.time() - t1
        opt.zero_grad()
        loss = loss_fn(model(x), y, r)
        loss.backward()
        opt.step()
        sched.step()
        running += loss.item()
        if (step + 1) % every == 0 or step + 1 == r.steps:
            n = (step % every) + 1
            log(f"model {key}: step {step + 1:5d}/{r.steps}  loss {running / n:.4f}  "
                f"({time.time() - t0:.0f} s, data {t_data:.0f} s)")
            running = 0.0
    model.eval()
    return model


THRESHOLDS = [round(0.05 * k, 2) for k in range(2, 19)]  # 0.10 .. 0.90


def full_masks(root, names):
    """The masks at the dataset's resolution (512 px), as booleans."""
    return np.stack([(gray(os.path.join(root, "masks", f"mask_{n}.png")) > 0.5) for n in names])


def probabilities(model, xs, norm):
    """The vein probability at twice the side of each 256 px image, as in Rust: normalised
    (`normalise`), the logits interpolated bilinearly (pixel centres aligned), the logistic."""
    out = []
    with torch.no_grad():
        for g in xs:
            z = torch.from_numpy(normalise(g, norm).astype(np.float32))[None, None]
            logit = F.interpolate(model(z), scale_factor=2, mode="bilinear", align_corners=False)
            out.append(torch.sigmoid(logit)[0, 0].numpy())
    return np.stack(out)


def dice(p, m, t):
    """Each image's Dice of the mask p >= t against m."""
    pred = p >= t
    inter = np.logical_and(pred, m).sum(axis=(1, 2))
    return 2 * inter / np.maximum(pred.sum(axis=(1, 2)) + m.sum(axis=(1, 2)), 1)


def fit_threshold(p, m):
    """The threshold of THRESHOLDS with the best mean Dice on (p, m): the model's own training
    pairs, never a test pair (the first of equals)."""
    return max(THRESHOLDS, key=lambda t: (dice(p, m, t).mean(), -t))


def export(model, path):
    dummy = torch.zeros(1, 1, SIDE, SIDE)
    torch.onnx.export(model, (dummy,), path, input_names=["z"], output_names=["logit"],
                      opset_version=17, dynamo=False)
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", help="the dataset: DIR/images/Image_NAME.png, DIR/masks/mask_NAME.png")
    ap.add_argument("--out", required=True, help="folder for the models, manifest and log")
    ap.add_argument("--only", choices=["all", "0", "1", "2", "3", "4"], action="append",
                    help="train only these models (default: the five folds and all)")
    a = ap.parse_args()
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(THREADS)
    os.makedirs(a.out, exist_ok=True)
    names = pairs(a.dir)
    xs, ys = load(a.dir, names)
    n = len(names)
    logf = open(os.path.join(a.out, "train.log"), "a")

    def log(s):
        print(s, flush=True)
        logf.write(s + "\n")
        logf.flush()

    recipe = Recipe()
    log(f"torch {torch.__version__}, {THREADS} threads, seed {SEED}, {n} pairs, {recipe.describe()}")
    manifest_path = os.path.join(a.out, "manifest.json")
    which = a.only or ["0", "1", "2", "3", "4", "all"]
    for key in which:
        train_idx = [i for i in range(n) if key == "all" or fold_of(i, n) != int(key)]
        log(f"model {key}: {len(train_idx)} training pairs")
        model = train(xs[train_idx], ys[train_idx], SEED, log, key, recipe, every=100)
        file = "all.onnx" if key == "all" else f"fold{key}.onnx"
        sha = export(model, os.path.join(a.out, file))
        params = sum(p.numel() for p in model.parameters())
        log(f"model {key}: {params} parameters, {file} sha256 {sha}")
        # Read again just before writing: another process may be training the other models.
        manifest = json.load(open(manifest_path)) if os.path.exists(manifest_path) else {}
        p = probabilities(model, xs[train_idx], recipe.norm)
        m = full_masks(a.dir, [names[i] for i in train_idx])
        threshold = fit_threshold(p, m)
        log(f"model {key}: threshold {threshold} (training pairs' mean Dice {dice(p, m, threshold).mean():.3f}; "
            f"{dice(p, m, 0.5).mean():.3f} at 0.5)")
        manifest[key] = {"file": file, "sha256": sha, "threshold": threshold,
                         "trained_on": [names[i] for i in train_idx]}
        with open(f"{manifest_path}.{os.getpid()}.tmp", "w") as f:
            json.dump(manifest, f, indent=1, sort_keys=True)
            f.write("\n")
        os.replace(f"{manifest_path}.{os.getpid()}.tmp", manifest_path)


if __name__ == "__main__":
    sys.exit(main())
