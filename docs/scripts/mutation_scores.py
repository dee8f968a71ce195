"""Mutation score per package from mutmut's results (docs/testing.md).

Run from the repository root after ``mutmut run`` (its configuration is in pyproject.toml):

    python docs/scripts/mutation_scores.py            # the table
    python docs/scripts/mutation_scores.py --survivors  # and each surviving mutant's name

A mutant is caught when a test fails on it, it times out (an endless loop) or it crashes the test
process; it is missed when it survives or no test runs its code. The score is caught / (caught +
missed); mutants not yet checked are counted apart.

mutmut marks a mutant "suspicious" when pytest, run inside its forked worker, ends with a usage
error instead of a verdict (seen here for mutants that make a fixture raise; the same tests in a
fresh process fail as they should). ``--recheck`` runs each suspicious mutant's tests again in a
fresh process, with the mutant switched on as mutmut does it, and records the verdict in
``mutants/recheck.json``; until then, a suspicious mutant counts as missed.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
from pathlib import Path

PACKAGES = ("scarp.metrics", "scarp.io", "scarp.geometry")
CAUGHT = {"killed", "timeout", "segfault"}
MISSED = {"survived", "no tests", "suspicious"}
MUTANTS = Path("mutants")
RECHECK = MUTANTS / "recheck.json"


def results() -> dict[str, str]:
    """mutant name -> status, from ``mutmut results --all true``."""
    done = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], capture_output=True,
                          text=True, check=True)
    out = {}
    for line in done.stdout.splitlines():
        name, _, status = line.strip().rpartition(": ")
        if name:
            out[name] = status
    if RECHECK.exists():
        out.update({k: v for k, v in json.loads(RECHECK.read_text()).items() if out.get(k) == "suspicious"})
    return out


def recheck(status: dict[str, str], workers: int) -> None:
    """Run every suspicious mutant's tests in a fresh pytest process; 1 (a test failed) is caught."""
    from concurrent.futures import ThreadPoolExecutor

    tests = json.loads((MUTANTS / "mutmut-stats.json").read_text())["tests_by_mangled_function_name"]
    verdicts = json.loads(RECHECK.read_text()) if RECHECK.exists() else {}

    def verdict(name: str) -> tuple[str, str]:
        selected = sorted(tests.get(name.rsplit("__mutmut_", 1)[0], []))
        if not selected:
            return name, "no tests"
        done = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *selected],
                              cwd=MUTANTS, capture_output=True, env={**os.environ, "MUTANT_UNDER_TEST": name})
        return name, {0: "survived", 1: "killed"}.get(done.returncode, "suspicious")

    todo = sorted(n for n, s in status.items() if s == "suspicious" and n not in verdicts)
    with ThreadPoolExecutor(workers) as pool:
        for name, found in pool.map(verdict, todo):
            verdicts[name] = found
            RECHECK.write_text(json.dumps(verdicts, indent=0))
            print(f"{found}\t{name}", file=sys.stderr)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--survivors", action="store_true", help="also list every missed mutant")
    parser.add_argument("--recheck", action="store_true", help="first rerun the suspicious mutants' tests")
    parser.add_argument("--workers", type=int, default=2, help="pytest processes of --recheck at a time")
    args = parser.parse_args()
    status = results()
    if args.recheck:
        recheck(status, args.workers)
        status = results()
    print("| package | mutants | caught | survived | no test | suspicious | not checked | score |")
    print("|---|---|---|---|---|---|---|---|")
    for package in PACKAGES:
        counts = collections.Counter(s for name, s in status.items() if name.startswith(package + "."))
        caught = sum(counts[s] for s in CAUGHT)
        missed = sum(counts[s] for s in MISSED)
        score = f"{100 * caught / (caught + missed):.1f} %" if caught + missed else "-"
        print(f"| `{package}` | {sum(counts.values())} | {caught} | {counts['survived']} | {counts['no tests']} | "
              f"{counts['suspicious']} | {counts['not checked']} | {score} |")
    if args.survivors:
        for name, s in sorted(status.items()):
            if s in MISSED:
                print(f"{s}\t{name}")


if __name__ == "__main__":
    main()
