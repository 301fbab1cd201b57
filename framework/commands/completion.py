"""``reparto completion bash|zsh``: the shell completion script, from the parser.

shtab turns the argparse parser into a static script (no Python runs when
you press Tab); subcommands, options and choices complete, and so do file
names where an argument is a path (missions, logs, scenes, outputs).
"""

from __future__ import annotations

import argparse

_PATH_OPTIONS = {"-o", "--output", "--log"}


def add_parser(sub) -> None:
    p = sub.add_parser(
        "completion",
        help="print the shell completion script (bash or zsh)",
        description="Print a completion script for bash or zsh, generated from reparto's own "
        "argument parser by shtab. bash: reparto completion bash > "
        "~/.local/share/bash-completion/completions/reparto; zsh: reparto completion "
        "zsh > ~/.zfunc/_reparto (with ~/.zfunc in fpath). See docs/cli.md.",
    )
    p.add_argument("shell", choices=("bash", "zsh"), help="the shell")
    p.set_defaults(func=run)


def _mark_paths(parser: argparse.ArgumentParser, file_complete) -> None:
    """Paths complete as file names: positionals without choices and the
    options that name a file."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _mark_paths(sub, file_complete)
        elif (
            action.choices is None
            and action.nargs != 0
            and (not action.option_strings or _PATH_OPTIONS & set(action.option_strings))
        ):
            action.complete = file_complete  # type: ignore[attr-defined]  # shtab's hook


def run(args) -> int:
    import shtab

    from ..cli import make_parser

    parser = make_parser()
    _mark_paths(parser, shtab.FILE)
    print(shtab.complete(parser, shell=args.shell))
    return 0
