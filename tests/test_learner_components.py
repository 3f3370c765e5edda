"""Normaliser, HER sampling, the DDPG + BC update and the target networks."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from scape.learner.ddpg_bc import AgentConfig, DDPGBC
from scape.learner.her_replay import EpisodeBuffer
from scape.learner.normalizer import Normalizer
from scape.learner.trainer import TrainConfig, TrainError


def test_normalizer_statistics_floor_and_clips():
    rng = np.random.default_rng(0)
    x = rng.normal([1.0, -3.0, 0.0], [2.0, 0.5, 0.0], size=(5000, 3))
    x[0, 0] = 1e6  # pre-clipped to 200 before it enters the statistics
    norm = Normalizer(3)
    norm.update(x[:2000])
    norm.update(x[2000:])
    clipped = np.clip(x, -200, 200)
    np.testing.assert_allclose(norm.mean, clipped.mean(0), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(norm.std[:2], clipped.std(0)[:2], rtol=1e-6)
    assert norm.std[2] == pytest.approx(0.01)          # std floor
    z = norm.normalize(torch.tensor([[1e9, -1e9, 0.5]])).numpy()
    assert z[0, 0] == pytest.approx(5.0) and z[0, 1] == pytest.approx(-5.0)  # clip 5
    np.testing.assert_allclose(norm.normalize(torch.tensor(x[:10], dtype=torch.float32)).numpy(),
                               norm.normalize_np(x[:10]), atol=1e-5)
    other = Normalizer(3)
    other.load_state_dict(norm.state_dict())
    np.testing.assert_array_equal(other.std, norm.std)


def _reward(ag, g, info):
    return -(np.abs(ag[..., 0] - g[..., 0]) > 0.05).astype(np.float32) - info["force_est"][..., 0]


def _buffer(n_episodes=6, T=10):
    buf = EpisodeBuffer(T, 2, 1, 1, 10_000, {"force_est": (2,)})
    for e in range(n_episodes):
        ag = (100 * e + np.arange(T + 1, dtype=np.float32))[:, None]   # encodes (episode, t)
        buf.store({"observation": np.concatenate([ag, ag], 1), "achieved_goal": ag,
                   "desired_goal": np.full((T, 1), -1.0, np.float32),
                   "action": np.zeros((T, 1), np.float32),
                   "info": {"force_est": np.stack([ag[1:, 0] * 1e-4, np.zeros(T)], 1)}})
    return buf


def test_her_future_relabelling_is_vectorised_and_correct():
    T = 10
    buf = _buffer(T=T)
    rng = np.random.default_rng(1)
    s = buf.sample(20_000, rng, _reward, future_p=0.8)
    ep, t = (s["o"][:, 0] // 100).astype(int), (s["o"][:, 0] % 100).astype(int)
    relabelled = s["g"][:, 0] >= 0
    assert abs(relabelled.mean() - 0.8) < 0.02                      # k = 4 -> p = 0.8
    g_ep, g_t = (s["g"][relabelled, 0] // 100).astype(int), (s["g"][relabelled, 0] % 100).astype(int)
    assert np.all(g_ep == ep[relabelled])                            # same episode
    assert np.all(g_t > t[relabelled]) and np.all(g_t <= T)          # strictly in the future
    assert np.all(s["o2"][:, 0] == s["o"][:, 0] + 1)
    # reward recomputed from the next achieved goal and the (relabelled) goal; the force term is
    # the transition's own (state), never relabelled
    expected = _reward(s["o2"][:, :1], s["g"], {"force_est": np.stack(
        [s["o2"][:, 0] * 1e-4, np.zeros(len(ep))], 1)})
    np.testing.assert_allclose(s["r"], expected, rtol=1e-6)
    # the transition right before the future goal gets the task reward 0
    hit = relabelled & (s["g"][:, 0] == s["o2"][:, 0])
    assert hit.any() and np.all(s["r"][hit] > -0.1)


@pytest.mark.parametrize("future_p", [0.0, 0.5])
def test_her_relabels_the_share_of_goals_replay_k_sets(future_p):
    """--replay-k 0 leaves every goal the episode's own; k = 1 relabels half."""
    s = _buffer(T=10).sample(20_000, np.random.default_rng(2), _reward, future_p=future_p)
    relabelled = s["g"][:, 0] >= 0
    assert abs(relabelled.mean() - future_p) < 0.02


def test_buffer_ring_and_state_dict_roundtrip():
    buf = EpisodeBuffer(10, 2, 1, 1, 30, {"force_est": (2,)})   # 3 episodes
    full = _buffer(n_episodes=5)
    for e in range(5):
        buf.store({"observation": full.obs[e], "achieved_goal": full.ag[e],
                   "desired_goal": full.g[e], "action": full.u[e],
                   "info": {"force_est": full.info["force_est"][e]}})
    assert buf.size == 3 and buf.next == 2
    assert buf.ag[0, 0, 0] == 300 and buf.ag[2, 0, 0] == 200
    other = EpisodeBuffer(10, 2, 1, 1, 30, {"force_est": (2,)})
    other.load_state_dict(buf.state_dict())
    np.testing.assert_array_equal(other.obs[:3], buf.obs[:3])
    assert (other.size, other.next) == (3, 2)


def _agent(q_filter=True, q_weight=0.001, seed=0, hidden=32, matmul_dtype="float32", compile=False,
           algorithm="ddpg", cloned_dims=0, filter_critic="first", filter_margin="none",
           workers=1, cloning_rows=128, filter_scope="action", q_term="fixed"):
    torch.manual_seed(seed)
    a = DDPGBC(AgentConfig(obs_dim=3, goal_dim=1, action_dim=2, T=20, hidden=hidden,
                           q_filter=q_filter, q_weight=q_weight, matmul_dtype=matmul_dtype,
                           compile=compile, algorithm=algorithm, cloned_dims=cloned_dims,
                           filter_critic=filter_critic, filter_margin=filter_margin,
                           workers=workers, cloning_rows=cloning_rows,
                           filter_scope=filter_scope, stiffness_dims=1, q_term=q_term))
    rng = np.random.default_rng(seed)
    a.o_norm.update(rng.normal(size=(100, 3)))
    a.g_norm.update(rng.normal(size=(100, 1)))
    return a


def _batch(n=64, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (torch.randn(n, 3, generator=g), torch.randn(n, 1, generator=g),
            torch.randn(n, 3, generator=g), torch.rand(n, 2, generator=g) * 2 - 1,
            -torch.rand(n, generator=g))


def _reference_step(agent: DDPGBC, o, g, o2, u, r, n_bc):
    """The losses of the paper written out plainly, applied with fresh Adam states (cloning only
    the first ``cloned_dims`` action entries when that is set; with the filter's TD-error margin
    when ``filter_margin`` is set)."""
    c = agent.cfg
    actor, critic = copy.deepcopy(agent.actor), copy.deepcopy(agent.critic)
    x = agent.inputs(o, g)
    x2 = agent.inputs(o2, g)
    with torch.no_grad():
        y = torch.clamp(r + c.gamma * agent.critic_target(x2, agent.actor_target(x2)).squeeze(-1),
                        -1.0 / (1.0 - c.gamma), 0.0)
    q = critic(x, u).squeeze(-1)
    critic_loss = torch.mean((y - q) ** 2)
    pi = actor(x)
    q_pi = critic(x, pi).squeeze(-1)
    actor_loss = -c.q_weight * q_pi.mean() + c.q_weight * (pi ** 2).mean()
    if n_bc:
        d = slice(len(o) - n_bc, None)
        margin = critic_loss.sqrt() if c.filter_margin == "td-error" else 0.0
        mask = (q[d] > q_pi[d] - margin).float() if c.q_filter else torch.ones(n_bc)
        cloned = slice(0, c.cloned_dims or None)
        actor_loss = actor_loss + c.bc_weight * torch.sum(mask.detach() *
                                                          ((pi[d, cloned] - u[d, cloned]) ** 2).sum(-1))
    c_opt = torch.optim.Adam(critic.parameters(), lr=c.lr_critic)
    a_opt = torch.optim.Adam(actor.parameters(), lr=c.lr_actor)
    c_grads = torch.autograd.grad(critic_loss, list(critic.parameters()))
    a_grads = torch.autograd.grad(actor_loss, list(actor.parameters()))
    for p, gr in zip(critic.parameters(), c_grads):
        p.grad = gr
    for p, gr in zip(actor.parameters(), a_grads):
        p.grad = gr
    c_opt.step()
    a_opt.step()
    return actor, critic


@pytest.mark.parametrize("q_filter,n_bc,q_weight,cloned_dims,filter_margin", [
    (True, 32, 0.001, 0, "none"), (False, 32, 0.001, 0, "none"), (True, 0, 1.0, 0, "none"),
    (True, 32, 0.001, 1, "none"), (True, 32, 0.001, 0, "td-error")])
def test_update_matches_the_written_out_losses(q_filter, n_bc, q_weight, cloned_dims,
                                               filter_margin):
    agent = _agent(q_filter=q_filter, q_weight=q_weight, cloned_dims=cloned_dims,
                   filter_margin=filter_margin)
    batch = _batch()
    ref_actor, ref_critic = _reference_step(agent, *batch, n_bc)
    agent.update(*batch, n_bc=n_bc)
    for p, q in zip(agent.actor.parameters(), ref_actor.parameters()):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)
    for p, q in zip(agent.critic.parameters(), ref_critic.parameters()):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)
    stats = agent.pop_stats()
    assert np.isfinite(stats["mean_q"]) and np.isfinite(stats["critic_loss"])
    if n_bc:
        assert 0.0 <= stats["bc_filter_pass"] <= 1.0
        if not q_filter:
            assert stats["bc_filter_pass"] == 1.0


def _assert_same_training(a: DDPGBC, b: DDPGBC, rtol: float, atol: float) -> None:
    """Both agents hold the same weights and logged the same statistics."""
    for p, q in zip(list(a.actor.parameters()) + list(a.critic.parameters()),
                    list(b.actor.parameters()) + list(b.critic.parameters())):
        torch.testing.assert_close(p, q, rtol=rtol, atol=atol)
    sa, sb = a.pop_stats(), b.pop_stats()
    for key in sa:
        assert sb[key] == pytest.approx(sa[key], rel=rtol, abs=atol)


def test_a_larger_batch_weighs_the_cloning_as_averaged_workers_do():
    """--batch-size 1024 at one worker (512 cloning rows) takes the step that 4 workers' batches
    of 256 take on the same rows; at 256 rows per worker the summed cloning term would weigh
    4 x as much and the step would differ."""
    batch = _batch(n=1024, seed=7)
    large = _agent(cloning_rows=512)
    workers = _agent(workers=4)
    unscaled = _agent()
    for agent in (large, workers, unscaled):
        agent.update(*batch, n_bc=512)
    _assert_same_training(large, workers, rtol=1e-5, atol=1e-6)
    assert not all(torch.allclose(p, q) for p, q in zip(large.actor.parameters(),
                                                         unscaled.actor.parameters()))


@pytest.mark.parametrize("cloned_dims,filter_margin,filter_scope", [
    (0, "none", "action"), (1, "none", "action"), (0, "td-error", "action"), (0, "none", "parts"),
    (1, "td-error", "parts"), (0, "td-error-pose", "parts")])
def test_explicit_backward_equals_autograd(cloned_dims, filter_margin, filter_scope):
    a = _agent(cloned_dims=cloned_dims, filter_margin=filter_margin, filter_scope=filter_scope)
    b = _agent(cloned_dims=cloned_dims, filter_margin=filter_margin, filter_scope=filter_scope)
    batch = _batch(seed=5)
    for _ in range(3):
        a.update(*batch, n_bc=32)
        b.update_autograd(*batch, n_bc=32)
    _assert_same_training(a, b, rtol=1e-4, atol=1e-5)


def test_random_actions_of_the_stiffness_scope_draw_only_the_last_entries():
    """act(random_eps=1, random_last=m): the first entries stay the policy's (noise 0 here), the
    last m are drawn; random_last=0 draws the whole action."""
    agent, o, g = _agent(), np.zeros(3), np.zeros(1)
    greedy = agent.act(o, g, np.random.default_rng(0))
    part = agent.act(o, g, np.random.default_rng(1), 0.0, 1.0, random_last=1)
    whole = agent.act(o, g, np.random.default_rng(1), 0.0, 1.0)
    assert part[0] == greedy[0] and part[1] != greedy[1] and -1.0 <= part[1] <= 1.0
    assert whole[0] != greedy[0] and whole[1] == part[1]


def _returns_near(agent: DDPGBC, q: float) -> DDPGBC:
    """The agent with its critics' output bias set so that Q starts near ``q``."""
    with torch.no_grad():
        for critic in (agent.critic, agent.critic_target):
            critic.body[-1].bias.fill_(q)
    agent._refresh_stacks()
    return agent


def test_the_normalized_q_term_divides_the_q_gradient_by_the_mean_return():
    """--q-term normalized: the explicit backward equals autograd; the actor's Q term is the
    paper's while |Q| < 1 and w_q / mean |Q(s, pi(s))| beyond, so that at Q near -8 the actor's
    step differs from the fixed weight's."""
    batch = _batch(seed=5)
    a = _returns_near(_agent(q_term="normalized"), -8.0)
    b = _returns_near(_agent(q_term="normalized"), -8.0)
    for _ in range(3):
        a.update(*batch, n_bc=32)
        b.update_autograd(*batch, n_bc=32)
    _assert_same_training(a, b, rtol=1e-4, atol=1e-5)

    normalized, fixed = (_returns_near(_agent(q_term=t), -8.0) for t in ("normalized", "fixed"))
    x = normalized.inputs(batch[0], batch[1])
    with torch.no_grad():
        mean_q = normalized.critic(x, normalized.actor(x)).abs().mean().item()
    assert mean_q > 4.0
    for agent in (normalized, fixed):
        agent.update_autograd(*batch, n_bc=32)
    assert not all(torch.allclose(p, q, rtol=1e-5, atol=1e-7)
                   for p, q in zip(normalized.actor.parameters(), fixed.actor.parameters()))
    assert normalized.q_term_scale(torch.full((4,), -mean_q)).item() == pytest.approx(1 / mean_q)
    assert normalized.q_term_scale(torch.full((4,), -0.5)).item() == 1.0
    assert fixed.q_term_scale(torch.full((4,), -8.0)).item() == 1.0


def _td3_reference_step(agent: DDPGBC, o, g, o2, u, r, n_bc, noise):
    """TD3's first update (the actor steps) written out plainly, with fresh Adam states; the
    Q-filter asks the critic of ``agent.cfg.filter_critic``, with that critic's TD-error margin
    when ``agent.cfg.filter_margin`` is set."""
    c = agent.cfg
    actor, critics = copy.deepcopy(agent.actor), [copy.deepcopy(agent.critic),
                                                   copy.deepcopy(agent.critic2)]
    x, x2 = agent.inputs(o, g), agent.inputs(o2, g)
    with torch.no_grad():
        a2 = torch.clamp(agent.actor_target(x2) + noise, -1.0, 1.0)
        q_next = torch.minimum(agent.critic_target(x2, a2), agent.critic2_target(x2, a2)).squeeze(-1)
        y = torch.clamp(r + c.gamma * q_next, -1.0 / (1.0 - c.gamma), 0.0)
    critic_losses = [torch.mean((y - critic(x, u).squeeze(-1)) ** 2) for critic in critics]
    pi = actor(x)
    q_pi = critics[0](x, pi).squeeze(-1)
    judge = 1 if c.filter_critic == "second" else 0
    margin = critic_losses[judge].detach().sqrt() if c.filter_margin == "td-error" else 0.0
    d = slice(len(o) - n_bc, None)
    mask = (critics[judge](x, u).squeeze(-1)[d]
            > critics[judge](x, pi).squeeze(-1)[d] - margin).float().detach()
    actor_loss = (-c.q_weight * q_pi.mean() + c.q_weight * (pi ** 2).mean()
                  + c.bc_weight * torch.sum(mask * ((pi[d] - u[d]) ** 2).sum(-1)))
    nets = [actor] + critics
    for net, loss, lr in zip(nets, [actor_loss] + critic_losses, (c.lr_actor, c.lr_critic, c.lr_critic)):
        grads = torch.autograd.grad(loss, list(net.parameters()))
        for p, grad in zip(net.parameters(), grads):
            p.grad = grad
        torch.optim.Adam(net.parameters(), lr=lr).step()
    return nets


@pytest.mark.parametrize("filter_critic,filter_margin", [
    ("first", "none"), ("second", "none"), ("first", "td-error"), ("second", "td-error")])
def test_td3_update_matches_the_written_out_losses(filter_critic, filter_margin):
    agent = _agent(algorithm="td3", filter_critic=filter_critic, filter_margin=filter_margin)
    batch = _batch()
    torch.manual_seed(11)
    noise, actor_step = agent._td3_step_inputs(len(batch[0]))
    assert actor_step and noise.abs().max() <= 0.5 and noise.std() > 0.1
    reference = _td3_reference_step(agent, *batch, 32, noise)
    torch.manual_seed(11)
    agent.update(*batch, n_bc=32)
    for net, ref in zip((agent.actor, agent.critic, agent.critic2), reference):
        for p, q in zip(net.parameters(), ref.parameters()):
            torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)


def test_the_second_critic_judges_the_q_filter_when_asked():
    """With filter_critic="second" the rows cloned are those where Q_2 prefers the demonstration
    (on this batch another set than Q_1's), counted in bc_filter_pass."""
    batch = _batch(seed=3)
    passes = {}
    for judge in ("first", "second"):
        agent = _agent(algorithm="td3", filter_critic=judge)
        x = agent.inputs(batch[0], batch[1])
        with torch.no_grad():
            pi = agent.actor(x)
            critic = agent.critic2 if judge == "second" else agent.critic
            expected = (critic(x, batch[3]) > critic(x, pi)).squeeze(-1)[-32:]
        agent.update(*batch, n_bc=32)
        passes[judge] = agent.pop_stats()["bc_filter_pass"]
        assert passes[judge] == pytest.approx(float(expected.float().mean()))
    assert passes["first"] != passes["second"]
    with pytest.raises(ValueError, match="'second' needs td3"):
        _agent(filter_critic="second")


def test_the_td_error_margin_clones_where_the_critic_prefers_pi_by_less_than_its_error():
    """filter_margin="td-error": a row is cloned unless Q(s, pi(s)) exceeds Q(s, a_demo) by more
    than the root of the critic's mean squared TD error on the batch; so it passes every row the
    plain filter passes, and more (bc_filter_pass)."""
    batch = _batch(seed=3)
    passes = {}
    for margin in ("none", "td-error"):
        agent = _agent(filter_margin=margin)
        x, x2 = agent.inputs(batch[0], batch[1]), agent.inputs(batch[2], batch[1])
        with torch.no_grad():
            q_demo = agent.critic(x, batch[3]).squeeze(-1)
            q_pi = agent.critic(x, agent.actor(x)).squeeze(-1)
            y = (batch[4] + agent.cfg.gamma * agent.critic_target(
                x2, agent.actor_target(x2)).squeeze(-1)).clamp(-agent.cfg.clip_return, 0.0)
            tolerance = (y - q_demo).square().mean().sqrt() if margin == "td-error" else 0.0
            expected = (q_demo > q_pi - tolerance)[-32:].float().mean()
        agent.update(*batch, n_bc=32)
        passes[margin] = agent.pop_stats()["bc_filter_pass"]
        assert passes[margin] == pytest.approx(float(expected))
    assert passes["none"] < passes["td-error"]
    with pytest.raises(ValueError, match="filter_margin must be one of none, td-error"):
        _agent(filter_margin="half")


def test_the_filter_per_part_clones_a_good_pose_beside_a_bad_stiffness():
    """Q = -(a_pose - 1)^2 - (a_stiff + 1)^2, pi(s) = [0, 0], the demo [1, 1]: the whole demo
    action is worse than pi's (-4 < -2), so one decision refuses both entries; per part, the
    demo's pose beside pi's stiffness is better (-1), its stiffness beside pi's pose worse (-5)."""
    def q_of(xa):
        return -(xa[:, -2] - 1.0).square() - (xa[:, -1] + 1.0).square()

    x, demo, pi = torch.zeros(1, 4), torch.ones(1, 2), torch.zeros(1, 2)
    xa = torch.cat([x, demo], dim=-1), torch.cat([x, pi], dim=-1)
    q_demo, q_pi = q_of(xa[0]), q_of(xa[1])
    whole = _agent().clone_columns(q_of, x, demo, pi, q_demo, q_pi)
    parts = _agent(filter_scope="parts").clone_columns(q_of, x, demo, pi, q_demo, q_pi)
    assert whole.tolist() == [[0.0, 0.0]]
    assert parts.tolist() == [[1.0, 0.0]]
    assert _agent(filter_scope="parts").clone_columns(q_of, x, demo, pi, q_demo, q_pi,
                                                      q_filter=False).tolist() == [[1.0, 1.0]]


def test_the_pose_margin_leaves_the_stiffness_to_the_plain_comparison():
    """td-error-pose: the margin widens the pose part's decision only. Q as above, pi = [0, 0]
    (-2), the demo [-0.5, 0.2]: its pose beside pi's stiffness -3.25, its stiffness beside pi's
    pose -2.44; a margin of 2 passes both, the plain comparison neither."""
    def q_of(xa):
        return -(xa[:, -2] - 1.0).square() - (xa[:, -1] + 1.0).square()

    x, demo, pi = torch.zeros(1, 4), torch.tensor([[-0.5, 0.2]]), torch.zeros(1, 2)
    q_demo, q_pi = q_of(torch.cat([x, demo], -1)), q_of(torch.cat([x, pi], -1))
    both = _agent(filter_scope="parts", filter_margin="td-error")
    pose = _agent(filter_scope="parts", filter_margin="td-error-pose")
    assert both.clone_columns(q_of, x, demo, pi, q_demo, q_pi, margin=2.0).tolist() == [[1.0, 1.0]]
    assert pose.clone_columns(q_of, x, demo, pi, q_demo, q_pi, margin=2.0).tolist() == [[1.0, 0.0]]
    with pytest.raises(ValueError, match="needs filter_scope 'parts'"):
        _agent(filter_margin="td-error-pose")


def test_td3_actor_steps_every_second_update_and_both_critics_every_update():
    agent = _agent(algorithm="td3")
    batch = _batch(seed=2)
    agent.update(*batch, n_bc=32)                     # update 0: the actor steps
    actor = [p.clone() for p in agent.actor.parameters()]
    critics = [p.clone() for p in agent.critic_params]
    agent.update(*batch, n_bc=32)                     # update 1: critics only
    for p, before in zip(agent.actor.parameters(), actor):
        torch.testing.assert_close(p, before, rtol=0, atol=0)
    assert all(not torch.equal(p, before) for p, before in zip(agent.critic_params, critics))
    agent.update(*batch, n_bc=32)                     # update 2: the actor again
    assert any(not torch.equal(p, before) for p, before in zip(agent.actor.parameters(), actor))
    assert len(agent.critic_params) == 2 * len(list(agent.critic.parameters()))


def _td3_trained(update_name: str, compile: bool = False, filter_critic: str = "first",
                 filter_scope: str = "action") -> DDPGBC:
    agent = _agent(algorithm="td3", compile=compile, filter_critic=filter_critic,
                   filter_scope=filter_scope)
    batch = _batch(seed=5)
    for step in range(3):                  # actor steps at updates 0 and 2
        torch.manual_seed(100 + step)      # the same target-policy noise for every agent
        getattr(agent, update_name)(*batch, n_bc=32)
    return agent


@pytest.mark.parametrize("other,filter_critic,filter_scope", [
    ("autograd", "first", "action"), ("compiled", "first", "action"),
    ("autograd", "second", "action"), ("autograd", "first", "parts"),
    ("compiled", "first", "parts"), ("autograd", "second", "parts")])
def test_td3_explicit_backward_equals_autograd_and_the_compiled_step(other, filter_critic,
                                                                    filter_scope):
    explicit = _td3_trained("update", filter_critic=filter_critic, filter_scope=filter_scope)
    twin = (_td3_trained("update_autograd", filter_critic=filter_critic, filter_scope=filter_scope)
            if other == "autograd" else _td3_trained("update", True, filter_critic, filter_scope))
    for p, q in zip(explicit.critic2.parameters(), twin.critic2.parameters()):
        torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-5)
    _assert_same_training(explicit, twin, rtol=1e-4, atol=1e-5)


def test_td3_targets_and_checkpoint_include_the_second_critic():
    agent = _agent(algorithm="td3")
    agent.update(*_batch(), n_bc=0)
    before = [p.clone() for p in agent.critic2_target.parameters()]
    agent.update_targets()
    for t, b, m in zip(agent.critic2_target.parameters(), before, agent.critic2.parameters()):
        torch.testing.assert_close(t, 0.95 * b + 0.05 * m)
    copy_ = _agent(algorithm="td3", seed=1)
    copy_.load_state_dict(agent.state_dict())
    assert copy_.updates == 1
    for p, q in zip(copy_.critic2_target.parameters(), agent.critic2_target.parameters()):
        torch.testing.assert_close(p, q, rtol=0, atol=0)


def test_unknown_algorithm_is_refused():
    with pytest.raises(ValueError, match="algorithm"):
        _agent(algorithm="sac")
    with pytest.raises(TrainError, match="--algorithm"):
        TrainConfig(algorithm="sac").check()


def test_bfloat16_step_has_the_float32_gradients_to_bfloat16_precision():
    # without the Q-filter, whose yes/no per row flips where Q(s, a) and Q(s, pi) nearly tie
    exact = _agent(hidden=256, q_filter=False)
    fast = _agent(hidden=256, q_filter=False, matmul_dtype="bfloat16")
    batch = _batch(n=256, seed=7)
    exact.update(*batch, n_bc=128)
    fast.update(*batch, n_bc=128)
    # relative error of each gradient tensor; the actor's cloning gradient is a sum of per-row
    # terms that largely cancel, which magnifies the rounding of the products
    for net, tolerance in (("critic", 0.03), ("actor", 0.1)):
        for (name, p), q in zip(getattr(exact, net).named_parameters(),
                                getattr(fast, net).parameters()):
            error = float((p.grad - q.grad).norm() / p.grad.norm())
            assert error < tolerance, (net, name, error)
    sa, sb = exact.pop_stats(), fast.pop_stats()
    assert sb["mean_q"] == pytest.approx(sa["mean_q"], rel=0.02, abs=1e-3)
    assert sb["critic_loss"] == pytest.approx(sa["critic_loss"], rel=0.02)
    for p in fast.critic.parameters():
        assert p.dtype == torch.float32 and p.grad.dtype == torch.float32   # master weights


def test_compiled_step_equals_the_eager_step():
    eager, compiled = _agent(), _agent(compile=True)
    for seed in range(3):
        batch = _batch(seed=seed)
        eager.update(*batch, n_bc=32)
        compiled.update(*batch, n_bc=32)
    _assert_same_training(eager, compiled, rtol=1e-5, atol=1e-6)


def test_a_failing_compiler_falls_back_to_the_eager_step(monkeypatch):
    def no_compiler(fn, **kwargs):
        def call(*args):
            raise RuntimeError("no C++ compiler")
        return call
    monkeypatch.setattr(torch, "compile", no_compiler)
    eager, fallback = _agent(), _agent(compile=True)
    batch = _batch(seed=3)
    eager.update(*batch, n_bc=32)
    with pytest.warns(RuntimeWarning, match="runs uncompiled"):
        fallback.update(*batch, n_bc=32)
    fallback.update(*batch, n_bc=32)       # warned once, then eager
    eager.update(*batch, n_bc=32)
    for p, q in zip(eager.critic.parameters(), fallback.critic.parameters()):
        torch.testing.assert_close(p, q)


def test_unknown_matmul_dtype_is_refused():
    with pytest.raises(ValueError, match="matmul_dtype"):
        _agent(matmul_dtype="float16")


def test_q_filter_clones_only_where_the_demo_action_is_rated_higher():
    agent = _agent(q_filter=True)
    pi = torch.zeros(4, 2)
    a = torch.ones(4, 2)
    q_demo = torch.tensor([1.0, -1.0, 0.5, 0.0])
    q_pi = torch.tensor([0.0, 0.0, 0.0, 0.0])
    x = torch.zeros(4, 4)

    def loss() -> float:
        keep = agent.clone_columns(None, x, a, pi, q_demo, q_pi)
        return float(agent.cloning_loss(pi, a, keep))
    assert loss() == pytest.approx(2.0 * 2)  # rows 0, 2
    agent.cfg.q_filter = False
    assert loss() == pytest.approx(2.0 * 4)  # all, summed


def test_targets_follow_with_polyak_095_and_gamma():
    agent = _agent()
    assert agent.cfg.gamma == pytest.approx(1 - 1 / 20)
    assert agent.cfg.clip_return == pytest.approx(20.0)
    before = [p.clone() for p in agent.critic_target.parameters()]
    agent.update(*_batch(), n_bc=0)
    agent.update_targets()
    for t, b, m in zip(agent.critic_target.parameters(), before, agent.critic.parameters()):
        torch.testing.assert_close(t, 0.95 * b + 0.05 * m)


def test_act_explores_within_bounds():
    agent = _agent()
    rng = np.random.default_rng(0)
    o, g = np.zeros(3), np.zeros(1)
    greedy = agent.act(o, g, rng)
    noisy = np.stack([agent.act(o, g, rng, 0.2, 0.3) for _ in range(500)])
    assert np.all(np.abs(noisy) <= 1.0)
    assert noisy.std(0).min() > 0.1
    np.testing.assert_allclose(agent.act(o, g, rng), greedy)


def test_evaluation_summary_counts_episodes_that_broke_the_object():
    from scape.learner.rollout import evaluation_summary, wilson_interval

    def row(task: bool, safe_steps: int) -> dict:
        return {"task_success": float(task), "safety_success": safe_steps / 10,
                "overall_success": float(task and safe_steps == 10), "mean_force_true": 1.0,
                "mean_force_est": 1.0, "mean_k": 0.5}

    rows = [row(True, 10), row(True, 9), row(False, 10), row(False, 0)]
    summary = evaluation_summary(rows, T=10)
    assert summary["task"][0] == 0.5 and summary["overall"][0] == 0.25
    assert summary["safety"][0] == pytest.approx(29 / 40)
    assert summary["broken"] == (0.5, wilson_interval(2, 4))   # one unsafe step is enough


def test_cloning_without_the_last_entries_leaves_them_to_the_critic():
    """With cloned_dims = 1 the cloning term's gradient reaches only the first action entry: a
    demo that differs from the policy in the second entry alone adds no cloning loss."""
    agent = _agent(q_filter=False, cloned_dims=1)
    pi = torch.tensor([[0.2, -0.5]])
    demo = torch.tensor([[0.2, 0.9]])
    q, x = torch.zeros(1), torch.zeros(1, 4)

    def loss(a: DDPGBC) -> float:
        return float(a.cloning_loss(pi, demo, a.clone_columns(None, x, demo, pi, q, q)))
    assert loss(agent) == 0.0
    assert loss(_agent(q_filter=False)) == pytest.approx(1.96)


def test_the_regulator_that_never_switches():
    from scape.learner.regulator import ImitationRegulator

    regulator = ImitationRegulator(0.65, rule="never")
    for _ in range(5):
        regulator.record(10, 10)
    assert not regulator.reached()
    assert ImitationRegulator(0.65, rule="latest").reached() is False
