"""The game contract (uri_core/domain.py), checked over every game registered under `uri.domains`; and that no
code of uri_core/ or flows/ names a game."""

from __future__ import annotations

import ast
import io
import tokenize
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uri_core.domain import Domain, domain_names, load_domain
from uri_core.settings import Settings, preset_for
from uri_core.understand.ingest import ingest

GAMES = domain_names()
ROOT = Path(__file__).resolve().parents[1]


def test_the_three_games_are_registered() -> None:
    assert {"tictactoe", "football", "blackjack"} <= set(GAMES)


@pytest.mark.parametrize("name", GAMES)
def test_a_game_states_what_it_is_and_what_it_can_do(name: str) -> None:
    game = load_domain(name)
    assert isinstance(game, Domain) and game.name == name
    assert game.n_actions > 0 and game.state_dim > 0
    info = game.sim_info
    assert {"policy", "dynamics", "reward"} <= set(info.knowledge_type) and info.observation_space_desc
    assert ingest(game.book_path()), f"{name}'s book reads as no paragraphs"
    for book in game.ablation_books().values():
        assert Path(book).exists(), book
    players, opponents = game.players(), game.opponents()
    assert opponents, f"{name} has no opponent to evaluate against"
    assert set(game.baselines) <= set(players), set(game.baselines) - set(players)
    assert set(game.exact_opponents()) <= set(opponents)
    assert game.reference_player is None or game.reference_player in {**players, **opponents}
    assert game.terminal_side in (None, "opponent", "player")
    for preset in game.presets():
        Settings(preset=preset_for(name, preset))   # every game preset is valid settings
    assert preset_for(name, "nonexistent") == "nonexistent"


@pytest.mark.parametrize("name", GAMES)
def test_a_games_states_are_what_its_checks_and_network_read(name: str) -> None:
    game = load_domain(name)
    states = game.initial_states(3, seed=0)
    assert len(states) == 3
    for state in states:
        vec = game.state_vector(state)
        assert vec.shape == (game.state_dim,) and vec.dtype == np.float32
        legal = game.legal_actions(state)
        assert legal and set(legal) <= set(range(game.n_actions)) and not game.is_terminal(state)
        for action in legal:
            game.check_action(state, action)
        assert isinstance(game.state_text(state), str) and game.state_text(state)
        assert np.array_equal(game.state_vector(game.state_from_text(game.state_text(state))), vec)


@pytest.mark.parametrize("name", GAMES)
def test_a_symmetry_maps_a_state_and_its_legal_actions_together(name: str) -> None:
    game = load_domain(name)
    for symmetry in game.symmetries():
        for state in game.initial_states(3, seed=0):
            image = symmetry.state(state)
            assert image is not state and game.state_vector(image).shape == (game.state_dim,)
            assert sorted(game.legal_actions(image)) == sorted(symmetry.action(a) for a in game.legal_actions(state))


@pytest.mark.parametrize("name", GAMES)
def test_an_action_is_shown_as_its_index_first(name: str) -> None:
    """The prompts and `uri play` show an action as Domain.action_text; the simulated provider and a model's
    answer read its index, so the text starts with it."""
    game = load_domain(name)
    for action in range(game.n_actions):
        assert game.action_text(action).split()[0] == str(action)


@pytest.mark.parametrize("name", GAMES)
def test_a_simulated_responder_reads_the_games_own_book(name: str) -> None:
    from uri_core.sim.report import reading_report

    responder = load_domain(name).sim_responder()
    if responder is None:
        return  # optional: the game runs with real models only
    assert callable(getattr(responder, "respond", None))
    report = reading_report(responder.grammar, [s.text for s in ingest(load_domain(name).book_path())])
    assert report["read"] > 0 and all(report["statements"][k] > 0 for k in ("policy", "dynamics", "reward")), report


@pytest.mark.parametrize("name", GAMES)
def test_an_exact_outcome_is_a_distribution_against_the_opponents_it_names(name: str) -> None:
    game = load_domain(name)
    known = [p for p in game.players() if not p.startswith("llm")]
    for opponent in game.exact_opponents():
        result = game.exact_outcome(game.players()[known[0]](), game.opponents()[opponent]())
        assert result is not None and abs(sum(result) - 1) < 1e-9 and min(result) >= 0


@pytest.mark.slow
@pytest.mark.parametrize("name", GAMES)
def test_the_environment_reports_the_state_in_info(name: str) -> None:
    game = load_domain(name)
    opponent = next(iter(game.opponents()))
    kwargs: dict[str, Any] = {"max_steps": 5} if game.levels() else {}
    env = game.make_env(opponent=opponent, **kwargs)
    try:
        _, info = env.reset(seed=0)
        assert "state" in info, f"{name}'s env puts no state in info"
        game.state_vector(info["state"])
        action = game.legal_actions(info["state"])[0]
        _, _, terminated, truncated, info = env.step(action)
        assert "state" in info
        if terminated or truncated:
            assert info.get("outcome", "win") in ("win", "draw", "loss")
    finally:
        env.close()


def _code_names(path: Path, games: set[str]) -> list[str]:
    """Game names in a file's code: every token but comments, docstrings, and help texts (`help=` of the CLI,
    `description=` of a setting)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    allowed: set[tuple[int, int]] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef | ast.Module) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                allowed.update((ln, 0) for ln in range(first.lineno, (first.end_lineno or first.lineno) + 1))
        if isinstance(node, ast.keyword) and node.arg in ("help", "description"):
            allowed.update((ln, 0) for ln in range(node.value.lineno, (node.value.end_lineno or node.lineno) + 1))
    found = []
    for tok in tokenize.generate_tokens(io.StringIO(path.read_text(encoding="utf-8")).readline):
        if tok.type in (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE) or (tok.start[0], 0) in allowed:
            continue
        words = {w for w in games if w in tok.string.lower()}
        found += [f"{path.relative_to(ROOT)}:{tok.start[0]}: {tok.string}" for _ in words]
    return found


def test_no_code_in_the_core_or_the_flows_names_a_game() -> None:
    games = set(GAMES) | {"tictactoe", "football", "blackjack"}
    found = [hit for folder in ("uri_core", "flows") for path in sorted((ROOT / folder).rglob("*.py"))
             for hit in _code_names(path, games)]
    assert not found, "\n".join(found)


@pytest.mark.parametrize("name", [g for g in GAMES if load_domain(g).terminal_side is not None])
def test_a_terminal_game_is_played_to_its_end(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    import itertools

    from rich.console import Console

    from flows.play import play_terminal

    game = load_domain(name)
    typed = itertools.cycle(str(a) for a in range(game.n_actions))
    monkeypatch.setattr(Console, "input", lambda self, prompt="": next(typed))
    built_in = next(p for p in game.players() if not p.startswith("llm"))
    assert play_terminal(name, built_in) in ("win", "draw", "loss")


def test_a_game_without_a_terminal_side_is_refused() -> None:
    from flows.play import play_terminal

    names = [g for g in GAMES if load_domain(g).terminal_side is None]
    assert names, "football has no terminal side"
    with pytest.raises(ValueError, match="cannot be played in the terminal"):
        play_terminal(names[0], "random")


def test_the_blackjack_package_imports_only_the_public_api() -> None:
    folder = ROOT / "games" / "blackjack" / "uri_blackjack"
    imported = set()
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module:
                imported.add(node.module)
            elif isinstance(node, ast.Import):
                imported.update(alias.name for alias in node.names)
    assert {m for m in imported if m.split(".")[0] == "uri_core"} == {"uri_core.api"}
