import pytest
import torch

from uav_marl.modules import MultiAgentTransformer


def make_transformer(obs_dim=7, n_actions=5, n_agents=4, *, scale=0.7, **kwargs):
    """A MAT whose weights are re-drawn large, so that every input visibly moves the output
    (the authors' 0.01 output gain makes a fresh model nearly constant)."""
    torch.manual_seed(0)
    mat = MultiAgentTransformer(obs_dim, n_actions, n_agents, **kwargs)
    with torch.no_grad():
        for p in mat.parameters():
            if p.ndim >= 2:
                p.normal_(0.0, scale / p.shape[-1] ** 0.5 * 2)
    return mat


@pytest.fixture(
    params=[
        {},
        {"pre_norm": True},
        {"block_mlp": False, "head_hidden": False},
        {"block_mlp": False, "pre_norm": True},
    ],
    ids=["post_ln", "pre_ln", "shallow_post_ln", "shallow_pre_ln"],
)
def transformer(request):
    """The authors' post-LN blocks and the ablations of their structure (pre-LN blocks
    ``pre_norm``; attention-only blocks ``block_mlp=False`` and one-Linear heads
    ``head_hidden=False``): every property of the decoding holds for each."""
    return make_transformer(n_embd=32, n_head=2, n_block=2, **request.param)
