"""Judge a tuned candidate against the shipped design by the issue-11 shipping rule, set by set.

    python benchmarks/judge_rule.py build/comfort/targets-X.json --shipped hinf-ca \
        --candidate "hinf-ca (tune-X)" [--pitch-slack 0.005]

Reads the JSON of one ``benchmarks/comfort_targets.py`` run that evaluated both columns, and prints one row per
case set with the five clauses the pre-registered rules name (benchmarks/results/hinf-modal-blend-tuned.md):

1. the W_k vertical + W_e roll pairs at or below the best baseline are not fewer;
2. the worst W_k / W_e roll ratio is not higher;
3. the worst W_e pitch ratio is at most ``--pitch-slack`` above the shipped one;
4. no bump-stop contact in a sample (by scenario name) that the shipped design does not have;
5. FMVSS 126 passed (a set without a handling manoeuvre passes).

Exit code 0 when every clause holds on every set, 1 otherwise.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def contacts(check: dict) -> set[str]:
    """Scenario (sample) names of one column's bump-stop contacts (``comfort_targets.check``'s ``hard``)."""
    return {h.split(":")[0] for h in check.get("hard", []) if ": bump stop" in h}


def judge_set(shipped: dict, candidate: dict, pitch_slack: float = 0.005) -> dict:
    """The five clauses of one case set: ``{"wins", "worst", "pitch", "contacts", "fmvss"}`` -> passed, plus
    ``"new_contacts"`` (sorted names) and ``"pass"`` (all five)."""
    new = sorted(contacts(candidate) - contacts(shipped))
    clauses = {
        "wins": candidate["T1_wins"] >= shipped["T1_wins"],
        "worst": candidate["T1_worst"] <= shipped["T1_worst"],
        "pitch": candidate["T3_worst_pitch"] <= shipped["T3_worst_pitch"] + pitch_slack,
        "contacts": not new,
        "fmvss": candidate.get("T5_fmvss126_pass") is not False,
    }
    return {**clauses, "new_contacts": new, "pass": all(clauses.values())}


def judge(targets: dict, shipped: str, candidate: str, pitch_slack: float = 0.005) -> dict[str, dict]:
    """:func:`judge_set` of every case set in a ``comfort_targets.py`` JSON (``{"sets": {set: {label: check}}}``)."""
    out = {}
    for name, columns in targets["sets"].items():
        for label in (shipped, candidate):
            if label not in columns:
                raise KeyError(f"set {name}: no column {label!r} (columns: {', '.join(columns)})")
        out[name] = judge_set(columns[shipped], columns[candidate], pitch_slack)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("targets", help="the JSON of one comfort_targets.py run with both columns")
    ap.add_argument("--shipped", required=True, help="the shipped design's column label (e.g. hinf-ca)")
    ap.add_argument("--candidate", required=True, help="the candidate's column label")
    ap.add_argument("--pitch-slack", type=float, default=0.005)
    args = ap.parse_args(argv)
    try:
        targets = json.loads(Path(args.targets).read_text(encoding="utf-8"))
        verdicts = judge(targets, args.shipped, args.candidate, args.pitch_slack)
    except (OSError, ValueError, KeyError) as exc:
        print(f"judge_rule: error: {args.targets}: {exc}", file=sys.stderr)
        return 2
    print("| set | wins (shipped → candidate) | worst ratio | worst W_e pitch | new bump-stop contact | clauses |")
    print("|---|---|---|---|---|---|")
    for name, v in verdicts.items():
        s, c = targets["sets"][name][args.shipped], targets["sets"][name][args.candidate]
        failed = [k for k in ("wins", "worst", "pitch", "contacts", "fmvss") if not v[k]]
        print(f"| {name} | {s['T1_wins']}/{s['T1_pairs']} → {c['T1_wins']}/{c['T1_pairs']} | "
              f"{s['T1_worst']:.3f} → {c['T1_worst']:.3f} | {s['T3_worst_pitch']:.3f} → {c['T3_worst_pitch']:.3f} | "
              f"{', '.join(v['new_contacts']) or 'none'} | {'pass' if v['pass'] else 'fail: ' + ', '.join(failed)} |")
    every = all(v["pass"] for v in verdicts.values())
    print(f"\n{'every clause holds on every set' if every else 'the rule fails'} "
          f"({sum(v['pass'] for v in verdicts.values())}/{len(verdicts)} sets pass)")
    return 0 if every else 1


if __name__ == "__main__":
    sys.exit(main())
