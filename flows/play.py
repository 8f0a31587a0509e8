"""`uri play`: a person plays a game in the terminal, inside the real environment, beside a trained policy.

Where the game's `terminal_side` is "opponent" (Tic-Tac-Toe) the person plays the environment's other side
against the policy; where it is "player" (Blackjack: the other side is the dealer) the person plays the
learner's side and the policy's move for the same state is shown after each of theirs.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rich.console import Console

from uri_core.domain import Domain, Opponent, load_domain
from uri_core.evaluate import load_player


class TerminalPlayer(Opponent):
    """A side of the game played by a person typing moves."""

    name = "you"

    def __init__(self, domain: Domain, console: Console, advisor: Opponent | None = None) -> None:
        self.domain, self.console, self.advisor = domain, console, advisor

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        legal = self.domain.legal_actions(state)
        self.console.print(self.domain.state_text(state))
        moves = ", ".join(self.domain.action_text(a) for a in legal)
        while True:
            answer = self.console.input(f"your move ({moves}): ").strip()
            if answer.lstrip("-").isdigit() and int(answer) in legal:
                break
            self.console.print(f"[red]{answer!r} is not a legal move[/red]")
        if self.advisor is not None:
            self.console.print(f"the policy would {self.domain.action_text(self.advisor.act(state, rng))}")
        return int(answer)


def play_terminal(domain_name: str, policy_path: str) -> str:
    """One game in the terminal; the learner's outcome ("win", "draw" or "loss")."""
    domain = load_domain(domain_name)
    if domain.terminal_side is None:
        raise ValueError(f"{domain_name} cannot be played in the terminal")
    policy = load_player(domain, policy_path)
    console = Console()
    rng = np.random.default_rng()
    if domain.terminal_side == "opponent":
        console.print(f"You play the opponent's side against {policy_path}.")
        env = domain.make_env(opponent=TerminalPlayer(domain, console))
        mover: Opponent = policy
    else:
        console.print(f"You play the hand; {policy_path}'s move is shown after yours.")
        env = domain.make_env()
        mover = TerminalPlayer(domain, console, advisor=policy)
    _, info = env.reset(seed=int(rng.integers(2**31)))
    done, ret = False, 0.0
    while not done:
        action = mover.act(info["state"], rng)
        if mover is policy:
            console.print(f"the policy plays {domain.action_text(action)}")
        _, reward, terminated, truncated, info = env.step(action)
        ret += float(reward)
        done = terminated or truncated
    console.print(domain.state_text(info["state"]))
    outcome = info.get("outcome", "win" if ret > 0 else "loss" if ret < 0 else "draw")
    if domain.terminal_side == "opponent":
        console.print({"win": "The policy wins.", "loss": "You win.", "draw": "A draw."}[outcome])
    else:
        console.print({"win": "You win.", "loss": "You lose.", "draw": "A draw."}[outcome])
    env.close()
    return outcome
