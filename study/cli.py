"""Command-line building blocks: one-line errors, checked numbers, and flags made from dataclasses.

A user's bad input (a negative step count, a learning rate of "fast") gets one line on stderr
and exit status 2, never a traceback. Every field of a settings dataclass (agent.Config,
env.EnvConfig) becomes a flag of the same name, with the field's help, type, choices and check:
a new field brings its flag with it.

    p = Parser(); add_setting_flags(p, Config); args = p.parse_args(["--lr", "1e-3"])
    given = given_dests(p, argv)             # the flags the user wrote, defaults left out
"""

import argparse
import dataclasses
import math

from settings import base_type, problem


class Parser(argparse.ArgumentParser):
    def __init__(self, **kwargs):
        super().__init__(allow_abbrev=False, **kwargs)  # --lr is --lr, never a prefix of --lr-x

    def error(self, message):
        """One line on stderr and exit status 2, instead of usage plus error."""
        self.exit(2, f"{self.prog}: error: {message}\n")


def number(kind, low, high=math.inf, low_open=False, what="positive"):
    """An argparse type: a finite `kind` (int or float) in [low, high], or (low, high] if low_open."""

    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            noun = "a whole number" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"expected {noun}, got {text!r}") from None
        above_low = value > low if low_open else value >= low
        if not (math.isfinite(value) and above_low and value <= high):
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
        return value

    return parse


count = number(int, 0, low_open=True)  # 1, 2, 3, ...
seed = number(int, 0, what="0 or more")


def refuse(dests, why):
    """ValueError "--flag: why" naming the first of the flags `dests` given, if any."""
    if dests:
        raise ValueError(f"{flag(sorted(dests)[0])}: {why}")


# ------------------------------------------------------------------------- flags from fields
def flag(name):
    """'memory_size' -> '--memory-size'."""
    return "--" + name.replace("_", "-")


def field_type(f):
    """An argparse type for one value of field f: parsed as the field's type, then its check
    (settings.problem, the words the field itself refuses a value with)."""
    kind, optional = base_type(f), f.default is None
    if kind is tuple:  # a tuple field (the hidden sizes) takes several whole numbers
        return count
    noun = {int: "a whole number", float: "a number"}.get(kind)

    def parse(text):
        if optional and text.lower() == "none":
            return None
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {noun}, got {text!r}") from None
        if kind is float and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
        why = problem(f, value)
        if why is not None:
            raise argparse.ArgumentTypeError(f"{why}, got {text!r}")
        return value

    return parse


def shown(value):
    """A setting's value as a flag takes it: (50, 20) -> '50 20', 0.001 -> '0.001'."""
    return " ".join(map(str, value)) if isinstance(value, (tuple, list)) else str(value)


def add_setting_flags(parser, settings_class, title, names=None):
    """A flag for every field of `settings_class` (or those in `names`), in a group named
    `title`; no default is set on the parser (argparse.SUPPRESS), so that only the flags given
    appear in the namespace."""
    group = parser.add_argument_group(title)
    for f in dataclasses.fields(settings_class):
        if names is not None and f.name not in names:
            continue
        optional, default = f.default is None, f.default
        text = f"{f.metadata['help']} (default {'none' if default is None else shown(default)})"
        text = text.replace("%", "%%")
        kwargs = {"help": text, "default": argparse.SUPPRESS}
        if f.metadata.get("choices") is not None:
            kwargs["choices"] = f.metadata["choices"]
        else:
            kwargs["type"] = field_type(f)
            kwargs["metavar"] = f.name.upper() + ("|none" if optional else "")
        if base_type(f) is tuple:  # the hidden sizes: as many whole numbers as the default
            kwargs["nargs"] = len(default)
            kwargs["metavar"] = "H"
        group.add_argument(flag(f.name), dest=f.name, **kwargs)


def given_dests(parser, argv):
    """The dests of the flags written on the command line (parsed again with every default
    suppressed: what is left in the namespace was given)."""
    saved = [(action, action.default) for action in parser._actions]
    try:
        for action, _ in saved:
            action.default = argparse.SUPPRESS
        return set(vars(parser.parse_args(argv)))
    finally:
        for action, default in saved:
            action.default = default
