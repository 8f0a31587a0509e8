"""Appendix D: the LLM as the agent itself (D.1) and LLM-RAG (D.2), for any game.

The LLM picks the move (role `agent`); with the book's passages and an embedder it is LLM-RAG: the
`top_k` paragraphs of the book most similar (cosine) to the state's text go into the prompt as they are,
and the model reads them at decision time (no understanding stage, no pseudocode). A move that stays
illegal after the re-asks, or an answer that never parses, is replaced by a uniform legal move and
counted in `fallbacks`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from uri_core import prompts
from uri_core.domain import Domain, Opponent
from uri_core.errors import InvalidAnswerError
from uri_core.schemas import AgentAnswer

if TYPE_CHECKING:
    from uri_core.embed import Embedder
    from uri_core.llm.gateway import Gateway


class LLMAgentPlayer(Opponent):
    def __init__(self, gateway: Gateway, domain: Domain, passages: list[str] | None = None,
                 embedder: Embedder | None = None, top_k: int = 3, stage: str = "evaluate") -> None:
        if passages is not None and embedder is None:
            raise ValueError("llm-rag needs an embedder to rank the book's passages")
        self.gateway, self.domain, self.stage, self.top_k = gateway, domain, stage, top_k
        self.passages = [p for p in passages if p.strip()] if passages is not None else None
        self.embedder = embedder
        self.name = "llm-rag" if passages is not None else "llm-agent"
        self.fallbacks = 0
        self._vectors: np.ndarray | None = None

    def retrieve(self, state_text: str) -> list[dict[str, str]]:
        if not self.passages:
            return []
        assert self.embedder is not None
        if self._vectors is None:
            self._vectors = self.embedder.embed(self.passages)
        query = self.embedder.embed([state_text])[0]
        order = np.argsort(-(self._vectors @ query), kind="stable")[: self.top_k]
        return [{"text": self.passages[i]} for i in order]

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        from uri_core.llm.gateway import AnswerRejected  # litellm only once an LLM player plays

        legal = self.domain.legal_actions(state)
        text = self.domain.state_text(state)
        knowledge = self.retrieve(text) if self.passages is not None else None
        messages = prompts.build("agent", self.domain.sim_info, observation=text, legal_actions=legal,
                                 knowledge=knowledge)

        def check(answer: AgentAnswer) -> None:
            if answer.action not in legal:
                raise AnswerRejected(f"action {answer.action} is not legal; legal actions are {legal}")

        seed = int(rng.integers(2**31))
        try:
            answer = self.gateway.complete(stage=self.stage, role="agent", messages=messages,
                                           response_model=AgentAnswer, seed=seed, check=check)
        except InvalidAnswerError:
            answer = None
        if answer is not None and answer.valid:
            return int(answer.value.action)
        self.fallbacks += 1
        return int(rng.choice(legal))


def llm_players(domain: Domain) -> dict[str, Any]:
    """The two LLM players of appendix D as a game's player factories: llm-agent (the LLM with the state alone)
    and llm-rag (it reads the book's passages nearest the state), built from the evaluation's gateway,
    passages and embedder."""
    def llm_agent(gateway: Any = None, **_: Any) -> Opponent:
        if gateway is None:
            raise ValueError("llm-agent needs a gateway")
        return LLMAgentPlayer(gateway, domain)

    def llm_rag(gateway: Any = None, passages: Any = None, embedder: Any = None, **_: Any) -> Opponent:
        if gateway is None or passages is None or embedder is None:
            raise ValueError("llm-rag needs a gateway, the book's passages and an embedder")
        return LLMAgentPlayer(gateway, domain, passages=list(passages), embedder=embedder)

    return {"llm-agent": llm_agent, "llm-rag": llm_rag}
