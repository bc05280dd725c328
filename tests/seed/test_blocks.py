"""Building blocks: identity at init (AdaLN-Zero), SE gate, PointNet++ sampling and grouping."""

import torch

from fmlog.seed.checkpoint import build_network
from fmlog.seed.config import MODEL_PRESETS
from fmlog.seed.pointnet import ball_query, farthest_point_sample
from fmlog.seed.se_block import SETransformerBlock, SqueezeExcite


def test_block_starts_as_identity():
    torch.manual_seed(0)
    blk = SETransformerBlock(dim=32, cond_dim=40, num_heads=4, mlp_ratio=2.0, num_tokens=128, se_reduction=8)
    x, c = torch.randn(3, 128, 32), torch.randn(3, 40)
    assert torch.equal(blk(x, c), x)
    # ... and stops being one once the modulation is non-zero
    torch.nn.init.normal_(blk.ada[1].weight)
    assert not torch.allclose(blk(x, c), x)


def test_every_fm_block_is_identity_and_head_outputs_zero_at_init():
    torch.manual_seed(0)
    net = build_network("fm", MODEL_PRESETS["tiny"])
    c = torch.randn(2, net.cfg.cond_dim)
    h = torch.randn(2, 128, net.cfg.latent_dim)
    for blk in [*net.in_blocks, net.mid_block, *net.out_blocks]:
        assert torch.equal(blk(h, c), h)
    enc = net.encode(torch.rand(2, 128, 4).round(), torch.randn(2, 6), torch.randn(2, 6))
    assert torch.equal(net(x=torch.randn(2, 128, 6), t=torch.rand(2), cond=enc), torch.zeros(2, 128, 6))


def test_squeeze_excite_gates_each_token_by_a_scalar():
    torch.manual_seed(0)
    se = SqueezeExcite(num_tokens=16, reduction=4)
    x = torch.randn(2, 16, 8)
    ratio = se(x) / x  # (B, T, C): one gate per token, constant across channels, in (0, 1)
    assert torch.allclose(ratio, ratio[..., :1].expand_as(ratio), atol=1e-5)
    assert bool(((ratio > 0) & (ratio < 1)).all())


def test_farthest_point_sample_matches_brute_force_and_is_deterministic():
    g = torch.Generator().manual_seed(1)
    xyz = torch.rand(2, 50, 3, generator=g)
    idx = farthest_point_sample(xyz, 10)
    assert torch.equal(idx, farthest_point_sample(xyz, 10)) and bool((idx[:, 0] == 0).all())
    for b in range(2):
        chosen = [0]
        for _ in range(9):
            d = torch.cdist(xyz[b], xyz[b, chosen]).min(dim=1).values
            chosen.append(int(d.argmax()))
        assert idx[b].tolist() == chosen


def test_ball_query_returns_only_points_inside_radius():
    g = torch.Generator().manual_seed(2)
    xyz = torch.rand(1, 200, 3, generator=g)
    centres = xyz[:, :5]
    idx = ball_query(xyz, centres, 0.2, 8)
    assert idx.shape == (1, 5, 8)
    d = torch.linalg.norm(xyz[0, idx[0]] - centres[0, :, None], dim=-1)
    assert bool((d <= 0.2 + 1e-6).all())
    for p in range(5):  # the first hits are the lowest-index points inside the ball
        inside = torch.nonzero(torch.linalg.norm(xyz[0] - centres[0, p], dim=-1) <= 0.2).flatten()[:8]
        assert idx[0, p, : len(inside)].tolist() == inside.tolist()


def test_one_shared_memory_gives_what_a_repeated_memory_gives():
    """Cross-attention to one memory (1, P, C) shared by B rows (`EncodedCondition.for_seeds`: one problem's
    seeds) gives nn.MultiheadAttention's answer on the memory repeated B times, in the block and in the net."""
    import dataclasses

    torch.manual_seed(0)
    blk = SETransformerBlock(dim=32, cond_dim=40, num_heads=4, mlp_ratio=2.0, num_tokens=16, se_reduction=8,
                             cross_attention=True)
    torch.nn.init.normal_(blk.ada[1].weight, std=0.2)  # modulation on, so the cross-attention sublayer counts
    x, c, mem = torch.randn(5, 16, 32), torch.randn(5, 40), torch.randn(1, 24, 32)
    with torch.inference_mode():
        shared, repeated = blk(x, c, mem), blk(x, c, mem.expand(5, -1, -1).contiguous())
        assert torch.allclose(shared, repeated, atol=1e-6, rtol=1e-5)
        assert not torch.allclose(shared, blk(x, c, torch.randn(1, 24, 32)), atol=1e-3)  # the memory matters
    net = build_network("fm", dataclasses.replace(MODEL_PRESETS["tiny"], cross_attention=True)).eval()
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.05 * torch.randn_like(p))
    with torch.inference_mode():
        enc = net.encode(torch.cat([torch.rand(1, 128, 3) - 0.5, torch.randint(0, 2, (1, 128, 1)).float()], -1),
                         torch.randn(1, 6), torch.randn(1, 6))
        xt, t = torch.randn(4, net.cfg.num_tokens, 6), torch.rand(4)
        assert enc.for_seeds(4).local_tokens.shape[0] == 1
        assert torch.allclose(net(x=xt, t=t, cond=enc.for_seeds(4)), net(x=xt, t=t, cond=enc.repeat(4)), atol=1e-6, rtol=1e-5)
