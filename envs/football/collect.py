"""Initial states for rehearsing: sampled from the rule-based AI's matches against the hard built-in AI
(appendix B: the paper takes 7,500), stored as Parquet (match seed, step, state as JSON)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from envs.football.state import canonical


def collect_states(matches: int, every: int, seed: int = 0, level: str = "stock-hard",
                   max_steps: int | None = None) -> list[dict[str, Any]]:
    """Rows {match_seed, step, state} every `every` steps of `matches` rule-based matches at `level`."""
    from envs.football import FootballDomain
    from envs.football.rules import RuleBasedAI

    if matches < 1 or every < 1:
        raise ValueError(f"matches and every must be positive, got {matches} and {every}")
    domain, ai, rows = FootballDomain(), RuleBasedAI(), []
    rng = np.random.default_rng(seed)
    env = domain.make_env(level, max_steps=max_steps)
    try:
        for m in range(matches):
            match_seed = seed * 1000 + m
            _, info = env.reset(seed=match_seed)
            done = False
            while not done:
                if info["state"]["step"] % every == 0:
                    rows.append({"match_seed": match_seed, "step": info["state"]["step"], "state": info["state"]})
                _, _, term, trunc, info = env.step(ai.act_raw(info["raw"], rng))
                done = term or trunc
    finally:
        env.close()
    return rows


def write_states(rows: list[dict[str, Any]], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.table({"match_seed": [r["match_seed"] for r in rows], "step": [r["step"] for r in rows],
                      "state_json": [json.dumps(r["state"], sort_keys=True) for r in rows]})
    tmp = path.with_suffix(".tmp")
    pq.write_table(table, tmp)
    tmp.replace(path)


def load_states(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        raise FileNotFoundError(f"no initial states at {path}; make them with "
                                "`python -m envs.football.collect --matches 8 --every 15`")
    table = pq.read_table(path, columns=["state_json"])
    states = []
    for i, text in enumerate(table.column("state_json").to_pylist()):
        try:
            states.append(canonical(json.loads(text)))
        except ValueError as exc:
            raise ValueError(f"{path}: row {i} is not a valid football state: {exc}") from exc
    if not states:
        raise ValueError(f"{path} holds no states")
    return states


if __name__ == "__main__":
    import argparse

    from envs.football import INITIAL_STATES

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--matches", type=int, default=8)
    parser.add_argument("--every", type=int, default=15)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=INITIAL_STATES)
    args = parser.parse_args()
    rows = collect_states(args.matches, args.every, args.seed)
    write_states(rows, args.out)
    print(f"wrote {len(rows)} states to {args.out}")
