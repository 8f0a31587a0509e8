"""Measure a game's estimate assumptions (uri_core.estimate.Assumptions) on one finished run's workspace.

    python benchmarks/estimate_assumptions.py WORKSPACE --preset demo [--seed 1] [--key default]

prints the assumptions under the preset's key, to go into envs/<game>/estimate.yaml.

What the answers decided is read from the run: pieces per segment and their size (the knowledge table), the
share of extract answers "none" (the response cache), extract and scope answer sizes, re-asks per role (the
usage ledger). The rest is solved from the estimate itself: with thoughts of 0 tokens, instantiated code the
size of its pieces and every evaluation request sent, the estimate's per-call completion tokens and calls
are set against the run's, and the difference is the thought, the code's share, the shares sent.
Measure on one run (seed) and compare the estimate with another (docs/estimate.md).
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import sys
from pathlib import Path

import yaml

from uri_core.domain import load_domain
from uri_core.estimate import Assumptions, estimate
from uri_core.schemas import KINDS
from uri_core.settings import Settings, preset_for
from uri_core.sim.request import count_tokens
from uri_core.store import Store


def ledger(workspace: Path) -> dict[tuple[str, str], dict[str, float]]:
    con = sqlite3.connect(workspace / "llm_cache.sqlite")
    rows = con.execute("SELECT stage, role, SUM(calls), SUM(cache_hits), SUM(reasks), SUM(valid_first), "
                       "SUM(valid_after_reask), SUM(never_valid), SUM(prompt_tokens), SUM(completion_tokens) "
                       "FROM usage GROUP BY stage, role").fetchall()
    names = ("calls", "cache_hits", "reasks", "valid_first", "valid_after_reask", "never_valid", "prompt_tokens",
             "completion_tokens")
    return {(r[0], r[1]): dict(zip(names, r[2:], strict=True)) for r in rows}


def none_share(workspace: Path) -> float:
    con = sqlite3.connect(workspace / "llm_cache.sqlite")
    statuses = []
    for (answer,) in con.execute("SELECT answer FROM responses WHERE stage = 'understand'"):
        try:
            statuses.append(json.loads(answer).get("status"))
        except (json.JSONDecodeError, AttributeError):
            continue
    return sum(s == "none" for s in statuses) / len(statuses)


def measure(workspace: Path, preset: str, seed: int) -> dict:
    summary = json.loads((workspace / "reports" / "summary.json").read_text())
    domain = load_domain(summary["domain"])
    settings = Settings(preset=preset_for(domain.name, preset), seed=seed, home=workspace)
    use = ledger(workspace)
    store = Store(workspace)
    segments = summary["stages"]["understand"]["segments"]
    pieces = {k: store.knowledge(k) for k in KINDS}
    first_round = {k: store.knowledge(k, round_=0) for k in KINDS}
    piece_tokens = {k: round(sum(count_tokens(json.dumps({"id": p.id, "title": p.title, "code": p.code},
                                                         ensure_ascii=False)) for p in ps) / max(1, len(ps)), 1)
                    for k, ps in pieces.items()}

    def per_call(stage: str, role: str, field: str) -> float:
        row = use.get((stage, role))
        return row[field] / row["calls"] if row and row["calls"] else 0.0

    def reask(stage: str, role: str) -> float:
        row = use.get((stage, role))
        if not row:
            return 0.0
        asked = row["valid_first"] + row["valid_after_reask"] + row["never_valid"] - row["cache_hits"]
        return round(max(0.0, row["calls"] / asked - 1), 4) if asked > 0 else 0.0

    scope = use.get(("rehearse", "scope"), {"completion_tokens": 0})
    measured = {
        "none_rate": round(none_share(workspace), 3),
        "pieces_per_segment": {k: round(len(first_round[k]) / segments, 4) for k in KINDS},
        "grouped_share": 0.0 if not use.get(("understand", "aggregate")) else 0.5,
        "piece_tokens": piece_tokens,
        "extract_tokens": round(per_call("understand", "extract", "completion_tokens"), 1),
        "scope_tokens": round(scope["completion_tokens"] / max(1, sum(len(p) for p in pieces.values())), 1),
        "reask_rate": {role: reask(stage, role) for stage, role in
                       (("understand", "extract"), ("understand", "aggregate"), ("rehearse", "scope"),
                        ("rehearse", "instantiate"), ("rehearse", "policy"), ("rehearse", "dynamics"),
                        ("rehearse", "reward"), ("evaluate", "agent"))},
    }
    zero = Assumptions(**measured, thought_tokens={r: 0.0 for r in Assumptions().thought_tokens},
                       code_share=1.0, agent_sent_share=1.0, behaviour_sent_share=1.0)
    est = {(r.stage, r.role): r for r in estimate(settings, domain, zero).roles}

    def est_per_call(stage: str, role: str) -> float:
        r = est[(stage, role)]
        return r.completion_tokens / r.calls if r.calls else 0.0

    thoughts = {role: round(max(0.0, per_call(stage, role, "completion_tokens") - est_per_call(stage, role)), 1)
                for stage, role in (("rehearse", "policy"), ("rehearse", "dynamics"), ("rehearse", "reward"),
                                    ("evaluate", "agent"))}
    skeleton = count_tokens(json.dumps({"thought": "", "code": ""}))
    inst = est_per_call("rehearse", "instantiate")
    code_share = (per_call("rehearse", "instantiate", "completion_tokens") - skeleton) / max(1e-9, inst - skeleton)

    def sent_share(stage: str, role: str) -> float:
        r, row = est[(stage, role)], use.get((stage, role))
        return round(min(1.0, row["calls"] / r.calls), 4) if row and r.calls else 1.0

    return {**measured, "thought_tokens": {**thoughts, "instantiate": 0.0, "aggregate": 40.0},
            "code_share": round(code_share, 3), "agent_sent_share": sent_share("evaluate", "agent"),
            "behaviour_sent_share": sent_share("evaluate", "policy")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("workspace", type=Path)
    parser.add_argument("--preset", default="demo")
    parser.add_argument("--seed", type=int, default=0, help="the run's seed")
    parser.add_argument("--key", default=None, help="the preset key in estimate.yaml (default: --preset)")
    args = parser.parse_args()
    out = measure(args.workspace, args.preset, args.seed)
    print(f"# measured by benchmarks/estimate_assumptions.py on {args.workspace} (preset {args.preset}, "
          f"seed {args.seed})")
    yaml.safe_dump({args.key or args.preset: out}, sys.stdout, sort_keys=False)


if __name__ == "__main__":
    main()
