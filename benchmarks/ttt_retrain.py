"""Tic-Tac-Toe development: CQL trained again on a finished workspace's scored imaginary data, settings varied.

It runs what the introspect stage's training task runs (flows.introspect.ciql_task: the uncertainties already
in `datasets/imaginary_scored.parquet`, the penalty rule, `train_ciql`), with the demo preset's introspect
settings and the overrides given, its images under the board's symmetries or not, and prints the last
checkpoint's tactics over every reachable position with X to move and its exact evaluation
(benchmarks/ttt_tactics.py). No LLM call and no ensemble fit: a lever of the training is measured in minutes.

Run: python benchmarks/ttt_retrain.py WORKSPACE --seed 1 --label a5 --set '{"alpha": 5}' [--no-images]
     [--out rows.jsonl]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from ttt_tactics import exact_evaluation  # benchmarks/ is on the path of a script run from it

from envs.tictactoe.tactics import shares_row, tactic_shares
from uri_core.domain import load_domain
from uri_core.evaluate import PolicyPlayer
from uri_core.introspect.augment import augment_symmetries
from uri_core.introspect.ciql import train_ciql
from uri_core.introspect.policy import load_policy
from uri_core.rehearse.dataset import arrays, read_dataset
from uri_core.settings import Settings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("workspace", type=Path, help="a workspace whose introspect stage has run")
    parser.add_argument("--seed", type=int, required=True, help="the training seed (the workspace's own)")
    parser.add_argument("--label", required=True)
    parser.add_argument("--set", default="{}", help="introspect settings over the demo preset's, as JSON")
    parser.add_argument("--no-images", action="store_true", help="train on the imagined rows only")
    parser.add_argument("--out", type=Path, help="append the row here as a JSON line")
    args = parser.parse_args()
    overrides = json.loads(args.set)
    settings = Settings(preset="tictactoe-demo", seed=args.seed, introspect=overrides)
    domain = load_domain("tictactoe")
    scored = args.workspace / "datasets" / "imaginary_scored.parquet"
    if not scored.is_file():
        parser.error(f"{scored} does not exist: run the pipeline's introspect stage in {args.workspace} first")
    table = read_dataset(scored)
    images = not args.no_images
    if images:
        table = augment_symmetries(table, domain)
    a = arrays(table)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as out:
        paths = train_ciql(a["obs"], a["actions"], a["rewards"], a["terminals"], a["timeouts"], domain.n_actions,
                           settings.introspect, Path(out), args.seed, next_obs=a["next_obs"],
                           r_t=table.column("r_t").to_numpy(), r_r=table.column("r_r").to_numpy())
        policy = PolicyPlayer(load_policy(paths[-1]), domain, name=args.label)
    row = {"label": args.label, "seed": args.seed, "images": images, "set": overrides, "rows": table.num_rows,
           "train_s": round(time.perf_counter() - started), **shares_row(args.label, tactic_shares(policy)),
           **exact_evaluation(policy)}
    print(json.dumps(row))
    if args.out:
        with args.out.open("a") as fh:
            fh.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
