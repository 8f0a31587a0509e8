"""Blackjack (games/blackjack): exact evaluation against gymnasium's env, the checks of imagined hands, what the
simulated reader makes of the book's sentences, and what each book's knowledge plays."""

from __future__ import annotations

import random
from typing import Any

import numpy as np
import pytest

from tests.conftest import require_installed

require_installed(("uri_blackjack",), "the Blackjack game package", "setup")

from uri_blackjack import BlackjackDomain  # noqa: E402
from uri_blackjack.exact import optimal_action, outcome  # noqa: E402
from uri_blackjack.sim import GRAMMAR, BlackjackResponder, policy_move  # noqa: E402
from uri_blackjack.state import HIT, STICK, make_state, state_text  # noqa: E402

from uri_core.domain import InvalidState, Opponent, load_domain  # noqa: E402
from uri_core.evaluate import exact_match, load_player, play_match  # noqa: E402
from uri_core.settings import SimSettings  # noqa: E402
from uri_core.sim import reader  # noqa: E402
from uri_core.sim.request import SimRequest  # noqa: E402

DOMAIN: BlackjackDomain = load_domain("blackjack")  # type: ignore[assignment]
DEALER = DOMAIN.opponents()["dealer"]()
QUIET = SimSettings(policy_random_rate=0, illegal_action_rate=0, dynamics_error_rate=0, reward_error_rate=0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["optimal", "dealer-mimic", "random"])
def test_the_exact_return_lies_in_monte_carlo_interval_of_gymnasium(name: str) -> None:
    player = load_player(DOMAIN, name)
    exact = exact_match(DOMAIN, player, DEALER)
    played = play_match(DOMAIN, player, DEALER, 20000, seed=11)
    assert exact is not None and exact.exact
    assert abs(exact.win + exact.draw + exact.loss - 1) < 1e-9
    assert played.net_ci[0] <= exact.net <= played.net_ci[1], (name, exact.net, played.net_ci)


def test_the_optimal_policy_is_basic_strategy_and_beats_the_others() -> None:
    # hard 16 against a 10: hit; hard 12 against a 4: stand; against a 3: hit; soft 18 against a 9: hit
    assert optimal_action(16, False, 10) == HIT and optimal_action(12, False, 4) == STICK
    assert optimal_action(12, False, 3) == HIT and optimal_action(18, True, 9) == HIT
    assert optimal_action(18, True, 8) == STICK and optimal_action(17, False, 1) == STICK
    best = exact_match(DOMAIN, load_player(DOMAIN, "optimal"), DEALER).net
    assert -0.045 < best < -0.04  # sab=True: a natural wins unless the dealer has one
    for name in ("dealer-mimic", "random"):
        assert exact_match(DOMAIN, load_player(DOMAIN, name), DEALER).net < best - 0.03


def test_an_unknown_distribution_has_no_exact_return() -> None:
    class Guess(Opponent):
        name = "guess"

        def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
            return HIT

    assert exact_match(DOMAIN, Guess(), DEALER) is None


def test_the_env_reports_the_state_and_the_outcome() -> None:
    env = DOMAIN.make_env()
    _, info = env.reset(seed=3)
    assert DOMAIN.legal_actions(info["state"]) == [STICK, HIT]
    _, reward, terminated, _, info = env.step(STICK)
    assert terminated and info["state"]["done"] and info["state"]["dealer_total"] >= 17
    assert info["outcome"] == {1.0: "win", 0.0: "draw", -1.0: "loss"}[reward]
    with pytest.raises(ValueError, match="against the dealer"):
        DOMAIN.make_env(opponent="minimax")


def test_imagined_hands_are_checked_card_by_card() -> None:
    hard12 = make_state(12, False, 10)
    assert DOMAIN.check_next_state(hard12, HIT, make_state(22, False, 10, done=True))["done"]
    assert not DOMAIN.check_next_state(hard12, HIT, make_state(21, False, 10))["done"]
    with pytest.raises(InvalidState, match="no card turns hard 12 into hard 23"):
        DOMAIN.check_next_state(hard12, HIT, make_state(23, False, 10, done=True))
    with pytest.raises(InvalidState, match="exactly when you are bust"):
        DOMAIN.check_next_state(hard12, HIT, make_state(22, False, 10))
    with pytest.raises(InvalidState, match="up card never changes"):
        DOMAIN.check_next_state(hard12, HIT, make_state(15, False, 9))
    soft17 = make_state(17, True, 6)
    assert DOMAIN.check_next_state(soft17, HIT, make_state(12, False, 6)) == make_state(12, False, 6)  # +5
    with pytest.raises(InvalidState, match="final total"):
        DOMAIN.check_next_state(soft17, STICK, make_state(17, True, 6, done=True))
    with pytest.raises(InvalidState, match="cannot be 16"):
        DOMAIN.check_next_state(soft17, STICK, {**soft17, "dealer_total": 16, "done": True})
    assert DOMAIN.check_next_state(soft17, STICK, make_state(17, True, 6, 23, True))["dealer_total"] == 23


def _policy(text: str):
    reading = reader.read(text, GRAMMAR)
    codes = [code for _, code in reader.pieces(reading, "policy", params="state")]

    def move(total: int, soft: bool, up: int) -> int | None:
        chosen, why = policy_move(codes, make_state(total, soft, up), [STICK, HIT], random.Random(0))
        return chosen if why.startswith("The knowledge") else None
    return move


def test_the_reader_reads_a_range_against_a_set_of_up_cards() -> None:
    move = _policy("With a hard 13 to 16, stand when the dealer shows a 2 to a 6. "
                   "Hit when she shows a 7 or higher, or an ace.")
    assert move(14, False, 5) == STICK and move(16, False, 2) == STICK
    assert move(13, False, 7) == HIT and move(15, False, 1) == HIT
    assert move(17, False, 5) is None and move(14, True, 5) is None  # no rule speaks of these


def test_the_reader_reads_soft_hands_and_prohibitions() -> None:
    move = _policy("Always hit a soft 17 or less. Never stand on 11 or less.")
    assert move(17, True, 10) == HIT and move(17, False, 10) is None
    avoided = reader.pieces(reader.read("Never stand on 11 or less.", GRAMMAR), "policy", params="state")
    assert "avoid(STICK)" in avoided[0][1]


def _ask(role: str, **sections: Any) -> dict[str, Any]:
    import json
    body = "\n".join(f"<{k}>\n{v if isinstance(v, str) else json.dumps(v)}\n</{k}>" for k, v in sections.items())
    request = SimRequest(role=role, sections={k: (v if isinstance(v, str) else json.dumps(v))
                                              for k, v in sections.items()}, messages=[{"content": body}])
    return BlackjackResponder().respond(request, random.Random(5), QUIET)


def _knowledge(text: str, kind: str) -> list[dict[str, str]]:
    answer = _ask("extract", knowledge_type=kind, text=text)
    return answer["snippets"]


def test_the_dealer_plays_as_the_book_says_and_guesses_without_it() -> None:
    state = make_state(15, False, 6)
    rule = _knowledge("She must keep drawing until her total is 17 or more.", "dynamics")
    played = _ask("dynamics", observation=state_text(state), action="0", knowledge=rule)
    assert played["next_state"]["dealer_total"] >= 17 and played["terminal"]
    guessed = {BlackjackResponder().respond(SimRequest(role="dynamics", sections={
        "observation": state_text(make_state(15, False, 6)), "action": "0",
        "knowledge": "[]"}), random.Random(seed), QUIET)["next_state"]["dealer_total"] for seed in range(40)}
    assert min(guessed) < 17  # no rule: the model does not know where she stops


def test_the_reward_is_what_the_book_says_a_hand_is_worth() -> None:
    text = ("If you bust, you lose one unit. If the dealer busts and you have not, you win one unit. "
            "If your total is higher than the dealer's, you win one unit. If the totals are equal, the hand is a "
            "push. Nothing is won or lost while you are still drawing cards.")
    pieces = _knowledge(text, "reward")
    start = make_state(15, False, 6)

    def worth(nxt: dict[str, Any], action: int = STICK) -> float:
        return _ask("reward", observation=state_text(start), action=str(action), next_observation=state_text(nxt),
                    knowledge=pieces)["reward"]

    assert worth(make_state(25, False, 6, done=True), HIT) == -1
    assert worth(make_state(18, False, 6), HIT) == 0
    assert worth(make_state(15, False, 6, 24, True)) == 1
    assert worth(make_state(15, False, 6, 17, True)) == 0  # no rule says what a lower total is worth: 0
    assert worth(make_state(19, False, 6, 18, True)) == 1
    assert worth(make_state(18, False, 6, 18, True)) == 0


class KnowledgePlayer(Opponent):
    """What the policy role plays from a book's policy knowledge (no training): its rule's move, else either."""

    name = "knowledge"

    def __init__(self, codes: list[str]) -> None:
        self.codes = codes

    def distribution(self, state: dict[str, Any]) -> dict[int, float]:
        move, why = policy_move(self.codes, state, [STICK, HIT], random.Random(0))
        return {move: 1.0} if why.startswith("The knowledge") else {STICK: 0.5, HIT: 0.5}

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        raise NotImplementedError


def _book_return(path: Any) -> float:
    reading = reader.read(path.read_text(encoding="utf-8"), GRAMMAR)
    codes = [code for _, code in reader.pieces(reading, "policy", params="state")]
    win, _, loss = outcome(KnowledgePlayer(codes).distribution)
    return win - loss


def test_the_shipped_book_teaches_near_optimal_play_and_the_contrarian_book_bad_play() -> None:
    best = exact_match(DOMAIN, load_player(DOMAIN, "optimal"), DEALER).net
    assert abs(_book_return(DOMAIN.book_path()) - best) < 0.002
    assert _book_return(DOMAIN.ablation_books()["contrarian"]) < best - 0.05
