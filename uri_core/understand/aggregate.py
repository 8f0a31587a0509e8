"""Algorithm 2 (code-based aggregation), one round, and the rule that says when to stop.

Pieces are embedded (title + code). Taking them in a fixed order, a piece whose neighbours above the
similarity threshold tau number at least N_agg - 1 forms a group with its N_agg - 1 nearest unused
neighbours; the LLM merges each group (prompt 11). Pieces in no group are carried into the round
unchanged, with the piece they came from as parent.
"""

from __future__ import annotations

import asyncio

import numpy as np

from uri_core import prompts
from uri_core.domain import Domain
from uri_core.errors import InvalidAnswerError
from uri_core.llm.gateway import Gateway
from uri_core.schemas import AggregateAnswer, Knowledge, Snippet
from uri_core.settings import Settings, UnderstandSettings
from uri_core.understand.extract import piece_id


def piece_text(piece: Knowledge) -> str:
    return f"{piece.title}\n{piece.code}"


def similarity_groups(vectors: np.ndarray, tau: float, n_agg: int) -> tuple[list[list[int]], list[int]]:
    """(groups of n_agg indices to merge, indices left alone), deterministic for given vectors."""
    sims = vectors @ vectors.T
    used: set[int] = set()
    groups: list[list[int]] = []
    alone: list[int] = []
    for i in range(len(vectors)):
        if i in used:
            continue
        near = [int(j) for j in np.argsort(-sims[i], kind="stable") if j != i and j not in used and sims[i, j] > tau]
        if len(near) + 1 >= n_agg:
            group = [i, *near[: n_agg - 1]]
            groups.append(group)
            used.update(group)
        else:
            alone.append(i)
            used.add(i)
    return groups, alone


async def _merge(group: list[Knowledge], kind: str, round_: int, gateway: Gateway, domain: Domain) -> list[Knowledge]:
    messages = prompts.build("aggregate", domain.sim_info, kind,
                             pieces=[{"title": p.title, "code": p.code} for p in group])
    parents = [p.id for p in group]
    try:
        answer = (await gateway.acomplete(stage="understand", role="aggregate", messages=messages,
                                          response_model=AggregateAnswer)).value
    except InvalidAnswerError:  # no usable merge: the group's pieces go on unmerged
        answer = AggregateAnswer(snippets=[Snippet(title=p.title, code=p.code) for p in group])
    segments = list(dict.fromkeys(s for p in group for s in p.segment_ids))
    return [Knowledge(id=piece_id(kind, round_, s.title, s.code, parents), kind=kind, round=round_,
                      title=s.title.strip(), code=s.code.strip(), parent_ids=parents, segment_ids=segments)
            for s in answer.snippets]


async def aggregate_round(pieces: list[Knowledge], vectors: np.ndarray, kind: str, round_: int, gateway: Gateway,
                          domain: Domain, settings: Settings) -> list[Knowledge]:
    cfg = settings.understand
    groups, alone = similarity_groups(vectors, cfg.tau, cfg.n_agg)
    merged = await asyncio.gather(*[_merge([pieces[i] for i in g], kind, round_, gateway, domain) for g in groups])
    carried = [Knowledge(id=piece_id(kind, round_, p.title, p.code, [p.id]), kind=kind, round=round_, title=p.title,
                         code=p.code, parent_ids=[p.id], segment_ids=p.segment_ids) for p in (pieces[i] for i in alone)]
    out = {p.id: p for p in [*carried, *(p for group in merged for p in group)]}
    return sorted(out.values(), key=lambda p: p.id)


def should_stop(previous: int, current: int, cfg: UnderstandSettings) -> bool:
    """The paper stops when a round no longer shrinks the set; its public code when it shrinks by < 10%."""
    if cfg.stop_rule == "no_shrink":
        return current >= previous
    return previous == 0 or (previous - current) / previous < 0.10
