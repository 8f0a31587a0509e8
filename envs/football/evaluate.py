"""Matches against GRF's built-in AI: win/draw/loss and goal difference per match with 95% intervals,
matches spread over processes (each process runs its own GRF engine)."""

from __future__ import annotations

import math
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from uri_core.schemas import MatchResult

BASELINES = ("random", "rule-based")


def _player(spec: str, override: bool):
    from envs.football import FootballDomain
    from envs.football.players import Overridden
    from uri_core.evaluate import load_player

    player = load_player(FootballDomain(), spec)
    return Overridden(player) if override else player


def play_one(spec: str, level: str, seed: int, override: bool = False, max_steps: int | None = None) -> dict[str, Any]:
    """One match of player `spec` (a baseline name or a saved policy path) at `level`; its score."""
    from envs.football import FootballDomain
    from envs.football.players import Overridden
    from envs.football.rules import RuleBasedAI

    player = _player(spec, override)
    rng = np.random.default_rng(seed)
    env = FootballDomain().make_env(level, max_steps=max_steps)
    try:
        _, info = env.reset(seed=seed)
        done = False
        while not done:
            if isinstance(player, RuleBasedAI):
                action = player.act_raw(info["raw"], rng)
            elif isinstance(player, Overridden):
                action = player.act_raw(info["state"], info["raw"], rng)
            else:
                action = player.act(info["state"], rng)
            _, _, term, trunc, info = env.step(action)
            done = term or trunc
    finally:
        env.close()
    left, right = info["state"]["score"]
    return {"seed": seed, "left": left, "right": right, "steps": info["state"]["step"]}


def _run(args: tuple) -> dict[str, Any]:
    return play_one(*args)


def evaluate_football(policy: str, level: str, games: int, seed: int = 0, workers: int = 2,
                      override: bool = False, max_steps: int | None = None) -> MatchResult:
    """`games` matches of `policy` against the built-in AI at `level` (a name of envs.football.LEVELS)."""
    from envs.football import LEVELS
    from uri_core.evaluate import net_interval, wilson

    if level not in LEVELS:
        raise ValueError(f"unknown level {level!r}; choose one of {list(LEVELS)}")
    if games < 1 or workers < 1:
        raise ValueError(f"games and workers must be positive, got {games} and {workers}")
    jobs = [(policy, level, seed * 10_007 + g, override, max_steps) for g in range(games)]
    start = time.perf_counter()
    if workers == 1:
        results = [_run(j) for j in jobs]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(_run, jobs))
    wall = time.perf_counter() - start
    diffs = np.array([r["left"] - r["right"] for r in results], dtype=float)
    win, draw, loss = (int((diffs > 0).sum()), int((diffs == 0).sum()), int((diffs < 0).sum()))
    n = games
    sd = float(diffs.std(ddof=1)) if n > 1 else 0.0
    half = 1.959963984540054 * sd / math.sqrt(n)
    return MatchResult(policy=policy + ("+override" if override else ""), opponent=level,
                       win=win / n, draw=draw / n, loss=loss / n, net=(win - loss) / n, games=n, exact=False,
                       win_ci=wilson(win, n), net_ci=net_interval(win / n, loss / n, n),
                       extra={"goal_diff": float(diffs.mean()), "goal_diff_ci_low": float(diffs.mean() - half),
                              "goal_diff_ci_high": float(diffs.mean() + half),
                              "goals_for": float(np.mean([r["left"] for r in results])),
                              "goals_against": float(np.mean([r["right"] for r in results])),
                              "wall_s": wall})
