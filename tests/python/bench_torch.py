"""Times the PyTorch reference (foldsformer_ref.py) on the shapes
`foldsformer bench model` times ours: the forward pass at batch 1 and one
training step (forward, BCE with logits on both heads, backward, Adam) at
the given batch, on the CPU with the given thread count. Prints one JSON
line per figure, as `foldsformer bench model --json` does.

    python3 tests/python/bench_torch.py --preset cpu --batch 8 --runs 7 --threads 2

`foldsformer bench model --torch` runs this beside our own figures,
alternating, and prints the ratios (docs/BENCHMARKS.md). The forward pass
runs under torch.inference_mode(), as a PyTorch user runs inference.
"""
import argparse
import json
import statistics
import time

import torch
import torch.nn.functional as F

from foldsformer_ref import Config, Foldsformer, param_count

PRESETS = {
    # core/policy/src/config.rs: FoldsformerConfig::cpu() and ::paper().
    "cpu": dict(img=112, patch=16, frames=6, dim=128, blocks=4, heads=8, mlp_hidden=512,
                decoder_channels=(128, 128, 64, 64)),
    "paper": dict(img=224, patch=16, frames=6, dim=256, blocks=8, heads=16, mlp_hidden=1024,
                  decoder_channels=(256, 256, 128, 128)),
}


def timed(f, runs):
    f()
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        times.append((time.perf_counter() - t) * 1000.0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", choices=sorted(PRESETS), default="cpu")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--threads", type=int, default=torch.get_num_threads())
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    cfg = Config(**PRESETS[args.preset])
    model = Foldsformer(cfg)
    for p in model.parameters():
        torch.nn.init.normal_(p, std=0.02)
    n, f = cfg.img, cfg.frames
    line = dict(preset=args.preset, device="cpu", params=param_count(model), threads=args.threads,
                torch=torch.__version__)

    x1 = torch.rand(1, 1, f, n, n)

    def forward():
        with torch.inference_mode():
            model(x1)

    print(json.dumps(dict(bench="forward", batch=1, median_ms=timed(forward, args.runs), **line)), flush=True)

    xb = torch.rand(args.batch, 1, f, n, n)
    target = torch.rand(args.batch, 1, n, n)
    opt = torch.optim.Adam(model.parameters(), lr=1e-4, betas=(0.9, 0.999), eps=1e-8)

    def step():
        opt.zero_grad(set_to_none=True)
        out = model(xb)
        loss = F.binary_cross_entropy_with_logits(out["pick_logits"], target) + \
            F.binary_cross_entropy_with_logits(out["place_logits"], target)
        loss.backward()
        opt.step()

    ms = timed(step, args.runs)
    print(json.dumps(dict(bench="train_step", batch=args.batch, median_ms=ms,
                          samples_per_s=args.batch * 1000.0 / ms, **line)), flush=True)


if __name__ == "__main__":
    main()
