import pytest
import torch

from uav_marl.modules import MultiAgentTransformer

from .conftest import make_transformer


def test_logits_of_agent_i_ignore_actions_of_agents_from_i_on(transformer):
    obs = torch.randn(16, 4, 7)
    _, rep = transformer.encode(obs)
    action = torch.randint(0, 5, (16, 4))
    logits = transformer.decode(rep, action)
    for i in range(4):
        changed = action.clone()
        changed[:, i:] = (changed[:, i:] + torch.randint(1, 5, changed[:, i:].shape)) % 5
        other = transformer.decode(rep, changed)
        assert torch.allclose(other[:, : i + 1], logits[:, : i + 1], atol=1e-6), i


def test_logits_of_agent_i_depend_on_actions_of_earlier_agents(transformer):
    obs = torch.randn(16, 4, 7)
    _, rep = transformer.encode(obs)
    action = torch.randint(0, 5, (16, 4))
    logits = transformer.decode(rep, action)
    for j in range(3):  # change agent j's action only: every later agent must notice
        changed = action.clone()
        changed[:, j] = (changed[:, j] + 1) % 5
        other = transformer.decode(rep, changed)
        for i in range(j + 1, 4):
            assert (other[:, i] - logits[:, i]).abs().max() > 1e-3, (j, i)


def test_sampled_log_prob_equals_teacher_forced_log_prob(transformer):
    obs = torch.randn(64, 4, 7)
    _, rep = transformer.encode(obs)
    action, log_prob = transformer.sample(rep)
    logits = transformer.decode(rep, action)
    forced = torch.log_softmax(logits, -1).gather(-1, action.unsqueeze(-1)).squeeze(-1)
    assert torch.allclose(log_prob, forced, atol=1e-5)
    assert log_prob.std() > 0.05  # a non-trivial policy, not a uniform one


def test_without_autoregression_no_agent_sees_earlier_actions():
    """``autoregressive=False``: changing any agent's action moves nobody's logits, and the
    agent-after-agent sampling still gives the teacher-forced log-probs."""
    mat = make_transformer(n_embd=32, n_head=2, n_block=2, autoregressive=False)
    obs = torch.randn(16, 4, 7)
    _, rep = mat.encode(obs)
    action = torch.randint(0, 5, (16, 4))
    logits = mat.decode(rep, action)
    changed = (action + torch.randint(1, 5, action.shape)) % 5
    assert torch.allclose(mat.decode(rep, changed), logits, atol=1e-6)
    sampled, log_prob = mat.sample(rep)
    forced = torch.log_softmax(mat.decode(rep, sampled), -1)
    assert torch.allclose(log_prob, forced.gather(-1, sampled.unsqueeze(-1)).squeeze(-1), atol=1e-5)
    greedy, _ = mat.sample(rep, deterministic=True)
    assert torch.equal(greedy, logits.argmax(-1))  # each agent's own argmax
    assert (logits[:, 1:] - logits[:, :1]).abs().max() > 1e-3  # agents still differ (by obs)


def test_without_encoder_attention_an_agent_is_encoded_from_its_own_observation():
    """``encoder_attention=False``: changing agent j's observation moves only agent j's
    encoding and value (with attention it moves every agent's)."""
    for attention in (True, False):
        mat = make_transformer(n_embd=32, n_head=2, n_block=2, encoder_attention=attention)
        obs = torch.randn(8, 4, 7)
        value, rep = mat.encode(obs)
        moved = obs.clone()
        moved[:, 2] += torch.randn(8, 7)
        other_value, other_rep = mat.encode(moved)
        change = (other_rep - rep).abs().amax(-1)  # [8, 4]
        assert change[:, 2].min() > 1e-3
        others = change[:, [0, 1, 3]]
        assert (others.min() > 1e-4) if attention else torch.equal(others, torch.zeros_like(others))
        assert attention or torch.equal(other_value[:, [0, 1, 3]], value[:, [0, 1, 3]])


def test_deterministic_decoding_is_greedy_given_earlier_choices(transformer):
    obs = torch.randn(32, 4, 7)
    _, rep = transformer.encode(obs)
    action, _ = transformer.sample(rep, deterministic=True)
    assert torch.equal(transformer.decode(rep, action).argmax(-1), action)
    again, _ = transformer.sample(rep, deterministic=True)
    assert torch.equal(action, again)


@pytest.mark.parametrize("batch", [(), (3,), (2, 5)])
@pytest.mark.parametrize("n_agents", [1, 4, 13])
def test_shapes_for_any_leading_dims_and_agent_counts(batch, n_agents):
    mat = make_transformer(n_agents=n_agents, n_embd=16)
    obs = torch.randn(*batch, n_agents, 7)
    value, rep = mat.encode(obs)
    assert value.shape == (*batch, n_agents, 1) and rep.shape == (*batch, n_agents, 16)
    action, log_prob = mat.sample(rep)
    assert action.shape == (*batch, n_agents) and action.dtype == torch.long
    assert log_prob.shape == (*batch, n_agents)
    logits, value2 = mat(obs, action)
    assert logits.shape == (*batch, n_agents, 5)
    assert torch.allclose(value, value2)
    forced = torch.log_softmax(logits, -1).gather(-1, action.unsqueeze(-1)).squeeze(-1)
    assert torch.allclose(log_prob, forced, atol=1e-5)


def test_shifted_actions_start_token_and_one_hots():
    mat = MultiAgentTransformer(3, 5, 3)
    shifted = mat.shifted_actions(torch.tensor([[2, 4, 1]]))
    expected = torch.zeros(1, 3, 6)
    expected[0, 0, 0] = 1  # start token
    expected[0, 1, 1 + 2] = 1  # a_0 = 2
    expected[0, 2, 1 + 4] = 1  # a_1 = 4; a_2 is never an input
    assert torch.equal(shifted, expected)


def test_every_parameter_receives_a_gradient():
    mat = MultiAgentTransformer(7, 5, 4, n_block=2, n_head=2, n_embd=16)
    logits, value = mat(torch.randn(8, 4, 7), torch.randint(0, 5, (8, 4)))
    (logits.square().sum() + value.sum()).backward()
    missing = [
        name for name, p in mat.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0
    ]
    assert missing == []


def test_initialisation_follows_the_authors():
    mat = MultiAgentTransformer(7, 5, 4, n_embd=64)
    w = mat.logit_head[-1].weight  # output layer: orthogonal with gain 0.01
    assert torch.allclose(w @ w.T, torch.eye(5) * 1e-4, atol=1e-8)
    w = mat.obs_embedding[1].weight  # followed by GELU: gain sqrt(2)
    assert torch.allclose(w.T @ w, torch.eye(7) * 2.0, atol=1e-5)
    assert mat.action_embedding[0].bias is None
    assert all(
        m.bias.abs().sum() == 0
        for m in mat.modules()
        if isinstance(m, torch.nn.Linear) and m.bias is not None
    )


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"n_agents": 0}, "n_agents"),
        ({"obs_dim": -1}, "obs_dim"),
        ({"n_embd": 30, "n_head": 4}, "n_head"),
        ({"n_block": 0}, "n_block"),
    ],
)
def test_bad_sizes(kwargs, name):
    args = {"obs_dim": 7, "n_actions": 5, "n_agents": 4} | kwargs
    with pytest.raises(ValueError, match=name):
        MultiAgentTransformer(
            args.pop("obs_dim"), args.pop("n_actions"), args.pop("n_agents"), **args
        )


def test_wrong_observation_shape_is_reported():
    mat = MultiAgentTransformer(7, 5, 4)
    with pytest.raises(ValueError, match=r"\[\*B, 4, 7\]"):
        mat.encode(torch.randn(2, 3, 7))


def test_block_gain_sets_the_scale_of_the_blocks_inner_layers_only():
    """``block_gain`` is the orthogonal gain of the attention projections and each MLP's
    second layer (every singular value equals it); the heads' output layers stay at 0.01, and
    at full scale the encoder's blocks move the representation that they leave almost
    unchanged at the authors' 0.01."""
    obs = torch.randn(32, 4, 7)
    moved = {}
    for gain in (0.01, 1.0):
        torch.manual_seed(0)
        mat = MultiAgentTransformer(7, 5, 4, n_embd=16, n_block=2, block_gain=gain)
        blocks = [*mat.encoder_blocks, *mat.decoder_blocks]
        inner = [b.mlp[2].weight for b in blocks]
        for block in blocks:
            for attn in (
                getattr(block, name, None) for name in ("attn", "self_attn", "cross_attn")
            ):
                if attn is not None:
                    inner += [
                        attn.query.weight,
                        attn.key.weight,
                        attn.value.weight,
                        attn.proj.weight,
                    ]
        for weight in inner:
            assert torch.allclose(
                torch.linalg.svdvals(weight.detach()), torch.full((16,), gain), rtol=1e-4
            )
        for head in (mat.logit_head, mat.value_head):
            assert torch.allclose(
                torch.linalg.svdvals(head[3].weight.detach()).max(), torch.tensor(0.01), rtol=1e-4
            )
        with torch.no_grad():
            start = mat.encoder_ln(mat.obs_embedding(obs))
            _, rep = mat.encode(obs)
        moved[gain] = (rep - start).norm() / start.norm()
    assert moved[0.01] < 0.05 < moved[1.0]
    with pytest.raises(ValueError, match="block_gain"):
        MultiAgentTransformer(7, 5, 4, block_gain=0.0)


def test_pre_norm_blocks_add_to_an_unnormalised_stream():
    """``pre_norm``: each encoder block adds ``f(LN(x))`` to its input (the stream is not
    normalised inside the blocks), the encoder output is normalised once at the end, and the
    post-LN default normalises after every addition instead: the two differ."""
    obs = torch.randn(8, 4, 7)
    pre = make_transformer(n_embd=16, n_block=1, pre_norm=True)
    post = make_transformer(n_embd=16, n_block=1, pre_norm=False)
    block = pre.encoder_blocks[0]
    with torch.no_grad():
        x = pre.obs_embedding(obs)
        h = x + block.attn(block.ln1(x), block.ln1(x), causal=False)
        expected = pre.encoder_ln(h + block.mlp(block.ln2(h)))
        _, rep = pre.encode(obs)
        _, rep_post = post.encode(obs)
    assert torch.allclose(rep, expected, atol=1e-6)
    assert (rep - rep_post).abs().max() > 1e-3


def test_head_norm_false_drops_the_heads_layernorm_only():
    """``head_norm=False``: neither head holds a LayerNorm (an Identity in its place, so the
    output layer keeps its index), the blocks keep theirs, and decoding is still exact."""
    mat = make_transformer(n_embd=16, n_block=1, head_norm=False)
    for head in (mat.logit_head, mat.value_head):
        assert not any(isinstance(m, torch.nn.LayerNorm) for m in head)
        assert isinstance(head[3], torch.nn.Linear)
    assert any(isinstance(m, torch.nn.LayerNorm) for m in mat.encoder_blocks.modules())
    obs = torch.randn(32, 4, 7)
    _, rep = mat.encode(obs)
    action, log_prob = mat.sample(rep)
    forced = torch.log_softmax(mat.decode(rep, action), -1)
    assert torch.allclose(log_prob, forced.gather(-1, action.unsqueeze(-1)).squeeze(-1), atol=1e-5)


def test_attention_only_blocks_and_one_linear_heads_are_what_they_say():
    """``block_mlp=False``: each block is its attention sublayers alone (post-LN: the
    decoder block's output is ``LN(rep + cross-attention)``), no MLP parameters exist;
    ``head_hidden=False``: each head is one Linear of gain 0.01 on the normalised stream."""
    mat = make_transformer(n_embd=16, n_block=1, block_mlp=False, head_hidden=False)
    assert not any(n.endswith(("mlp.0.weight", "ln3.weight")) for n, _ in mat.named_parameters())
    for head in (mat.logit_head, mat.value_head):
        assert len(head) == 1 and isinstance(head[0], torch.nn.Linear)
    fresh = MultiAgentTransformer(7, 5, 4, n_embd=16, head_hidden=False)
    assert torch.linalg.matrix_norm(fresh.logit_head[0].weight.detach(), 2).item() == (
        pytest.approx(0.01, rel=1e-4)
    )
    obs, action = torch.randn(8, 4, 7), torch.randint(0, 5, (8, 4))
    with torch.no_grad():
        enc = mat.encoder_blocks[0]
        x = mat.encoder_ln(mat.obs_embedding(obs))
        rep_expected = enc.ln1(x + enc.attn(x, x, causal=False))
        value, rep = mat.encode(obs)
        dec = mat.decoder_blocks[0]
        y = mat._embed_actions(mat.shifted_actions(action))
        y = dec.ln1(y + dec.self_attn(y, y, causal=True))
        y = dec.ln2(rep + dec.cross_attn(rep, y, causal=True))
        logits = mat.decode(rep, action)
    assert torch.allclose(rep, rep_expected, atol=1e-6)
    assert torch.allclose(logits, mat.logit_head[0](y), atol=1e-6)
    assert torch.allclose(value, mat.value_head[0](rep), atol=1e-6)
