"""Embeddings from any litellm embedding model (the local model lives in uri_core.embed)."""

from __future__ import annotations

import litellm
import numpy as np


def remote_embed(model: str, texts: list[str], api_base: str | None = None, timeout: float = 60.0) -> np.ndarray:
    kwargs = {"api_base": api_base} if api_base else {}
    response = litellm.embedding(model=model, input=texts, timeout=timeout, **kwargs)
    return np.asarray([item["embedding"] for item in response.data], dtype=np.float32)
