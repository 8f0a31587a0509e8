"""Matches against GRF's built-in AI: win/draw/loss and goal difference per match with 95% intervals,
matches spread over processes (each process runs its own GRF engine).

With `override=True` appendix B.3's low-level control is on: the env lets the rule-based AI act whenever
`rules.overrides` holds (set pieces, and a ball not in our possession within one zone of the active player)."""

from __future__ import annotations

import multiprocessing
import signal
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

import numpy as np

from uri_core.domain import Opponent
from uri_core.schemas import MatchResult

BASELINES = ("random", "rule-based")


@contextmanager
def workers_end_with_sigterm() -> Iterator[None]:
    """While match workers run, SIGTERM ends them with this process (exit 143): a spawned worker otherwise
    outlives its parent, playing its match to the end with nobody to report to. Python lets only the main
    thread set a handler, so in any other thread this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: Any) -> None:
        for child in multiprocessing.active_children():
            child.terminate()
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def load_football_player(spec: str, **deps: Any) -> Opponent:
    """A baseline of FootballDomain.players() by name (`deps`: gateway=, passages=, embedder= for the LLM
    ones) or a trained policy from its path."""
    from envs.football import FootballDomain
    from uri_core.evaluate import load_player

    domain = FootballDomain()
    players = domain.players()
    if spec in players:
        return players[spec](**deps)
    if spec in domain.opponents():
        raise ValueError(f"{spec!r} is a level of the built-in AI, not a player; players are {list(players)} "
                         "or a trained policy's path")
    return load_player(domain, spec)


def player_spec(spec: str) -> tuple[str, bool]:
    """A player as the benchmarks name it, `NAME` or `NAME+override`: the name, and whether B.3's control is on."""
    name, _, flag = spec.partition("+")
    if flag not in ("", "override"):
        raise ValueError(f"unknown player suffix {flag!r} in {spec!r}; only +override exists")
    return name, bool(flag)


def play_one(spec: str | Opponent, level: str, seed: int, override: bool | Callable[[dict[str, Any], int], bool] = False,
             max_steps: int | None = None,
             on_step: Callable[[dict[str, Any], int, dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """One match of player `spec` (a baseline name, a policy path or a player) at `level`; its score.
    `override`: B.3's control on or off, or in its place a predicate over the state and the side that owned
    the ball last (see GRFEnv). `on_step(state, action played, next state)` is called after every step; it
    must not change the states, which the player and the override go on to read."""
    from envs.football import FootballDomain
    from envs.football.rules import RuleBasedAI

    player = load_football_player(spec) if isinstance(spec, str) else spec
    rng = np.random.default_rng(seed)
    env = FootballDomain().make_env(level, max_steps=max_steps, override=override)
    try:
        _, info = env.reset(seed=seed)
        done = False
        with _one_torch_thread(player):
            while not done:
                # the rule-based AI plays from GRF's exact coordinates where it has them
                action = player.act_raw(info["raw"], rng) if isinstance(player, RuleBasedAI) \
                    else player.act(info["state"], rng)
                state = info["state"]
                _, _, term, trunc, info = env.step(action)
                if on_step is not None:
                    on_step(state, info["action"], info["state"])
                done = term or trunc
    finally:
        env.close()
    left, right = info["state"]["score"]
    steps = env._steps
    return {"seed": seed, "left": left, "right": right, "steps": steps,
            "overridden": info.get("overridden", 0) / max(steps, 1)}


@contextmanager
def _one_torch_thread(player: Opponent) -> Iterator[None]:
    """A learned policy acts on one state per step: torch's default thread pool only adds wake-ups there,
    which measured 6 ms per layer (instead of microseconds) on two busy cores."""
    from uri_core.evaluate import PolicyPlayer

    if not isinstance(player, PolicyPlayer):
        yield
        return
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def _run(args: tuple) -> dict[str, Any]:
    return play_one(*args)


def evaluate_football(policy: str, level: str, games: int, seed: int = 0, workers: int = 2,
                      override: bool = False, max_steps: int | None = None, **deps: Any) -> MatchResult:
    """`games` matches of `policy` against the built-in AI at `level` (a name of envs.football.LEVELS).
    LLM players (given `deps`) play in this process, one match after another."""
    from envs.football import LEVELS
    from uri_core.evaluate import mean_half_width, net_interval, wilson

    if level not in LEVELS:
        raise ValueError(f"unknown level {level!r}; choose one of {list(LEVELS)}")
    if games < 1 or workers < 1:
        raise ValueError(f"games and workers must be positive, got {games} and {workers}")
    seeds = [seed * 10_007 + g for g in range(games)]
    start = time.perf_counter()
    if deps or policy.startswith("llm-"):
        player = load_football_player(policy, **deps)
        results = [play_one(player, level, s, override, max_steps) for s in seeds]
    else:
        load_football_player(policy)  # a bad name or path fails here, not in a worker
        jobs = [(policy, level, s, override, max_steps) for s in seeds]
        if workers == 1:
            results = [_run(j) for j in jobs]
        else:
            # spawn: a forked child would inherit the parent's LanceDB and torch threads mid-flight
            with workers_end_with_sigterm(), ProcessPoolExecutor(
                    max_workers=min(workers, games), mp_context=multiprocessing.get_context("spawn")) as pool:
                results = list(pool.map(_run, jobs))
    wall = time.perf_counter() - start
    diffs = np.array([r["left"] - r["right"] for r in results], dtype=float)
    win, draw, loss = (int((diffs > 0).sum()), int((diffs == 0).sum()), int((diffs < 0).sum()))
    n = games
    half = mean_half_width(diffs)
    return MatchResult(policy=policy + ("+override" if override else ""), opponent=level,
                       win=win / n, draw=draw / n, loss=loss / n, net=(win - loss) / n, games=n, exact=False,
                       win_ci=wilson(win, n), net_ci=net_interval(win / n, loss / n, n),
                       extra={"goal_diff": float(diffs.mean()), "goal_diff_ci_low": float(diffs.mean() - half),
                              "goal_diff_ci_high": float(diffs.mean() + half),
                              "goals_for": float(np.mean([r["left"] for r in results])),
                              "goals_against": float(np.mean([r["right"] for r in results])),
                              "steps_per_match": float(np.mean([r["steps"] for r in results])),
                              "overridden_fraction": float(np.mean([r["overridden"] for r in results])),
                              "wall_s": wall},
                       scores=[(r["seed"], r["left"], r["right"]) for r in results])
