"""R_scope(state, kind): the pieces whose scopes are nearest to the state; or plain vector retrieval."""

from __future__ import annotations

import threading

from uri_core.embed import Embedder
from uri_core.schemas import Knowledge
from uri_core.store import Store


class Retriever:
    def __init__(self, store: Store, embedder: Embedder, mode: str = "scope", n_ret: int = 15) -> None:
        if mode not in ("scope", "vector"):
            raise ValueError(f"unknown retrieval mode {mode!r}; use 'scope' or 'vector'")
        self.store, self.embedder, self.mode, self.n_ret = store, embedder, mode, n_ret
        self._memo: dict[tuple[str, str], list[Knowledge]] = {}
        self._lock = threading.Lock()

    def retrieve(self, state_text: str, kind: str) -> list[Knowledge]:
        key = (state_text, kind)
        with self._lock:
            if key in self._memo:
                return self._memo[key]
        vector = self.embedder.embed([state_text])[0]
        if self.mode == "vector":
            pieces = self.store.knowledge_search(vector, kind, self.n_ret)
        else:
            hits = self.store.scope_search(vector, kind, self.n_ret)
            ids = list(dict.fromkeys(scope.knowledge_id for scope, _ in hits))
            by_id = self.store.pieces_by_id(ids)
            pieces = [by_id[i] for i in ids if i in by_id]
        with self._lock:
            self._memo[key] = pieces
        return pieces
