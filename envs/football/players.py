"""Football players beyond the rule-based AI: the LLM as the agent (appendix D.1) and LLM-RAG (D.2).
Appendix B.3's low-level override of any player by the rule-based AI is GRFEnv's `override=True`."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np

from envs.football.state import N_ACTIONS
from uri_core.domain import Domain, Opponent

if TYPE_CHECKING:
    from uri_core.embed import Embedder
    from uri_core.llm.gateway import Gateway
    from uri_core.schemas import Knowledge


class LLMAgentPlayer(Opponent):
    """The LLM picks the action itself (role `agent`); with knowledge and an embedder it is LLM-RAG, the
    `top_k` pieces most similar to the state text going into the prompt."""

    def __init__(self, gateway: Gateway, domain: Domain, knowledge: list[Knowledge] | None = None,
                 embedder: Embedder | None = None, top_k: int = 3, stage: str = "evaluate") -> None:
        if knowledge is not None and embedder is None:
            raise ValueError("llm-rag needs an embedder to rank the knowledge")
        self.gateway, self.domain, self.stage, self.top_k = gateway, domain, stage, top_k
        self.knowledge = list(knowledge) if knowledge is not None else None
        self.embedder = embedder
        self.name = "llm-rag" if knowledge is not None else "llm-agent"
        self.fallbacks = 0
        self._vectors: np.ndarray | None = None

    def retrieve(self, text: str) -> list[dict[str, str]]:
        if not self.knowledge:
            return []
        assert self.embedder is not None
        if self._vectors is None:
            self._vectors = self.embedder.embed([f"{k.title}\n{k.code}" for k in self.knowledge])
        query = self.embedder.embed([text])[0]
        order = np.argsort(-(self._vectors @ query), kind="stable")[: self.top_k]
        return [{"title": self.knowledge[i].title, "code": self.knowledge[i].code} for i in order]

    def act(self, state: dict[str, Any], rng: np.random.Generator) -> int:
        from uri_core.llm.gateway import AnswerRejected
        from uri_core.prompts import build
        from uri_core.schemas import AgentAnswer

        legal = list(range(N_ACTIONS))
        text = self.domain.state_text(state)
        knowledge = self.retrieve(text) if self.knowledge is not None else None
        messages = build("agent", self.domain.sim_info, observation=text, state_json=json.dumps(state),
                         legal_actions=json.dumps(legal),
                         knowledge=json.dumps(knowledge) if knowledge is not None else None)

        def check(answer: AgentAnswer) -> None:
            if answer.action not in legal:
                raise AnswerRejected(f"action {answer.action} is not legal; legal actions are 0..{N_ACTIONS - 1}")

        answer = self.gateway.complete(stage=self.stage, role="agent", messages=messages, response_model=AgentAnswer,
                                       seed=int(rng.integers(2**31)), check=check)
        if answer.valid:
            return int(answer.value.action)
        self.fallbacks += 1
        return int(rng.integers(N_ACTIONS))
