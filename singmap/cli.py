"""The ``singmap`` command line: solve, classify, build, plot, view, export; serve, worker,
submit."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from singmap import __version__
from solver.io import ResultError
from solver.model import MechanismError, Model, compile_mechanism, load_mechanism
from solver.paver import Limits

DEFAULT_SIGMA = 0.1
EXIT_CODES = """exit status:
  0  complete result (also: complete with no singularity in the ranges)
  1  internal error (a bug: please report the traceback)
  2  user error (bad option, file or mechanism; service unreachable, job failed or cancelled)
  3  incomplete result: --max-boxes or --max-seconds stopped the run (what was found is written)
  4  no configuration: the mechanism cannot be assembled in its ranges (nothing to classify)
  130 interrupted"""


class CliError(Exception):
    """A user error to report as ``singmap: error: <field>: <message>``."""

    def __init__(self, field: str, message: str) -> None:
        """Remember which option or file is wrong, and why."""
        super().__init__(f"{field}: {message}")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors read ``singmap: error: <field>: <message>``."""

    def error(self, message: str) -> NoReturn:
        """Print the error in singmap's format and exit with status 2."""
        self.exit(2, f"singmap: error: {message.removeprefix('argument ')}\n")


def _positive(kind: type) -> Callable[[str], float]:
    """An argparse type accepting numbers of ``kind`` greater than zero."""

    def parse(text: str) -> int | float:
        """Parse ``text`` as a positive number."""
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text}")
        return value

    return parse


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Help that shows each option's default (none for options without one)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        """The help text, with ``(default: ...)`` only when there is a default to show."""
        if action.default in (None, False) or action.default is argparse.SUPPRESS:
            return action.help or ""
        return super()._get_help_string(action) or ""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _Parser(prog="singmap", description=__doc__, epilog=EXIT_CODES,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"singmap {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def command(name: str, text: str) -> argparse.ArgumentParser:
        """A subcommand whose help shows the defaults."""
        return commands.add_parser(name, help=text, description=text, formatter_class=_Formatter)

    solve = command("solve", "box cover of a configuration or singularity system")
    _mechanism_options(solve, "boxes.json")
    solve.add_argument("--system", choices=("config", "forward", "inverse", "singular"),
                       default="config", help="which system to pave")

    classify = command("classify", "singularity set, every box classified")
    _mechanism_options(classify, "result.json")
    classify.add_argument(
        "--refine-floor", type=_positive(float), help="split ambiguous boxes down to this width"
    )

    build = command("build", "write the equations derived from a linkage file")
    build.add_argument("mechanism", type=Path, help="linkage (or equation-format) JSON file")
    build.add_argument("-o", "--output", type=Path, default=Path("mechanism.json"))

    plot = command("plot", "draw the boxes of a solve or classify output (PNG, PDF, SVG)")
    _result_options(plot, "fig.png")
    plot.add_argument("--axes", help="two or three variable names (default: the mechanism's "
                                     "first three variables)")

    view = command("view", "write an interactive HTML page of a result (opens offline)")
    _result_options(view, "result.html")

    export = command("export", "write a result's boxes as a table: one row per box")
    export.add_argument("result", type=Path, help="result.json of solve or classify")
    export.add_argument("--format", choices=("csv", "npz"), default="csv", help="table format")
    export.add_argument("-o", "--output", type=Path,
                        help="output file, - for standard output (default: the result's name "
                             "with the format's extension)")

    serve = command("serve", "run the HTTP API (uvicorn)")
    serve.add_argument("--host", default="127.0.0.1", help="address to listen on")
    serve.add_argument("--port", type=_positive(int), default=8000, help="port to listen on")
    serve.add_argument("--workers", type=_positive(int),
                       help="API processes (default: $SINGMAP_API_WORKERS, else 1)")

    worker = command("worker", "run RQ worker processes on this machine (reads REDIS_URL)")
    worker.add_argument("--processes", type=_positive(int), default=os.cpu_count() or 1,
                        help="worker processes")

    submit = command("submit", "send a mechanism to a singmap service")
    submit.add_argument("mechanism", type=Path, help="mechanism JSON file")
    submit.add_argument("--url", default="http://127.0.0.1:8000", help="the service")
    submit.add_argument("--wait", action="store_true",
                        help="poll until done, write the result, exit with its status")
    submit.add_argument("-o", "--output", type=Path, default=Path("result.json"),
                        help="result file with --wait, - for standard output")
    submit.add_argument("--token", default=os.environ.get("SINGMAP_API_TOKEN"),
                        help="bearer token (default: $SINGMAP_API_TOKEN)")
    submit.add_argument("--sigma", type=_positive(float), help="box width (default: the "
                                                               "service's)")
    submit.add_argument("--max-boxes", type=_positive(int), help="stop after processing M boxes")
    submit.add_argument("--max-seconds", type=_positive(float),
                        help="stop T seconds after submission")
    return parser


def _mechanism_options(command: argparse.ArgumentParser, output: str) -> None:
    """Options shared by solve and classify."""
    command.add_argument("mechanism", type=Path, help="mechanism JSON file")
    command.add_argument("--sigma", type=_positive(float), default=DEFAULT_SIGMA,
                         help="solution boxes are narrower than sigma")
    command.add_argument("-o", "--output", type=Path, default=Path(output),
                         help="output file, - for standard output")
    command.add_argument("--processes", type=_positive(int), default=os.cpu_count() or 1,
                         help="local processes")
    command.add_argument("--max-boxes", type=_positive(int), help="stop after processing M boxes")
    command.add_argument("--max-seconds", type=_positive(float),
                         help="stop the whole command after T seconds")


def _result_options(command: argparse.ArgumentParser, output: str) -> None:
    """Options shared by plot and view: the result, which boxes, the output."""
    command.add_argument("result", type=Path, help="result.json of solve or classify")
    command.add_argument("-o", "--output", type=Path, default=Path(output),
                         help="output file, - for standard output")
    command.add_argument("--classes", action="append", metavar="CLASS",
                         help="only boxes that may hold this class, e.g. RI,IO (repeatable)")
    command.add_argument("--source", choices=("forward", "inverse", "config"),
                         help="only boxes of this system")


def _load_model(path: Path) -> Model:
    """The compiled model of a mechanism file."""
    return compile_mechanism(load_mechanism(path))


def _limits(args: argparse.Namespace, started: float) -> Limits:
    """The run's limits: ``--max-boxes``, and what is left of ``--max-seconds`` since the
    command started at ``started`` (``time.monotonic()``)."""
    if args.max_seconds is None:
        return Limits(max_boxes=args.max_boxes)
    left = max(0.0, args.max_seconds - (time.monotonic() - started))
    return Limits(max_boxes=args.max_boxes, max_seconds=left)


def check_output(path: Path, option: str = "--output") -> None:
    """Refuse, before any work, an output path that cannot be written (``-`` is stdout)."""
    if str(path) == "-":
        return
    if path.is_dir():
        raise CliError(option, f"{path} is a directory")
    folder = path.parent
    if not folder.is_dir():
        raise CliError(option, f"no such directory: {folder}")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise CliError(option, f"cannot write {path}: permission denied")


def _configuration(model: Model, args: argparse.Namespace, started: float) -> bool:
    """Whether the mechanism assembles in its ranges, within what is left of --max-seconds."""
    from solver.report import CONFIGURATION_CHECK_SECONDS, finds_configuration

    left = _limits(args, started).max_seconds
    seconds = CONFIGURATION_CHECK_SECONDS if left is None else min(CONFIGURATION_CHECK_SECONDS,
                                                                   max(0.1, left))
    return finds_configuration(model, args.sigma, seconds)


def _run_solve(args: argparse.Namespace) -> int:
    """``singmap solve``: write the solution boxes of a system."""
    from jobs import pipeline
    from solver import io

    started = time.monotonic()
    check_output(args.output)
    model = _load_model(args.mechanism)
    records, stats = pipeline.solve(
        model, args.system, args.sigma, _limits(args, started), args.processes,
        show_progress=True
    )
    configuration = None
    if not records and stats["complete"]:
        configuration = False if args.system == "config" else _configuration(model, args, started)
    options = {"sigma": args.sigma, "system": args.system, "max_boxes": args.max_boxes,
               "max_seconds": args.max_seconds}
    document = io.result_document(model, records, stats, options, stats["complete"],
                                  configuration)
    return _finish(args.output, document, configuration, started)


def _run_classify(args: argparse.Namespace) -> int:
    """``singmap classify``: write the classified singularity boxes."""
    from jobs import pipeline
    from solver import io

    started = time.monotonic()
    check_output(args.output)
    model = _load_model(args.mechanism)
    document = pipeline.classify(
        model, args.sigma, args.processes, args.refine_floor, _limits(args, started),
        show_progress=True
    )
    document["options"]["max_seconds"] = args.max_seconds  # the user's, not what was left
    configuration = None
    if not document["boxes"] and document["complete"]:
        configuration = _configuration(model, args, started)
        document = io.result_document(model, [], document["stats"], document["options"], True,
                                      configuration)
    return _finish(args.output, document, configuration, started)


def _finish(output: Path, document: dict, configuration: bool | None, started: float) -> int:
    """Write a result, tell the user what it holds (with the command's time since
    ``started``); the exit status of the result."""
    from solver import io
    from solver.report import paragraph

    io.write_document(output, document)
    print(f"singmap: wrote {output}", file=sys.stderr)
    print(paragraph(document["mechanism"]["name"], document["summary"], document["complete"],
                    document["warnings"], time.monotonic() - started, configuration),
          file=sys.stderr)
    return document["exit_status"]


def _selected(args: argparse.Namespace) -> tuple[dict, list[dict]]:
    """The result of plot/view and its boxes chosen by ``--classes`` and ``--source``."""
    from solver import io
    from solver.select import parse_class, select_boxes

    classes = [parse_class(text) for text in args.classes or ()]
    document = io.load_result(args.result)
    boxes = select_boxes(document["boxes"], classes, args.source)
    if not boxes:
        what = "" if len(boxes) == len(document["boxes"]) else " with those --classes/--source"
        raise CliError(str(args.result), f"no boxes{what} to draw (see its summary and warnings)")
    return document, boxes


def _run_build(args: argparse.Namespace) -> None:
    """``singmap build``: write a mechanism in the equation format (derived from a linkage)."""
    mechanism = load_mechanism(args.mechanism).model_dump(mode="json", exclude_none=True)
    args.output.write_text(_listing(mechanism), encoding="utf-8")
    print(f"singmap: wrote {args.output} ({len(mechanism['variables'])} variables, "
          f"{len(mechanism['equations'])} equations)", file=sys.stderr)


def _listing(document: dict) -> str:
    """JSON text with one line per key and per item of a top-level list (easy to edit)."""
    parts = []
    for key, value in document.items():
        if isinstance(value, list):
            items = ",\n".join(f"    {json.dumps(item)}" for item in value)
            parts.append(f"  {json.dumps(key)}: [\n{items}\n  ]")
        else:
            parts.append(f"  {json.dumps(key)}: {json.dumps(value)}")
    return "{\n" + ",\n".join(parts) + "\n}\n"


def _run_plot(args: argparse.Namespace) -> None:
    """``singmap plot``: draw a projection of the boxes of a result file."""
    from solver import plot

    plot.check_format(args.output)
    check_output(args.output)
    document, boxes = _selected(args)
    known = plot.axis_names(document)
    axes = plot.default_axes(document) if args.axes is None else [
        name.strip() for name in args.axes.split(",")]
    if len(axes) not in (2, 3):
        raise CliError("--axes", f"give two or three names, got {len(axes)}")
    unknown = [name for name in axes if name not in known]
    if unknown:
        raise CliError("--axes", f"unknown variable {unknown[0]!r}; known: {', '.join(known)}")
    plot.plot_result(document, boxes, axes, args.output)
    print(f"singmap: wrote {args.output}", file=sys.stderr)


def _run_view(args: argparse.Namespace) -> None:
    """``singmap view``: write the interactive HTML page of a result file."""
    from solver import viewer

    check_output(args.output)
    document, boxes = _selected(args)
    _write_text(args.output, viewer.page(document, boxes))
    print(f"singmap: wrote {args.output}", file=sys.stderr)


def _run_export(args: argparse.Namespace) -> None:
    """``singmap export``: write a result's boxes as CSV or npz."""
    from solver import export, io

    output = args.output or args.result.with_suffix(f".{args.format}")
    check_output(output)
    document = io.load_result(args.result)
    if args.format == "csv":
        _write_text(output, "".join(export.csv_lines(document["mechanism"], document["boxes"])))
    elif str(output) == "-":
        export.write_npz(sys.stdout.buffer, document["mechanism"], document["boxes"])
    else:
        export.write_npz(output, document["mechanism"], document["boxes"])
    print(f"singmap: wrote {output}", file=sys.stderr)


def _write_text(path: Path, text: str) -> None:
    """Write text to a file, or to standard output for ``-``."""
    if str(path) == "-":
        sys.stdout.write(text)
    else:
        path.write_text(text, encoding="utf-8")


def _run_serve(args: argparse.Namespace) -> int:
    """``singmap serve``: run the API; its exit status (a bad setting is a user error naming the
    variable, a port that is taken one naming the address)."""
    from jobs.config import SettingsError
    from singmap.commands import serve

    try:
        return serve(args.host, args.port, args.workers)
    except SettingsError as err:
        raise CliError("environment", str(err)) from None


def _run_worker(args: argparse.Namespace) -> int:
    """``singmap worker``: run RQ worker processes against ``REDIS_URL``; their exit status (a
    bad setting is a user error naming the variable, before any process starts)."""
    from jobs.config import SettingsError
    from singmap.commands import run_workers

    try:
        return run_workers(args.processes)
    except SettingsError as err:
        raise CliError("environment", str(err)) from None


def _run_submit(args: argparse.Namespace) -> int:
    """``singmap submit``: post a mechanism to a service, optionally wait for the result; the
    exit status of the job's result with ``--wait``."""
    from singmap.commands import submit

    load_mechanism(args.mechanism)  # report a bad file here, before any network traffic
    if args.wait:
        check_output(args.output)
    given = {"sigma": args.sigma, "max_boxes": args.max_boxes, "max_seconds": args.max_seconds}
    options = {key: value for key, value in given.items() if value is not None}
    return submit(args.mechanism, args.url, args.wait, args.output, args.token, options)


COMMANDS: dict[str, Callable[[argparse.Namespace], int | None]] = {
    "solve": _run_solve,
    "classify": _run_classify,
    "build": _run_build,
    "plot": _run_plot,
    "view": _run_view,
    "export": _run_export,
    "serve": _run_serve,
    "worker": _run_worker,
    "submit": _run_submit,
}


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status (see ``EXIT_CODES``)."""
    args = build_parser().parse_args(argv)
    try:
        status = COMMANDS[args.command](args)
    except (MechanismError, CliError, ResultError) as err:
        print(f"singmap: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"singmap: error: {err.filename}: {err.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("singmap: interrupted", file=sys.stderr)
        return 130
    return status or 0
