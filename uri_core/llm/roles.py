"""The LLM roles and the call parameters each gets where the settings give none.

Roles that must be right rather than varied (reading rules out of a book, stating where a rule applies,
imagining the game's next state and scoring a move) sample at a low temperature; those whose variety feeds
the data (merging pieces, composing the knowledge for one state, the behaviour policy that explores, the
LLM agent) at a moderate one. The paper names no temperature; these follow its split of the work.

max_tokens is a ceiling on the answer, sized for each role's largest answer with room for a short
thought: extraction and aggregation write code for several pieces, a dynamics answer is a thought and the
next state's key fields (a football answer gives six of them, ~150 tokens, and the game fills in the rest),
a policy or reward answer is a thought and one number. tests/data/answers holds an answer per role and game
as a capable model writes it; each fits its role's ceiling with room to spare (tests/test_capable_answers.py). An answer cut at its
ceiling is asked once more with twice the room (the gateway), so a ceiling too low costs a call, not a run.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RoleDefaults:
    """The temperature and max_tokens of one role where neither the role's settings nor the top level set one."""

    temperature: float
    max_tokens: int


ROLE_DEFAULTS: dict[str, RoleDefaults] = {
    "extract": RoleDefaults(temperature=0.2, max_tokens=4096),
    "aggregate": RoleDefaults(temperature=0.5, max_tokens=4096),
    "scope": RoleDefaults(temperature=0.0, max_tokens=1024),
    "instantiate": RoleDefaults(temperature=0.5, max_tokens=2048),
    "policy": RoleDefaults(temperature=0.7, max_tokens=1024),
    "dynamics": RoleDefaults(temperature=0.2, max_tokens=1024),
    "reward": RoleDefaults(temperature=0.2, max_tokens=512),
    "agent": RoleDefaults(temperature=0.5, max_tokens=1024),
}
