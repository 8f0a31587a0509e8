"""Algorithm 1 (code extractor): read paragraphs in order, accumulating context, and ask for knowledge.

The context grows by one paragraph per call. An answer "none" clears it (the paper's rule); "more"
and "knowledge" keep it, and it never holds more than `max_more_text + 1` paragraphs (the oldest is
dropped). The prompt shows the newest paragraph apart from the earlier ones and asks only for what it
adds; a model that gives an earlier paragraph's knowledge again anyway gives the same piece, which then
also records the newer paragraphs. The same knowledge taught
again elsewhere in the book is a new piece; merging those is aggregation's job.
"""

from __future__ import annotations

from uri_core.domain import Domain
from uri_core.errors import InvalidAnswerError
from uri_core.llm.gateway import Gateway
from uri_core.prompts import extract_messages
from uri_core.schemas import ExtractAnswer, Knowledge, Segment, stable_id
from uri_core.settings import Settings


def piece_id(kind: str, round_: int, title: str, code: str, parents: list[str] | None = None) -> str:
    return stable_id(kind, round_, title.strip(), code.strip(), sorted(parents or []))


async def extract_batch(segments: list[Segment], kind: str, gateway: Gateway, domain: Domain,
                        settings: Settings) -> list[Knowledge]:
    """Knowledge of one kind from a run of consecutive segments; the context starts empty."""
    bound = settings.understand.max_more_text + 1
    pieces: list[Knowledge] = []
    recent: dict[tuple[str, str], Knowledge] = {}  # pieces found since the context was last cleared
    context: list[Segment] = []
    for segment in segments:
        context = [*context, segment][-bound:]
        messages = extract_messages(domain, kind, context)
        try:
            answer = (await gateway.acomplete(stage="understand", role="extract", messages=messages,
                                              response_model=ExtractAnswer, cut="context")).value
        except InvalidAnswerError:  # counted as never valid in the ledger; the text is read as teaching nothing
            answer = ExtractAnswer(status="none")
        if answer.status == "none":
            context, recent = [], {}
        elif answer.status == "knowledge":
            source = [s.id for s in context]
            for snippet in answer.snippets:
                title, code = snippet.title.strip(), snippet.code.strip()
                if (title, code) in recent:
                    piece = recent[(title, code)]
                    piece.segment_ids = list(dict.fromkeys([*piece.segment_ids, *source]))
                    continue
                piece = Knowledge(id=piece_id(kind, 0, title, code, source), kind=kind, round=0, title=title,
                                  code=code, segment_ids=source)
                recent[(title, code)] = piece
                pieces.append(piece)
    return pieces
