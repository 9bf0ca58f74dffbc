"""Entry point of the ``gaitsym`` command: the verb registry and error handling."""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys

import gaitsym
from gaitsym.errors import GaitsymError

# verb -> (module under gaitsym.cli, one-line help). Later verbs plug in here.
VERBS: dict[str, tuple[str, str]] = {
    "replay": (
        "replay",
        "re-run the controller on a session log and verify it reproduces what ran",
    ),
    "inspect": ("inspect", "describe an MCAP log: channels, counts, rates, damage, replayability"),
    "stats": ("stats", "Table I, the Kruskal-Wallis/post-hoc statistics and the results figure"),
    "study": ("study", "check a study (folder or manifest of trials) without computing anything"),
    "trial": ("trial", "hip angles, gait events, strides and hip moments of one C3D trial"),
    "simulate": (
        "simulate",
        "simulate subjects walking the paper's protocol: session logs + C3D per condition",
    ),
    "batch": ("batch", "batch replay INPUT... --out DIR: replay many logs, one results row each"),
    "sweep": (
        "sweep",
        "counterfactual replays of logs over a grid of controller parameters, a row each",
    ),
}


class UsageError(Exception):
    """A command line argparse refused (its message; argparse has printed the usage)."""


class _Parser(argparse.ArgumentParser):
    """argparse that raises :class:`UsageError` instead of exiting, so ``main`` can also
    print the error as JSON when the command asked for JSON output."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    """The ``gaitsym`` parser with every verb's options."""
    parser = _Parser(
        prog="gaitsym",
        description=(
            "Replay, measure and test the assist-as-needed hip-exoskeleton controller "
            "for gait asymmetry correction."
        ),
    )
    parser.add_argument("--version", action="version", version=f"gaitsym {gaitsym.__version__}")
    sub = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    for verb, (module_name, help_text) in VERBS.items():
        module = importlib.import_module(f"gaitsym.cli.{module_name}")
        verb_parser = sub.add_parser(verb, help=help_text, description=help_text)
        module.add_arguments(verb_parser)
        verb_parser.set_defaults(_run=module.run, _parser=verb_parser)
    return parser


def _wants_json(argv: list[str]) -> bool:
    """Whether the command line asks for JSON on stdout (``--json`` or ``--format json``)."""
    return "--json" in argv or any(
        a == "--format=json" or (a == "--format" and b == "json") for a, b in zip(argv, argv[1:])
    )


def _flag_of(parser: argparse.ArgumentParser, option: str | None) -> str:
    """`` (option --flag)`` for the library parameter ``option``, when this verb has a flag
    for it (the library's messages name parameters, not flags)."""
    for action in parser._actions:
        if option is not None and action.dest == option and action.option_strings:
            return f" (option {max(action.option_strings, key=len)})"
    return ""


def _fail(verb: str, kind: str, message: str, exit_code: int, as_json: bool) -> int:
    """Report an error: one line on stderr and, for a JSON command, the JSON error object
    ``{"error": {"type", "message", "exit_code"}}`` on stdout (docs/replay.md)."""
    label = "internal error" if exit_code == 70 else "error"
    print(f"gaitsym {verb}: {label}: {message}", file=sys.stderr)
    if as_json:
        error = {"type": kind, "message": message, "exit_code": exit_code}
        print(json.dumps({"error": error}))
    return exit_code


def main(argv: list[str] | None = None) -> int:
    """Run the ``gaitsym`` command line; returns the exit code (0 ok, 1 failed or diverged,
    2 bad input or configuration, 3 damaged input partly used, 70 a bug, 130 interrupted)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    as_json = _wants_json(argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        verb = next((a for a in argv if a in VERBS), "")
        return _fail(verb or "", "UsageError", str(exc), 2, as_json)
    if args.verb is None:
        parser.print_help()
        return 0
    try:
        return int(args._run(args))
    except GaitsymError as exc:
        message = str(exc) + _flag_of(args._parser, exc.option)
        return _fail(args.verb, type(exc).__name__, message, exc.exit_code, as_json)
    except KeyboardInterrupt:
        print(f"gaitsym {args.verb}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:
        if os.environ.get("GAITSYM_DEBUG"):
            raise
        return _fail(
            args.verb,
            "InternalError",
            f"{type(exc).__name__}: {exc} (a bug in gaitsym; rerun with GAITSYM_DEBUG=1 for "
            "the traceback and report it)",
            70,
            as_json,
        )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
