"""gymnasium's Blackjack-v1 (toy_text: an infinite deck, hit or stick, the dealer draws to 17) as a uri game.

Imports only uri's public API (uri_core.api). The learner is the player; the other side of every hand is the
environment's dealer. The built-in players are baselines beside the learned policy: the optimal policy (a
dynamic programme over the infinite deck), a dealer-mimic (hits below 17), random, LLM-as-agent and LLM-RAG.
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from uri_blackjack import state as S
from uri_blackjack.cards import CARDS, P_CARD, add_card, hand_of
from uri_blackjack.env import BlackjackStateEnv
from uri_blackjack.players import Dealer, DealerMimic, OptimalPlayer, RandomPlayer
from uri_core.api import Domain, IllegalAction, InvalidState, Opponent, SimInfo, llm_players

_HERE = Path(__file__).parent
_P = np.array([P_CARD[c] for c in CARDS])

# The demo: a hand lasts one to three moves, so 1,500 trajectories give about 2,500 transitions; the
# evaluation is exact for every player but the LLM ones, which play 200 hands.
PRESETS: dict[str, dict[str, Any]] = {
    "demo": {"rehearse": {"trajectories": 1500, "horizon": 6},
             "introspect": {"n_ens": 5, "ens_epochs": 30, "steps": 4000, "checkpoint_interval": 500, "lr": 3e-4,
                            "alpha": 5.0},
             "evaluate": {"games": 200, "behaviour_games": 200}},
    "tiny": {"understand": {"max_segments": 12, "max_rounds": 2},
             "rehearse": {"trajectories": 8, "batch_size": 4, "n_ret": 5, "horizon": 4},
             "introspect": {"n_ens": 2, "ens_epochs": 3, "steps": 200, "checkpoint_interval": 100, "hidden": 32,
                            "ens_hidden": 32},
             "evaluate": {"games": 10, "behaviour_games": 10}},
}


class BlackjackDomain(Domain):
    name = "blackjack"
    n_actions = 2
    state_dim = S.DIM
    baselines = ("optimal", "dealer-mimic", "random", "llm-agent", "llm-rag")
    terminal_side = "player"   # you play the hand; the trained policy's move is shown beside yours

    @cached_property
    def sim_info(self) -> SimInfo:
        return SimInfo.load(_HERE / "sim_info.yaml")

    def book_path(self) -> Path:
        return _HERE / "book" / "blackjack.md"

    def ablation_books(self) -> dict[str, Path]:
        return {"contrarian": _HERE / "ablation" / "contrarian.md"}

    def presets(self) -> dict[str, dict[str, Any]]:
        return PRESETS

    def state_text(self, state: dict[str, Any]) -> str:
        return S.state_text(self._parse(state))

    def state_from_text(self, text: str) -> dict[str, Any]:
        try:
            return S.state_from_text(text)
        except ValueError as err:
            raise InvalidState(f"observation: {err}") from err

    def action_text(self, action: int) -> str:
        meaning = S.ACTIONS.get(int(action))
        return f"{action} ({meaning})" if meaning else str(action)

    # ------------------------------------------------------------------ the imaginary MDP
    def initial_states(self, n: int, seed: int) -> list[dict[str, Any]]:
        """First deals as the real game deals them: two cards to the player, one up card to the dealer."""
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n}")
        rng = np.random.default_rng(seed)
        cards = rng.choice(CARDS, size=(n, 3), p=_P)
        return [S.make_state(*hand_of([int(a), int(b)]), int(up)) for a, b, up in cards]

    def reference_states(self, n: int, seed: int) -> list[dict[str, Any]]:
        """States where the optimal player acts in the real environment (figure 6)."""
        env, player, rng = self.make_env(), OptimalPlayer(), np.random.default_rng(seed)
        out: list[dict[str, Any]] = []
        hand = 0
        while len(out) < n:
            _, info = env.reset(seed=seed + hand)
            hand += 1
            done = False
            while not done and len(out) < n:
                out.append(info["state"])
                _, _, terminated, truncated, info = env.step(player.act(info["state"], rng))
                done = terminated or truncated
        env.close()
        return out

    def state_vector(self, state: dict[str, Any]) -> np.ndarray:
        return S.state_vector(self._parse(state))

    def legal_actions(self, state: dict[str, Any]) -> list[int]:
        return [] if self.is_terminal(state) else [S.STICK, S.HIT]

    def is_terminal(self, state: dict[str, Any]) -> bool:
        s = self._parse(state)
        return s["done"] or s["player_sum"] > 21

    def check_action(self, state: dict[str, Any], action: int) -> None:
        if isinstance(action, bool) or not isinstance(action, int | np.integer) or action not in (S.STICK, S.HIT):
            raise IllegalAction(f"action must be 0 (stick) or 1 (hit), got {action!r}")
        if self.is_terminal(state):
            raise IllegalAction("the hand is over; no move is legal")

    def check_next_state(self, state: dict[str, Any], action: int, next_state: dict[str, Any]) -> dict[str, Any]:
        s = self._parse(state)
        try:
            self.check_action(s, action)
        except IllegalAction as err:
            raise InvalidState(f"no next state for an illegal action: {err}") from err
        n = self._parse(next_state, "next_state")
        if n["dealer_card"] != s["dealer_card"]:
            raise InvalidState(f"the dealer's up card never changes: it is {s['dealer_card']}, "
                               f"the next state has {n['dealer_card']}")
        hand = (n["player_sum"], n["usable_ace"])
        if action == S.HIT:
            reachable = {add_card(s["player_sum"], s["usable_ace"], c): c for c in CARDS}
            if hand not in reachable:
                said = ", ".join(f"{t}{' soft' if soft else ''}" for t, soft in sorted(reachable))
                raise InvalidState(f"no card turns {'soft' if s['usable_ace'] else 'hard'} {s['player_sum']} into "
                                   f"{'soft' if hand[1] else 'hard'} {hand[0]}; one card gives one of {said}")
            if n["dealer_total"]:
                raise InvalidState("the dealer plays only once you stand: dealer_total must stay 0 after a hit")
            bust = hand[0] > 21
            if n["done"] != bust:
                raise InvalidState(f"after a hit the hand is over exactly when you are bust (over 21): total "
                                   f"{hand[0]}, so done must be {str(bust).lower()}")
            return n
        if hand != (s["player_sum"], s["usable_ace"]):
            raise InvalidState("a stick takes no card: player_sum and usable_ace must stay as they were")
        if not n["done"] or not n["dealer_total"]:
            raise InvalidState("after a stick the hand is over: give the dealer's final total (17 or more) in "
                               "dealer_total and done true")
        return n

    def _parse(self, state: dict[str, Any], what: str = "state") -> dict[str, Any]:
        try:
            return S.parse_state(state)
        except ValueError as err:
            raise InvalidState(f"{what}: {err}") from err

    # ------------------------------------------------------------------ the real game
    def make_env(self, opponent: str | Opponent = "dealer", **kwargs: Any) -> BlackjackStateEnv:
        name = opponent if isinstance(opponent, str) else opponent.name
        if name != "dealer":
            raise ValueError(f"blackjack is played against the dealer; opponent must be 'dealer', got {name!r}")
        return BlackjackStateEnv(**kwargs)

    def opponents(self) -> dict[str, Any]:
        return {"dealer": lambda **_: Dealer()}

    def players(self) -> dict[str, Any]:
        return {"optimal": lambda **_: OptimalPlayer(), "dealer-mimic": lambda **_: DealerMimic(),
                "random": lambda **_: RandomPlayer(), **llm_players(self)}

    def exact_outcome(self, player: Opponent, opponent: Opponent) -> tuple[float, float, float] | None:
        """(win, push, loss) of `player` against Blackjack-v1's dealer over the infinite deck."""
        if not isinstance(opponent, Dealer):
            return None
        from uri_blackjack.exact import outcome
        return outcome(player.distribution)

    def sim_responder(self):
        from uri_blackjack.sim import BlackjackResponder
        return BlackjackResponder()
