"""Successes of two `generate` runs on the same states, rule by rule:
    python pair.py RUN_A RUN_B
prints, for each success rule, A's and B's successes over the states both
judged, how many states B gained and lost against A, and how many of each
run's episodes ended before their last frame (a refused pose, a diverging
simulation)."""

import json
import sys
from pathlib import Path


def verdicts(run):
    """Each state's verdict under every rule, {state: {rule: bool}} (empty
    for an episode that ended early), and the count that ended early."""
    out, ended_early = {}, 0
    for path in sorted((run / "episodes").glob("state_*/episode.json")):
        episode = json.loads(path.read_text())
        outcome = episode["outcome"]
        ended_early += outcome.get("kind") == "failed"
        out[episode["state"]] = outcome.get("success_by_rule", {})
    return out, ended_early


def main():
    a, b = Path(sys.argv[1]), Path(sys.argv[2])
    (va, early_a), (vb, early_b) = verdicts(a), verdicts(b)
    both = sorted(set(va) & set(vb))
    rules = sorted({rule for state in both for rule in va[state]})
    for rule in rules:
        sa = [va[s].get(rule, False) for s in both]
        sb = [vb[s].get(rule, False) for s in both]
        gained = sum(not x and y for x, y in zip(sa, sb))
        lost = sum(x and not y for x, y in zip(sa, sb))
        print(
            f"{a.parent.name}/{a.name} -> {b.parent.name}/{b.name}, rule {rule}: "
            f"{sum(sa)} -> {sum(sb)} of {len(both)} (gained {gained}, lost {lost})"
        )
    print(f"  ended early: {early_a} -> {early_b}")


if __name__ == "__main__":
    main()
