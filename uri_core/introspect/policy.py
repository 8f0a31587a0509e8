"""The learned Q network as a plain torch module: loading and acting need no d3rlpy.

A saved policy is one `torch.save` file holding the layer sizes, the weights and a JSON-like `meta`
dict; `load_policy` reads it with `weights_only=True`, so loading never runs pickled code.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

FORMAT = "uri-policy/1"


def _mlp(obs_dim: int, hidden: list[int], n_actions: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    sizes = [obs_dim, *hidden]
    for fin, fout in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Linear(fin, fout), nn.ReLU()]
    layers.append(nn.Linear(sizes[-1], n_actions))
    return nn.Sequential(*layers)


class PolicyNet(nn.Module):
    """Q(s, .) of d3rlpy's discrete mean Q function (ReLU MLP encoder + linear head), averaged over critics."""

    def __init__(self, obs_dim: int, n_actions: int, hidden: list[int], n_critics: int = 1,
                 meta: dict[str, Any] | None = None):
        super().__init__()
        if obs_dim < 1 or n_actions < 1 or n_critics < 1 or any(h < 1 for h in hidden):
            raise ValueError(f"bad PolicyNet sizes: obs_dim={obs_dim}, n_actions={n_actions}, hidden={hidden}, "
                             f"n_critics={n_critics}")
        self.obs_dim, self.n_actions, self.hidden, self.n_critics = obs_dim, n_actions, list(hidden), n_critics
        self.meta: dict[str, Any] = dict(meta or {})
        self.critics = nn.ModuleList(_mlp(obs_dim, self.hidden, n_actions) for _ in range(n_critics))
        self.eval()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        q = self.critics[0](x)
        for critic in self.critics[1:]:
            q = q + critic(x)
        return q / self.n_critics

    @torch.no_grad()
    def q_values(self, vecs: np.ndarray) -> np.ndarray:
        x = torch.as_tensor(np.asarray(vecs, dtype=np.float32))
        return self(x).numpy()

    def action_probs(self, state_vec: np.ndarray, legal: list[int]) -> np.ndarray:
        """Greedy one-hot over the legal actions only (illegal ones masked); ties go to the lowest index."""
        vec = np.asarray(state_vec, dtype=np.float32)
        if vec.shape != (self.obs_dim,):
            raise ValueError(f"state_vec has shape {vec.shape}, expected ({self.obs_dim},)")
        legal_idx = self._check_legal(legal)
        with torch.no_grad():
            q = self(torch.from_numpy(vec).unsqueeze(0))[0].numpy()
        best = legal_idx[int(np.argmax(q[legal_idx]))]
        probs = np.zeros(self.n_actions, dtype=np.float32)
        probs[best] = 1.0
        return probs

    def act_batch(self, vecs: np.ndarray, masks: np.ndarray) -> np.ndarray:
        """Greedy legal action of each row: vecs (B, obs_dim), masks (B, n_actions) true where legal -> (B,)."""
        x = np.asarray(vecs, dtype=np.float32)
        m = np.asarray(masks, dtype=bool)
        if x.ndim != 2 or x.shape[1] != self.obs_dim:
            raise ValueError(f"vecs has shape {x.shape}, expected (B, {self.obs_dim})")
        if m.shape != (x.shape[0], self.n_actions):
            raise ValueError(f"masks has shape {m.shape}, expected ({x.shape[0]}, {self.n_actions})")
        empty = np.flatnonzero(~m.any(axis=1))
        if empty.size:
            raise ValueError(f"rows with no legal action: {empty[:10].tolist()}")
        with torch.no_grad():
            q = self(torch.from_numpy(x))
            q = q.masked_fill(~torch.from_numpy(m), float("-inf"))
            return q.argmax(dim=1).numpy()

    def _check_legal(self, legal: list[int]) -> np.ndarray:
        idx = np.asarray(list(legal), dtype=np.int64)
        if idx.size == 0:
            raise ValueError("legal is empty: no action to choose from")
        bad = idx[(idx < 0) | (idx >= self.n_actions)]
        if bad.size:
            raise ValueError(f"legal actions {bad.tolist()} are outside 0..{self.n_actions - 1}")
        return idx


def _from_d3rlpy(q_funcs: nn.ModuleList) -> tuple[list[nn.Sequential], list[int], int, int]:
    """The plain MLPs inside d3rlpy's DiscreteMeanQFunction ensemble (VectorEncoder layers, then `_fc`)."""
    mlps, hidden = [], None
    for q in q_funcs:
        encoder, fc = getattr(q, "_encoder", None), getattr(q, "_fc", None)
        layers = getattr(encoder, "_layers", None)
        if not isinstance(layers, nn.Sequential) or not isinstance(fc, nn.Linear):
            raise TypeError(f"unsupported Q function {type(q).__name__}: expected d3rlpy's DiscreteMeanQFunction "
                            "with a VectorEncoder")
        if any(not isinstance(layer, nn.Linear | nn.ReLU) for layer in layers):
            raise TypeError("only VectorEncoder layers of Linear and ReLU can be exported; got "
                            f"{[type(layer).__name__ for layer in layers]}")
        linears = [layer for layer in layers if isinstance(layer, nn.Linear)]
        hidden = [layer.out_features for layer in linears]
        mlps.append(nn.Sequential(*layers, fc))
    if not mlps or hidden is None:
        raise ValueError("the Q function ensemble is empty")
    obs_dim = mlps[0][0].in_features
    return mlps, hidden, obs_dim, mlps[0][-1].out_features


def to_policy_net(q_module_or_algo: Any, meta: dict[str, Any] | None = None) -> PolicyNet:
    """A PolicyNet copied from a d3rlpy Q-learning algorithm, its q_function ModuleList, or a PolicyNet."""
    if isinstance(q_module_or_algo, PolicyNet):
        net = q_module_or_algo
        out = PolicyNet(net.obs_dim, net.n_actions, net.hidden, net.n_critics, {**net.meta, **(meta or {})})
        out.load_state_dict(net.state_dict())
        return out
    q_funcs = q_module_or_algo
    impl = getattr(q_module_or_algo, "impl", None)
    if impl is not None:
        q_funcs = impl.q_function
    elif hasattr(q_module_or_algo, "impl"):
        raise ValueError("the d3rlpy algorithm has no model yet: train or build it before saving")
    if not isinstance(q_funcs, nn.ModuleList):
        raise TypeError(f"cannot make a policy from {type(q_module_or_algo).__name__}")
    mlps, hidden, obs_dim, n_actions = _from_d3rlpy(q_funcs)
    net = PolicyNet(obs_dim, n_actions, hidden, len(mlps), meta)
    for target, source in zip(net.critics, mlps, strict=True):
        target.load_state_dict({k: v.detach().cpu() for k, v in source.state_dict().items()})
    return net


def save_policy(q_module_or_algo: Any, path: Path, meta: dict[str, Any]) -> None:
    """Write the Q network as a plain torch file; `meta` must be JSON-serialisable."""
    try:
        json.dumps(meta)
    except TypeError as exc:
        raise ValueError(f"policy meta must be JSON-serialisable: {exc}") from exc
    net = to_policy_net(q_module_or_algo, meta)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = {"format": FORMAT, "obs_dim": net.obs_dim, "n_actions": net.n_actions, "hidden": net.hidden,
            "n_critics": net.n_critics, "meta_json": json.dumps(net.meta), "state_dict": net.state_dict()}
    tmp = path.with_name(path.name + ".tmp")
    torch.save(blob, tmp)
    os.replace(tmp, path)


def load_policy(path: Path) -> PolicyNet:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no policy file at {path}")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ValueError(f"{path} is not a readable policy file: {exc}") from exc
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise ValueError(f"{path} is not a {FORMAT} file")
    net = PolicyNet(int(blob["obs_dim"]), int(blob["n_actions"]), [int(h) for h in blob["hidden"]],
                    int(blob["n_critics"]), json.loads(blob["meta_json"]))
    net.load_state_dict(blob["state_dict"])
    net.eval()
    return net
