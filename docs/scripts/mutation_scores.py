"""Mutation score per package from mutmut's results (docs/testing.md).

Run from the repository root after ``mutmut run`` (its configuration is in pyproject.toml):

    python docs/scripts/mutation_scores.py            # the table
    python docs/scripts/mutation_scores.py --survivors  # and each surviving mutant's name

A mutant is caught when a test fails on it, it crashes the test process, or its tests still run
past 300 s in a fresh process (an endless loop); it is missed when it survives or no test runs its
code. An *equivalent* mutant computes what the code does (``workers=`` changed in a KD-tree query,
``"utf-8"`` spelt ``"UTF-8"``): no test can catch it. Each one is named, with why, in
``docs/scripts/equivalent_mutants.tsv``. The score is caught / (caught + missed − equivalent), the
usual definition; mutants not yet checked are counted apart.

mutmut marks a mutant "suspicious" when pytest, run inside its forked worker, ends with a usage
error instead of a verdict (seen here for mutants that make a fixture raise; the same tests in a
fresh process fail as they should), and a test that hangs in a forked worker would look like a
timeout. ``--recheck`` runs each suspicious or timed-out mutant's tests again in a fresh process,
with the mutant switched on as mutmut does it, and records the verdict in ``mutants/recheck.json``
(a run over 300 s is a timeout). Until then a suspicious or timed-out mutant counts as missed.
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
CAUGHT = {"killed", "segfault", "timeout (rechecked)"}
MISSED = {"survived", "no tests", "suspicious", "timeout"}
UNJUDGED = {"suspicious", "timeout"}
MUTANTS = Path("mutants")
RECHECK = MUTANTS / "recheck.json"
RECHECKED = {"suspicious", "timeout"}
EQUIVALENT = Path(__file__).with_name("equivalent_mutants.tsv")


def equivalents() -> dict[str, str]:
    """mutant name -> why it computes what the code does, from ``equivalent_mutants.tsv``."""
    rows = (line.split("\t", 1) for line in EQUIVALENT.read_text().splitlines()
            if line.strip() and not line.startswith("#"))
    return {name.strip(): why.strip() for name, why in rows}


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
        out.update({k: v for k, v in json.loads(RECHECK.read_text()).items()
                    if out.get(k) in RECHECKED | {"survived"}})
    return out


def recheck(status: dict[str, str], workers: int, extra: list[str], survivors: tuple[str, ...],
            longest: float) -> None:
    """Run every suspicious or timed-out mutant's tests in a fresh pytest process; 1 (a test failed)
    is caught. A survivor of ``survivors`` (not named equivalent) passed its own tests in mutmut's
    run, so only the ``extra`` files run on it."""
    from concurrent.futures import ThreadPoolExecutor

    stats = json.loads((MUTANTS / "mutmut-stats.json").read_text())
    tests, seconds = stats["tests_by_mangled_function_name"], stats["duration_by_test"]
    verdicts = json.loads(RECHECK.read_text()) if RECHECK.exists() else {}

    def verdict(name: str) -> tuple[str, str]:
        selected = [] if status[name] == "survived" else sorted(
            t for t in tests.get(name.rsplit("__mutmut_", 1)[0], []) if seconds.get(t, 0) <= longest)
        selected += extra
        if not selected:
            return name, "no tests"
        try:
            done = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *selected],
                                  cwd=MUTANTS, capture_output=True, timeout=300,
                                  env={**os.environ, "MUTANT_UNDER_TEST": name})
        except subprocess.TimeoutExpired:
            return name, "timeout (rechecked)"
        return name, {0: "survived", 1: "killed"}.get(done.returncode, "suspicious")

    # Suspicious first, then survivors of the package asked for, then timeouts (their tests are slow).
    rank = {"suspicious": 0, "survived": 1, "timeout": 2}
    same = equivalents()
    todo = sorted((n for n, s in status.items() if n not in verdicts and (
        s in RECHECKED or (survivors and s == "survived" and n.startswith(survivors) and n not in same))),
        key=lambda n: (rank[status[n]], n))
    with ThreadPoolExecutor(workers) as pool:
        for name, found in pool.map(verdict, todo):
            verdicts[name] = found
            RECHECK.write_text(json.dumps(verdicts, indent=0))
            print(f"{found}\t{name}", file=sys.stderr)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--survivors", action="store_true", help="also list every missed mutant")
    parser.add_argument("--recheck", action="store_true", help="first rerun the suspicious and timed-out mutants' tests")
    parser.add_argument("--workers", type=int, default=2, help="pytest processes of --recheck at a time")
    parser.add_argument("--extra", action="append", default=[],
                        help="with --recheck, a test file to run beside each mutant's own tests (one written "
                             "after mutmut's run; copy it into mutants/tests first)")
    parser.add_argument("--survivors-of", action="append", default=[],
                        help="with --recheck, also rerun the survivors whose names start so (repeatable)")
    parser.add_argument("--longest", type=float, default=float("inf"),
                        help="with --recheck, leave out tests that took longer than this many seconds in "
                             "mutmut's clean run (a mutant only they would catch then counts as survived)")
    args = parser.parse_args()
    status = results()
    if args.recheck:
        recheck(status, args.workers, args.extra, tuple(args.survivors_of), args.longest)
        status = results()
    same = equivalents()
    stale = sorted(name for name in same if status.get(name) not in MISSED)
    if stale:
        print(f"{EQUIVALENT.name} names {len(stale)} mutants that are caught or gone, e.g. {stale[0]}",
              file=sys.stderr)
    print("| package | mutants | caught | equivalent | survived | no test | suspicious or timed out, "
          "not rechecked | not checked | score |")
    print("|---|---|---|---|---|---|---|---|---|")
    for package in PACKAGES:
        mine = {name: s for name, s in status.items() if name.startswith(package + ".")}
        counts = collections.Counter(s for name, s in mine.items() if name not in same or s not in MISSED)
        equivalent = sum(1 for name, s in mine.items() if name in same and s in MISSED)
        caught = sum(counts[s] for s in CAUGHT)
        missed = sum(counts[s] for s in MISSED)
        score = f"{100 * caught / (caught + missed):.1f} %" if caught + missed else "-"
        unjudged = sum(counts[s] for s in UNJUDGED)
        print(f"| `{package}` | {len(mine)} | {caught} | {equivalent} | {counts['survived']} | "
              f"{counts['no tests']} | {unjudged} | {counts['not checked']} | {score} |")
    if args.survivors:
        for name, s in sorted(status.items()):
            if s in MISSED and name not in same:
                print(f"{s}\t{name}")


if __name__ == "__main__":
    main()
