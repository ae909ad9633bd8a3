"""The ``singmap`` command line: solve, classify, build, plot, and the service commands."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from solver.model import MechanismError, Model, compile_mechanism, load_mechanism
from solver.paver import Limits

DEFAULT_SIGMA = 0.1
DEFAULT_REDIS_URL = "redis://127.0.0.1:6379/0"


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


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _Parser(prog="singmap", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    solve = commands.add_parser("solve", help="box cover of a configuration or singularity system")
    _mechanism_options(solve, "boxes.json")
    solve.add_argument(
        "--system", choices=("config", "forward", "inverse", "singular"), default="config"
    )

    classify = commands.add_parser("classify", help="singularity set, every box classified")
    _mechanism_options(classify, "result.json")
    classify.add_argument(
        "--refine-floor", type=_positive(float), help="split ambiguous boxes down to this width"
    )

    build = commands.add_parser("build", help="write the equations derived from a linkage file")
    build.add_argument("mechanism", type=Path, help="linkage (or equation-format) JSON file")
    build.add_argument("-o", "--output", type=Path, default=Path("mechanism.json"))

    plot = commands.add_parser("plot", help="draw the boxes of a solve or classify output")
    plot.add_argument("result", type=Path)
    plot.add_argument("--axes", default="x,y,tA", help="two or three variable names")
    plot.add_argument("-o", "--output", type=Path, default=Path("fig.png"))

    serve = commands.add_parser("serve", help="run the HTTP API (uvicorn)")
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--port", type=_positive(int), default=8000)

    worker = commands.add_parser("worker", help="run RQ worker processes on this machine")
    worker.add_argument("--processes", type=_positive(int), default=os.cpu_count() or 1)

    submit = commands.add_parser("submit", help="send a mechanism to a singmap service")
    submit.add_argument("mechanism", type=Path)
    submit.add_argument("--url", default="http://127.0.0.1:8000")
    submit.add_argument("--wait", action="store_true", help="poll until done, write the result")
    submit.add_argument("-o", "--output", type=Path, default=Path("result.json"))
    submit.add_argument("--token", default=os.environ.get("SINGMAP_API_TOKEN"))
    submit.add_argument("--sigma", type=_positive(float), help="default: the service's")
    submit.add_argument("--max-boxes", type=_positive(int))
    submit.add_argument("--max-seconds", type=_positive(float))
    return parser


def _mechanism_options(command: argparse.ArgumentParser, output: str) -> None:
    """Options shared by solve and classify."""
    command.add_argument("mechanism", type=Path, help="mechanism JSON file")
    command.add_argument("--sigma", type=_positive(float), default=DEFAULT_SIGMA)
    command.add_argument("-o", "--output", type=Path, default=Path(output))
    command.add_argument("--processes", type=_positive(int), default=os.cpu_count() or 1)
    command.add_argument("--max-boxes", type=_positive(int), help="stop after processing M boxes")
    command.add_argument("--max-seconds", type=_positive(float), help="stop after T seconds")


def _load_model(path: Path) -> Model:
    """The compiled model of a mechanism file."""
    return compile_mechanism(load_mechanism(path))


def _limits(args: argparse.Namespace) -> Limits:
    """The paver limits of the options."""
    return Limits(max_boxes=args.max_boxes, max_seconds=args.max_seconds)


def _run_solve(args: argparse.Namespace) -> None:
    """``singmap solve``: write the solution boxes of a system."""
    from solver import io, pipeline

    model = _load_model(args.mechanism)
    records, stats = pipeline.solve(
        model, args.system, args.sigma, _limits(args), args.processes, show_progress=True
    )
    io.write_document(args.output, io.result_document(model, records, stats, args.sigma))
    _report(args.output, len(records), stats)


def _run_classify(args: argparse.Namespace) -> None:
    """``singmap classify``: write the classified singularity boxes."""
    from solver import io, pipeline

    model = _load_model(args.mechanism)
    document = pipeline.classify(
        model, args.sigma, args.processes, args.refine_floor, _limits(args), show_progress=True
    )
    io.write_document(args.output, document)
    _report(args.output, len(document["boxes"]), document["stats"])


def _report(path: Path, boxes: int, stats: dict) -> None:
    """Tell the user what was written."""
    print(f"singmap: wrote {path} ({boxes} boxes, {stats['seconds']:.1f} s)", file=sys.stderr)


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
    from solver import io, plot

    try:
        document = io.read_document(args.result)
    except json.JSONDecodeError as err:
        raise CliError(str(args.result), f"not a JSON document ({err})") from None
    if not isinstance(document, dict) or not isinstance(document.get("boxes"), list):
        raise CliError(str(args.result), "not a singmap result (no 'boxes' list)")
    axes = [name.strip() for name in args.axes.split(",")]
    known = plot.axis_names(document)
    if len(axes) not in (2, 3):
        raise CliError("--axes", f"give two or three names, got {len(axes)}")
    unknown = [name for name in axes if name not in known]
    if unknown:
        raise CliError("--axes", f"unknown variable {unknown[0]!r}; known: {', '.join(known)}")
    plot.plot_result(document, axes, args.output)
    print(f"singmap: wrote {args.output}", file=sys.stderr)


def _run_serve(args: argparse.Namespace) -> None:
    """``singmap serve``: start the API."""
    from service.cli_commands import serve

    serve(args.host, args.port)


def _run_worker(args: argparse.Namespace) -> int:
    """``singmap worker``: run RQ worker processes against ``REDIS_URL``; their exit status."""
    from service.cli_commands import run_workers

    return run_workers(args.processes, os.environ.get("REDIS_URL", DEFAULT_REDIS_URL))


def _run_submit(args: argparse.Namespace) -> None:
    """``singmap submit``: post a mechanism to a service, optionally wait for the result."""
    from service.cli_commands import submit

    load_mechanism(args.mechanism)  # report a bad file here, before any network traffic
    given = {"sigma": args.sigma, "max_boxes": args.max_boxes, "max_seconds": args.max_seconds}
    options = {key: value for key, value in given.items() if value is not None}
    submit(args.mechanism, args.url, args.wait, args.output, args.token, options)


COMMANDS: dict[str, Callable[[argparse.Namespace], int | None]] = {
    "solve": _run_solve,
    "classify": _run_classify,
    "build": _run_build,
    "plot": _run_plot,
    "serve": _run_serve,
    "worker": _run_worker,
    "submit": _run_submit,
}


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status (2 for user errors)."""
    args = build_parser().parse_args(argv)
    try:
        status = COMMANDS[args.command](args)
    except (MechanismError, CliError) as err:
        print(f"singmap: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"singmap: error: {err.filename}: {err.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("singmap: interrupted", file=sys.stderr)
        return 130
    return status or 0
