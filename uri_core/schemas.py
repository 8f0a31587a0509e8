"""Pydantic records that cross a boundary between stages, stores and the LLM."""

from __future__ import annotations

import hashlib
import json
import re
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Kind = Literal["policy", "dynamics", "reward"]
KINDS: tuple[Kind, ...] = ("policy", "dynamics", "reward")


def stable_id(*parts: Any, length: int = 16) -> str:
    """A content hash of the parts, stable across processes and machines."""
    blob = json.dumps(parts, sort_keys=True, default=str, ensure_ascii=False).encode()
    return hashlib.sha256(blob).hexdigest()[:length]


class Record(BaseModel):
    model_config = ConfigDict(extra="forbid")


# ---------------------------------------------------------------- book and knowledge

class Segment(Record):
    id: str
    book: str
    position: int
    text: str
    source: str = Field(description="file and line the paragraph starts at, e.g. book.md:12")


class Knowledge(Record):
    id: str
    kind: Kind
    round: int
    title: str
    code: str
    parent_ids: list[str] = Field(default_factory=list)
    segment_ids: list[str] = Field(default_factory=list)


class Scope(Record):
    id: str
    knowledge_id: str
    kind: Kind
    description: str
    fields: list[str] = Field(default_factory=list)


# ---------------------------------------------------------------- LLM answers (the JSON each role returns)

_DEF = re.compile(r"(?:async\s+)?def\s+(\w+)")


def snippet_title(code: str) -> str:
    """A title for untitled code: the function's name where its first line defines one, else that line
    (a comment's text without its `#`)."""
    first = next((line.strip() for line in code.splitlines() if line.strip()), "")
    defined = _DEF.match(first)
    return defined[1] if defined else first.lstrip("#").strip()


class Snippet(Record):
    title: str = Field(description="a short name of what the pseudocode does")
    code: str = Field(description="pseudocode, in Python syntax")

    @model_validator(mode="before")
    @classmethod
    def _from_bare_code(cls, data: Any) -> Any:
        """A bare string, as in the paper's list-of-code answers, is a snippet of that code."""
        return {"title": snippet_title(data), "code": data} if isinstance(data, str) else data


class ExtractAnswer(Record):
    """Prompt F.1.2: the text holds knowledge, holds none, or needs more text."""

    status: Literal["knowledge", "none", "more"]
    thought: str = ""
    snippets: list[Snippet] = Field(default_factory=list)


class AggregateAnswer(Record):
    """Prompts 11/12: a group of similar pieces merged into fewer pieces."""

    thought: str = ""
    snippets: list[Snippet]


class ScopeItem(Record):
    index: int = Field(description="the number of the piece in the prompt, from 0")
    description: str
    fields: list[str] = Field(default_factory=list)


class ScopeAnswer(Record):
    """Prompts 13/14: each piece's preferred scope."""

    scopes: list[ScopeItem]


class InstantiateAnswer(Record):
    """Prompt 15: the retrieved pieces composed into pseudocode for one state."""

    thought: str = ""
    code: str


class PolicyAnswer(Record):
    thought: str = ""
    action: int


class DynamicsAnswer(Record):
    thought: str = ""
    next_state: dict[str, Any]
    terminal: bool


class RewardAnswer(Record):
    thought: str = ""
    reward: float


class DynamicsRewardAnswer(DynamicsAnswer):
    """The dynamics answer carrying the reward too (settings.rehearse.dynamics_reward)."""

    reward: float


class AgentAnswer(Record):
    """Appendix D: the LLM as the agent itself."""

    thought: str = ""
    action: int


# ---------------------------------------------------------------- imaginary data

class Transition(Record):
    trajectory_id: str
    step: int
    state: dict[str, Any]
    state_vec: list[float]
    action: int
    reward: float
    next_state: dict[str, Any]
    next_state_vec: list[float]
    terminal: bool
    thoughts: dict[str, str] = Field(default_factory=dict, description="role -> the model's stated reasoning")
    knowledge_ids: list[str] = Field(default_factory=list)
    models: dict[str, str] = Field(default_factory=dict, description="role -> model string")
    action_valid: bool = True
    state_valid: bool = True
    reward_valid: bool = True
    sim_fault: str = Field(default="", description="what the simulated provider injected: '', or 'state', "
                           "'reward', 'action' joined by commas")


class MatchResult(Record):
    """One policy against one opponent: win/draw/loss rates, exact or from `games` matches."""

    policy: str
    opponent: str
    win: float
    draw: float
    loss: float
    net: float
    games: int
    exact: bool
    win_ci: tuple[float, float] | None = None
    net_ci: tuple[float, float] | None = None
    extra: dict[str, float] = Field(default_factory=dict)
    scores: list[tuple[int, int, int]] = Field(default_factory=list)  # (seed, ours, theirs) per match played


class BookAnswer(Record):
    """Prompt 1 (appendix A.2): a tutorial written from expert trajectories."""

    paragraphs: list[str]
