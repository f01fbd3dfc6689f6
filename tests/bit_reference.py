"""The bit-identity reference of the shipped configurations (issue 8).

``python tests/bit_reference.py`` records, for every shipped configuration and seeds 0 and 1,
the SHA-256 digests of each level's arrays (nodes, values, neighbours, Q, pseudogoal mask,
noted boundaries) and its counts (episodes, Q updates, aerodynamic evaluations, stop reason,
success), plus the run's summary figures, in ``tests/data/bit_reference.json``. The test
``tests/learn/test_bit_identity.py`` reruns them and compares bit for bit, so that a
restructuring of the package cannot change a result unnoticed.

The reference was recorded before the package was split into layers (commit b9f80a0).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

REFERENCE = Path(__file__).resolve().parent / "data" / "bit_reference.json"
CONFIGS = ("paper", "tuned", "three_params", "four_params", "pitching_moment")
SEEDS = (0, 1)


def digest(array: Any) -> str:
    """SHA-256 of an array's dtype, shape and bytes (C order)."""
    a = np.ascontiguousarray(array)
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.tobytes())
    return h.hexdigest()


def fingerprint(result: Any) -> dict[str, Any]:
    """The comparable record of one run (an ExperimentResult)."""
    levels = []
    for lev in result.levels:
        levels.append(
            {
                "level": lev.level,
                "region": digest(lev.region),
                "nodes": digest(lev.nodes),
                "values": digest(lev.values),
                "neighbors": digest(lev.neighbors),
                "q": digest(lev.q),
                "goal": digest(lev.goal),
                "noted": digest(lev.noted),
                "episodes": lev.episodes,
                "q_updates": lev.q_updates,
                "aero_evaluations": lev.aero_evaluations,
                "stop_reason": lev.stop_reason,
                "first_success_episode": lev.first_success_episode,
                "success": repr(lev.success),
                "policy_change": repr(lev.policy_change),
                "pauses": len(lev.history),
            }
        )
    return {
        "levels": levels,
        "end_to_end_success": repr(result.end_to_end_success),
        "end_to_end_last_level": repr(result.end_to_end_last_level),
        "total_nodes": result.total_nodes,
        "total_episodes": result.total_episodes,
        "aero_evaluations": result.aero_evaluations,
        "q_updates": result.q_updates,
    }


def run(name: str, seed: int) -> dict[str, Any]:
    """Run one shipped configuration and return its fingerprint."""
    import morphq
    from morphq.experiment.config import load_config

    return fingerprint(morphq.run_experiment(load_config(name), seed))


def main() -> None:
    out: dict[str, Any] = {}
    for name in CONFIGS:
        for seed in SEEDS:
            print(name, seed, file=sys.stderr, flush=True)
            out[f"{name}/{seed}"] = run(name, seed)
    REFERENCE.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
