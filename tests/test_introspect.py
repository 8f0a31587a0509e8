"""Introspection: uncertainty ensemble, uncertainty penalties, CIQL training, the plain-torch policy."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from uri_core.introspect import (
    GaussianEnsemble,
    fit_ensemble,
    load_policy,
    penalised_rewards,
    save_policy,
    train_ciql,
    train_cql,
    uncertainties,
)
from uri_core.introspect.ciql import build_dataset
from uri_core.introspect.penalty import penalty_weights
from uri_core.introspect.policy import PolicyNet
from uri_core.settings import IntrospectSettings

# ---------------------------------------------------------------- ensemble


def _linear_world(rng: np.random.Generator, obs: np.ndarray, act: np.ndarray, dim: int):
    nxt = obs + 0.5 * np.eye(dim, dtype=np.float32)[act] + rng.normal(0, 0.02, obs.shape).astype(np.float32)
    rew = obs[:, 0] - obs[:, 1] + rng.normal(0, 0.02, len(obs)).astype(np.float32)
    return nxt, rew


@pytest.fixture(scope="module")
def fitted():
    rng = np.random.default_rng(0)
    dim, n_actions = 4, 4
    obs = rng.random((1000, dim)).astype(np.float32)
    act = rng.integers(0, 2, size=1000)  # actions 2 and 3 never appear
    nxt, rew = _linear_world(rng, obs, act, dim)
    cfg = IntrospectSettings(n_ens=5, ens_hidden=32, ens_epochs=60, batch_size=128)
    return fit_ensemble(obs, act, nxt, rew, n_actions, cfg, seed=0), obs, act, rng


def test_uncertainty_is_higher_on_unseen_transitions(fitted):
    ens, obs, act, rng = fitted
    seen_t, seen_r = uncertainties(ens, obs, act)
    assert seen_t.dtype == np.float32 and seen_t.shape == (1000,) and seen_r.shape == (1000,)
    fresh = rng.random((1000, 4)).astype(np.float32)
    unseen_t, unseen_r = uncertainties(ens, fresh, rng.integers(2, 4, size=1000))
    assert np.median(unseen_t) > 1.5 * np.median(seen_t)
    assert np.median(unseen_r) > 1.5 * np.median(seen_r)
    # fresh states of the seen actions are in distribution: no alarm there
    same_t, _ = uncertainties(ens, fresh, rng.integers(0, 2, size=1000))
    assert np.median(same_t) < 1.3 * np.median(seen_t)


def test_uncertainty_tracks_noise_level_in_data_units(fitted):
    ens, obs, act, _ = fitted
    r_t, r_r = uncertainties(ens, obs, act)
    # data noise: 0.02 per state dimension (L2 over 4 dims: 0.04) and 0.02 on rewards
    assert 0.02 < np.median(r_t) < 0.12
    assert 0.01 < np.median(r_r) < 0.08
    mean, std = ens.predict(obs[:5], act[:5])
    assert mean.shape == std.shape == (5, 5, 5)


def test_uncertainty_stays_at_the_noise_level_however_long_the_fit():
    """Many outputs (football has 312): the likelihood must outweigh the bounds' penalty on every output, or the
    penalty lifts the lower bound past the noise and every std grows with each epoch (R_T was 129 at the
    paper's scale)."""
    rng = np.random.default_rng(0)
    dim, n = 300, 256
    obs = rng.random((n, dim)).astype(np.float32)
    act = rng.integers(0, 2, n)
    nxt = obs + rng.normal(0, 0.01, obs.shape).astype(np.float32)
    rew = rng.normal(0, 0.01, n).astype(np.float32)
    cfg = IntrospectSettings(n_ens=2, ens_hidden=16, ens_epochs=1200, batch_size=n, ens_lr=1e-2)
    ens = fit_ensemble(obs, act, nxt, rew, 2, cfg, seed=0)
    r_t, r_r = uncertainties(ens, obs, act)
    noise_t = 0.01 * np.sqrt(dim)   # the L2 norm of the next state's noise
    assert 0.7 * noise_t < np.median(r_t) < 1.3 * noise_t
    assert 0.007 < np.median(r_r) < 0.013
    assert (ens.min_logstd < ens.max_logstd).all()


def _heteroscedastic(rng: np.random.Generator, n: int, noisy_share: float = 0.4):
    """Board-like data: 6 binary dims that the action sets, 4 continuous ones that drift, a reward from both. In
    the rows whose state lies in the noisy region (obs[:, 6] above a threshold, `noisy_share` of the rows) the next
    state and the reward carry noise 30 times the clean rows'. The ensemble sees only (s, a)."""
    dim, n_actions = 10, 6
    obs = np.zeros((n, dim), np.float32)
    obs[:, :6] = rng.integers(0, 2, (n, 6))
    obs[:, 6:] = rng.random((n, 4))
    act = rng.integers(0, n_actions, n)
    nxt = obs.copy()
    nxt[np.arange(n), act] = 1.0
    nxt[:, 6:] += 0.1 * obs[:, 7:8]
    rew = (obs[:, 6] - obs[:, 7] + nxt[:, :6].sum(1) / 6).astype(np.float32)
    noisy = obs[:, 6] > 1 - noisy_share
    scale = np.where(noisy, 0.3, 0.01).astype(np.float32)
    nxt[:, 6:] += rng.normal(0, 1, (n, 4)).astype(np.float32) * scale[:, None]
    rew += rng.normal(0, 1, n).astype(np.float32) * scale
    return obs, act, nxt, rew, noisy, n_actions


@pytest.mark.parametrize("n, members", [(6500, 5), pytest.param(14650, 20, marks=pytest.mark.slow)])
def test_the_ensemble_ranks_planted_noisy_rows_on_training_and_fresh_rows(n, members):
    """The demo's and the paper's length of Tic-Tac-Toe data (6,500 and 14,650 rows)."""
    from uri_core.introspect.diagnostics import auc

    rng = np.random.default_rng(3)
    obs, act, nxt, rew, noisy, n_actions = _heteroscedastic(rng, n)
    cfg = IntrospectSettings(n_ens=members, ens_hidden=64, ens_epochs=40, batch_size=256)
    ens = fit_ensemble(obs, act, nxt, rew, n_actions, cfg, seed=0)
    r_t, r_r = uncertainties(ens, obs, act)
    assert auc(r_t, noisy) >= 0.9 and auc(r_r, noisy) >= 0.9
    f_obs, f_act, _, _, f_noisy, _ = _heteroscedastic(np.random.default_rng(4), 3000)
    f_t, f_r = uncertainties(ens, f_obs, f_act)
    assert auc(f_t, f_noisy) >= 0.9 and auc(f_r, f_noisy) >= 0.9
    assert (ens.min_logstd < ens.max_logstd).all()
    log = ens.fit_log
    assert log.holdout_rows == 1000 and len(log.elites) == round(members * 5 / 7)
    assert log.epochs == len(log.train_nll) and max(log.best_epoch) <= log.epochs


def test_the_fit_reports_every_epoch_and_stops_when_no_member_improves():
    rng = np.random.default_rng(0)
    obs, act, nxt, rew, _, n_actions = _heteroscedastic(rng, 1500)
    seen = []
    cfg = IntrospectSettings(n_ens=3, ens_hidden=16, ens_epochs=200, ens_patience=3, batch_size=256)
    ens = fit_ensemble(obs, act, nxt, rew, n_actions, cfg, seed=0, progress=lambda *row: seen.append(row))
    assert [e for e, _, _ in seen] == list(range(1, ens.fit_log.epochs + 1))
    assert ens.fit_log.stopped_early and ens.fit_log.epochs < 200
    assert all(improved == 0 for _, _, improved in seen[-3:])     # the patience ran out on three quiet epochs


def test_bounds_stay_ordered_where_the_reward_never_varies_much():
    """The reward is almost deterministic: the likelihood pulls its log std far down (at paper length the
    bounds of the old parametrisation crossed, min +0.009 above max -6.4, and R_R was one value on every row)."""
    rng = np.random.default_rng(0)
    n = 3000
    obs = rng.random((n, 3)).astype(np.float32)
    act = rng.integers(0, 2, n)
    rew = (1e-4 * rng.normal(size=n)).astype(np.float32)
    cfg = IntrospectSettings(n_ens=3, ens_hidden=32, ens_epochs=60, ens_patience=60, batch_size=256, ens_lr=3e-3)
    ens = fit_ensemble(obs, act, obs + 0.1, rew, 2, cfg, seed=0)
    assert (ens.bound_gaps() > 0).all() and (ens.min_logstd < ens.max_logstd).all()
    _, r_r = uncertainties(ens, obs, act)
    assert np.all(r_r > 0)


def test_a_constant_target_dim_is_masked_and_reported_as_zero():
    rng = np.random.default_rng(0)
    obs = rng.random((800, 3)).astype(np.float32)
    act = rng.integers(0, 2, 800)
    nxt = obs.copy()
    nxt[:, 0] += 0.5 + rng.normal(0, 0.05, 800).astype(np.float32)   # dims 1 and 2 never change
    cfg = IntrospectSettings(n_ens=2, ens_hidden=16, ens_epochs=5, batch_size=128)
    ens = fit_ensemble(obs, act, nxt, obs[:, 0], 2, cfg, seed=0)
    assert ens.mask.tolist() == [1.0, 0.0, 0.0, 1.0] and ens.fit_log.masked_outputs == 2
    mean, std = ens.predict(obs[:50], act[:50])
    assert np.all(std[..., 1:3] == 0) and np.all(std[..., 0] > 0)
    np.testing.assert_allclose(mean[..., 1:3], np.broadcast_to(obs[:50, 1:3], mean[..., 1:3].shape), atol=1e-6)
    r_t, _ = uncertainties(ens, obs, act)
    np.testing.assert_allclose(r_t, std_norm_of_dim0(ens, obs, act), rtol=1e-5)


def std_norm_of_dim0(ens, obs, act):
    _, std = ens.predict(obs, act)
    return std[ens.elites.numpy(), :, 0].max(axis=0)


def test_a_member_that_breaks_sets_nothing():
    """Elites are chosen on held-out rows: a member whose predictions went wild is left out, and R is the max over
    the elites only. Without elites it would set R on every row."""
    from uri_core.introspect.ensemble import select_elites

    rng = np.random.default_rng(0)
    obs, act, nxt, rew, _, n_actions = _heteroscedastic(rng, 2000)
    cfg = IntrospectSettings(n_ens=4, n_elites=3, ens_hidden=32, ens_epochs=10, batch_size=256)
    ens = fit_ensemble(obs, act, nxt, rew, n_actions, cfg, seed=0)
    before_t, before_r = uncertainties(ens, obs, act)
    with torch.no_grad():
        ens.layers[-1].weight[2] *= 50.0              # member 2 breaks
        ens.layers[-1].bias[2] += 5.0
    h_obs, h_act, h_nxt, h_rew, _, _ = _heteroscedastic(np.random.default_rng(1), 1000)
    select_elites(ens, h_obs, h_act, h_nxt, h_rew, 3)
    assert 2 not in ens.elites.tolist()
    after_t, after_r = uncertainties(ens, obs, act)
    assert np.median(after_t) < 2 * np.median(before_t) and np.median(after_r) < 2 * np.median(before_r)
    ens.elites = torch.arange(4)
    all_t, _ = uncertainties(ens, obs, act)
    assert np.median(all_t) > 1.4 * np.median(after_t)  # its std is capped by its upper bound)


def test_the_warning_fires_on_a_constant_penalty_and_on_a_cost_per_move():
    from uri_core.introspect.diagnostics import penalty_report, warnings

    rng = np.random.default_rng(0)
    rewards = rng.choice([-1.0, 0.0, 1.0], 1000)
    flat = np.full(1000, 1.2) + rng.normal(0, 0.001, 1000)
    spread = rng.gamma(2.0, 0.5, 1000)
    said = warnings(flat, spread, penalty_report(rewards, flat, spread, 0.5, 0.5))
    assert len(said) == 2 and "R_T is nearly constant" in said[0] and "cost per move" in said[1]
    cfg = IntrospectSettings()
    eta_t, eta_r = penalty_weights(rewards, spread, spread * 2, cfg)
    report = penalty_report(rewards, spread, spread * 2, eta_t, eta_r)
    assert report["penalty_mean_over_reward_std"] == pytest.approx(0.25, abs=1e-3)
    assert warnings(spread, spread * 2, report) == []


def test_residual_scores_tell_a_wrong_row_from_a_right_one_at_the_same_state():
    from uri_core.introspect.diagnostics import auc
    from uri_core.introspect.ensemble import residual_scores

    rng = np.random.default_rng(0)
    obs, act, nxt, rew, _, n_actions = _heteroscedastic(rng, 3000, noisy_share=0.0)
    wrong = rng.random(3000) < 0.2
    bad_rew = np.where(wrong, rew + rng.choice([-2.0, 2.0], 3000), rew).astype(np.float32)
    bad_nxt = nxt.copy()
    bad_nxt[wrong, 0] = 1 - bad_nxt[wrong, 0]
    cfg = IntrospectSettings(n_ens=3, ens_hidden=32, ens_epochs=20, batch_size=256)
    ens = fit_ensemble(obs, act, bad_nxt, bad_rew, n_actions, cfg, seed=0)
    res_t, res_r = residual_scores(ens, obs, act, bad_nxt, bad_rew)
    r_t, r_r = uncertainties(ens, obs, act)   # the same (s, a) spread: the paper's R cannot see them
    assert auc(r_r, wrong) < 0.6 and auc(r_t, wrong) < 0.6
    # a wrong reward stands out at once; a flipped state dim beside four noisy ones less so
    assert auc(res_r, wrong) > 0.95 and auc(res_t, wrong) > 0.7


def test_ensemble_members_differ_and_seed_reproduces():
    a = GaussianEnsemble(3, 2, members=4, hidden=8, seed=1)
    b = GaussianEnsemble(3, 2, members=4, hidden=8, seed=1)
    w = a.layers[0].weight
    assert torch.equal(w, b.layers[0].weight)
    assert not torch.equal(w[0], w[1])


def test_ensemble_rejects_bad_input():
    cfg = IntrospectSettings(n_ens=2, ens_hidden=8, ens_epochs=1)
    obs = np.zeros((4, 3), np.float32)
    with pytest.raises(ValueError, match="actions must lie in 0..1"):
        fit_ensemble(obs, np.array([0, 1, 2, 0]), obs, np.zeros(4), 2, cfg, seed=0)
    with pytest.raises(ValueError, match="next_obs"):
        fit_ensemble(obs, np.zeros(4, int), obs[:3], np.zeros(4), 2, cfg, seed=0)
    with pytest.raises(ValueError, match="NaN"):
        fit_ensemble(np.full((4, 3), np.nan, np.float32), np.zeros(4, int), obs, np.zeros(4), 2, cfg, seed=0)


# ---------------------------------------------------------------- penalties and dataset


def test_penalties_follow_the_formula():
    r = np.array([1.0, 0.0, -1.0], np.float32)
    r_t = np.array([0.2, 0.0, 1.0], np.float32)
    r_r = np.array([0.4, 2.0, 0.0], np.float32)
    out = penalised_rewards(r, r_t, r_r, eta_t=0.5, eta_r=0.25)
    np.testing.assert_allclose(out, [1.0 - 0.1 - 0.1, -0.5, -1.5], rtol=1e-6)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(penalised_rewards(r, r_t, r_r, 0.0, 0.0), r)
    with pytest.raises(ValueError, match="one length"):
        penalised_rewards(r, r_t[:2], r_r, 0.5, 0.5)
    with pytest.raises(ValueError, match="non-negative"):
        penalised_rewards(r, -r_t, r_r, 0.5, 0.5)


def test_dataset_keeps_every_given_transition():
    obs = np.arange(5, dtype=np.float32)[:, None]
    nxt = obs + 1
    nxt[1] = 7.0  # a break: row 2 does not start where row 1 ended
    term = np.array([0, 0, 0, 0, 1], bool)
    tout = np.array([0, 0, 1, 0, 0], bool)  # horizon cut after row 2
    ds = build_dataset(obs, np.zeros(5, int), np.arange(5, dtype=np.float32), term, tout, 2, next_obs=nxt)
    pairs = sorted((float(e.observations[i, 0]), float(e.rewards[i, 0])) for e in ds.episodes
                   for i in range(e.transition_count))
    assert pairs == [(float(i), float(i)) for i in range(5)]
    succ = {float(e.observations[i, 0]): float(e.observations[i + 1, 0]) for e in ds.episodes
            for i in range(e.size() - 1)}
    assert succ[1.0] == 7.0 and succ[2.0] == 3.0
    without = build_dataset(obs, np.zeros(5, int), np.zeros(5, np.float32), term, tout, 2)
    assert without.transition_count == 4  # d3rlpy alone drops the row cut at the horizon
    with pytest.raises(ValueError, match="last row ends no episode"):
        build_dataset(obs, np.zeros(5, int), np.zeros(5), np.zeros(5, bool), np.zeros(5, bool), 2)
    with pytest.raises(ValueError, match="both terminal and timeout"):
        build_dataset(obs, np.zeros(5, int), np.zeros(5), term, term, 2)


# ---------------------------------------------------------------- CIQL


def _chain_data(seed: int, length: int = 4, horizon: int = 8, episodes: int = 150):
    """Chain MDP: actions left/stay/right; reaching the right end pays 1 and ends the episode."""
    rng = np.random.default_rng(seed)
    rows: list[tuple] = []
    for _ in range(episodes):
        s = int(rng.integers(0, length - 1))
        for t in range(horizon):
            a = int(rng.integers(3))
            s2 = min(max(s + a - 1, 0), length - 1)
            done = s2 == length - 1
            rows.append((np.eye(length, dtype=np.float32)[s], a, float(done), done, t == horizon - 1 and not done,
                         np.eye(length, dtype=np.float32)[s2]))
            s = s2
            if done:
                break
    obs, act, rew, term, tout, nxt = (np.array(col) for col in zip(*rows, strict=True))
    return obs, act, rew.astype(np.float32), term, tout, nxt


def _chain_success(choose, length: int = 4, horizon: int = 8) -> float:
    """Fraction of start states 0..length-2 from which `choose(state)` reaches the goal within the horizon."""
    wins = 0
    for start in range(length - 1):
        s = start
        for _ in range(horizon):
            s = min(max(s + choose(s) - 1, 0), length - 1)
            if s == length - 1:
                wins += 1
                break
    return wins / (length - 1)


def test_tiny_ciql_beats_random_on_a_chain(tmp_path):
    obs, act, rew, term, tout, nxt = _chain_data(seed=0)
    cfg = IntrospectSettings(steps=600, checkpoint_interval=300, hidden=32, batch_size=32, lr=1e-3, alpha=1.0,
                             target_update_interval=25, gamma=0.9)
    calls: list[tuple[int, int]] = []
    paths = train_ciql(obs, act, rew, term, tout, 3, cfg, tmp_path, seed=0, progress=lambda i, n: calls.append((i, n)),
                       r_t=np.zeros(len(rew)), r_r=np.zeros(len(rew)), next_obs=nxt)
    assert [p.name for p in paths] == ["policy_000300.pt", "policy_000600.pt"]
    assert (tmp_path / "model_000600.d3").is_file()
    assert calls[-1] == (600, 600)
    policy = load_policy(paths[-1])
    assert policy.meta["step"] == 600 and policy.meta["algo"] == "ciql"
    greedy = _chain_success(lambda s: int(policy.action_probs(np.eye(4, dtype=np.float32)[s], [0, 1, 2]).argmax()))
    rng = np.random.default_rng(1)
    random_rate = np.mean([_chain_success(lambda s: int(rng.integers(3))) for _ in range(200)])
    assert greedy == 1.0 > random_rate


@pytest.mark.slow
def test_penalties_steer_ciql_away_from_inconsistent_rewards(tmp_path):
    """One state; action 0's imagined reward is 1.5 or 0.1 at random (mean 0.8), action 1's is always 0.5.

    Plain CQL follows the mean and picks action 0; the ensemble sees action 0's reward spread, and CIQL's
    penalised backup picks the consistent action 1.
    """
    rng = np.random.default_rng(0)
    n = 600
    obs = np.ones((n, 2), np.float32)
    act = rng.integers(0, 2, size=n)
    # spread kept under the Huber loss's delta of 1 (d3rlpy's TD loss), where Q fits the mean reward
    rew = np.where(act == 0, rng.choice([1.5, 0.1], size=n), 0.5).astype(np.float32)
    nxt = np.zeros_like(obs)
    term = np.ones(n, bool)
    tout = np.zeros(n, bool)
    cfg = IntrospectSettings(n_ens=3, ens_hidden=16, ens_epochs=30, batch_size=64, steps=600,
                             checkpoint_interval=600, hidden=16, lr=3e-3, alpha=0.5, eta_r=1.0, eta_t=0.5)
    ens = fit_ensemble(obs, act, nxt, rew, 2, cfg, seed=0)
    r_t, r_r = uncertainties(ens, obs, act)
    assert r_r[act == 0].mean() > 0.4 > 0.25 > r_r[act == 1].mean()
    state = np.ones(2, np.float32)
    ciql = load_policy(train_ciql(obs, act, rew, term, tout, 2, cfg, tmp_path / "ciql", 0, r_t=r_t, r_r=r_r)[-1])
    cql = load_policy(train_cql(obs, act, rew, term, tout, 2, cfg, tmp_path / "cql", 0)[-1])
    assert ciql.action_probs(state, [0, 1]).argmax() == 1
    assert cql.action_probs(state, [0, 1]).argmax() == 0


def test_train_rejects_half_given_uncertainties(tmp_path):
    obs, act, rew, term, tout, _ = _chain_data(seed=0, episodes=5)
    with pytest.raises(ValueError, match="both r_t and r_r"):
        train_ciql(obs, act, rew, term, tout, 3, IntrospectSettings(steps=1), tmp_path, 0, r_t=np.zeros(len(rew)))


# ---------------------------------------------------------------- policy


def test_policy_round_trip_and_masking(tmp_path):
    torch.manual_seed(0)
    net = PolicyNet(obs_dim=5, n_actions=4, hidden=[8, 8])
    with torch.no_grad():
        net.critics[0][-1].bias.copy_(torch.tensor([0.0, 0.0, 10.0, 5.0]))
        net.critics[0][-1].weight.zero_()
    path = tmp_path / "p.pt"
    save_policy(net, path, {"note": "x"})
    back = load_policy(path)
    vecs = np.random.default_rng(0).random((6, 5)).astype(np.float32)
    np.testing.assert_allclose(back.q_values(vecs), net.q_values(vecs), rtol=1e-6)
    assert back.meta == {"note": "x"}
    np.testing.assert_array_equal(back.action_probs(vecs[0], [0, 1, 2, 3]), [0, 0, 1, 0])
    np.testing.assert_array_equal(back.action_probs(vecs[0], [0, 1, 3]), [0, 0, 0, 1])
    np.testing.assert_array_equal(back.action_probs(vecs[0], [1]), [0, 1, 0, 0])
    masks = np.ones((6, 4), bool)
    masks[1, 2] = False
    masks[2, 2:] = False
    assert back.act_batch(vecs, masks).tolist() == [2, 3, 0, 2, 2, 2]
    with pytest.raises(ValueError, match="outside 0..3"):
        back.action_probs(vecs[0], [4])
    with pytest.raises(ValueError, match="legal is empty"):
        back.action_probs(vecs[0], [])
    with pytest.raises(ValueError, match="expected \\(5,\\)"):
        back.action_probs(np.zeros(3), [0])
    masks[3] = False
    with pytest.raises(ValueError, match="no legal action: \\[3\\]"):
        back.act_batch(vecs, masks)
    with pytest.raises(ValueError, match="JSON"):
        save_policy(net, path, {"bad": object()})
    (tmp_path / "junk.pt").write_text("not a policy")
    with pytest.raises(ValueError, match="junk.pt"):
        load_policy(tmp_path / "junk.pt")


def test_saved_policy_matches_d3rlpy_q_values(tmp_path):
    obs, act, rew, term, tout, nxt = _chain_data(seed=2, episodes=20)
    cfg = IntrospectSettings(steps=20, checkpoint_interval=20, hidden=16, batch_size=16)
    train_cql(obs, act, rew, term, tout, 3, cfg, tmp_path, seed=0, next_obs=nxt)
    import d3rlpy

    algo = d3rlpy.load_learnable(str(tmp_path / "model_000020.d3"))
    policy = load_policy(tmp_path / "policy_000020.pt")
    x = np.eye(4, dtype=np.float32)
    expected = np.stack([algo.predict_value(x, np.full(4, a)) for a in range(3)], axis=1)
    np.testing.assert_allclose(policy.q_values(x), expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(policy.act_batch(x, np.ones((4, 3), bool)), algo.predict(x))


@pytest.mark.parametrize("game", ["tictactoe", "football"])
def test_figure_6_has_real_states_of_each_game(game, tmp_path):
    """The paper's t-SNE figure: real states of the game's reference play beside imaginary ones."""
    from flows.reports import plot_tsne
    from uri_core.domain import load_domain

    domain = load_domain(game)
    real = domain.reference_states(60, seed=0)
    assert len(real) == 60
    vectors = np.stack([domain.state_vector(s) for s in real])
    assert vectors.shape == (60, domain.state_dim) and len({v.tobytes() for v in vectors}) > 10
    imaginary = vectors + np.random.default_rng(0).normal(0, 0.1, vectors.shape).astype(np.float32)
    plot_tsne(imaginary, np.arange(60, dtype=float), vectors, tmp_path / "tsne.png")
    assert (tmp_path / "tsne.png").read_bytes()[:4] == b"\x89PNG"


def test_the_ceiling_of_a_state_action_score_is_its_groups_fault_rate():
    from uri_core.introspect.diagnostics import auc, ceiling

    rng = np.random.default_rng(0)
    keys = rng.integers(0, 40, 4000).tolist()
    rate = np.where(np.arange(40) < 10, 0.6, 0.05)          # a quarter of the (s, a) pairs err often
    faults = rng.random(4000) < rate[keys]
    best = auc(rate[keys], faults)                           # the true rate: the best an (s, a) score can do
    assert abs(ceiling(keys, faults) - best) < 0.03
    assert ceiling(list(range(4000)), faults) == 0.5         # no (s, a) repeats: nothing to go on
