"""Command-line pieces that train.py and test.py share.

A yes/no flag is the easiest to get silently wrong: argparse's ``type=bool``
turns the text ``"False"`` into True, and ``store_true`` refuses ``--x False``
with "unrecognized arguments". :class:`BoolFlag` takes every spelling a user
types and refuses anything else by name.
"""

from __future__ import annotations

import argparse

TRUE_WORDS = ("true", "yes", "on", "1")
FALSE_WORDS = ("false", "no", "off", "0")
ACCEPTED = "True or False (also yes/no, on/off, 1/0)"


def parse_bool(text: str) -> bool:
    """``"True"``, ``"yes"``, ``"1"`` ... -> True; ``"False"``, ``"no"``, ``"0"`` ... -> False."""
    word = text.strip().lower()
    if word in TRUE_WORDS:
        return True
    if word in FALSE_WORDS:
        return False
    raise argparse.ArgumentTypeError(f"expected {ACCEPTED}, got {text!r}")


class BoolFlag(argparse.Action):
    """A yes/no flag: ``--x`` and ``--x True`` turn it on, ``--x False`` off."""

    def __init__(self, option_strings, dest, default=None, help=None, **kwargs):
        super().__init__(
            option_strings, dest, nargs="?", type=parse_bool, default=default, help=help, **kwargs
        )
        self.metavar = "True|False"

    def __call__(self, parser, namespace, value, option_string=None):
        setattr(namespace, self.dest, True if value is None else value)


def add_bool_flag(parser, flag: str, default, help: str, negation: bool = True) -> None:
    """Add ``flag`` (``--x``) as a :class:`BoolFlag`, and, unless ``negation`` is False,
    ``--no-x`` for off (left out for a flag whose name is a negation already, such as
    ``--no_plot``)."""
    dest = flag.removeprefix("--")
    if negation:
        help += f" (--no-{dest}: off)"
    parser.add_argument(flag, action=BoolFlag, default=default, help=help)
    if negation:
        parser.add_argument(
            f"--no-{dest}", dest=dest, action="store_false", default=default, help=argparse.SUPPRESS
        )
