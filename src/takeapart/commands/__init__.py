"""One module per ``takeapart`` subcommand (see :mod:`takeapart.cli`).

A command module defines ``add_parser(subparsers) -> None``, which adds its parser and sets
``run=<function(args) -> int>`` with ``set_defaults``, and keeps imports of heavy modules inside ``run``
so that ``takeapart --help`` stays fast.
"""
