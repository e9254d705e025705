"""A plain PyTorch reference of the Foldsformer network (SPEC section
7, "The network", with its "Exact conventions"), written from that text to
audit the candle network in core/policy number for number.

It is a reference, not a trainer: no dropout, no drop-path, no initialiser
(golden.py draws the weights). Module and parameter names are the published
code's, so that a state dict reads as the golden files' `weights.*`:

    patch_embed, pos_embed, time_embed,
    blocks.i.{norm1, attn.qkv, attn.proj,
              temporal_norm1, temporal_attn.qkv, temporal_attn.proj, temporal_fc,
              fusion_attn.{fc_q, fc_k, fc_v, fc_o}, fusion_norm,
              norm2, mlp.fc1, mlp.fc2},
    norm, decoder_pick.net.{0,2,4,6,8}, decoder_place.net.{0,2,4,6,8}

Layouts are PyTorch's: a Linear weight is [out, in] and y = x W^T + b; a
convolution weight is [out, in, kh, kw].

Variants (SPEC section 7, "Ablations from the paper"):

- "full": every block runs space attention, time self-attention over the
  sub-goals, time cross-attention from the observation, MLP.
- "no_time_attn": every block runs space attention then the MLP only; the
  module has no temporal_* / fusion_* parameters at all.
- "goal_conditioned": the full block structure with 2 frames, the
  observation and ONE sub-goal. The time self-attention then runs over that
  single sub-goal token (a softmax over one key is 1, so it passes the
  sub-goal's projected value through) and the cross-attention reads it.
  time_embed is [1, 2, D].

Tokens are kept as [B, F, P, D] throughout (batch, frame, patch, channel;
frame 0 the observation, frames 1.. the sub-goals, patches row-major), so
that "the same patch position" and "within each frame" are plain indexing.
"""
import math

import torch
import torch.nn.functional as F
from torch import nn

VARIANTS = ("full", "no_time_attn", "goal_conditioned")


class Config:
    """The network's shape (the golden files' "config" object)."""

    def __init__(self, img=64, patch=16, frames=6, dim=32, blocks=2, heads=4, mlp_hidden=64,
                 decoder_channels=(16, 16, 8, 8), ln_eps=1e-5):
        self.img = img
        self.patch = patch
        self.frames = frames
        self.dim = dim
        self.blocks = blocks
        self.heads = heads
        self.mlp_hidden = mlp_hidden
        self.decoder_channels = list(decoder_channels)
        self.ln_eps = ln_eps
        assert img % patch == 0 and dim % heads == 0
        # "bilinear x2 upsampling between them (14->28->56->112->224)": one
        # upsampling per decoder width brings the token grid back to the image.
        assert (img // patch) * 2 ** len(self.decoder_channels) == img

    @property
    def grid(self):
        return self.img // self.patch

    @property
    def patches(self):
        return self.grid * self.grid

    def as_dict(self):
        return {
            "img": self.img, "patch": self.patch, "frames": self.frames, "dim": self.dim,
            "blocks": self.blocks, "heads": self.heads, "mlp_hidden": self.mlp_hidden,
            "decoder_channels": list(self.decoder_channels), "ln_eps": self.ln_eps,
        }

    @staticmethod
    def from_dict(d):
        return Config(**d)


def split_heads(x, heads):
    """[N, T, D] -> [N, heads, T, D / heads]: head h takes channels
    h * hd .. (h + 1) * hd - 1, consecutive groups of the head width."""
    n, t, d = x.shape
    return x.reshape(n, t, heads, d // heads).transpose(1, 2)


def join_heads(x):
    """[N, heads, T, hd] -> [N, T, heads * hd], the inverse of split_heads."""
    n, h, t, hd = x.shape
    return x.transpose(1, 2).reshape(n, t, h * hd)


def attend(q, k, v, scale):
    """softmax(q k^T * scale) v over the last (key) axis, per head."""
    weights = torch.softmax(torch.matmul(q, k.transpose(-2, -1)) * scale, dim=-1)
    return torch.matmul(weights, v)


class Attention(nn.Module):
    """Multi-head self-attention, as the space and time branches use it:
    "one qkv projection (256 -> 768, no bias), scale 1/sqrt(16) [the head
    width], and an output projection with bias"."""

    def __init__(self, dim, heads):
        super().__init__()
        self.heads = heads
        # q, k, v stacked in that order along the output rows.
        self.qkv = nn.Linear(dim, 3 * dim, bias=False)
        self.proj = nn.Linear(dim, dim, bias=True)

    def forward(self, x):
        """x [N, T, D]: T tokens attend to each other, N independent groups."""
        q, k, v = self.qkv(x).chunk(3, dim=-1)
        q, k, v = (split_heads(t, self.heads) for t in (q, k, v))
        head_dim = q.shape[-1]
        out = attend(q, k, v, 1.0 / math.sqrt(head_dim))
        return self.proj(join_heads(out))


class CrossAttention(nn.Module):
    """The time cross-attention: "separate q, k, v projections (256 -> 256,
    no bias) and an output projection with bias"; multi-head with the same
    head width as the self-attention, but "its scale is 1/sqrt(256) = 1/16
    (not 1/sqrt(16))": one over the square root of the full width D."""

    def __init__(self, dim, heads):
        super().__init__()
        self.heads = heads
        self.dim = dim
        self.fc_q = nn.Linear(dim, dim, bias=False)
        self.fc_k = nn.Linear(dim, dim, bias=False)
        self.fc_v = nn.Linear(dim, dim, bias=False)
        self.fc_o = nn.Linear(dim, dim, bias=True)

    def forward(self, query, key, value):
        """query [N, Tq, D] against key = value [N, Tk, D] -> [N, Tq, D]."""
        q = split_heads(self.fc_q(query), self.heads)
        k = split_heads(self.fc_k(key), self.heads)
        v = split_heads(self.fc_v(value), self.heads)
        out = attend(q, k, v, 1.0 / math.sqrt(self.dim))
        return self.fc_o(join_heads(out))


class Mlp(nn.Module):
    """fc2(GELU(fc1(x))); "GELU is the exact (erf) form"."""

    def __init__(self, dim, hidden):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden, bias=True)
        self.fc2 = nn.Linear(hidden, dim, bias=True)

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(x), approximate="none"))


class Block(nn.Module):
    """One encoder block, "paper semantics", on tokens [B, F, P, D]."""

    def __init__(self, cfg, time_layers):
        super().__init__()
        d, eps = cfg.dim, cfg.ln_eps
        self.time_layers = time_layers
        self.norm1 = nn.LayerNorm(d, eps=eps)
        self.attn = Attention(d, cfg.heads)
        if time_layers:
            self.temporal_norm1 = nn.LayerNorm(d, eps=eps)
            self.temporal_attn = Attention(d, cfg.heads)
            # "the attention output passes through temporal_fc (256 -> 256
            # with bias ...) before the residual add".
            self.temporal_fc = nn.Linear(d, d, bias=True)
            self.fusion_attn = CrossAttention(d, cfg.heads)
            # "LayerNorm is applied to its output before the residual add".
            self.fusion_norm = nn.LayerNorm(d, eps=eps)
        self.norm2 = nn.LayerNorm(d, eps=eps)
        self.mlp = Mlp(d, cfg.mlp_hidden)

    def forward(self, x):
        b, f, p, d = x.shape

        # 1. "space self-attention within each frame (obs and each sub-goal,
        # shared weights), pre-LayerNorm, residual": every frame's P tokens
        # attend to each other, frames apart.
        xs = x.reshape(b * f, p, d)
        xs = xs + self.attn(self.norm1(xs))
        x = xs.reshape(b, f, p, d)

        if self.time_layers:
            obs = x[:, 0]  # [B, P, D]
            goals = x[:, 1:]  # [B, S, P, D]
            s = f - 1

            # 2. "time self-attention across the [S] sub-goal tokens at the
            # same patch position, pre-LayerNorm, residual", through
            # temporal_fc before the add: group by patch position.
            g = goals.permute(0, 2, 1, 3).reshape(b * p, s, d)  # [B * P, S, D]
            g = g + self.temporal_fc(self.temporal_attn(self.temporal_norm1(g)))

            # 3. "time cross-attention: the observation token at each patch
            # position is the query, the [S] sub-goal tokens at that position
            # are keys and values"; "its inputs are NOT layer-normed (q =
            # observation tokens after step 1, k = v = sub-goal tokens after
            # step 2)"; "O += LN_f(CrossAttn(O, G, G))".
            q = obs.reshape(b * p, 1, d)
            o = q + self.fusion_norm(self.fusion_attn(q, g, g))

            # 4. "concatenate obs and sub-goal tokens" (back to frame-major).
            obs = o.reshape(b, 1, p, d)
            goals = g.reshape(b, p, s, d).permute(0, 2, 1, 3)
            x = torch.cat([obs, goals], dim=1)

        # 4. (cont.) "MLP with pre-LayerNorm, residual", per token.
        x = x + self.mlp(self.norm2(x))
        return x


class Upsample2x(nn.Module):
    """Bilinear x2 upsampling, align_corners = False (no parameters: it takes
    the odd indices of the decoder's `net`)."""

    def forward(self, x):
        return F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=False)


class Decoder(nn.Module):
    """"1x1 convolutions 512->256->256->128->128->1 with bilinear x2
    upsampling between them ... No activations and no sigmoid: logits out."
    Run layer by layer: conv, upsample, conv, upsample, ..., conv."""

    def __init__(self, inp, widths):
        super().__init__()
        layers = []
        c = inp
        for w in widths:
            layers.append(nn.Conv2d(c, w, kernel_size=1, bias=True))
            layers.append(Upsample2x())
            c = w
        layers.append(nn.Conv2d(c, 1, kernel_size=1, bias=True))
        self.net = nn.Sequential(*layers)

    def forward(self, x):
        return self.net(x)


class Foldsformer(nn.Module):
    """The network: input [B, 1, F, H, W] depth frames (channel, then frame 0
    the observation, then the sub-goals); output features [B, 2D, g, g],
    pick and place logits [B, 1, H, W]."""

    def __init__(self, cfg, variant="full"):
        super().__init__()
        assert variant in VARIANTS, variant
        if variant == "goal_conditioned":
            assert cfg.frames == 2, "goal-conditioned: the observation and one sub-goal"
        else:
            assert cfg.frames >= 3
        self.cfg = cfg
        self.variant = variant
        d = cfg.dim
        # "Patches 16 x 16 ..., linear embedding to D": a convolution with
        # kernel = stride = patch is exactly that linear map per patch.
        self.patch_embed = nn.Conv2d(1, d, kernel_size=cfg.patch, stride=cfg.patch, bias=True)
        # "learnable spatial position embedding (shared by frames) plus a
        # learnable per-frame time embedding. No class token."
        self.pos_embed = nn.Parameter(torch.zeros(1, cfg.patches, d))
        self.time_embed = nn.Parameter(torch.zeros(1, cfg.frames, d))
        time_layers = variant != "no_time_attn"
        self.blocks = nn.ModuleList([Block(cfg, time_layers) for _ in range(cfg.blocks)])
        # "Final LayerNorm".
        self.norm = nn.LayerNorm(d, eps=cfg.ln_eps)
        # "Two decoders (pick, place), no shared weights", on 2D channels.
        self.decoder_pick = Decoder(2 * d, cfg.decoder_channels)
        self.decoder_place = Decoder(2 * d, cfg.decoder_channels)

    def embed(self, x):
        """[B, 1, F, H, W] -> tokens [B, F, P, D]."""
        b, c, f, h, w = x.shape
        cfg = self.cfg
        assert c == 1 and f == cfg.frames and h == w == cfg.img, x.shape
        frames = x.permute(0, 2, 1, 3, 4).reshape(b * f, 1, h, w)
        # Patch n = row * g + col (row-major), as flatten(2) lays them out.
        t = self.patch_embed(frames).flatten(2).transpose(1, 2)  # [B * F, P, D]
        t = t.reshape(b, f, cfg.patches, cfg.dim)
        # "the position embedding is added to every frame, then the time
        # embedding of that frame" (frame t adds row t).
        t = t + self.pos_embed.unsqueeze(1)  # [1, 1, P, D]
        t = t + self.time_embed.unsqueeze(2)  # [1, F, 1, D]
        return t

    def encode(self, x):
        """The encoder and feature filtering: features [B, 2D, g, g]."""
        t = self.embed(x)
        for block in self.blocks:
            t = block(t)
        t = self.norm(t)
        # '"feature filtering" keeps the observation's tokens and the last
        # sub-goal's tokens, concatenated to a 512-channel 14 x 14 map':
        # channels 0..D-1 the observation's, D..2D-1 the last sub-goal's;
        # pixel (row, col) of the map is patch row * g + col.
        b, g = t.shape[0], self.cfg.grid
        kept = torch.cat([t[:, 0], t[:, -1]], dim=-1)  # [B, P, 2D]
        return kept.transpose(1, 2).reshape(b, 2 * self.cfg.dim, g, g)

    def forward(self, x):
        features = self.encode(x)
        return {
            "features": features,
            "pick_logits": self.decoder_pick(features),
            "place_logits": self.decoder_place(features),
        }


def param_count(model):
    return sum(p.numel() for p in model.parameters())


def load_weights(model, weights):
    """Loads `weights` (name -> tensor, without the `weights.` prefix) into
    `model`. Every parameter of the model must be there with its shape;
    extra names are allowed only for parameters the variant does not have
    (no_time_attn ignores the time layers of a full file)."""
    own = model.state_dict()
    missing = [k for k in own if k not in weights]
    if missing:
        raise KeyError(f"weights lack {missing}")
    for k, v in own.items():
        if tuple(weights[k].shape) != tuple(v.shape):
            raise ValueError(f"{k}: shape {tuple(weights[k].shape)}, the model wants {tuple(v.shape)}")
    extra = [k for k in weights if k not in own]
    allowed = ("temporal_", "fusion_")
    if any(not any(a in k for a in allowed) for k in extra):
        raise KeyError(f"unknown weights {extra}")
    model.load_state_dict({k: weights[k] for k in own}, strict=True)
    return model
