#!/usr/bin/env python3
"""What the labels, the network's input scale and the class balance say, before any training.

    python3 crates/vena-vision/train/inspect_fold0.py ../shared/veins

On fold 0's 60 training pairs only (as `tune_fold0.py`; no test fold is read). Prints:
- the masks' vein share (each mask's fraction of vein pixels) and the veins' width at the
  dataset's 512 px (`2 d - 1` at the local maxima of each vein pixel's chessboard depth `d`,
  the number of 3 x 3 erosions it survives: the width across the vein at its centreline);
- the Dice the 256 px grid costs by itself: each mask halved 2 x 2 (as `train_unet.load`),
  interpolated back to 512 px (as `train_unet.probabilities` and Rust's `Prepared::back`) and
  thresholded, against the mask;
- the class balance the training sees: of 2000 random unrotated 128 px crops of the 256 px
  masks (a fixed seed), the share without any vein and the mean vein share.
"""

import os
import sys

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import train_unet as T  # noqa: E402


def widths(mask):
    """The vein's width (px) at each local maximum of the chessboard depth."""
    m = torch.from_numpy(mask.astype(np.float32))[None, None]
    depth, e = torch.zeros_like(m), m.clone()
    for _ in range(64):
        if e.sum() == 0:
            break
        depth += e
        e = -F.max_pool2d(-e, 3, 1, 1)
    ridge = (depth == F.max_pool2d(depth, 3, 1, 1)) & (m > 0)
    return (2 * depth[ridge] - 1).numpy()


def main():
    root = sys.argv[1]
    names = T.pairs(root)
    n = len(names)
    train0 = [names[i] for i in range(n) if T.fold_of(i, n) != 0]
    masks = T.full_masks(root, train0)
    share = masks.mean(axis=(1, 2))
    print(f"{len(train0)} pairs (fold 0's training pairs)")
    print(f"vein share of a mask: min {share.min():.4f}, p10 {np.percentile(share, 10):.4f}, median "
          f"{np.median(share):.4f}, p90 {np.percentile(share, 90):.4f}, max {share.max():.4f} "
          f"(max / min {share.max() / share.min():.0f})")
    med = np.array([np.median(widths(m)) for m in masks])
    print(f"vein width at the centreline, px at 512 (each mask's median): p10 {np.percentile(med, 10):.1f}, "
          f"median {np.median(med):.1f}, p90 {np.percentile(med, 90):.1f}")
    halved = np.stack([T.half(m.astype(np.float32)) for m in masks])
    back = F.interpolate(torch.from_numpy(halved)[:, None], scale_factor=2, mode="bilinear",
                         align_corners=False)[:, 0].numpy()
    for t in (0.3, 0.5, 0.7):
        print(f"the masks halved to 256 px and interpolated back, at {t}: mean Dice {T.dice(back, masks, t).mean():.3f}")
    rng = np.random.default_rng(0)
    crops = []
    for _ in range(2000):
        k = rng.integers(len(halved))
        y, x = rng.integers(0, T.SIDE - 128 + 1, size=2)
        crops.append(halved[k, y:y + 128, x:x + 128].mean())
    crops = np.array(crops)
    print(f"128 px crops: {100 * (crops == 0).mean():.1f}% without vein, mean vein share {crops.mean():.4f}")


if __name__ == "__main__":
    sys.exit(main())
