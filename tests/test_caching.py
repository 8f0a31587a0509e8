"""Task cache keys: what a task reads is in its key, what it does not read is not (flows.caching)."""

from __future__ import annotations

import sys
import threading
from pathlib import Path
from types import SimpleNamespace

import pytest
from pydantic_core import PydanticSerializationError

from flows import caching
from flows.caching import StageKey, code_version
from flows.rehearse import ROLLOUT_USES, rollout_task
from flows.understand import ingest_task
from uri_core.settings import Settings


def key(task, uses: tuple[str, ...], stage: str, exclude: tuple[str, ...] = (), **inputs) -> str:
    return StageKey(stage=stage, uses=uses, exclude=exclude).compute_key(SimpleNamespace(task=task), inputs, {})


def rollout_key(settings: Settings, **changed) -> str:
    inputs = dict(domain="tictactoe", settings=settings, batch=0, first=0, last=3, ids=["t0", "t1"],
                  initial_states=[{"board": [0] * 9}], knowledge_ids=["k1", "k2"]) | changed
    return key(rollout_task, ROLLOUT_USES, "rehearse", **inputs)


def test_ingest_is_keyed_on_the_books_digest_not_its_path() -> None:
    one = key(ingest_task, (), "ingest", ("book",), book="/a/mybook.md", digest="d1", max_chars=1200)
    assert key(ingest_task, (), "ingest", ("book",), book="/b/mybook.md", digest="d1", max_chars=1200) == one
    assert key(ingest_task, (), "ingest", ("book",), book="/a/mybook.md", digest="d2", max_chars=1200) != one
    assert key(ingest_task, (), "ingest", ("book",), book="/a/mybook.md", digest="d1", max_chars=600) != one


def test_a_key_holds_the_settings_the_task_reads_and_no_others(clean_env: Path) -> None:
    base = Settings(preset="tiny")
    one = rollout_key(base)
    assert rollout_key(base) == one
    for unread in ({"evaluate": {"games": 3}}, {"introspect": {"steps": 10}}, {"understand": {"max_rounds": 1}},
                   {"concurrency": 2}, {"timeout_s": 5.0}, {"home": "/elsewhere"},
                   {"sim": {"latency_s": 0.5, "exception_rate": 0.1}}):  # faults and latency change no answer
        assert rollout_key(Settings(preset="tiny", **unread)) == one, unread
    for read in ({"rehearse": {"horizon": 5}}, {"model": "openai/gpt-4o-mini"}, {"seed": 1}, {"temperature": 0.1},
                 {"embedding_model": "openai/text-embedding-3-small"}, {"sim": {"dynamics_error_rate": 0.3}}):
        assert rollout_key(Settings(preset="tiny", **read)) != one, read
    assert rollout_key(base, knowledge_ids=["k1", "k3"]) != one  # new knowledge, new rollouts


def test_a_key_changes_with_the_code_of_its_stage(clean_env: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    one = rollout_key(Settings(preset="tiny"))
    monkeypatch.setattr(caching, "code_version", lambda stage, domain: "another version")
    assert rollout_key(Settings(preset="tiny")) != one


def test_the_code_version_hashes_every_file_of_the_stages_modules(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    package = tmp_path / "fakestage"
    (package / "prompts").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "prompts" / "ask.txt").write_text("Answer in JSON.")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(caching.STAGE_MODULES, "fake", ("fakestage", "uri_core.schemas", "uri_core.no_such_module"))

    def version() -> str:
        code_version.cache_clear()
        return code_version("fake", None)

    before = version()
    assert version() == before
    (package / "prompts" / "ask.txt").write_text("Answer in YAML.")
    edited = version()
    assert edited != before
    (package / "helper.py").write_text("X = 1\n")
    assert version() != edited
    sys.modules.pop("fakestage", None)
    code_version.cache_clear()


def test_the_game_is_part_of_the_code_of_the_stages_that_run_it() -> None:
    files = [name for name, _ in caching._module_files(caching._game_package("tictactoe"))]
    assert "envs.tictactoe/sim_info.yaml" in files and "envs.tictactoe/sim.py" in files
    assert caching.GAME in caching.STAGE_MODULES["rehearse"] and caching.GAME not in caching.STAGE_MODULES["ingest"]


def test_an_input_that_cannot_be_hashed_raises_instead_of_dropping_out_of_the_key() -> None:
    with pytest.raises(PydanticSerializationError):  # Prefect then runs the task uncached
        key(ingest_task, (), "ingest", book="b.md", digest="d", max_chars=threading.Lock())
