"""``scape-report``: result tables (markdown) and plots from run directories.

    scape-report RUN_OR_FOLDER... --out DIR [--into FILE.md [--name NAME]] [--no-plots]
                 [--threshold 0.9]
    scape-report RUN_OR_FOLDER... --transfer --out DIR [--into docs/transfer.md]

Each argument is a run directory or a folder searched for them (e.g. a sweep's ``runs/``). Runs
are grouped by env; for each env the report writes ``table.md`` (``scape.report.tables`` lists the
columns) and the figures of ``scape-plot`` (success, exploration, force, stiffness, Q) into
``DIR`` (one env) or ``DIR/<env>/`` (several). ``--into FILE.md`` also replaces the table between
the lines ``<!-- scape-report: NAME -->`` and ``<!-- /scape-report: NAME -->`` of that file
(NAME: ``--name``, default the env), so a results page carries generated tables only.
``--transfer`` writes ``DIR/transfer.md`` instead, one table over the runs that hold a
``scape-transfer --json`` result (``scape.report.transfer``; default NAME ``transfer``).
"""
from __future__ import annotations

import sys
from pathlib import Path

from scape.cli import arguments
from scape.cli.signals import command, write_atomic


class ReportError(Exception):
    pass


def replace_section(document: str, name: str, text: str) -> str:
    """``document`` with the text between NAME's markers replaced by ``text``."""
    from scape.input_files import marker_lines

    begin, end = marker_lines(name)
    if document.count(begin) != 1 or document.count(end) != 1:
        raise ReportError(f"needs exactly one line '{begin}' and one '{end}'")
    head, rest = document.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{text}{end}{tail}"


def _read_page(into: Path, names: list[str]) -> str:
    """The --into page, refused (before anything is written) unless it has each name's markers."""
    from scape.input_files import InputFileError, read_marked_page

    try:
        return read_marked_page(into, names)
    except InputFileError as error:
        raise ReportError(str(error)) from None


def markdown_page(text: str) -> Path:
    """--into: an existing page this command may edit (between its markers only)."""
    path = arguments.input_file(text)
    return arguments.output_file(str(path))


markdown_page.bad = arguments.input_file.bad     # type: ignore[attr-defined]


def transfer_report(paths: list[Path], out: Path, into: Path | None = None,
                    name: str | None = None) -> list[Path]:
    """``transfer.md`` (and the ``--into`` section, default name ``transfer``) from the runs'
    ``scape-transfer --json`` files (``scape.report.transfer``)."""
    from scape.report.transfer import transfer_table
    from scape.run_dir import RunDirError, find_runs

    try:
        text = transfer_table(find_runs(paths))
    except RunDirError as error:
        raise ReportError(str(error)) from None
    if text is None:
        raise ReportError("no run directory with a transfer.json (scape-transfer --json "
                          "RUN/transfer.json) in " + " ".join(str(p) for p in paths))
    page = None
    if into is not None:
        page = replace_section(_read_page(into, [name or "transfer"]), name or "transfer", text)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "transfer.md", text)
    written = [out / "transfer.md"]
    if into is not None:
        write_atomic(into, page)
        written.append(into)
    return written


def report(paths: list[Path], out: Path, plots: bool = True, threshold: float = 0.9,
           into: Path | None = None, name: str | None = None) -> list[Path]:
    from scape.cli.plot import PlotError, plot
    from scape.report.tables import summarize, table
    from scape.run_dir import RunDirError, find_runs

    try:
        summaries = [s for s in (summarize(r) for r in find_runs(paths)) if s is not None]
    except RunDirError as error:
        raise ReportError(str(error)) from None
    if not summaries:
        raise ReportError("no run directory with a finished epoch in " +
                          " ".join(str(p) for p in paths))
    by_env: dict[str, list] = {}
    for s in summaries:
        by_env.setdefault(s.env, []).append(s)
    if into is not None and name is not None and len(by_env) > 1:
        raise ReportError(f"--name {name} names one table, the runs are of {len(by_env)} envs: "
                          f"{', '.join(sorted(by_env))}")
    document = None
    if into is not None:   # every section checked before anything is written
        document = _read_page(into, [name or env for env in sorted(by_env)])
    tables = {env: table(runs, threshold) for env, runs in sorted(by_env.items())}
    for env, text in tables.items():
        if document is not None:
            document = replace_section(document, name or env, text)
    written = []
    for env, runs in sorted(by_env.items()):
        folder = out if len(by_env) == 1 else out / env
        folder.mkdir(parents=True, exist_ok=True)
        write_atomic(folder / "table.md", tables[env])
        written.append(folder / "table.md")
        if plots:
            try:
                written += plot([s.run for s in runs], folder)
            except PlotError as error:
                raise ReportError(str(error)) from None
    if into is not None:
        write_atomic(into, document)
        written.append(into)
    return written


@command("scape-report")
def main(argv: list[str] | None = None) -> int:
    p = arguments.Parser(prog="scape-report",
                         description="Result tables and plots from run directories.")
    p.add_argument("runs", nargs="+", type=arguments.input_dir,
                   help="run directories, or folders holding them")
    p.add_argument("--out", required=True, type=arguments.output_dir,
                   help="folder for table.md and the figures (made when missing; they are replaced)")
    p.add_argument("--into", default=None, type=markdown_page, metavar="FILE.md",
                   help="also replace the table between the scape-report markers of FILE.md")
    p.add_argument("--name", default=None, help="the markers' name in --into (default: the env)")
    p.add_argument("--threshold", type=arguments.number(0.0, 1.0), default=None,
                   help="success of the 'first overall >= X' column (default 0.9)")
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.add_argument("--transfer", action="store_true",
                   help="the transfer table (docs/transfer.md) from the runs' scape-transfer --json files")
    args = p.parse_args(argv)
    try:
        out, into = args.out, args.into
        if args.name is not None and into is None:
            raise ReportError("--name names the markers of --into; give --into FILE.md")
        if args.transfer and (args.no_plots or args.threshold is not None):
            raise ReportError("--no-plots and --threshold do not apply with --transfer")
        if args.transfer:
            written = transfer_report(args.runs, out, into, args.name)
        else:
            threshold = 0.9 if args.threshold is None else args.threshold
            written = report(args.runs, out, not args.no_plots, threshold, into, args.name)
    except ReportError as error:
        print(f"scape-report: error: {error}", file=sys.stderr)
        return 2
    print("wrote " + ", ".join(str(w) for w in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
