"""The football evaluation table: each player against GRF's built-in AI at the paper's levels (difficulty
0.01, 0.05, 0.25) and the stock scenarios (0.05, 0.6, 0.95); win/draw/loss, goal difference per match with
95% intervals, and the wall time.

Players: random, rule-based, rule-based-zones (the same rules seeing only the compact state, as a learned
policy does), llm-agent (through the settings' model; sim/football offline) or a trained policy's path;
`+override` after a name turns on appendix B.3's low-level control (the rule-based AI acts at set pieces and in
duels for a ball not in our possession within one zone). `LABEL=SPEC` names a row ("uri=runs/.../policy_002000.pt+override").

Seeds: match g of a row plays seed `seed * 10007 + g`. The results' table uses --seed 7 (seeds 70,049 to
70,068 for 20 matches), a range the rule-based AI's thresholds were never tuned on (docs/football.md says
which seeds they were chosen on).

`--out FILE` appends one JSON line per cell as it finishes (a long run keeps what it has), with the commit
that played it and each match's seed and score; `--table FILE ...` prints the markdown table of such files;
with `--pool` it pools the rows of one configuration trained with several seeds, named `LABEL-s1`,
`LABEL-s2` ... beside `LABEL` or `LABEL-s0` (training seed 0; before any `+override`), each perhaps played on
several match sets (--seed): the goal difference over all their matches with its 95% interval, each training
run's mean, and the 95% interval over the runs' means (Student's t), which counts the spread between training
runs that the interval over matches leaves out; with `--kickoff`, by who kicked off, and with `--goals`, the
goals scored and conceded per match (both from the rows that kept their matches); with `--headline`, each
configuration's win rate (Wilson 95% interval) and W-D-L per level and over the levels shown together (one
training run's rows, or several pooled); with `--gap A B`, A's
pooled goal difference less B's with its 95% interval, and how far apart A's and B's own intervals are.
benchmarks/results/ keeps the rows behind the results' tables (docs/gen_results.py renders them).
`--reading` prints the simulated reader's report on the shipped book and on the paraphrase and contrarian
books of envs/football/ablation/.

Usage: python benchmarks/football_eval.py [--games N] [--max-steps S] [--players random rule-based ...]
"""

from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from envs.football import LEVELS
from envs.football.evaluate import evaluate_football, player_spec
from uri_core.evaluate import Z95, mean_half_width

ROOT = Path(__file__).resolve().parents[1]


def _deps(spec: str, workspace: str) -> dict[str, Any]:
    if not spec.startswith("llm-"):
        return {}
    from uri_core.llm.gateway import open_gateway
    from uri_core.settings import load_settings

    if spec == "llm-rag":
        raise SystemExit("llm-rag needs a workspace's knowledge; evaluate it with the pipeline's evaluate flow")
    return {"gateway": open_gateway(load_settings(home=workspace), "football")}


def reading() -> None:
    """Sentences read and not read, and pieces per kind, for the shipped book and the paraphrase."""
    from envs.football.sim import GRAMMAR, PARAMS
    from uri_core.paragraphs import split_paragraphs
    from uri_core.sim import reader
    from uri_core.sim.report import reading_report

    for name, path in (("shipped book", ROOT / "envs/football/book/football.md"),
                       ("paraphrase", ROOT / "envs/football/ablation/paraphrase.md"),
                       ("contrarian", ROOT / "envs/football/ablation/contrarian.md")):
        paragraphs = split_paragraphs(path.read_text())
        report = reading_report(GRAMMAR, paragraphs, examples=200)
        pieces = {kind: sum(len(reader.pieces(reader.read(p, GRAMMAR), kind, params=", ".join(PARAMS[kind])))
                            for p in paragraphs) for kind in PARAMS}
        print(f"{name}: {report['read']} of {report['sentences']} sentences read ({report['not_read']} not read); "
              f"statements per kind {report['statements']}; pieces (one per paragraph and kind) {pieces}")


def read_rows(paths: list[Path], levels: list[str] | None = None) -> list[dict[str, Any]]:
    """The rows of --out files, those at `levels` only when given."""
    rows = [json.loads(line) for path in paths for line in path.read_text().splitlines() if line.strip()]
    return [r for r in rows if levels is None or r["level"] in levels]


def _levels_in(rows: list[dict[str, Any]]) -> list[str]:
    """The levels the rows were played at, in LEVELS order: a table's columns."""
    return [lv for lv in LEVELS if any(r["level"] == lv for r in rows)]


def table(paths: list[Path], levels: list[str] | None = None) -> str:
    """A markdown table of the rows in --out files: one line per player, one cell per level."""
    rows = read_rows(paths, levels)
    players = list(dict.fromkeys(r["player"] for r in rows))
    columns = _levels_in(rows)
    out = ["| player | " + " | ".join(columns) + " |", "|---|" + "---|" * len(columns)]
    for player in players:
        cells = []
        for level in columns:
            r = next((r for r in rows if r["player"] == player and r["level"] == level), None)
            cells.append("" if r is None else
                         f"{r['win']:.2f} [{r['win_ci'][0]:.2f}, {r['win_ci'][1]:.2f}] W-D-L {r['wins']}-{r['draws']}-"
                         f"{r['losses']}, GD {r['goal_diff']:+.2f} [{r['goal_diff_ci'][0]:+.2f}, "
                         f"{r['goal_diff_ci'][1]:+.2f}], n={r['games']}")
        out.append(f"| {player} | " + " | ".join(cells) + " |")
    return "\n".join(out)


CODE = ("uri_core", "envs", "flows", "benchmarks/*.py", "pyproject.toml", "constraints.txt")


def commit() -> str | None:
    """The checkout's commit, with '+dirty' when its code differs from it: what played a row."""
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True).stdout
    try:
        dirty = bool(git("status", "--porcelain", "-uno", "--", *CODE))
        return git("rev-parse", "--short", "HEAD").strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return None


_SEED_TAG = re.compile(r"-s\d+(?=\+|$)")
_SEED_0 = re.compile(r"-s0(?=\+|$)")


def training_run(player: str) -> str:
    """The training run a row's label names: `uri-s0+override` is `uri+override` (training seed 0)."""
    return _SEED_0.sub("", player)


def pooled(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The goal difference of one configuration at one level, over every match of `rows` (several training
    seeds, each perhaps on several match sets): its mean and 95% interval from the rows' means and standard
    deviations (recovered from their intervals); each training run's mean; and, with two runs or more, the
    two-level interval that treats the runs as the sample (mean of the runs' means, Student's t over runs)."""
    ns = [r["games"] for r in rows]
    means = [r["goal_diff"] for r in rows]
    sds = [(r["goal_diff_ci"][1] - r["goal_diff_ci"][0]) / 2 * math.sqrt(n) / Z95 for r, n in zip(rows, ns, strict=True)]
    total = sum(ns)
    mean = sum(n * m for n, m in zip(ns, means, strict=True)) / total
    ss = sum((n - 1) * sd ** 2 + n * (m - mean) ** 2 for n, m, sd in zip(ns, means, sds, strict=True))
    half = Z95 * math.sqrt(ss / (total - 1) / total) if total > 1 else 0.0
    games: dict[str, int] = {}
    goals: dict[str, float] = {}
    for r in rows:
        run = training_run(r["player"])
        games[run] = games.get(run, 0) + r["games"]
        goals[run] = goals.get(run, 0.0) + r["games"] * r["goal_diff"]
    runs = {run: goals[run] / games[run] for run in games}
    out = {"goal_diff": mean, "goal_diff_ci": [mean - half, mean + half], "games": total, "runs": runs,
           "wins": sum(r["wins"] for r in rows), "draws": sum(r["draws"] for r in rows),
           "losses": sum(r["losses"] for r in rows)}
    if len(runs) > 1:
        from scipy.stats import t

        per_run = np.array(list(runs.values()))
        centre = float(per_run.mean())
        spread = float(t.ppf(0.975, len(per_run) - 1) * per_run.std(ddof=1) / math.sqrt(len(per_run)))
        out["runs_mean"], out["runs_ci"] = centre, [centre - spread, centre + spread]
    return out


def _configurations(rows: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """The rows of each configuration (a label less its training seed), in the order they first appear."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(_SEED_TAG.sub("", r["player"]), []).append(r)
    return groups


def _grid(rows: list[dict[str, Any]], cell: Callable[[list[dict[str, Any]]], str], runs_column: bool = False) -> str:
    """A markdown table of the rows' configurations by level; `cell` fills a level's cell from that
    configuration's rows there (never empty), and `runs_column` adds the number of training runs."""
    columns = _levels_in(rows)
    runs = "training runs | " if runs_column else ""
    out = [f"| configuration | {runs}" + " | ".join(columns) + " |", "|---|" + "---|" * (len(columns) + runs_column)]
    for group, members in _configurations(rows).items():
        cells = [cell(at) if (at := [r for r in members if r["level"] == level]) else "" for level in columns]
        runs = f"{len({training_run(r['player']) for r in members})} | " if runs_column else ""
        out.append(f"| {group} | {runs}" + " | ".join(cells) + " |")
    return "\n".join(out)


def _pooled_cell(at: list[dict[str, Any]]) -> str:
    p = pooled(at)
    cell = (f"GD {p['goal_diff']:+.2f} [{p['goal_diff_ci'][0]:+.2f}, {p['goal_diff_ci'][1]:+.2f}], "
            f"W-D-L {p['wins']}-{p['draws']}-{p['losses']}, n={p['games']}")
    if "runs_ci" in p:
        cell += (f"; over runs {p['runs_mean']:+.2f} [{p['runs_ci'][0]:+.2f}, {p['runs_ci'][1]:+.2f}], "
                 "per run " + " / ".join(f"{m:+.2f}" for m in p["runs"].values()))
    return cell


def pooled_table(paths: list[Path], levels: list[str] | None = None) -> str:
    """A markdown table of the --out files' configurations, each pooled over its training runs and match sets:
    the interval over matches, then (two runs or more) the one over runs."""
    return _grid(read_rows(paths, levels), _pooled_cell, runs_column=True)


def headline_table(paths: list[Path], levels: list[str] | None = None) -> str:
    """The headline's table: for each configuration, at each level and over all the levels shown together, the
    win rate with its Wilson 95% interval, wins-draws-losses and the goal difference per match."""
    from uri_core.evaluate import wilson

    rows = read_rows(paths, levels)
    columns = _levels_in(rows)

    def cell(at: list[dict[str, Any]]) -> str:
        p = pooled(at)
        low, high = wilson(p["wins"], p["games"])
        return (f"{p['wins'] / p['games']:.1%} [{low:.1%}, {high:.1%}], W-D-L {p['wins']}-{p['draws']}-"
                f"{p['losses']}, GD {p['goal_diff']:+.2f}, n={p['games']}")

    out = ["| configuration | " + " | ".join(columns) + " | all shown levels |", "|---|" + "---|" * (len(columns) + 1)]
    for group, members in _configurations(rows).items():
        cells = [cell(at) if (at := [r for r in members if r["level"] == level]) else "" for level in columns]
        out.append(f"| {group} | " + " | ".join([*cells, cell(members)]) + " |")
    return "\n".join(out)


def gap(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Configuration a's pooled goal difference (`pooled`) less b's: the difference with its 95% interval
    (normal, over matches: the two standard errors combined, so the spread between training runs is not in
    it), and how far apart the two configurations' own 95% intervals are (negative: they overlap by that
    much), over matches and, where a has several training runs, a's interval over runs against b's (its
    interval over runs too where it has one)."""
    diff = a["goal_diff"] - b["goal_diff"]
    half = math.hypot(*((p["goal_diff_ci"][1] - p["goal_diff_ci"][0]) / 2 for p in (a, b)))

    def apart(x: list[float], y: list[float]) -> float:
        return max(x[0], y[0]) - min(x[1], y[1])

    out = {"diff": diff, "diff_ci": [diff - half, diff + half], "apart": apart(a["goal_diff_ci"], b["goal_diff_ci"])}
    if "runs_ci" in a:
        out["apart_over_runs"] = apart(a["runs_ci"], b.get("runs_ci", b["goal_diff_ci"]))
    return out


def gap_table(paths: list[Path], pairs: list[list[str]], levels: list[str] | None = None) -> str:
    """For each pair of configurations (A, B): at each level, A's goal difference less B's with its 95%
    interval, and whether their own intervals are apart (the done-when's reading) or by how much they overlap."""
    rows = read_rows(paths, levels)
    groups, columns = _configurations(rows), _levels_in(rows)
    missing = sorted({name for pair in pairs for name in pair} - set(groups))
    if missing:
        raise SystemExit(f"no rows for configuration(s) {missing}; the files have {sorted(groups)}")

    def said(x: float) -> str:
        return f"apart by {x:.2f}" if x > 0 else f"overlap by {-x:.2f}"

    out = ["| A less B | " + " | ".join(columns) + " |", "|---|" + "---|" * len(columns)]
    for a, b in pairs:
        cells = []
        for level in columns:
            at = [[r for r in groups[name] if r["level"] == level] for name in (a, b)]
            if not all(at):
                cells.append("")
                continue
            g = gap(pooled(at[0]), pooled(at[1]))
            cells.append(f"{g['diff']:+.2f} [{g['diff_ci'][0]:+.2f}, {g['diff_ci'][1]:+.2f}]; intervals "
                         f"{said(g['apart'])}" + (f", over runs {said(g['apart_over_runs'])}"
                                                  if "apart_over_runs" in g else ""))
        out.append(f"| {a} less {b} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def kickoff_table(paths: list[Path], levels: list[str] | None = None) -> str:
    """For each configuration of rows that kept their matches, pooled over its training seeds and over the
    paper's levels or the stock ones: the goal difference per match when we kicked off and when the built-in
    AI did, and the difference between the two with its 95% interval (Welch)."""
    from envs.football.env import we_kick_off

    rows = [r for r in read_rows(paths, levels) if r.get("matches")]

    def key(r: dict[str, Any]) -> tuple[str, str]:
        return _SEED_TAG.sub("", r["player"]), r["level"].split("-")[0]

    out = ["| configuration | levels | we kick off | they kick off | difference |", "|---|---|---|---|---|"]
    for group, family in dict.fromkeys(key(r) for r in rows):
        members = [r for r in rows if key(r) == (group, family)]
        split: dict[bool, list[int]] = {True: [], False: []}
        for r in members:
            for seed, ours, theirs in r["matches"]:
                split[we_kick_off(seed)].append(ours - theirs)
        we, they = np.array(split[True], dtype=float), np.array(split[False], dtype=float)
        cells = [f"GD {v.mean():+.2f}, n={len(v)}" if len(v) else "-" for v in (we, they)]
        if len(we) > 1 and len(they) > 1:
            diff = we.mean() - they.mean()
            half = Z95 * math.sqrt(we.var(ddof=1) / len(we) + they.var(ddof=1) / len(they))
            cells.append(f"{diff:+.2f} [{diff - half:+.2f}, {diff + half:+.2f}]")
        else:
            cells.append("-")
        levels = ", ".join(dict.fromkeys(r["level"] for r in members))
        out.append(f"| {group} | {levels} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def goals_table(paths: list[Path], levels: list[str] | None = None) -> str:
    """Where the goal difference comes from: for each configuration of rows that kept their matches, pooled
    over its training runs and match sets, the goals scored and conceded per match at each level with their
    95% intervals over matches (normal approximation: a lower bound can fall below zero)."""
    def cell(at: list[dict[str, Any]]) -> str:
        scores = np.array([[ours, theirs] for r in at for _, ours, theirs in r["matches"]], dtype=float)
        return "; ".join(f"{what} {_mean_ci(scores[:, side])}" for side, what in ((0, "for"), (1, "against"))) \
            + f", n={len(scores)}"

    return _grid([r for r in read_rows(paths, levels) if r.get("matches")], cell)


def _mean_ci(values: np.ndarray) -> str:
    half = mean_half_width(values)
    return f"{values.mean():.2f} [{values.mean() - half:.2f}, {values.mean() + half:.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--games", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--players", nargs="+", default=["rule-based", "random", "random+override"])
    parser.add_argument("--levels", nargs="+", default=list(LEVELS), help="levels to play (or, with --table, to show)")
    parser.add_argument("--max-steps", type=int, default=None, help="shorter matches (default: the full 3000)")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", type=Path, default=None, help="append one JSON line per cell to this file")
    parser.add_argument("--table", type=Path, nargs="+", default=None, help="print the markdown table of --out files")
    view = parser.add_mutually_exclusive_group()
    view.add_argument("--pool", action="store_true", help="with --table: pool each configuration's seeds")
    view.add_argument("--kickoff", action="store_true",
                      help="with --table: each configuration's goal difference by who kicked off")
    view.add_argument("--goals", action="store_true",
                      help="with --table: each configuration's goals for and against (rows that kept their matches)")
    view.add_argument("--headline", action="store_true",
                      help="with --table: win rate and W-D-L per configuration and level, and over the levels")
    view.add_argument("--gap", nargs=2, action="append", metavar=("A", "B"),
                      help="with --table: configuration A's pooled goal difference less B's (repeatable)")
    parser.add_argument("--reading", action="store_true", help="print the reader's report on the book and paraphrase")
    args = parser.parse_args()
    if not args.table and (args.pool or args.kickoff or args.goals or args.gap or args.headline):
        parser.error("--pool, --kickoff, --goals, --gap and --headline read kept rows: give them with --table FILE ...")
    if args.table:
        if args.gap:
            print(gap_table(args.table, args.gap, args.levels))
            return
        show = (kickoff_table if args.kickoff else goals_table if args.goals else pooled_table if args.pool
                else headline_table if args.headline else table)
        print(show(args.table, args.levels))
        return
    if args.reading:
        reading()
        return
    start = time.perf_counter()
    print(f"{args.games} matches per row, {args.max_steps or 3000} steps per match, {args.workers} workers, "
          f"seed {args.seed}")
    print(f"{'player':<34}{'level':<14}{'games':>6}{'win':>6}{'win 95% CI':>15}{'draw':>6}{'loss':>6}"
          f"{'GD/match':>9}{'GD 95% CI':>17}{'overr.':>7}{'wall s':>7}")
    rows: dict[str, list[float]] = {}
    code = commit()
    with tempfile.TemporaryDirectory() as workspace:
        for entry in args.players:
            label, _, spec = entry.rpartition("=")
            name, override = player_spec(spec)
            label = label or spec
            deps = _deps(name, workspace)
            for level in args.levels:
                r = evaluate_football(name, level, args.games, seed=args.seed, workers=args.workers,
                                      override=override, max_steps=args.max_steps, **deps)
                e = r.extra
                shown = label if len(label) <= 33 else "..." + label[-30:]
                print(f"{shown:<34}{level:<14}{r.games:>6}{r.win:>6.2f}  [{r.win_ci[0]:.2f}, {r.win_ci[1]:.2f}]"
                      f"{r.draw:>6.2f}{r.loss:>6.2f}{e['goal_diff']:>9.2f}  [{e['goal_diff_ci_low']:5.2f}, "
                      f"{e['goal_diff_ci_high']:5.2f}]{e['overridden_fraction']:>7.2f}{e['wall_s']:>7.0f}", flush=True)
                rows.setdefault(f"{shown} {level.split('-')[0]}", []).append(r.win)
                if args.out:
                    n = r.games
                    with args.out.open("a") as f:
                        f.write(json.dumps({
                            "player": label, "spec": spec, "level": level, "games": n, "seed": args.seed,
                            "commit": code, "max_steps": args.max_steps, "win": r.win, "draw": r.draw, "loss": r.loss,
                            "wins": round(r.win * n), "draws": round(r.draw * n), "losses": round(r.loss * n),
                            "win_ci": list(r.win_ci), "net": r.net, "net_ci": list(r.net_ci),
                            "goal_diff": e["goal_diff"], "goal_diff_ci": [e["goal_diff_ci_low"], e["goal_diff_ci_high"]],
                            "goals_for": e["goals_for"], "goals_against": e["goals_against"],
                            "overridden_fraction": e["overridden_fraction"], "wall_s": e["wall_s"],
                            "matches": [list(m) for m in r.scores]}) + "\n")
    print("mean win rate over the three levels of each set:")
    for key, wins in rows.items():
        print(f"  {key:<40}{sum(wins) / len(wins):.3f}")
    print(f"total wall time {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
