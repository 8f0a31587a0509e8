"""R_scope(state, kind): the pieces whose scopes are nearest to the state; or plain vector retrieval.

States are retrieved in batches: one embedding call and one vector query for all the states of a
batch. In a rollout, `aretrieve` gathers the requests that arrive while a batch is being retrieved
and answers them with the next one.
"""

from __future__ import annotations

import asyncio
import threading

from uri_core.embed import Embedder
from uri_core.schemas import Knowledge
from uri_core.store import Store

Key = tuple[str, str]  # (state text, kind)


class Retriever:
    def __init__(self, store: Store, embedder: Embedder, mode: str = "scope", n_ret: int = 15) -> None:
        if mode not in ("scope", "vector"):
            raise ValueError(f"unknown retrieval mode {mode!r}; use 'scope' or 'vector'")
        self.store, self.embedder, self.mode, self.n_ret = store, embedder, mode, n_ret
        self._memo: dict[Key, list[Knowledge]] = {}
        self._lock = threading.Lock()
        # requests waiting for the next batch; touched on the event loop's thread only
        self._waiting: dict[Key, asyncio.Future[list[Knowledge]]] = {}
        self._draining = False

    def retrieve(self, state_text: str, kind: str) -> list[Knowledge]:
        return self.retrieve_many([state_text], kind)[0]

    def retrieve_many(self, state_texts: list[str], kind: str) -> list[list[Knowledge]]:
        """The pieces for each state, with one embedding call and one vector query for those not seen before."""
        with self._lock:
            new = [t for t in dict.fromkeys(state_texts) if (t, kind) not in self._memo]
        if new:
            vectors = self.embedder.embed(new)
            if self.mode == "vector":
                found = self.store.knowledge_search_many(vectors, kind, self.n_ret)
            else:
                hits = self.store.scope_search_many(vectors, kind, self.n_ret)
                ids = [list(dict.fromkeys(scope.knowledge_id for scope, _ in h)) for h in hits]
                by_id = self.store.pieces_by_id(list(dict.fromkeys(i for row in ids for i in row)))
                found = [[by_id[i] for i in row if i in by_id] for row in ids]
            with self._lock:
                self._memo.update({(t, kind): pieces for t, pieces in zip(new, found, strict=True)})
        with self._lock:
            return [self._memo[(t, kind)] for t in state_texts]

    async def aretrieve(self, state_text: str, kind: str) -> list[Knowledge]:
        """retrieve(), batched with the other requests of the moment (run in a worker thread)."""
        key = (state_text, kind)
        with self._lock:
            if key in self._memo:
                return self._memo[key]
        future = self._waiting.get(key)
        if future is None:
            future = self._waiting[key] = asyncio.get_running_loop().create_future()
            if not self._draining:
                self._draining = True
                asyncio.get_running_loop().create_task(self._drain())
        return await future

    async def _drain(self) -> None:
        try:
            await asyncio.sleep(0)  # the requests made in this turn of the loop join the first batch
            while self._waiting:
                batch, self._waiting = self._waiting, {}
                kinds = dict.fromkeys(kind for _, kind in batch)
                try:
                    for kind in kinds:
                        texts = [t for t, k in batch if k == kind]
                        await asyncio.to_thread(self.retrieve_many, texts, kind)
                except Exception as err:  # noqa: BLE001 - every waiting caller gets the error
                    for future in batch.values():
                        if not future.done():
                            future.set_exception(err)
                    continue
                with self._lock:
                    for key, future in batch.items():
                        if not future.done():
                            future.set_result(self._memo[key])
        finally:
            self._draining = False
