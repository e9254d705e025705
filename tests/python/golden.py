"""Golden files of the Foldsformer network, from the plain PyTorch reference
in foldsformer_ref.py (SPEC section 7).

Audit a file: recompute every `output.*` (and `upsample.output` from
`upsample.input`) from its `weights.*` and `input`, print the largest
relative error per tensor (max |ours - stored| / max |stored|), and exit 1
naming the tensors that exceed the threshold:

    python3 tests/python/golden.py --check FILE.safetensors [--dtype float32]

Write the repository's files (core/policy/tests/golden/):

    python3 tests/python/golden.py --seed 0 --out DIR

which writes DIR/foldsformer_tiny.safetensors (full model and NoTimeAttn on
the same weights), DIR/foldsformer_tiny_goal_conditioned.safetensors, and a
JSON sidecar for each. The same seed gives byte-identical files.

The draw (torch.manual_seed(seed), then the default CPU generator, in this
order):

1. The full model's parameters, in its state_dict order: every weight, bias
   and embedding N(0, 0.3^2), LayerNorm weights 1 + N(0, 0.1^2), LayerNorm
   biases N(0, 0.3^2). The spread is large on purpose, so that every path
   (time branch, cross-attention, both decoders) moves the output; in
   particular temporal_fc is NOT zero (the published initialiser's zero would
   switch the time self-attention off).
2. The input [2, 1, 6, 64, 64]: depth-like frames (see draw_input): a table at
   0.65, a rectangular cloth a little nearer, a folded part nearer still, a
   little noise; the top 8 rows are 0.
3. upsample.input [1, 2, 3, 5]: N(0, 1).

The goal-conditioned file is derived from the same draw: the same weights
except time_embed, which keeps its first 2 rows (observation, first
sub-goal), and the input's frames 0 and 1 (the observation and the first
sub-goal, so each frame keeps its own time-embedding row).

Outputs are computed in float64 from the float32 weights and input, then
rounded to float32 (the stored dtype), so that they carry the least error
our reference can give; --check computes in float64 too unless told
--dtype float32.
"""
import argparse
import json
import os
import sys

import torch
import torch.nn.functional as F
from safetensors import safe_open
from safetensors.torch import load_file, save_file

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from foldsformer_ref import Config, Foldsformer, load_weights, param_count  # noqa: E402

# Largest relative error --check accepts: float32 noise. Measured with
# torch 2.15 on CPU (core/policy/tests/golden/README.md has the table):
# the independent file passes at 3.4e-6 at most (4.5e-6 computing in
# float32); our reference run in float32 against our own float64 files
# reaches 8.3e-6 (place logits, whose largest value is small next to the
# terms that sum into it). A semantic slip is far above it: tanh GELU
# instead of erf gives 8.7e-4, a cross-attention scale of 1/sqrt(head
# width) 1.4e-2.
THRESHOLD = 1e-5

METADATA_KEY = "foldsformer.golden"
FULL_FILE = "foldsformer_tiny.safetensors"
GOAL_FILE = "foldsformer_tiny_goal_conditioned.safetensors"


def tiny_config(frames=6):
    """The golden network: 64 x 64 input, patch 16, width 32, 2 blocks, 4
    heads, MLP 64, decoder [16, 16, 8, 8], LayerNorm eps 1e-5."""
    return Config(img=64, patch=16, frames=frames, dim=32, blocks=2, heads=4, mlp_hidden=64,
                  decoder_channels=(16, 16, 8, 8), ln_eps=1e-5)


# ---------------------------------------------------------------- running


def run_model(cfg, variant, weights, x, dtype):
    """Builds the reference, loads `weights` (float32, cast to `dtype`),
    runs input `x`: dict of output tensors in float32."""
    model = Foldsformer(cfg, variant)
    load_weights(model, {k: v.to(torch.float32) for k, v in weights.items()})
    model = model.to(dtype).eval()
    with torch.no_grad():
        out = model(x.to(dtype))
    return {k: v.to(torch.float32).contiguous() for k, v in out.items()}, param_count(model)


def upsample(x, dtype):
    """Bilinear x2, align_corners = False."""
    y = F.interpolate(x.to(dtype), scale_factor=2, mode="bilinear", align_corners=False)
    return y.to(torch.float32).contiguous()


def rel_err(got, want):
    """Largest absolute difference relative to the largest reference value."""
    assert tuple(got.shape) == tuple(want.shape), (tuple(got.shape), tuple(want.shape))
    g, w = got.double(), want.double()
    scale = max(w.abs().max().item(), 1e-12)
    return (g - w).abs().max().item() / scale


# ---------------------------------------------------------------- check


def file_description(path, tensors):
    """The variant and config of a golden file: its metadata (our files),
    else the JSON sidecar next to it, else the tiny config; the variant from
    the metadata or the input's frame count (2 frames: goal-conditioned)."""
    with safe_open(path, framework="pt") as f:
        meta = f.metadata() or {}
    frames = tensors["input"].shape[2]
    if METADATA_KEY in meta:
        desc = json.loads(meta[METADATA_KEY])
        return desc["variant"], Config.from_dict(desc["config"]), "file metadata"
    variant = "goal_conditioned" if frames == 2 else "full"
    sidecar = os.path.splitext(path)[0] + ".json"
    if os.path.exists(sidecar):
        with open(sidecar) as f:
            side = json.load(f)
        return side.get("variant", variant), Config.from_dict(side["config"]), "sidecar " + sidecar
    return variant, tiny_config(frames), "the tiny config (no metadata, no sidecar)"


def check(path, dtype, threshold):
    tensors = load_file(path)
    variant, cfg, source = file_description(path, tensors)
    weights = {k[len("weights."):]: v for k, v in tensors.items() if k.startswith("weights.")}
    x = tensors["input"]
    print(f"{path}")
    print(f"  variant {variant}, config from {source}: {json.dumps(cfg.as_dict())}")
    print(f"  computing in {dtype}, threshold {threshold:g}")

    # Every output the file holds, recomputed.
    ours = {}
    out, count = run_model(cfg, variant, weights, x, dtype)
    stored = sum(v.numel() for v in weights.values())
    print(f"  parameters: {count} in the {variant} model, {stored} stored")
    for k, v in out.items():
        ours[f"output.{k}"] = v
    if any(k.startswith("output.no_time_attn.") for k in tensors):
        out, count = run_model(cfg, "no_time_attn", weights, x, dtype)
        print(f"  parameters: {count} in the no_time_attn model")
        for k, v in out.items():
            ours[f"output.no_time_attn.{k}"] = v
    if "upsample.input" in tensors:
        ours["upsample.output"] = upsample(tensors["upsample.input"], dtype)

    failed = []
    names = sorted(k for k in tensors if k.startswith("output.") or k == "upsample.output")
    for name in names:
        if name not in ours:
            print(f"  {name:36s} NOT RECOMPUTED (unknown output)")
            failed.append(name)
            continue
        e = rel_err(ours[name], tensors[name])
        ok = e <= threshold
        print(f"  {name:36s} {list(tensors[name].shape)!s:18s} rel err {e:.3e} {'ok' if ok else 'FAIL'}")
        if not ok:
            failed.append(name)
    if failed:
        print(f"FAILED: {', '.join(failed)}")
        return 1
    print("  all agree")
    return 0


# ---------------------------------------------------------------- generate


def draw_weights(model):
    """Draws every parameter of `model` in place (see the module docstring),
    in state_dict order, from the default generator."""
    norms = {name for name, m in model.named_modules() if isinstance(m, torch.nn.LayerNorm)}
    with torch.no_grad():
        for name, p in model.named_parameters():
            owner, _, kind = name.rpartition(".")
            if owner in norms and kind == "weight":
                p.copy_(1.0 + 0.1 * torch.randn(p.shape))
            else:
                p.copy_(0.3 * torch.randn(p.shape))


def draw_input(batch, frames, img):
    """Depth-like frames [batch, 1, frames, img, img]: metres from a camera
    above a table. Each frame: table at 0.65; a rectangular cloth (random
    position and size, its own per frame) 1 cm nearer; a random part of it
    (a fold) 2 cm nearer; uniform noise of up to 2 mm; the top 8 rows 0
    (no depth there)."""
    x = torch.full((batch, 1, frames, img, img), 0.65)
    for b in range(batch):
        for f in range(frames):
            # Cloth: rows in [8, img), columns anywhere; at least 12 px a side.
            r0, c0 = (torch.randint(8, img - 24, (1,)).item(), torch.randint(0, img - 24, (1,)).item())
            h, w = torch.randint(12, 24, (1,)).item() + 1, torch.randint(12, 24, (1,)).item() + 1
            x[b, 0, f, r0:r0 + h, c0:c0 + w] -= 0.01
            # Fold: the top-left part of the cloth, up to half of each side.
            fh, fw = torch.randint(1, h // 2 + 1, (1,)).item(), torch.randint(1, w // 2 + 1, (1,)).item()
            x[b, 0, f, r0:r0 + fh, c0:c0 + fw] -= 0.01
    x -= 0.002 * torch.rand(x.shape)
    x[..., :8, :] = 0.0
    return x


def sidecar(cfg, variant, params, seed, tensors, files, note):
    return {
        "config": cfg.as_dict(),
        "variant": variant,
        "params": params,
        "seed": seed,
        "dtype": "float32",
        "compute_dtype": "float64",
        "torch": torch.__version__,
        "note": note,
        "files": files,
        "shapes": {k: list(v.shape) for k, v in sorted(tensors.items()) if not k.startswith("weights.")},
    }


def write(out_dir, name, tensors, meta_json, side):
    path = os.path.join(out_dir, name)
    tensors = {k: v.to(torch.float32).contiguous() for k, v in tensors.items()}
    save_file(tensors, path, metadata={METADATA_KEY: json.dumps(meta_json, sort_keys=True)})
    with open(os.path.splitext(path)[0] + ".json", "w") as f:
        json.dump(side, f, indent=1)
        f.write("\n")
    print(f"wrote {path} and its .json")


def generate(seed, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    torch.manual_seed(seed)
    cfg = tiny_config(6)

    # 1. Weights, 2. input, 3. the upsampling's input: one draw, this order.
    model = Foldsformer(cfg, "full")
    draw_weights(model)
    weights = {k: v.detach().clone() for k, v in model.state_dict().items()}
    x = draw_input(2, cfg.frames, cfg.img)
    up_in = torch.randn(1, 2, 3, 5)

    # The full model and NoTimeAttn on the same weights.
    full, params = run_model(cfg, "full", weights, x, torch.float64)
    assert params == 47_826, params
    nta, _ = run_model(cfg, "no_time_attn", weights, x, torch.float64)
    tensors = {f"weights.{k}": v for k, v in weights.items()}
    tensors["input"] = x
    for k, v in full.items():
        tensors[f"output.{k}"] = v
    for k in ("pick_logits", "place_logits"):
        tensors[f"output.no_time_attn.{k}"] = nta[k]
    tensors["upsample.input"] = up_in
    tensors["upsample.output"] = upsample(up_in, torch.float64)
    note = ("Weights N(0, 0.3^2), LayerNorm weights 1 + N(0, 0.1^2), LayerNorm biases N(0, 0.3^2), "
            "temporal_fc not zero; input depth-like, top 8 rows 0; outputs computed in float64 "
            "by tests/python/foldsformer_ref.py and stored as float32. output.no_time_attn.*: "
            "the same weights without the time layers.")
    write(out_dir, FULL_FILE, tensors, {"variant": "full", "config": cfg.as_dict(), "seed": seed},
          sidecar(cfg, "full", params, seed, tensors, [FULL_FILE], note))

    # Goal-conditioned: the same weights but time_embed's first 2 rows; the
    # input's frames 0 (observation) and 1 (first sub-goal).
    gcfg = tiny_config(2)
    gweights = dict(weights)
    gweights["time_embed"] = weights["time_embed"][:, :2].clone()
    gx = x[:, :, :2].clone()
    gc, gparams = run_model(gcfg, "goal_conditioned", gweights, gx, torch.float64)
    assert gparams == 47_826 - 4 * cfg.dim, gparams
    gtensors = {f"weights.{k}": v for k, v in gweights.items()}
    gtensors["input"] = gx
    for k, v in gc.items():
        gtensors[f"output.{k}"] = v
    gnote = ("Goal-conditioned (observation + one sub-goal): the weights of foldsformer_tiny.safetensors "
             "(same seed) except time_embed, which keeps its first 2 rows; input = that file's frames 0 "
             "and 1; outputs computed in float64 and stored as float32.")
    write(out_dir, GOAL_FILE, gtensors, {"variant": "goal_conditioned", "config": gcfg.as_dict(), "seed": seed},
          sidecar(gcfg, "goal_conditioned", gparams, seed, gtensors, [GOAL_FILE], gnote))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", metavar="FILE", help="audit a golden .safetensors file")
    ap.add_argument("--dtype", choices=["float64", "float32"], default="float64",
                    help="what --check computes in (default float64)")
    ap.add_argument("--threshold", type=float, default=THRESHOLD,
                    help=f"largest relative error --check accepts (default {THRESHOLD:g})")
    ap.add_argument("--seed", type=int, help="generate golden files from this seed")
    ap.add_argument("--out", metavar="DIR", help="where --seed writes")
    args = ap.parse_args()
    torch.set_num_threads(1)  # the same reductions, run to run
    if args.check:
        dtype = torch.float64 if args.dtype == "float64" else torch.float32
        sys.exit(check(args.check, dtype, args.threshold))
    if args.seed is None or not args.out:
        ap.error("give --check FILE, or --seed N --out DIR")
    generate(args.seed, args.out)


if __name__ == "__main__":
    main()
