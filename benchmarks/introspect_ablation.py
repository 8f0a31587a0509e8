"""Does the uncertainty penalty earn its place? CIQL (the paper's R_T, R_R), plain CQL and CIQL with the
row-level residual penalty, trained on one workspace's imaginary data with several training seeds, each
policy's last checkpoint evaluated exactly against the game's exact opponents. Prints the per-seed rows, the
mean per variant with the 95% interval over seeds (Student's t), and how well each score ranks the faults the
simulated provider injected (AUC). Asserts nothing.

    python benchmarks/introspect_ablation.py WORKSPACE [--domain tictactoe] [--preset demo] [--seeds 1 2 3 4 5]
                                             [--out FILE.jsonl]
    python benchmarks/introspect_ablation.py --table FILE.jsonl     # the table of earlier --out rows

WORKSPACE holds rehearsed data. Without it (as `make bench` runs it) the protocol's data are made first in
runs/introspect-ablation: the demo with the game's check off and the simulated errors at 0.3
(benchmarks/results/introspection/PROTOCOL.md).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import stats

from uri_core.domain import load_domain
from uri_core.evaluate import PolicyPlayer
from uri_core.introspect.ciql import train_ciql
from uri_core.introspect.diagnostics import fault_report
from uri_core.introspect.ensemble import fit_ensemble, residual_scores, uncertainties
from uri_core.introspect.penalty import penalty_weights
from uri_core.introspect.policy import load_policy
from uri_core.rehearse.dataset import arrays, read_dataset
from uri_core.settings import Settings

VARIANTS = ("ciql", "cql", "ciql-residual")


def trainable(table, n_actions):
    import pyarrow.compute as pc

    actions = table.column("action")
    return table.filter(pc.and_(pc.greater_equal(actions, 0), pc.less(actions, n_actions)))


PROTOCOL_ENV = {"URI_REHEARSE__CHECK_DYNAMICS": "false", "URI_SIM__DYNAMICS_ERROR_RATE": "0.3",
                "URI_SIM__REWARD_ERROR_RATE": "0.3"}


def protocol_data(domain: str, preset: str) -> Path:
    """The protocol's workspace, understood and rehearsed here where it holds no imaginary data yet."""
    workspace = Path("runs") / "introspect-ablation"
    if not list((workspace / "datasets" / "imaginary").glob("batch-*.parquet")):
        env = {**os.environ, **PROTOCOL_ENV}
        for stage in ("understand", "rehearse"):
            subprocess.run([str(Path(sys.executable).parent / "uri"), stage, domain, "--preset", preset,
                            "--workspace", str(workspace)], env=env, check=True)
    return workspace


def interval(values: list[float]) -> tuple[float, float]:
    if len(values) < 2:
        return (float("nan"), float("nan"))
    mean, sem = statistics.fmean(values), statistics.stdev(values) / len(values) ** 0.5
    half = stats.t.ppf(0.975, len(values) - 1) * sem
    return mean - half, mean + half


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("workspace", type=Path, nargs="?")
    ap.add_argument("--domain", default="tictactoe")
    ap.add_argument("--preset", default="demo")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--table", type=Path, help="print the table of an earlier run's --out rows, run nothing")
    args = ap.parse_args()
    if args.table:
        rows = [json.loads(line) for line in args.table.read_text().splitlines() if line.strip()]
        print(variant_table(rows, [k for k in rows[0] if f"{k}_loss" in rows[0]]))
        return

    if args.workspace is None:
        args.workspace = protocol_data(args.domain, args.preset)
    domain = load_domain(args.domain)
    table = trainable(read_dataset(args.workspace / "datasets" / "imaginary"), domain.n_actions)
    a = arrays(table)
    opponents = {name: factory() for name, factory in domain.opponents().items()
                 if name in ("random", "minimax", "minimax-noise")}
    rows = []
    for seed in args.seeds:
        cfg = Settings(preset=args.preset, seed=seed).introspect
        started = time.perf_counter()
        ens = fit_ensemble(a["obs"], a["actions"], a["next_obs"], a["rewards"], domain.n_actions, cfg, seed)
        scores = {"ciql": uncertainties(ens, a["obs"], a["actions"]),
                  "ciql-residual": residual_scores(ens, a["obs"], a["actions"], a["next_obs"], a["rewards"])}
        keys = list(zip(table.column("state_json").to_pylist(), table.column("action").to_pylist(), strict=True))
        faults = fault_report(table.column("sim_fault").to_pylist(), *scores["ciql"], scores["ciql-residual"], keys)
        print(f"seed {seed}: ensemble {time.perf_counter() - started:.0f} s, {ens.fit_log.epochs} epochs; faults "
              f"{json.dumps(faults)}", flush=True)
        for variant in VARIANTS:
            r_t, r_r = scores.get(variant, (np.zeros(len(a["rewards"])), np.zeros(len(a["rewards"]))))
            eta_t, eta_r = penalty_weights(a["rewards"], r_t, r_r, cfg) if variant != "cql" else (0.0, 0.0)
            run_cfg = cfg.model_copy(update={"eta_t": eta_t, "eta_r": eta_r})
            with tempfile.TemporaryDirectory() as tmp:
                paths = train_ciql(a["obs"], a["actions"], a["rewards"], a["terminals"], a["timeouts"],
                                   domain.n_actions, run_cfg, Path(tmp), seed, r_t=r_t, r_r=r_r,
                                   next_obs=a["next_obs"])
                player = PolicyPlayer(load_policy(paths[-1]), domain, name=variant)
                row = {"variant": variant, "seed": seed, "eta_t": round(eta_t, 5), "eta_r": round(eta_r, 5)}
                for name, opponent in opponents.items():
                    win, _, loss = domain.exact_outcome(player, opponent)
                    row[name] = round(win - loss, 4)
                    row[f"{name}_loss"] = round(loss, 4)
            rows.append(row)
            print(json.dumps(row), flush=True)
    if args.out:
        args.out.write_text("".join(json.dumps(r) + "\n" for r in rows))
    print("\n" + variant_table(rows, list(opponents)))


def variant_table(rows: list[dict], opponents: list[str]) -> str:
    """Per variant: the mean net win rate against each opponent with its 95% interval over the training seeds."""
    out = ["| variant | seeds | " + " | ".join(f"{o} (net)" for o in opponents) + " | minimax loss |",
           "|---|---|" + "---|" * (len(opponents) + 1)]
    for variant in VARIANTS:
        mine = [r for r in rows if r["variant"] == variant]
        cells = []
        for name in opponents:
            values = [r[name] for r in mine]
            lo, hi = interval(values)
            cells.append(f"{statistics.fmean(values):+.3f} [{lo:+.3f}, {hi:+.3f}]")
        loss = statistics.fmean(r["minimax_loss"] for r in mine) if "minimax" in opponents else float("nan")
        out.append(f"| {variant} | {len(mine)} | " + " | ".join(cells) + f" | {loss:.3f} |")
    return "\n".join(out)


if __name__ == "__main__":
    main()
