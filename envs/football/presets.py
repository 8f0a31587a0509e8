"""Football's presets (`uri run football --preset demo` uses "demo" here in place of the core's demo)."""

from __future__ import annotations

from typing import Any

# Football's matches are long (3000 steps, ~17 s each) and every rehearsal step costs ~5 LLM calls.
_FOOTBALL_EVAL = {"override": True}  # appendix B.3's low-level control, on as in the paper
# At GRF's pace a player changes zone about once in ten steps, and a carrier needs some 80 steps from the centre
# spot to the box: 30 imagined steps see the ball carried two or three zones, or a pass and what follows it
HORIZON = 30
PRESETS: dict[str, dict[str, Any]] = {
    # The paper's 75,000 transitions (its 7,500 trajectories x horizon 10) as 2,500 trajectories x horizon 30:
    # imagination moves at GRF's pace (sim_info's pace), so 30 steps span 30 GRF steps (docs/football.md). Its
    # ensemble (20 x 50 epochs) and CIQL (alpha 60, 20,000 steps), on both cores (torch_threads 2 halves the
    # ensemble's 40 minutes). n_ret 40 for the demo's reason. The evaluation is cut to fit the hour: 4
    # checkpoints x 6 matches at the paper's three levels, no LLM behaviour matches.
    "paper": {"rehearse": {"trajectories": 2500, "horizon": HORIZON, "n_ret": 40},
              "introspect": {"torch_threads": 2, "checkpoint_interval": 5000},
              "evaluate": {"games": 6, "behaviour_games": 0,
                           "opponents": ["paper-easy", "paper-medium", "paper-hard"], "env": _FOOTBALL_EVAL}},
    "demo": {
        # 400 trajectories x horizon 30 (12,000 transitions, as many as 1,200 x 10 before imagination moved at
        # GRF's pace): rehearsal is most of the demo's time. n_ret 40 retrieves every
        # piece the shipped book gives (30 policy): the embedding of a football state text is dominated by its
        # 22 player lines (two states' texts have cosine 0.98 on average), so the top 15 were the same 15 pieces
        # for every state and "go to the ball" was never among them; the pieces' own conditions decide instead
        "rehearse": {"trajectories": 400, "horizon": HORIZON, "batch_size": 100, "n_ret": 40},
        "introspect": {"n_ens": 5, "ens_epochs": 30, "steps": 2000, "checkpoint_interval": 500, "lr": 3e-4,
                       "alpha": 5.0},
        # short matches and no LLM behaviour games (each of their steps costs two LLM calls): the full
        # 40-match table is benchmarks/football_eval.py's
        "evaluate": {"games": 2, "best_k": 2, "behaviour_games": 0, "env": {**_FOOTBALL_EVAL, "max_steps": 300}},
    },
    "tiny": {
        "understand": {"max_segments": 12, "max_rounds": 2},
        "rehearse": {"trajectories": 8, "batch_size": 4, "n_ret": 5},
        "introspect": {"n_ens": 2, "ens_epochs": 3, "steps": 200, "checkpoint_interval": 100, "hidden": 32,
                       "ens_hidden": 32},
        "evaluate": {"games": 1, "env": {**_FOOTBALL_EVAL, "max_steps": 100}},
    },
}
