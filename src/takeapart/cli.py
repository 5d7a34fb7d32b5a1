"""The command line, ``takeapart``: composes the layers below.

Each subcommand lives in a module of :mod:`takeapart.commands` that defines ``add_parser(subparsers)``
(registering its flags) and ``run(args) -> int``; this module discovers them, so adding a command never
edits this file. Errors the project raises on purpose (:data:`~takeapart.errors.USER_ERRORS`), bad
arguments, files that cannot be read or written (``OSError``) and requests too large for the memory end
the command with one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from takeapart import __version__
from takeapart.errors import USER_ERRORS

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, exit status 2."""

    given: Sequence[str] = ()
    """The arguments being parsed (set by :func:`main`), to explain a missing positional."""

    def error(self, message: str) -> None:  # type: ignore[override]
        if message.startswith("the following arguments are required:"):
            taken = self._taken_positional()
            if taken is not None:
                message += f" ({taken[0]} took {taken[1]!r}: give it before {taken[0]})"
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_USAGE)

    def _taken_positional(self) -> tuple[str, str] | None:
        """An option taking a list of NAME=VALUE words (``--perturb``) that was given a word without "="
        (a positional argument it swallowed): the option and the word, or None."""
        for action in self._actions:
            if action.nargs not in ("*", "+"):
                continue
            for option in action.option_strings:
                if option not in self.given:
                    continue
                i = list(self.given).index(option) + 1
                while i < len(self.given) and not self.given[i].startswith("-"):
                    if "=" not in self.given[i]:
                        return option, self.given[i]
                    i += 1
        return None


def build_parser() -> argparse.ArgumentParser:
    """The parser with every subcommand found in :mod:`takeapart.commands`."""
    from takeapart import commands  # numpy comes with it: imported once main can catch a Ctrl-C
    parser = _Parser(
        prog="takeapart",
        description="A robot learns an assembly task by first learning to take it apart "
        "(Simonič, Žlajpah, Ude, Nemec, Humanoids 2019). Start with 'takeapart demo'.",
    )
    parser.add_argument("--version", action="version", version=f"takeapart {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    parser.set_defaults(_commands=sub.choices)  # name -> parser, to name the command in an error
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    given = _joined_offsets(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser()
    except KeyboardInterrupt:  # while the libraries import, before any command runs
        sys.stderr.write(f"{_prog(given)}: interrupted\n")
        return 130
    _Parser.given = given
    args, unknown = parser.parse_known_args(given)
    if unknown:  # argparse would say "takeapart: error", not which command was given them
        args._commands[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        return int(args.run(args))
    except USER_ERRORS as exc:
        sys.stderr.write(f"takeapart {args.command}: error: {_one_line(str(exc))}\n")
        return EXIT_USAGE
    except OSError as exc:  # a file or folder the command cannot use (io.WriteError names the destination)
        sys.stderr.write(f"takeapart {args.command}: error: {_one_line(_os_error(exc))}\n")
        return EXIT_USAGE
    except RuntimeError as exc:
        if "MUJOCO_GL" not in str(exc):
            raise
        # MuJoCo refuses an unknown rendering backend as it is imported, whatever the command renders
        sys.stderr.write(
            f"takeapart {args.command}: error: {exc}; expected egl (the default here), osmesa, glx or "
            "glfw (on Linux), or disable for the commands that draw nothing\n"
        )
        return EXIT_USAGE
    except MemoryError:
        sys.stderr.write(
            f"takeapart {args.command}: error: out of memory; expected smaller --runs, --episodes or sizes\n"
        )
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write(f"takeapart {args.command}: interrupted\n")
        return 130


def _prog(given: Sequence[str]) -> str:
    """``takeapart COMMAND`` when the first argument names a command (found without importing it), else
    ``takeapart``: a Ctrl-C while the libraries import says which command it stopped, as one later does."""
    import importlib.util

    spec = importlib.util.find_spec("takeapart.commands")
    places = spec.submodule_search_locations if spec is not None else None
    names = {m.name for m in pkgutil.iter_modules(places or [])}
    if given and not given[0].startswith("_") and given[0] in names:
        return f"takeapart {given[0]}"
    return "takeapart"


def _one_line(message: str) -> str:
    """``message`` on one line: a newline or carriage return in it (a file name may hold one) escaped."""
    return message.replace("\r", "\\r").replace("\n", "\\n")


def _joined_offsets(argv: Sequence[str]) -> list[str]:
    """``--offset -0.001,0,0,0`` as ``--offset=-0.001,0,0,0``: argparse takes a value that begins with a
    dash and is not a plain negative number for an option, and says the offset is missing."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        arg, value = argv[i], argv[i + 1] if i + 1 < len(argv) else ""
        if arg == "--":  # what follows is positional
            out.extend(argv[i:])
            break
        negative = len(value) > 1 and value[0] == "-" and (value[1].isdigit() or value[1] == ".")
        if arg == "--offset" and negative:
            out.append(f"--offset={value}")
            i += 2
        else:
            out.append(arg)
            i += 1
    return out


def _os_error(exc: OSError) -> str:
    """One line for an ``OSError``: the file and the reason, without the errno."""
    from takeapart.io import WriteError

    if isinstance(exc, WriteError):
        return str(exc)
    reason = exc.strerror or str(exc)
    where = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
    return f"{where}: {reason}" if where else reason


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
