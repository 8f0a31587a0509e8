"""Understanding: algorithm 1's context (with the simulated provider), aggregation rounds and their stop
rules, and the Prefect flow (cached re-run, a crash between rounds)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from envs.tictactoe.sim import GRAMMAR
from uri_core.domain import load_domain
from uri_core.embed import Embedder
from uri_core.llm.cache import ResponseCache
from uri_core.llm.gateway import Gateway
from uri_core.prompts import extract_messages
from uri_core.schemas import KINDS, Knowledge, Segment, stable_id
from uri_core.settings import Settings, UnderstandSettings
from uri_core.sim import reader
from uri_core.sim.request import parse_request
from uri_core.store import Store
from uri_core.understand.aggregate import aggregate_round, piece_text, should_stop, similarity_groups
from uri_core.understand.extract import extract_batch

D = load_domain("tictactoe")


def read_code(sentence: str, kind: str = "policy") -> str:
    (_, code), = reader.pieces(reader.read(sentence, GRAMMAR), kind)
    return code


CENTRE, CORNER = read_code("Take the centre."), read_code("Take a corner.")
MORE = "The scores are given as follows:"
HISTORY = "In 1952 a program on the EDSAC computer in Cambridge played the game on a screen."
SCORES = "A winning move earns +2. Blocking earns +1."
NEUTRAL = "Many families play it on paper during long journeys."


class RecordingGateway:
    """The real gateway, keeping the paragraphs each extraction prompt carried (<context>, then the newest in
    <text>) and its answer."""

    def __init__(self, gateway: Gateway) -> None:
        self.gateway = gateway
        self.texts: list[list[str]] = []
        self.statuses: list[str] = []

    async def acomplete(self, **kwargs: Any):
        sections = parse_request(kwargs["messages"]).sections
        context = sections["context"].split("\n\n") if "context" in sections else []
        self.texts.append([*context, sections["text"]])
        answer = await self.gateway.acomplete(**kwargs)
        self.statuses.append(answer.value.status)
        return answer


def segs(*texts: str) -> list[Segment]:
    return [Segment(id=stable_id("t", i, t), book="t.md", position=i, text=t, source=f"t.md:{i + 1}")
            for i, t in enumerate(texts)]


@pytest.fixture
def settings(clean_env: Path, tmp_path: Path) -> Settings:
    return Settings(home=tmp_path / "ws", backoff_base_s=0.01)


def extract(segments: list[Segment], kind: str, settings: Settings) -> tuple[list[Knowledge], RecordingGateway]:
    gateway = Gateway(settings, "tictactoe")
    rec = RecordingGateway(gateway)
    return gateway.run(extract_batch(segments, kind, rec, D, settings)), rec


def test_extraction_accumulates_on_more_and_clears_on_none(settings: Settings) -> None:
    s = segs(MORE, HISTORY, MORE, SCORES, NEUTRAL, HISTORY)
    pieces, rec = extract(s, "reward", settings)
    # a paragraph that adds nothing to what its context taught is "none" too, and clears the context
    assert rec.statuses == ["more", "none", "more", "knowledge", "none", "none"]
    assert rec.texts == [[MORE], [MORE, HISTORY],  # "none": the context is cleared
                         [MORE], [MORE, SCORES], [MORE, SCORES, NEUTRAL], [HISTORY]]
    assert len(pieces) == 1 and "return 2" in pieces[0].code and "return 1" in pieces[0].code
    # each piece keeps every paragraph of the context it came from
    for p in pieces:
        assert p.segment_ids == [s[2].id, s[3].id]
        assert p.kind == "reward" and p.round == 0


def test_extraction_asks_only_for_what_the_newest_paragraph_adds(settings: Settings) -> None:
    s = segs(MORE, SCORES, "Taking the centre earns +1.")
    pieces, rec = extract(s, "reward", settings)
    assert rec.statuses == ["more", "knowledge", "knowledge"]
    third = parse_request(extract_messages(D, "reward", s)).sections
    assert third["text"] == s[2].text and third["context"] == f"{MORE}\n\n{SCORES}"
    assert "only the knowledge that the newest paragraph adds" in extract_messages(D, "reward", s)[1]["content"]
    # the third answer gives the centre's reward alone, not the scores again
    assert len(pieces) == 2 and "return 2" in pieces[0].code and "return 2" not in pieces[1].code
    assert pieces[1].segment_ids == [s[0].id, s[1].id, s[2].id]


def test_context_is_bounded_by_max_more_text(settings: Settings) -> None:
    settings = settings.model_copy(update={"understand": UnderstandSettings(max_more_text=1)})
    s = segs("First, the scores:", "Then the bonuses:", "And the penalties:", SCORES)
    pieces, rec = extract(s, "reward", settings)
    assert rec.statuses == ["more", "more", "more", "knowledge"]
    assert rec.texts == [[s[0].text], [s[0].text, s[1].text], [s[1].text, s[2].text], [s[2].text, SCORES]]
    assert {tuple(p.segment_ids) for p in pieces} == {(s[2].id, s[3].id)}


def test_a_book_without_knowledge_gives_nothing(settings: Settings) -> None:
    pieces, rec = extract(segs(HISTORY, NEUTRAL), "policy", settings)
    assert pieces == [] and rec.statuses == ["none", "none"] and rec.texts == [[HISTORY], [NEUTRAL]]


def test_stop_rules() -> None:
    paper, public = UnderstandSettings(stop_rule="no_shrink"), UnderstandSettings(stop_rule="shrink_below_10pct")
    assert should_stop(10, 10, paper) and should_stop(10, 11, paper) and not should_stop(10, 9, paper)
    assert should_stop(100, 95, public) and should_stop(10, 10, public) and not should_stop(10, 8, public)
    assert not should_stop(100, 95, paper)


def test_similarity_groups_take_nearest_above_tau() -> None:
    rng = np.random.default_rng(0)
    base = np.eye(8, dtype=np.float32)
    near = base[[0] * 5 + [1] * 2 + [2, 3]] + rng.normal(0, 0.01, (9, 8)).astype(np.float32)
    near /= np.linalg.norm(near, axis=1, keepdims=True)
    groups, alone = similarity_groups(near, tau=0.95, n_agg=4)
    assert len(groups) == 1 and sorted(groups[0]) != [] and set(groups[0]) <= {0, 1, 2, 3, 4}
    assert len(groups[0]) == 4 and sorted(alone) == sorted(set(range(9)) - set(groups[0]))
    assert similarity_groups(near, tau=0.999999, n_agg=4) == ([], list(range(9)))


def near_duplicates() -> list[Knowledge]:
    """Twelve pieces: eight copies of one rule (titles vary), two of another, two loose ones."""
    out = []
    for i, (code, title) in enumerate([(CENTRE, f"take the centre ({i})") for i in range(8)]
                                      + [(CORNER, "take a corner"), (CORNER, "take an empty corner")]):
        out.append(Knowledge(id=f"p{i:02d}", kind="policy", round=0, title=title, code=code, segment_ids=[f"s{i}"]))
    for i, code in enumerate(["def policy(board):\n    return 0", "def policy(board):\n    return 8"], start=10):
        out.append(Knowledge(id=f"p{i:02d}", kind="policy", round=0, title=f"loose {i}", code=code,
                             segment_ids=[f"s{i}"]))
    return out


def run_rounds(current: list[Knowledge], vectors_of, settings: Settings, store: Store | None = None,
               ) -> tuple[list[Knowledge], list[int], int]:
    """Aggregation rounds as the flow runs them: (final pieces, kept counts, rounds run)."""
    gateway = Gateway(settings, "tictactoe")
    counts = [len(current)]
    if store is not None:
        store.put_round("policy", 0, current, vectors_of(current))
    for round_ in range(1, settings.understand.max_rounds + 1):
        pieces = gateway.run(aggregate_round(current, vectors_of(current), "policy", round_, gateway, D, settings))
        stop = should_stop(len(current), len(pieces), settings.understand)
        if len(pieces) < len(current) or not stop:
            if store is not None:
                store.put_round("policy", round_, pieces, vectors_of(pieces))
            current = pieces
            counts.append(len(pieces))
        if stop:
            return current, counts, round_
    return current, counts, settings.understand.max_rounds


def test_aggregation_shrinks_near_duplicates_and_stops(settings: Settings) -> None:
    embedder = Embedder(cache=ResponseCache(settings.llm_cache_location))
    store = Store(settings.workspace)
    final, counts, rounds_run = run_rounds(near_duplicates(), lambda ps: embedder.embed([piece_text(p) for p in ps]),
                                           settings, store)
    # eight copies of take_centre -> two merges of four; the two left are fewer than N_agg, so round 2
    # no longer shrinks the set and is not kept
    assert counts == [12, 6] and rounds_run == 2
    assert store.last_round("policy") == 1
    centre = [p for p in final if p.code == CENTRE]
    assert len(centre) == 2 and all(len(p.parent_ids) == 4 for p in centre)
    assert {i for p in centre for i in p.parent_ids} == {f"p{i:02d}" for i in range(8)}
    for p in centre:
        pieces, segments = store.trace(p.id)
        assert {q.id for q in pieces if q.round == 0} == set(p.parent_ids)
        assert sorted(s for q in pieces if q.round == 0 for s in q.segment_ids) == sorted(p.segment_ids)
    for p in final:
        parents = store.pieces_by_id(p.parent_ids)
        assert len(parents) == len(p.parent_ids) and all(q.round == 0 for q in parents.values())
        assert set(p.segment_ids) == {s for q in parents.values() for s in q.segment_ids}
    assert sum(p.title.startswith("loose") for p in final) == 2  # the loose pieces survive unmerged
    assert sum(p.code == CORNER for p in final) == 2


@pytest.mark.parametrize(("stop_rule", "expected"), [("no_shrink", [174, 126, 114, 111]),
                                                     ("shrink_below_10pct", [174, 126, 114])])
def test_stop_rule_setting_decides_the_last_round(settings: Settings, stop_rule: str, expected: list[int]) -> None:
    """64 copies of one rule merge 64 -> 16 -> 4 -> 1 beside 110 unrelated pieces; round 2 shrinks the
    set by 9.5%, which ends the public code's aggregation but not the paper's."""
    settings = settings.model_copy(update={"understand": UnderstandSettings(stop_rule=stop_rule)})
    centre = CENTRE
    pieces = [Knowledge(id=f"c{i:02d}", kind="policy", round=0, title=f"take the centre ({i})", code=centre)
              for i in range(64)]
    pieces += [Knowledge(id=f"l{i:03d}", kind="policy", round=0, title=f"loose {i}",
                         code=f"def policy(board):\n    return {i}") for i in range(110)]
    dim = 111

    def vectors_of(ps: list[Knowledge]) -> np.ndarray:  # one direction for the rule, one per loose piece
        out = np.zeros((len(ps), dim), dtype=np.float32)
        for row, p in enumerate(ps):
            out[row, 0 if p.code == centre else 1 + int(p.code.rsplit(" ", 1)[1])] = 1.0
        return out

    final, counts, _ = run_rounds(pieces, vectors_of, settings)
    assert counts == expected
    assert sum(p.code == centre for p in final) == (1 if stop_rule == "no_shrink" else 4)


# ---------------------------------------------------------------- the flow (Prefect)

FLOW_OVERRIDES = {"understand": {"max_segments": None, "max_rounds": 4, "extract_batch": 4}}
# Four batches of four paragraphs; each batch teaches one rule of each kind, so round 0 holds four
# copies of each rule, which round 1 merges into one.
BATCH = ["Take the centre on your first move.{}", "The players take turns and X moves first.{}",
         "A winning move earns +2.{}", "In 1952 a program on the EDSAC computer in Cambridge played the game.{}"]
ENDINGS = ["", " Children learn this early.", " It is an old habit.", " Good clubs teach it."]


def knowledge_table(workspace: Path) -> list[tuple]:
    """Every visible piece of every completed round, as comparable tuples."""
    store = Store(workspace)
    out = []
    for mark in store.rounds():
        for p in store.knowledge(mark["kind"], round_=mark["round"]):
            out.append((p.kind, p.round, p.id, p.title, p.code, tuple(p.parent_ids), tuple(p.segment_ids)))
    return sorted(out)


def llm_calls(workspace: Path, role: str | None = None) -> int:
    return sum(r["calls"] for r in ResponseCache(workspace / "llm_cache.sqlite").usage_rows()
               if r["stage"] == "understand" and role in (None, r["role"]))


def run_flow(workspace: Path, book: Path) -> dict[str, Any]:
    from flows.understand import understand_flow

    return understand_flow("tictactoe", preset="tiny", workspace=str(workspace), book=str(book),
                           overrides=FLOW_OVERRIDES)


@pytest.fixture(scope="module")
def understood(prefect_harness: None, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("understand")
    book = root / "drill.md"
    book.write_text("\n\n".join(p.format(e) for e in ENDINGS for p in BATCH) + "\n", encoding="utf-8")
    ws = root / "ws"
    result = run_flow(ws, book)
    return {"workspace": ws, "book": book, "result": result, "calls": llm_calls(ws)}


@pytest.mark.slow
def test_flow_aggregates_round_by_round_and_traces_pieces(understood: dict[str, Any]) -> None:
    ws, result = understood["workspace"], understood["result"]
    assert understood["calls"] == 16 * 3 + 3  # extraction, then one merge per kind (round 2 has nothing to merge)
    assert result["segments"] == 16
    assert result["counts"] == {"policy": [4, 1], "dynamics": [4, 1], "reward": [4, 1]}
    store = Store(ws)
    assert [(m["kind"], m["round"]) for m in store.rounds()] == [(k, r) for k in sorted(KINDS) for r in (0, 1)]
    for p in store.knowledge():
        assert p.round == 1 and len(p.parent_ids) == 4
        pieces, segments = store.trace(p.id)
        assert {q.id for q in pieces if q.round == 0} == set(p.parent_ids)
        assert {s.id for s in segments} == {i for q in pieces for i in q.segment_ids} == set(p.segment_ids)
        assert len(segments) >= 4 and all(s.source.startswith("drill.md:") for s in segments)
    assert (ws / "reports" / "aggregation.png").stat().st_size > 0


@pytest.mark.slow
def test_second_flow_run_sends_no_llm_call(understood: dict[str, Any]) -> None:
    ws = understood["workspace"]
    before = knowledge_table(ws)
    again = run_flow(ws, understood["book"])
    assert llm_calls(ws) == understood["calls"]
    assert again["counts"] == understood["result"]["counts"]
    assert knowledge_table(ws) == before


class Crash(Exception):
    pass


@pytest.mark.slow
def test_flow_crashed_mid_round_reruns_to_the_same_knowledge(understood: dict[str, Any], tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    from uri_core.store import _knowledge_schema

    real = Store.put_round

    def put_round(self: Store, kind: str, round_: int, pieces: list[Knowledge], vectors: np.ndarray) -> None:
        if round_ >= 1:  # the round's rows are written, then the process dies before the completion mark
            rows = [{**p.model_dump(), "vector": v.tolist()} for p, v in zip(pieces, vectors, strict=True)]
            self._upsert("knowledge", _knowledge_schema(int(vectors.shape[1])), rows)
            raise Crash(f"crash while writing {kind} round {round_}")
        real(self, kind, round_, pieces, vectors)

    ws = tmp_path / "ws"
    monkeypatch.setattr(Store, "put_round", put_round)
    with pytest.raises(Crash):
        run_flow(ws, understood["book"])
    monkeypatch.setattr(Store, "put_round", real)
    store = Store(ws)
    assert {m["round"] for m in store.rounds()} == {0}
    assert store.db.open_table("knowledge").count_rows("round >= 1") > 0  # written, but not visible
    assert store.knowledge() and all(p.round == 0 for p in store.knowledge())
    extract_calls, calls = llm_calls(ws, "extract"), llm_calls(ws)
    run_flow(ws, understood["book"])
    # finished tasks came from Prefect's cache; only round-1 merges still running at the crash are re-sent
    assert llm_calls(ws, "extract") == extract_calls == 16 * 3
    assert llm_calls(ws) - calls < 3
    assert knowledge_table(ws) == knowledge_table(understood["workspace"])
