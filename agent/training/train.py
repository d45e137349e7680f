"""Trains the bundled detector (simdet) on `sim-server dataset` renders and exports it to ONNX.

The network is a small CenterNet-style single-stage detector: a strided conv backbone with a two-level
top-down path to stride 4, and three heads per output cell (class heat-map, sub-cell centre offset, log box
size). The exported graph ends in the YOLOv8 output layout `[1, 4 + C, N]` (cx, cy, w, h in input pixels, then
one score per class), with a 3x3 peak filter on the heat-map, so the agent decodes it with the same code as a
COCO YOLOv8 model. No ground truth reaches the graph: it sees only the RGB image.

    python train.py --data DIR [DIR ...] --out ../models/simdet-v1.onnx --epochs 12 --seed 0

agent/models/MODEL_CARD.md gives the exact commands that produced the committed model.
"""

import argparse
import json
import math
import os
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image

CLASSES = ["car", "truck", "person"]  # the order of ClassId::OF_INTEREST (proto/src/classes.rs)
STRIDE = 4


def load_dir(d):
    names = sorted(f[:-4] for f in os.listdir(os.path.join(d, "images")) if f.endswith(".png"))
    images, labels = [], []
    for n in names:
        images.append(np.asarray(Image.open(os.path.join(d, "images", n + ".png")).convert("RGB")))
        rows = []
        with open(os.path.join(d, "labels", n + ".txt")) as f:
            for line in f:
                c, cx, cy, w, h = line.split()
                rows.append((int(c), float(cx), float(cy), float(w), float(h)))
        labels.append(np.array(rows, dtype=np.float32).reshape(-1, 5))
    return images, labels


def targets(label, width, height, flip):
    """Heat-map (C, H/4, W/4), and per-cell offset / log-size targets with their mask."""
    gw, gh = width // STRIDE, height // STRIDE
    heat = np.zeros((len(CLASSES), gh, gw), np.float32)
    reg = np.zeros((4, gh, gw), np.float32)
    mask = np.zeros((gh, gw), np.float32)
    ys, xs = np.mgrid[0:gh, 0:gw].astype(np.float32)
    for c, cx, cy, w, h in label:
        if flip:
            cx = 1.0 - cx
        cx, cy, w, h = cx * width / STRIDE, cy * height / STRIDE, w * width / STRIDE, h * height / STRIDE
        ix, iy = min(int(cx), gw - 1), min(int(cy), gh - 1)
        sigma = max(0.5, min(w, h) / 6.0)
        g = np.exp(-((xs - ix) ** 2 + (ys - iy) ** 2) / (2 * sigma * sigma))
        heat[int(c)] = np.maximum(heat[int(c)], g)
        heat[int(c), iy, ix] = 1.0
        reg[:, iy, ix] = (cx - ix, cy - iy, math.log(max(w, 0.25)), math.log(max(h, 0.25)))
        mask[iy, ix] = 1.0
    return heat, reg, mask


def conv(cin, cout, stride=1, k=3):
    return nn.Sequential(nn.Conv2d(cin, cout, k, stride, k // 2, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class SimDet(nn.Module):
    def __init__(self, classes=len(CLASSES)):
        super().__init__()
        self.c1 = conv(3, 16, 2)  # 1/2
        self.c2 = nn.Sequential(conv(16, 32, 2), conv(32, 32))  # 1/4
        self.c3 = nn.Sequential(conv(32, 64, 2), conv(64, 64))  # 1/8
        self.c4 = nn.Sequential(conv(64, 96, 2), conv(96, 96), conv(96, 96))  # 1/16
        self.l3 = conv(96, 64, k=1)
        self.m3 = conv(64, 64)
        self.l2 = conv(64, 32, k=1)
        self.m2 = conv(32, 32)
        self.heat = nn.Conv2d(32, classes, 1)
        self.reg = nn.Conv2d(32, 4, 1)
        nn.init.constant_(self.heat.bias, -4.0)  # start with a low prior of an object per cell

    def forward(self, x):
        x2 = self.c2(self.c1(x))
        x3 = self.c3(x2)
        x4 = self.c4(x3)
        y3 = self.m3(x3 + F.interpolate(self.l3(x4), scale_factor=2, mode="nearest"))
        y2 = self.m2(x2 + F.interpolate(self.l2(y3), scale_factor=2, mode="nearest"))
        return self.heat(y2), self.reg(y2)


class YoloV8Head(nn.Module):
    """Wraps the net so that its output is YOLOv8's [1, 4 + C, N]: boxes in input pixels, peak scores."""

    def __init__(self, net, width, height):
        super().__init__()
        self.net = net
        gh, gw = height // STRIDE, width // STRIDE
        ys, xs = torch.meshgrid(torch.arange(gh, dtype=torch.float32), torch.arange(gw, dtype=torch.float32), indexing="ij")
        self.register_buffer("gx", xs.reshape(1, 1, -1))
        self.register_buffer("gy", ys.reshape(1, 1, -1))

    def forward(self, x):
        heat, reg = self.net(x)
        heat = torch.sigmoid(heat)
        peaks = heat * (F.max_pool2d(heat, 3, 1, 1) == heat).float()
        n = heat.shape[2] * heat.shape[3]
        reg = reg.reshape(1, 4, n)
        cx = (self.gx + torch.sigmoid(reg[:, 0:1])) * STRIDE
        cy = (self.gy + torch.sigmoid(reg[:, 1:2])) * STRIDE
        w = torch.exp(torch.clamp(reg[:, 2:3], -3.0, 5.0)) * STRIDE
        h = torch.exp(torch.clamp(reg[:, 3:4], -3.0, 5.0)) * STRIDE
        return torch.cat([cx, cy, w, h, peaks.reshape(1, -1, n)], dim=1)


def focal_loss(logits, gt):
    p = torch.sigmoid(logits).clamp(1e-4, 1 - 1e-4)
    pos = gt.eq(1).float()
    pos_loss = -torch.log(p) * (1 - p) ** 2 * pos
    neg_loss = -torch.log(1 - p) * p**2 * (1 - gt) ** 4 * (1 - pos)
    return (pos_loss.sum() + neg_loss.sum()) / pos.sum().clamp(min=1.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", nargs="+", required=True, help="directories written by `sim-server dataset`")
    ap.add_argument("--out", required=True, help="path of the .onnx to write (a .json sidecar goes beside it)")
    ap.add_argument("--epochs", type=int, default=12)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(args.seed)

    images, labels = [], []
    for d in args.data:
        i, l = load_dir(d)
        images += i
        labels += l
    height, width = images[0].shape[:2]
    print(f"{len(images)} frames {width}x{height}, {sum(len(l) for l in labels)} labels", flush=True)

    net = SimDet()
    print(f"parameters: {sum(p.numel() for p in net.parameters())}", flush=True)
    opt = torch.optim.AdamW(net.parameters(), lr=args.lr, weight_decay=1e-4)
    steps = args.epochs * (len(images) // args.batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=args.lr, total_steps=steps, pct_start=0.1)
    step, start = 0, time.time()
    for epoch in range(args.epochs):
        order = rng.permutation(len(images))
        net.train()
        total = 0.0
        for b in range(len(images) // args.batch):
            idx = order[b * args.batch : (b + 1) * args.batch]
            xs, hs, rs, ms = [], [], [], []
            for i in idx:
                flip = rng.random() < 0.5
                img = images[i][:, ::-1] if flip else images[i]
                x = img.astype(np.float32) / 255.0
                x = np.clip((x - 0.5) * rng.uniform(0.8, 1.2) + 0.5 + rng.uniform(-0.08, 0.08), 0, 1)
                xs.append(x.transpose(2, 0, 1))
                h, r, m = targets(labels[i], width, height, flip)
                hs.append(h), rs.append(r), ms.append(m)
            x = torch.from_numpy(np.stack(xs))
            heat_gt, reg_gt, mask = (torch.from_numpy(np.stack(a)) for a in (hs, rs, ms))
            heat, reg = net(x)
            off = torch.sigmoid(reg[:, 0:2])
            m = mask.unsqueeze(1)
            n = mask.sum().clamp(min=1.0)
            off_loss = (torch.abs(off - reg_gt[:, 0:2]) * m).sum() / n
            size_loss = (torch.abs(reg[:, 2:4] - reg_gt[:, 2:4]) * m).sum() / n
            loss = focal_loss(heat, heat_gt) + off_loss + size_loss
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            step += 1
            total += loss.item()
            if step % 50 == 0:
                print(f"epoch {epoch} step {step}/{steps} loss {loss.item():.3f} {time.time() - start:.0f}s", flush=True)
        print(f"epoch {epoch} mean loss {total / (len(images) // args.batch):.4f}", flush=True)

    net.eval()
    head = YoloV8Head(net, width, height).eval()
    dummy = torch.zeros(1, 3, height, width)
    torch.onnx.export(head, dummy, args.out, input_names=["images"], output_names=["output0"], opset_version=17, dynamo=False)
    card = {
        "format": "yolov8",
        "input": {"width": width, "height": height},
        "classes": CLASSES,
        "pad_value": 114,
        "training": {"frames": len(images), "epochs": args.epochs, "seed": args.seed, "data": [os.path.basename(d) for d in args.data]},
    }
    with open(os.path.splitext(args.out)[0] + ".json", "w") as f:
        json.dump(card, f, indent=2)
    print(f"wrote {args.out} ({os.path.getsize(args.out)} bytes)", flush=True)


if __name__ == "__main__":
    main()
