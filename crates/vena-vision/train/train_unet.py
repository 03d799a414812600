#!/usr/bin/env python3
"""Trains vena's vein segmentation network (a small U-Net) and exports it to ONNX.

One command, deterministic (fixed seeds, deterministic kernels, a fixed thread count):

    nice -n 15 python3 crates/vena-vision/train/train_unet.py ../shared/veins \
        --out crates/vena-vision/data/unet

(`--only 0 --only 1 ...` trains some of the models; two such processes on disjoint models
give the same files, each model's training being independent of the others.)

It trains one model per cross-validation fold (on the other four folds only) and one on all
the pairs, writes `fold0.onnx` .. `fold4.onnx`, `all.onnx`, `manifest.json` (each model's
training images and SHA-256) and `train.log` into `--out`. Never run in CI: `vena target-eval`
scores the committed models, it does not retrain them.

The input is what `vena_vision::unet::prepare` makes in Rust, to the same float: the grey
level (the mean of the colour channels / 255), 2 x 2 box-averaged to 256 x 256, standardised
over the image (z = (g - mean) / max(std, 0.01)). The output is the vein logit at 256 x 256.
Hyper-parameters were fixed before any fold was scored (docs/vision.md says why each).
"""

import argparse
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
EPOCHS = 24
STEPS_PER_EPOCH = 25
BATCH = 8
CROP = 128
LR = 3e-3
WIDTH = 8  # channels of the first level; x2 per level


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


def load(root, names):
    xs, ys = [], []
    for n in names:
        g = half(gray(os.path.join(root, "images", f"Image_{n}.png")))
        m = half((gray(os.path.join(root, "masks", f"mask_{n}.png")) > 0.5).astype(np.float32))
        assert g.shape == (SIDE, SIDE) and m.shape == (SIDE, SIDE), n
        xs.append(g.astype(np.float32))
        ys.append(m.astype(np.float32))
    return np.stack(xs), np.stack(ys)


def block(cin, cout):
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, padding=1, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
        nn.Conv2d(cout, cout, 3, padding=1, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class UNet(nn.Module):
    """Ronneberger et al. 2015's shape, small: 4 levels of WIDTH * 2^k channels."""

    def __init__(self, w=WIDTH):
        super().__init__()
        c = [w, 2 * w, 4 * w, 8 * w]
        self.e0, self.e1, self.e2, self.e3 = block(1, c[0]), block(c[0], c[1]), block(c[1], c[2]), block(c[2], c[3])
        self.u2 = nn.ConvTranspose2d(c[3], c[2], 2, stride=2)
        self.d2 = block(2 * c[2], c[2])
        self.u1 = nn.ConvTranspose2d(c[2], c[1], 2, stride=2)
        self.d1 = block(2 * c[1], c[1])
        self.u0 = nn.ConvTranspose2d(c[1], c[0], 2, stride=2)
        self.d0 = block(2 * c[0], c[0])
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


def augment(g, m, rng):
    """One training crop: a random rotation (any angle) and flip, a gain and a gamma on the
    grey level, Gaussian noise, then the standardisation and a CROP x CROP window."""
    angle = rng.uniform(-math.pi, math.pi)
    flip = rng.random() < 0.5
    gain = rng.uniform(0.7, 1.3)
    gamma = math.exp(rng.uniform(math.log(0.6), math.log(1.6)))
    sigma = rng.uniform(0.0, 0.04)
    cx, cy = rng.uniform(-0.5, 0.5, size=2)
    s = CROP / SIDE
    cos, sin = math.cos(angle) * s, math.sin(angle) * s
    theta = torch.tensor([[cos * (-1 if flip else 1), -sin, cx], [sin * (-1 if flip else 1), cos, cy]], dtype=torch.float32)
    grid = F.affine_grid(theta[None], [1, 1, CROP, CROP], align_corners=False)
    both = torch.from_numpy(np.stack([g, m]))[None]
    out = F.grid_sample(both, grid, mode="bilinear", padding_mode="reflection", align_corners=False)[0]
    gc, mc = out[0].numpy(), out[1].numpy()
    gc = np.clip(gain * np.power(np.clip(gc, 0, 1), gamma), 0, 1)
    gc = gc + rng.normal(0, sigma, size=gc.shape).astype(np.float32)
    return standardise(gc).astype(np.float32), mc.astype(np.float32)


def loss_fn(logit, target):
    bce = F.binary_cross_entropy_with_logits(logit, target)
    p = torch.sigmoid(logit)
    inter = (p * target).sum(dim=(1, 2, 3))
    dice = 1 - (2 * inter + 1) / (p.sum(dim=(1, 2, 3)) + target.sum(dim=(1, 2, 3)) + 1)
    return bce + dice.mean()


def train(xs, ys, seed, log, key):
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = UNet()
    opt = torch.optim.Adam(model.parameters(), lr=LR)
    total = EPOCHS * STEPS_PER_EPOCH
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: 0.5 * (1 + math.cos(math.pi * s / total)))
    model.train()
    t0 = time.time()
    for epoch in range(EPOCHS):
        running = 0.0
        for _ in range(STEPS_PER_EPOCH):
            idx = rng.integers(0, len(xs), size=BATCH)
            batch = [augment(xs[i], ys[i], rng) for i in idx]
            x = torch.from_numpy(np.stack([b[0] for b in batch]))[:, None]
            y = torch.from_numpy(np.stack([b[1] for b in batch]))[:, None]
            opt.zero_grad()
            loss = loss_fn(model(x), y)
            loss.backward()
            opt.step()
            sched.step()
            running += loss.item()
        log(f"model {key}: epoch {epoch + 1:3d}/{EPOCHS}  loss {running / STEPS_PER_EPOCH:.4f}  ({time.time() - t0:.0f} s)")
    model.eval()
    return model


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

    log(f"torch {torch.__version__}, {THREADS} threads, seed {SEED}, {n} pairs, {EPOCHS} epochs x "
        f"{STEPS_PER_EPOCH} steps x {BATCH} crops of {CROP} px, Adam {LR} cosine, BCE + Dice")
    manifest_path = os.path.join(a.out, "manifest.json")
    which = a.only or ["0", "1", "2", "3", "4", "all"]
    for key in which:
        train_idx = [i for i in range(n) if key == "all" or fold_of(i, n) != int(key)]
        log(f"model {key}: {len(train_idx)} training pairs")
        model = train(xs[train_idx], ys[train_idx], SEED, log, key)
        file = "all.onnx" if key == "all" else f"fold{key}.onnx"
        sha = export(model, os.path.join(a.out, file))
        params = sum(p.numel() for p in model.parameters())
        log(f"model {key}: {params} parameters, {file} sha256 {sha}")
        # Read again just before writing: another process may be training the other models.
        manifest = json.load(open(manifest_path)) if os.path.exists(manifest_path) else {}
        manifest[key] = {"file": file, "sha256": sha, "trained_on": [names[i] for i in train_idx]}
        with open(f"{manifest_path}.{os.getpid()}.tmp", "w") as f:
            json.dump(manifest, f, indent=1, sort_keys=True)
            f.write("\n")
        os.replace(f"{manifest_path}.{os.getpid()}.tmp", manifest_path)


if __name__ == "__main__":
    sys.exit(main())
