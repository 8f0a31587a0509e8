"""`uri play`: a person plays against a trained policy in the terminal, inside the real environment."""

from __future__ import annotations

from typing import Any

import numpy as np
from rich.console import Console

from uri_core.domain import Domain, Opponent, load_domain
from uri_core.evaluate import load_player


class TerminalPlayer(Opponent):
    """The environment's opponent, played by a person typing moves."""

    name = "you"

    def __init__(self, domain: Domain, console: Console) -> None:
        self.domain, self.console = domain, console

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        legal = self.domain.legal_actions(state)
        self.console.print(self.domain.state_text(state))
        while True:
            answer = self.console.input(f"your move {legal}: ").strip()
            if answer.isdigit() and int(answer) in legal:
                return int(answer)
            self.console.print(f"[red]{answer!r} is not a legal move[/red]")


def play_terminal(domain_name: str, policy_path: str) -> str:
    domain = load_domain(domain_name)
    policy = load_player(domain, policy_path)
    console = Console()
    env = domain.make_env(opponent=TerminalPlayer(domain, console))
    rng = np.random.default_rng()
    console.print(f"You play the opponent's side against {policy_path}.")
    _, info = env.reset(seed=int(rng.integers(2**31)))
    done, reward = False, 0.0
    while not done:
        action = policy.act(info["state"], rng)
        console.print(f"the policy plays {domain.action_text(action)}")
        _, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    console.print(domain.state_text(info["state"]))
    outcome = info.get("outcome", "win" if reward > 0 else "loss" if reward < 0 else "draw")
    console.print({"win": "The policy wins.", "loss": "You win.", "draw": "A draw."}[outcome])
    env.close()
    return outcome
