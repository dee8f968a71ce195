"""``scarp cd``, ``emd``, ``metrics`` and ``info``: distances between files, and the installation."""

from __future__ import annotations

import json
from typing import Annotated, Optional

import typer

from scarp.errors import ScarpError
from scarp_cli.app import (
    EXIT_BAD_INPUT,
    EXIT_PARTIAL,
    FormatOpt,
    JsonOpt,
    SampleOpt,
    SeedOpt,
    WorkersOpt,
    app,
    handle_errors,
    number,
    say,
    stderr_console,
)


@app.command("cd")
@handle_errors
def cd_command(
    a: Annotated[str, typer.Argument(help="First cloud or mesh (X), or '-' for stdin.")],
    b: Annotated[str, typer.Argument(help="Second cloud or mesh (Y).")],
    l1: Annotated[bool, typer.Option("--l1", help="CD-L1 = (mean nn(x,Y) + mean nn(y,X)) / 2 instead of CD-L2.")] = False,
    one_sided: Annotated[bool, typer.Option("--one-sided", help="Only the X->Y term: mean nn(x,Y)^p.")] = False,
    scale: Annotated[float, typer.Option("--scale", help="Multiply the result, e.g. 1000 for the tables' CDx10^3.")] = 1.0,
    json_out: JsonOpt = False,
    format: FormatOpt = None,
    sample: SampleOpt = None,
    seed: SeedOpt = 0,
    workers: WorkersOpt = -1,
) -> None:
    """Chamfer distance between A and B (default CD-L2 = mean nn(x,Y)^2 + mean nn(y,X)^2).

    The number is the last line of stdout; its definition goes to stderr.
    """
    from scarp.metrics.files import chamfer_files

    result = chamfer_files(a=a, b=b, l1=l1, one_sided=one_sided, scale=scale, format=format, sample=sample,
                           seed=seed, workers=workers)
    if json_out:
        print(json.dumps(result))
    else:
        say(result["definition"])
        print(number(result["cd"]))


@app.command("emd")
@handle_errors
def emd_command(
    a: Annotated[str, typer.Argument(help="First cloud or mesh (X), or '-' for stdin.")],
    b: Annotated[str, typer.Argument(help="Second cloud or mesh (Y), with as many points as A.")],
    approx: Annotated[bool, typer.Option("--approx", help="Bound EMD by bisection for large clouds; prints the bounds.")] = False,
    json_out: JsonOpt = False,
    format: FormatOpt = None,
    sample: SampleOpt = None,
    seed: SeedOpt = 0,
) -> None:
    """Earth Mover's distance: min over bijections of mean ||x - phi(x)||, exact by assignment.

    A and B must hold the same number of points. Exact up to 16384 points;
    --approx gives an upper bound with a proven lower bound beside it.
    """
    from scarp.metrics.files import emd_files

    result = emd_files(a=a, b=b, approximate=approx, format=format, sample=sample, seed=seed)
    if json_out:
        print(json.dumps(result))
    else:
        say(result["definition"])
        if not result["exact"]:
            say(f"approximate: the exact EMD lies in [{result['lower']:.6g}, {result['upper']:.6g}]")
        print(number(result["emd"]))


@app.command("metrics")
@handle_errors
def metrics_command(
    a: Annotated[str, typer.Argument(help="First cloud (prediction X), or a folder with --pairs.")],
    b: Annotated[str, typer.Argument(help="Second cloud (reference Y), or a folder with --pairs.")],
    pairs: Annotated[bool, typer.Option("--pairs", help="A and B are folders: match files by relative path.")] = False,
    out: Annotated[Optional[str], typer.Option("--out", help="With --pairs, also write the rows to a .csv or .jsonl file.")] = None,
    threshold: Annotated[float, typer.Option("--threshold", help="F-score distance tau.")] = 0.01,
    alpha: Annotated[float, typer.Option("--alpha", help="DCD temperature alpha.")] = 1000.0,
    n_lambda: Annotated[float, typer.Option("--n-lambda", help="DCD count exponent n_lambda.")] = 1.0,
    emd: Annotated[str, typer.Option("--emd", help="EMD mode: auto (exact up to 16384 points), exact, approx, skip.")] = "auto",
    json_out: JsonOpt = False,
    format: FormatOpt = None,
    sample: SampleOpt = None,
    seed: SeedOpt = 0,
    workers: WorkersOpt = -1,
) -> None:
    """All metrics: cd_l2 cd_l1 dcd emd fscore hausdorff (see docs/metrics.md).

    EMD needs equal sizes; otherwise it is null, with a warning.
    """
    from scarp.metrics import files

    options = dict(alpha=alpha, n_lambda=n_lambda, threshold=threshold, emd=emd, sample=sample, seed=seed,
                   workers=workers)
    if not pairs:
        if out is not None:
            raise ScarpError("--out writes the rows of --pairs; for one pair redirect --json instead")
        row = files.metrics_files(a=a, b=b, format=format, **options)
        if row["emd"] is None and emd != "skip":
            say("scarp: warning: the clouds differ in size, so EMD is null")
        if json_out:
            print(json.dumps({k: row[k] for k in files.METRIC_KEYS}))
        else:
            for key in files.METRIC_KEYS:
                print(f"{key:<10} {number(row[key])}")
        return
    raise typer.Exit(_metrics_pairs(files, a, b, out=out, json_out=json_out, options=options))


def _metrics_pairs(files, dir_a: str, dir_b: str, *, out: str | None, json_out: bool, options: dict) -> int:
    from rich.progress import Progress

    from scarp.io.tables import TABLE_FORMATS, write_table

    if out is not None and not out.lower().endswith(tuple("." + k for k in TABLE_FORMATS)):
        raise ScarpError(f"{out}: --out must end in .csv or .jsonl")
    pairing = files.match_folders(dir_a, dir_b)
    for key in pairing.only_a:
        say(f"scarp: warning: {key} is only in {dir_a}")
    for key in pairing.only_b:
        say(f"scarp: warning: {key} is only in {dir_b}")
    if not pairing.pairs:
        raise ScarpError(f"no files of {dir_a} and {dir_b} share a relative path")
    keys = ("pair", *files.METRIC_KEYS)
    if not json_out:
        print("\t".join(keys))
    rows = []
    with Progress(transient=True, console=stderr_console()) as progress:
        task = progress.add_task("metrics", total=len(pairing.pairs))
        for row in files.pair_rows(pairing, **options):
            rows.append(row)
            if row["error"]:
                progress.console.print(f"scarp: error: {row['error']}", markup=False, highlight=False)
            _print_row(row, keys, json_out)
            progress.advance(task)
    failed = sum(1 for row in rows if row["error"])
    if failed == len(rows):
        say(f"scarp: error: all {failed} pairs failed; nothing written")
        return EXIT_BAD_INPUT
    mean = files.mean_row(rows)
    _print_row(mean, keys, json_out)
    if out is not None:
        write_table(out, rows + [mean])
    if failed or pairing.only_a or pairing.only_b:
        say(f"scarp: {failed} of {len(rows)} pairs failed, {len(pairing.only_a) + len(pairing.only_b)} "
             "files had no partner")
        return EXIT_PARTIAL
    return 0


def _print_row(row: dict, keys: tuple[str, ...], json_out: bool) -> None:
    if json_out:
        print(json.dumps(row), flush=True)
    else:
        print("\t".join([row["pair"]] + [number(row[k]) for k in keys[1:]]), flush=True)


@app.command("info")
@handle_errors
def info_command(json_out: JsonOpt = False) -> None:
    """Versions, readable formats and threads of this installation."""
    from scarp.info import system_info

    info = system_info()
    if json_out:
        print(json.dumps(info))
        return
    print(f"scarp {info['scarp']} on Python {info['python']}")
    for name, version in info["packages"].items():
        print(f"  {name:<12} {version or 'not installed'}")
    print(f"threads: {info['threads']} usable of {info['cpus']} CPUs")
    print("formats:")
    for name, entry in info["formats"].items():
        print(f"  {name:<5} {'read/write' if entry['write'] else 'read'}  {entry['description']}")
