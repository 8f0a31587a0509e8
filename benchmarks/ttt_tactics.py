"""Tic-Tac-Toe tactics: what a trained policy plays in every reachable position where X is to move.

For each book (the shipped one, no book, the contrarian book of envs/tictactoe/ablation/) it runs the project's
own pipeline at the demo preset (the book-ablation flow, flows.ablate: each book in its own workspace under
<workspace>/ablations/, sharing one LLM cache, exact opponents), then reads the last checkpoint of each and
prints, over all 2,423 positions (envs/tictactoe/tactics.py), the share where it takes an available win (1,498
positions), blocks a must-block (512) and plays a game-theoretically optimal move (exact minimax), beside the
exact evaluation of the same checkpoint. It also prints what the imaginary data covers: the positions with X to
move that its rows start from, the same three shares for the moves the data made there (the behaviour policy
as the data shows it), and the policy's shares in the positions the data covers and in those it does not, and
in the positions the data or one of its images under the board's 8 symmetries covers and in the others.

--seed sets the training seed (URI_SEED: the rollouts' and the training's); the LLM behaviour policy plays no
matches unless --behaviour-games says how many (its moves cost LLM calls). --workspaces reads existing
workspaces (NAME=PATH ...) instead of running; --out writes the rows as JSON lines, --report prints their table.

Run: python benchmarks/ttt_tactics.py [--seed 0] [--workspace runs/ttt-tactics] [--out rows.jsonl] [--report rows.jsonl]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import time
from pathlib import Path
from typing import Any

from envs.tictactoe import game
from envs.tictactoe.tactics import DataPlayer, shares_row, tactic_shares
from uri_core.domain import load_domain
from uri_core.evaluate import PolicyPlayer
from uri_core.introspect.policy import load_policy
from uri_core.rehearse.dataset import read_dataset

BOOKS = ("shipped book", "no book", "contrarian")
ALL = game.positions_to_move(game.X)
EXACT = ("random", "minimax", "minimax-noise")


def last_checkpoint(workspace: Path) -> Path:
    """The checkpoint of the highest step that the workspace's introspection wrote."""
    found = json.loads((workspace / "reports" / "introspect.json").read_text())["checkpoints"]
    policies = [workspace / p for p in found if Path(p).name.startswith("policy_")]
    if not policies:
        raise FileNotFoundError(f"no policy checkpoint in {workspace / 'reports' / 'introspect.json'}")
    return max(policies, key=lambda p: int(re.sub(r"\D", "", p.stem)))


def exact_evaluation(policy: PolicyPlayer) -> dict[str, float]:
    """Net win rate against random and minimax-noise, loss rate against minimax, exact."""
    domain = load_domain("tictactoe")
    out = {}
    for name in EXACT:
        win, _, loss = domain.exact_outcome(policy, domain.opponents()[name]())
        out[f"{name}_{'loss' if name == 'minimax' else 'net'}"] = round(loss if name == "minimax" else win - loss, 4)
    return out


def analyse(name: str, workspace: Path) -> dict[str, Any]:
    """One row: the last checkpoint's tactics and exact evaluation, and the tactics of the data's moves."""
    domain = load_domain("tictactoe")
    checkpoint = last_checkpoint(workspace)
    policy = PolicyPlayer(load_policy(checkpoint), domain, name=name)
    table = read_dataset(workspace / "datasets" / "imaginary")
    rows = zip(table.column("state_json").to_pylist(), table.column("action").to_pylist(), strict=True)
    data = DataPlayer((json.loads(s), int(a)) for s, a in rows)
    data_shares = tactic_shares(data, data.boards)
    row = {"book": name, **shares_row(name, tactic_shares(policy)), **exact_evaluation(policy),
           "checkpoint": str(checkpoint.relative_to(workspace)), "transitions": table.num_rows}
    row |= {f"data_{k}": v for k, v in shares_row("data", data_shares).items() if k != "policy"}
    covered = set(data.boards)
    images = {game.transform(b, cells) for b in covered for cells in game.SYMMETRIES.values()}
    for part, held in (("covered", covered), ("image", images)):
        for side, boards in ((part, [b for b in ALL if b in held]), (f"un{part}", [b for b in ALL if b not in held])):
            row |= {f"{side}_{k}": v for k, v in shares_row(side, tactic_shares(policy, boards)).items()
                    if k != "policy"}
    return row


def run_books(workspace: str, seed: int, behaviour_games: int) -> dict[str, Path]:
    """The demo pipeline on each book of BOOKS (the book-ablation flow), each in <workspace>/ablations/<book>."""
    os.environ["URI_SEED"] = str(seed)
    os.environ["URI_EVALUATE__BEHAVIOUR_GAMES"] = str(behaviour_games)
    from flows.ablate import run_book_ablations, variant_workspace

    run_book_ablations("tictactoe", "demo", workspace=workspace, only=BOOKS, report="ttt_tactics.json")
    return {name: variant_workspace(Path(workspace).resolve(), name) for name in BOOKS}


def split_table(rows: list[dict[str, Any]], part: str = "covered") -> str:
    """The policy's shares in the positions its data starts a row from, and in the others; with `part`
    "image", in the positions the data or an image of it under the board's symmetries starts a row from."""
    what = "covered" if part == "covered" else "covered by an image"
    out = [f"| book | win: {what} | win: not | block: {what} | block: not | optimal: {what} | optimal: not |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = [f"{r[f'{side}_{t}_share']:.3f} ({r[f'{side}_{t}_positions']})" for t in ("win", "block", "optimal")
                 for side in (part, f"un{part}")]
        out.append(f"| {r['book']} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def table(rows: list[dict[str, Any]]) -> str:
    head = ("| book | win (of {w}) | block (of {b}) | optimal (of {o}) | random net | minimax loss | "
            "minimax-noise net | data: positions | data: win | data: block | data: optimal |")
    r0 = rows[0]
    out = [head.format(w=r0["win_positions"], b=r0["block_positions"], o=r0["optimal_positions"]),
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['book']} | {r['win_share']:.3f} | {r['block_share']:.3f} | {r['optimal_share']:.3f} | "
                   f"{r['random_net']:+.3f} | {r['minimax_loss']:.3f} | {r['minimax-noise_net']:+.3f} | "
                   f"{r['data_optimal_positions']} | {r['data_win_share']:.3f} ({r['data_win_positions']}) | "
                   f"{r['data_block_share']:.3f} ({r['data_block_positions']}) | {r['data_optimal_share']:.3f} |")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workspace", default="runs/ttt-tactics")
    parser.add_argument("--seed", type=int, default=0, help="the training seed (URI_SEED)")
    parser.add_argument("--behaviour-games", type=int, default=0,
                        help="matches of the LLM behaviour policy per opponent (the pipeline's own row; 0: none)")
    parser.add_argument("--workspaces", nargs="*", metavar="NAME=PATH",
                        help="analyse these workspaces, do not run the pipelines")
    parser.add_argument("--out", type=Path, help="write the rows here, one JSON line each")
    parser.add_argument("--report", type=Path, help="print the table of rows an earlier --out wrote, run nothing")
    args = parser.parse_args()
    if args.report:
        rows = [json.loads(line) for line in args.report.read_text().splitlines() if line.strip()]
        print(table(rows))
        for part in ("covered", "image"):
            if f"{part}_win_share" in rows[0]:
                print("\n" + split_table(rows, part))
        return
    started = time.perf_counter()
    if args.workspaces:
        pairs = [w.split("=", 1) for w in args.workspaces]
        bad = [w for w, p in zip(args.workspaces, pairs, strict=True) if len(p) != 2]
        if bad:
            parser.error(f"--workspaces takes NAME=PATH, got {bad}")
        found = {name: Path(path) for name, path in pairs}
    else:
        found = run_books(args.workspace, args.seed, args.behaviour_games)
    rows = [analyse(name, ws) for name, ws in found.items()]
    print(table(rows))
    print("\n" + split_table(rows))
    print("\n" + split_table(rows, "image"))
    print(f"\nwall time: {time.perf_counter() - started:.0f} s")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("".join(json.dumps(r) + "\n" for r in rows))


if __name__ == "__main__":
    main()
