"""Evaluation: Wilson intervals, sampled matches against exact outcomes, players by name or path, the CLI."""

from __future__ import annotations

import json
import math
import statistics

import numpy as np
import pytest
from typer.testing import CliRunner

from envs.tictactoe import MinimaxPlayer, RandomPlayer
from flows.cli import app
from uri_core.domain import load_domain
from uri_core.evaluate import Z95, PolicyPlayer, evaluate, exact_match, load_player, play_match, wilson
from uri_core.settings import Settings

D = load_domain("tictactoe")


def test_wilson_known_values():
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson(10, 10)[1] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        wilson(0, 0)


def test_mean_half_width_is_the_normal_interval_of_a_mean():
    from uri_core.evaluate import mean_half_width

    # 0, 1, 3, 0: sd sqrt(2), four values
    assert mean_half_width([0, 1, 3, 0]) == pytest.approx(Z95 * math.sqrt(2) / 2)
    assert mean_half_width([2]) == 0.0


def test_sampled_and_exact_agree_within_the_interval():
    exact = exact_match(D, RandomPlayer(), RandomPlayer())
    sampled = play_match(D, RandomPlayer(), RandomPlayer(), games=1500, seed=2)
    assert sampled.win_ci[0] <= exact.win <= sampled.win_ci[1]
    assert sampled.net_ci[0] <= exact.net <= sampled.net_ci[1]
    assert sampled.win + sampled.draw + sampled.loss == pytest.approx(1.0) and sampled.games == 1500


class FirstCell:
    """A greedy policy: always the lowest legal cell."""

    def action_probs(self, state_vec, legal):
        assert state_vec.shape == (D.state_dim,)
        probs = np.zeros(9)
        probs[min(legal)] = 1.0
        return probs


def test_policy_player_is_exact_and_plays_the_same():
    player = PolicyPlayer(FirstCell(), D)
    exact = exact_match(D, player, MinimaxPlayer())
    assert exact.loss == pytest.approx(1.0)          # a fixed-order player loses to perfect play
    sampled = play_match(D, player, MinimaxPlayer(), games=20, seed=0)
    assert sampled.loss == 1.0


def test_load_player_by_name_and_errors(tmp_path):
    assert load_player(D, "minimax").name == "minimax"
    assert load_player(D, "minimax-noise", eps=0.1).distribution({"board": [0] * 9, "player_turn": 1})
    with pytest.raises(ValueError, match="unknown player 'nobody'"):
        load_player(D, "nobody")
    with pytest.raises(ValueError, match="gateway"):
        load_player(D, "llm-agent")
    with pytest.raises(ValueError, match="no exact outcome"):
        evaluate(D, RandomPlayer(), _Opaque(), exact=True)


class _Opaque(RandomPlayer):
    def distribution(self, state):
        return None


def test_llm_agent_through_the_simulated_gateway(tmp_path):
    from uri_core.llm.gateway import open_gateway

    settings = Settings(home=tmp_path, sim={"illegal_action_rate": 0.3})
    gateway = open_gateway(settings, "tictactoe")
    agent = load_player(D, "llm-agent", gateway=gateway)
    result = play_match(D, agent, RandomPlayer(), games=6, seed=0)
    assert result.games == 6 and agent.fallbacks == 0
    usage = {(r["stage"], r["role"]): r for r in gateway.usage()}
    assert usage[("evaluate", "agent")]["reasks"] > 0          # illegal answers were re-asked and corrected


@pytest.mark.slow
def test_llm_rag_retrieves_three_passages_and_plays(tmp_path):
    from uri_core.embed import Embedder
    from uri_core.llm.gateway import open_gateway
    from uri_core.understand.ingest import ingest

    gateway = open_gateway(Settings(home=tmp_path), "tictactoe")
    passages = [s.text for s in ingest(D.book_path())]
    rag = load_player(D, "llm-rag", gateway=gateway, passages=passages, embedder=Embedder())
    got = rag.retrieve(D.state_text({"board": [0] * 9, "player_turn": 1}))
    assert len(got) == 3 and all(p["text"] in passages for p in got)
    assert play_match(D, rag, RandomPlayer(), games=4, seed=1).games == 4


def test_cli_evaluate_exact_json():
    out = CliRunner().invoke(app, ["evaluate", "tictactoe", "--policy", "minimax", "--opponent", "minimax-noise",
                                   "--exact", "--json"])
    assert out.exit_code == 0, out.output
    got = json.loads(out.stdout)
    assert {"policy", "opponent", "win", "draw", "loss", "net", "games", "exact"} <= set(got)
    assert got["exact"] and got["loss"] == 0.0 and got["win"] + got["draw"] == pytest.approx(1.0)
    bad = CliRunner().invoke(app, ["evaluate", "tictactoe", "--policy", "nobody", "--exact"])
    assert bad.exit_code == 2 and "unknown player" in bad.output


def test_cli_book_writes_a_tutorial(tmp_path, monkeypatch):
    monkeypatch.setenv("URI_HOME", str(tmp_path))
    target = tmp_path / "ttt.md"
    out = CliRunner().invoke(app, ["book", "tictactoe", "--model", "sim/tictactoe", "--out", str(target), "--json"])
    assert out.exit_code == 0, out.output
    report = json.loads(out.stdout)
    text = target.read_text()
    assert report["paragraphs"] == report["trajectories"] > 10 and text.count("In this game X plays") == report[
        "paragraphs"]


def test_pooling_seeds_gives_the_interval_of_all_their_matches_together():
    from benchmarks import football_eval as fe

    one, two = [1, 0, -2, 3, 0, 1], [-1, -1, 0, -3, 2]
    got, want = fe.pooled([_row("uri", one), _row("uri-s1", two)]), _row("uri", one + two)
    assert got["goal_diff"] == pytest.approx(want["goal_diff"])
    assert got["goal_diff_ci"] == pytest.approx(want["goal_diff_ci"])
    assert (got["games"], got["wins"], got["losses"]) == (11, 4, 4)
    assert got["runs"] == pytest.approx({"uri": 0.5, "uri-s1": -0.6})
    assert fe._SEED_TAG.sub("", "uri-s2+override") == "uri+override" and fe._SEED_TAG.sub("", "uri-s12") == "uri"


def _row(player, diffs):
    n, mean = len(diffs), sum(diffs) / len(diffs)
    half = Z95 * math.sqrt(sum((d - mean) ** 2 for d in diffs) / (n - 1)) / math.sqrt(n)
    return {"player": player, "games": n, "goal_diff": mean, "goal_diff_ci": [mean - half, mean + half],
            "wins": sum(d > 0 for d in diffs), "draws": sum(d == 0 for d in diffs),
            "losses": sum(d < 0 for d in diffs)}


def test_the_interval_over_training_runs_treats_each_run_as_one_sample():
    from benchmarks import football_eval as fe
    # seed 0 on two match sets (labelled with and without -s0), seeds 1 and 2 on one each
    rows = [_row("uri+override", [0, 0, -2, 0]), _row("uri-s0+override", [-1, -1, 0, 0]),
            _row("uri-s1+override", [1, 0, 1, 0]), _row("uri-s2+override", [-2, -1, -1, -2])]
    got = fe.pooled(rows)
    assert got["runs"] == pytest.approx({"uri+override": -0.5, "uri-s1+override": 0.5, "uri-s2+override": -1.5})
    # mean -0.5, standard deviation 1 over three runs; Student's t at 2 degrees of freedom is 4.3027
    assert got["runs_mean"] == pytest.approx(-0.5)
    assert got["runs_ci"] == pytest.approx([-0.5 - 4.302653 / 3 ** 0.5, -0.5 + 4.302653 / 3 ** 0.5])
    # wider than the interval over the 16 matches, which leaves the spread between runs out
    assert got["runs_ci"][1] - got["runs_ci"][0] > 2 * (got["goal_diff_ci"][1] - got["goal_diff_ci"][0])
    assert "runs_ci" not in fe.pooled([_row("random+override", [0, -1]), _row("random+override", [-2, 1])])


def test_the_pooled_table_reads_every_file_it_is_given(tmp_path):
    from benchmarks import football_eval as fe
    row = {"level": "paper-easy", "games": 2, "goal_diff": -0.5, "goal_diff_ci": [-1.5, 0.5], "wins": 0,
           "draws": 1, "losses": 1}
    (tmp_path / "a.jsonl").write_text(json.dumps(row | {"player": "uri+override"}) + "\n")
    (tmp_path / "b.jsonl").write_text(json.dumps(row | {"player": "uri-s1+override", "goal_diff": 0.5,
                                                        "goal_diff_ci": [-0.5, 1.5]}) + "\n\n")
    table = fe.pooled_table([tmp_path / "a.jsonl", tmp_path / "b.jsonl"])
    line = next(line for line in table.splitlines() if line.startswith("| uri+override |"))
    assert "| 2 |" in line and "GD +0.00" in line and "n=4" in line and "per run -0.50 / +0.50" in line
    hard_only = fe.pooled_table([tmp_path / "a.jsonl", tmp_path / "b.jsonl"], ["paper-hard"])
    assert "paper-easy" not in hard_only and "uri" not in hard_only


def test_the_kickoff_table_splits_kept_matches_by_who_kicked_off(tmp_path):
    from benchmarks import football_eval as fe
    from envs.football.env import we_kick_off
    ours = [s for s in range(70049, 70069) if we_kick_off(s)][:2]
    theirs = [s for s in range(70049, 70069) if not we_kick_off(s)][:2]
    matches = [[ours[0], 2, 0], [ours[1], 1, 0], [theirs[0], 0, 1], [theirs[1], 0, 3]]
    rows = [{"player": "uri-s1+override", "level": "paper-easy", "matches": matches[:2] + matches[2:3]},
            {"player": "uri-s2+override", "level": "paper-hard", "matches": matches[3:]},
            {"player": "random", "level": "paper-easy", "games": 20}]  # kept no matches: not in the table
    (tmp_path / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    lines = fe.kickoff_table([tmp_path / "rows.jsonl"]).splitlines()
    assert len(lines) == 3 and lines[2].startswith("| uri+override | paper-easy, paper-hard |")
    assert "GD +1.50, n=2 | GD -2.00, n=2 | +3.50 [" in lines[2]


def test_the_goals_table_splits_the_goal_difference_into_goals_for_and_against(tmp_path):
    from benchmarks import football_eval as fe
    rows = [{"player": "uri-s1+override", "level": "paper-hard", "matches": [[1, 2, 0], [2, 0, 1]]},
            {"player": "uri-s2+override", "level": "paper-hard", "matches": [[3, 1, 3], [4, 1, 0]]},
            {"player": "random", "level": "paper-hard", "games": 20}]  # kept no matches: not in the table
    (tmp_path / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    lines = fe.goals_table([tmp_path / "rows.jsonl"]).splitlines()
    assert len(lines) == 3 and lines[2].startswith("| uri+override |")
    # for 2, 0, 1, 1: mean 1, sd sqrt(2/3); against 0, 1, 3, 0: mean 1, sd sqrt(2)
    half_for, half_against = Z95 * math.sqrt(2 / 3) / 2, Z95 * math.sqrt(2) / 2
    assert f"for 1.00 [{1 - half_for:.2f}, {1 + half_for:.2f}]" in lines[2]
    assert f"against 1.00 [{1 - half_against:.2f}, {1 + half_against:.2f}], n=4" in lines[2]


def test_the_gap_is_the_difference_of_pooled_means_with_both_errors(tmp_path):
    from benchmarks import football_eval as fe
    matches_a, matches_b = [0, 1, -1, 2, 1, 1, 0, 2], [-1, -2, 0, -1, -2, 0]
    book = [_row("uri+override", matches_a[:4]) | {"level": "paper-hard"},
            _row("uri-s1+override", matches_a[4:]) | {"level": "paper-hard"}]
    rand = [_row("random+override", matches_b) | {"level": "paper-hard"}]
    a, b = fe.pooled(book), fe.pooled(rand)
    g = fe.gap(a, b)
    half = Z95 * math.sqrt(statistics.variance(matches_a) / 8 + statistics.variance(matches_b) / 6)
    assert g["diff"] == pytest.approx(0.75 + 1.0)
    assert g["diff_ci"] == pytest.approx([1.75 - half, 1.75 + half])
    assert g["apart"] == pytest.approx(a["goal_diff_ci"][0] - b["goal_diff_ci"][1]) and g["apart"] > 0
    # the runs' interval (t at 1 degree of freedom, runs +0.50 and +1.00) holds random's whole interval:
    # they overlap by the width of random's
    assert a["runs_ci"][0] < b["goal_diff_ci"][0] and b["goal_diff_ci"][1] < a["runs_ci"][1]
    assert g["apart_over_runs"] == pytest.approx(b["goal_diff_ci"][0] - b["goal_diff_ci"][1])
    reverse = fe.gap(b, a)
    assert "apart_over_runs" not in reverse and reverse["diff"] == pytest.approx(-1.75)
    assert reverse["apart"] == pytest.approx(g["apart"])     # apart is symmetric

    (tmp_path / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in book + rand))
    lines = fe.gap_table([tmp_path / "rows.jsonl"], [["uri+override", "random+override"]]).splitlines()
    assert lines[0] == "| A less B | paper-hard |"
    assert lines[2].startswith(f"| uri+override less random+override | +1.75 [{1.75 - half:+.2f}, ")
    assert f"intervals apart by {g['apart']:.2f}, over runs overlap by {-g['apart_over_runs']:.2f} |" in lines[2]
    with pytest.raises(SystemExit, match="no-book"):
        fe.gap_table([tmp_path / "rows.jsonl"], [["uri+override", "uri-no-book+override"]])
