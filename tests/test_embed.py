"""Embeddings: the packaged local model offline, normalised, batched and cached in the workspace."""

from __future__ import annotations

import numpy as np
import pytest

from uri_core.embed import Embedder
from uri_core.llm.cache import ResponseCache


@pytest.mark.slow
def test_local_model_vectors_are_normalised_meaningful_and_cached(tmp_path, monkeypatch):
    cache = ResponseCache(tmp_path / "c.sqlite")
    emb = Embedder(cache=cache, batch_size=2)
    texts = ["take the centre square", "occupy the middle cell", "the reward for a draw is zero",
             "take the centre square"]
    v = emb.embed(texts)
    assert v.shape == (4, 384) and v.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-5)
    assert v[0] @ v[1] > v[0] @ v[2] and np.array_equal(v[0], v[3])

    computed: list[list[str]] = []
    original = Embedder._compute
    monkeypatch.setattr(Embedder, "_compute", lambda self, t: computed.append(t) or original(self, t))
    again = Embedder(cache=ResponseCache(tmp_path / "c.sqlite")).embed(texts + ["a new text"])
    assert computed == [["a new text"]]  # everything else came from the cache
    np.testing.assert_allclose(again[:4], v, atol=1e-6)


def test_unknown_local_model_is_named():
    with pytest.raises(ValueError, match="local/bert"):
        Embedder("local/bert")


def test_no_texts_gives_an_empty_array():
    assert Embedder().embed([]).shape[0] == 0
