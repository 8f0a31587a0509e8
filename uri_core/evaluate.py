"""Evaluation: head-to-head matches in a domain's environment, exact outcomes where the game tree allows,
Wilson 95% intervals, and `load_player` (a built-in opponent's name or a trained policy's path).

The environment's `info` carries the state dict under "state" (the players act on it) and, at the end,
"outcome" ("win", "draw" or "loss" for the learner); without "outcome" the sign of the return decides.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from uri_core.domain import Domain, Opponent
from uri_core.schemas import MatchResult

Z95 = 1.959963984540054


def wilson(successes: float, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a proportion."""
    if n <= 0:
        raise ValueError("a Wilson interval needs n > 0 games")
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def net_interval(win: float, loss: float, n: int, z: float = Z95) -> tuple[float, float]:
    """Normal interval of win - loss over n games (a trinomial difference), clipped to [-1, 1]."""
    net = win - loss
    var = max(win + loss - net * net, 0.0) / n
    half = z * math.sqrt(var) + 1.0 / n  # continuity term, so an all-draw or all-win sample has width
    return max(-1.0, net - half), min(1.0, net + half)


def mean_half_width(values: Any, z: float = Z95) -> float:
    """Half the normal 95% interval of the mean of `values` (sample standard deviation; 0 for one value)."""
    values = np.asarray(values, dtype=float)
    return z * float(values.std(ddof=1)) / math.sqrt(len(values)) if len(values) > 1 else 0.0


class PolicyPlayer(Opponent):
    """A trained policy (`.action_probs(state_vec, legal)`) as a player; greedy, so its distribution is known."""

    def __init__(self, policy: Any, domain: Domain, name: str = "policy") -> None:
        self.policy, self.domain, self.name = policy, domain, name

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        legal = self.domain.legal_actions(state)
        probs = np.asarray(self.policy.action_probs(self.domain.state_vector(state), legal), dtype=float)
        dist = {a: float(probs[a]) for a in legal if probs[a] > 0}
        if not dist:
            raise ValueError(f"policy {self.name} gives no probability to any legal action {legal}")
        return dist

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        dist = self.distribution(state)
        actions = sorted(dist)
        p = np.array([dist[a] for a in actions])
        return int(actions[int(rng.choice(len(actions), p=p / p.sum()))])


def load_player(domain: Domain, spec: str, **deps: Any) -> Opponent:
    """A built-in opponent by name (`deps` go to its factory: gateway=, passages=, embedder=, eps=) or a
    trained policy loaded from a path."""
    factories = {**domain.opponents(), **domain.players()}
    if spec in factories:
        return factories[spec](**deps)
    if Path(spec).exists():
        from uri_core.introspect.policy import load_policy

        return PolicyPlayer(load_policy(Path(spec)), domain, name=str(spec))
    raise ValueError(f"unknown player {spec!r}: not a built-in opponent of {domain.name} "
                     f"({', '.join(factories)}) nor an existing policy path")


def _outcome(info: dict[str, Any], ret: float) -> str:
    out = info.get("outcome")
    if out in ("win", "draw", "loss"):
        return out
    return "win" if ret > 0 else "loss" if ret < 0 else "draw"


def play_match(domain: Domain, player: Opponent, opponent: Opponent, games: int, seed: int = 0,
               **env_kwargs: Any) -> MatchResult:
    """`games` games of `player` (the learner's side) against `opponent` inside the domain's environment."""
    if games <= 0:
        raise ValueError(f"games must be > 0, got {games}")
    env = domain.make_env(opponent=opponent, **env_kwargs)
    rng = np.random.default_rng(seed)
    counts = {"win": 0, "draw": 0, "loss": 0}
    lengths = []
    try:
        for g in range(games):
            _, info = env.reset(seed=seed * 100_003 + g)
            ret, steps, done = 0.0, 0, False
            while not done:
                if "state" not in info:
                    raise KeyError(f"{domain.name}'s environment puts no 'state' in info; players need it")
                action = player.act(info["state"], rng)
                _, reward, terminated, truncated, info = env.step(action)
                ret += float(reward)
                steps += 1
                done = terminated or truncated
            counts[_outcome(info, ret)] += 1
            lengths.append(steps)
    finally:
        env.close()
    win, draw, loss = (counts[k] / games for k in ("win", "draw", "loss"))
    return MatchResult(policy=player.name, opponent=opponent.name, win=win, draw=draw, loss=loss, net=win - loss,
                       games=games, exact=False, win_ci=wilson(counts["win"], games),
                       net_ci=net_interval(win, loss, games),
                       extra={"draw_ci_low": wilson(counts["draw"], games)[0],
                              "draw_ci_high": wilson(counts["draw"], games)[1],
                              "loss_ci_low": wilson(counts["loss"], games)[0],
                              "loss_ci_high": wilson(counts["loss"], games)[1],
                              "mean_length": float(np.mean(lengths))})


def exact_match(domain: Domain, player: Opponent, opponent: Opponent) -> MatchResult | None:
    """Exact expected outcome, or None where the domain or a player's distribution does not allow it."""
    found = domain.exact_outcome(player, opponent)
    if found is None:
        return None
    win, draw, loss = found
    return MatchResult(policy=player.name, opponent=opponent.name, win=win, draw=draw, loss=loss, net=win - loss,
                       games=0, exact=True)


def evaluate(domain: Domain, player: Opponent, opponent: Opponent, *, exact: bool = False, games: int = 200,
             seed: int = 0) -> MatchResult:
    if exact:
        result = exact_match(domain, player, opponent)
        if result is None:
            raise ValueError(f"no exact outcome for {player.name} against {opponent.name} in {domain.name}: "
                             "both move distributions must be known and the game tree small")
        return result
    return play_match(domain, player, opponent, games, seed)
