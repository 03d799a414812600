#!/usr/bin/env python3
"""Chooses the U-Net's training recipe without looking at any cross-validation test fold.

    nice -n 5 python3 crates/vena-vision/train/tune_fold0.py ../shared/veins NAME [FIELD=VALUE ...]

Only fold 0's 60 training pairs are used (fold 0's own 15 test pairs, and every other fold's
scores, are never looked at): of those, the 10 pairs of the people `f_29`, `f_32`, `f_35` and
`f_36` (the last 10 by name, both arms of each person) are held out for choosing, and the
model is trained on the other 50 by `train_unet.train` with the recipe's defaults changed by
the FIELD=VALUE arguments (e.g. `steps=600 norm=image lr=0.01`). It prints, and appends to
`tune.log` beside the models, the held-out pairs' mean Dice at the dataset's 512 px (the
logits interpolated back as in Rust, the probability at least 0.5, and at the threshold that
is best on the 50 training pairs), the training pairs' Dice (underfitting?) and the time.
"""

import dataclasses
import os
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import train_unet as T  # noqa: E402

HELD_OUT_PEOPLE = ("f_29_", "f_32_", "f_35_", "f_36_")
def main():
    root, name, *fields = sys.argv[1:]
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(T.THREADS)
    kw = {}
    types = {f.name: f.type for f in dataclasses.fields(T.Recipe)}
    for a in fields:
        k, v = a.split("=", 1)
        t = types[k]
        kw[k] = (v == "true") if t is bool else t(v)
    r = T.Recipe(**kw)
    names = T.pairs(root)
    n = len(names)
    train0 = [i for i in range(n) if T.fold_of(i, n) != 0]
    held = [i for i in train0 if names[i].lower().startswith(HELD_OUT_PEOPLE)]
    fit = [i for i in train0 if i not in held]
    assert len(held) == 10 and len(fit) == 50, (len(held), len(fit))
    xs, ys = T.load(root, names)
    t0 = time.time()
    model = T.train(xs[fit], ys[fit], T.SEED, lambda s: print(s, flush=True), name, r, every=100)
    t_train = time.time() - t0
    os.makedirs("/tmp/k24_models", exist_ok=True)
    torch.save(model.state_dict(), f"/tmp/k24_models/{name}.pt")
    p_fit, m_fit = T.probabilities(model, xs[fit], r.norm), T.full_masks(root, [names[i] for i in fit])
    p_held, m_held = T.probabilities(model, xs[held], r.norm), T.full_masks(root, [names[i] for i in held])
    best_t = T.fit_threshold(p_fit, m_fit)
    dice = T.dice
    line = (f"{name}: {r.describe()} | held-out Dice {dice(p_held, m_held, 0.5).mean():.3f} at 0.5, "
            f"{dice(p_held, m_held, best_t).mean():.3f} at {best_t} (best on the 50) | training Dice "
            f"{dice(p_fit, m_fit, 0.5).mean():.3f} | {t_train:.0f} s ({t_train / r.steps:.2f} s a step)")
    print(line, flush=True)
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "unet", "tune.log"), "a") as f:
        f.write(line + "\n")


if __name__ == "__main__":
    sys.exit(main())
