"""uri's public API for a game package: everything a game outside this repository's `envs/` may import.

A game is a package registered under the entry-point group `uri.domains` (docs/adding-a-game.md). It
subclasses `Domain`, and where it brings an offline simulated responder it subclasses `BaseResponder` and
builds its answers from the reader, the pseudocode interpreter and the rules below. Anything not named here is
internal and may change.
"""

from uri_core.domain import Domain, DomainError, IllegalAction, InvalidState, Opponent, SimInfo, Symmetry
from uri_core.evaluate import wilson
from uri_core.players import LLMAgentPlayer, llm_players
from uri_core.sim import reader
from uri_core.sim.describe import describe
from uri_core.sim.pseudocode import Interpreter
from uri_core.sim.reader import Clause, Statement, Token
from uri_core.sim.request import SimRequest, SimResponder
from uri_core.sim.responder import BaseResponder
from uri_core.sim.roles import aggregate, extract
from uri_core.sim.rules import (
    LAST,
    Effects,
    agreed,
    all_values,
    bind_composers,
    choose,
    choose_open,
    compose,
    error_chance,
    expand,
    first_value,
    knowledge_codes,
    runnable,
)
from uri_core.sim.settings import SimSettings

__all__ = [
    "LAST", "BaseResponder", "Clause", "Domain", "DomainError", "Effects", "IllegalAction", "Interpreter",
    "InvalidState", "LLMAgentPlayer", "Opponent", "SimInfo", "SimRequest", "SimResponder", "SimSettings",
    "Statement", "Symmetry", "Token", "aggregate", "agreed", "all_values", "bind_composers", "choose", "choose_open",
    "compose", "describe", "error_chance", "expand", "extract", "first_value", "knowledge_codes", "llm_players",
    "reader", "runnable", "wilson",
]
