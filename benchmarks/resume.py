"""Resume after a SIGKILL half way through a rollout batch (tictactoe, tiny preset, one batch of 8).

Prints: calls the re-run sent / calls that had not completed at the kill (target 1.0), records duplicated in
the dataset and LanceDB (target 0), and whether both equal an uninterrupted run's.
Run: python benchmarks/resume.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from helpers import resume_scenario  # noqa: E402


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="uri-resume-") as tmp:
        r = resume_scenario(Path(tmp))
    ratio = r["rerun_calls"] / max(1, r["not_completed"])
    print(f"batch calls (uninterrupted run): {r['ref_calls']:.0f}")
    print(f"completed before the kill:       {r['done_at_kill']} ({r['done_at_kill'] / r['ref_responses']:.0%})")
    print(f"not completed at the kill:       {r['not_completed']}")
    print(f"calls sent by the re-run:        {r['rerun_calls']:.0f}  (LLM cache hits {r['rerun_cache_hits']:.0f})")
    print(f"re-run calls / not completed:    {ratio:.3f}  (target 1.0)")
    print(f"Prefect cache hits (tasks):      {len(r['cached_tasks'])}: {', '.join(r['cached_tasks'])}")
    print(f"records duplicated:              {r['duplicated_records']} dataset, "
          f"{sum(r['lancedb_duplicates'].values())} LanceDB  (target 0)")
    print(f"dataset equals uninterrupted:    {r['same_dataset']}")
    print(f"LanceDB equals uninterrupted:    {r['same_lancedb']}")


if __name__ == "__main__":
    main()
