"""Prompts 13/14: each knowledge piece's preferred scope, asked n_scope pieces at a time."""

from __future__ import annotations

import asyncio
import random

from uri_core import prompts
from uri_core.domain import Domain
from uri_core.errors import InvalidAnswerError
from uri_core.llm.gateway import AnswerRejected, Gateway
from uri_core.schemas import Knowledge, Scope, ScopeAnswer, stable_id
from uri_core.settings import Settings


def scope_text(scope: Scope) -> str:
    """What is embedded for retrieval: the description and the preferred field values."""
    return scope.description + ("\n" + "\n".join(scope.fields) if scope.fields else "")


def _check_indices(n: int):
    def check(answer: ScopeAnswer) -> None:
        got = sorted(item.index for item in answer.scopes)
        if got != list(range(n)):
            raise AnswerRejected(f"give exactly one scope for each code index 0..{n - 1}; got indices {got}")
    return check


async def _scope_chunk(chunk: list[Knowledge], kind: str, gateway: Gateway, domain: Domain) -> list[Scope]:
    messages = prompts.build("scope", domain.sim_info, kind,
                             pieces=[{"index": i, "title": p.title, "code": p.code} for i, p in enumerate(chunk)])
    try:
        answer = (await gateway.acomplete(stage="rehearse", role="scope", messages=messages,
                                          response_model=ScopeAnswer, check=_check_indices(len(chunk)))).value
    except InvalidAnswerError:
        answer = ScopeAnswer(scopes=[])
    by_index = {item.index: item for item in answer.scopes}
    out = []
    for i, piece in enumerate(chunk):
        item = by_index.get(i)
        if item is None:  # no usable scope after re-asks: the piece falls back to its title
            out.append(Scope(id=stable_id(piece.id, piece.title), knowledge_id=piece.id, kind=kind,
                             description=piece.title, fields=[]))
        else:
            out.append(Scope(id=stable_id(piece.id, item.description, item.fields), knowledge_id=piece.id, kind=kind,
                             description=item.description, fields=item.fields))
    return out


async def scope_kind(pieces: list[Knowledge], kind: str, gateway: Gateway, domain: Domain,
                     settings: Settings) -> list[Scope]:
    order = sorted(pieces, key=lambda p: p.id)
    random.Random(f"{settings.seed}:{kind}:scope").shuffle(order)
    n = settings.rehearse.n_scope
    chunks = [order[i:i + n] for i in range(0, len(order), n)]
    results = await asyncio.gather(*[_scope_chunk(c, kind, gateway, domain) for c in chunks])
    return [s for chunk in results for s in chunk]
