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


@pytest.fixture(params=[False, True], ids=["post_ln", "pre_ln"])
def transformer(request):
    """The authors' post-LN blocks and the pre-LN ablation (``pre_norm``): every property
    of the decoding holds for both."""
    return make_transformer(n_embd=32, n_head=2, n_block=2, pre_norm=request.param)
