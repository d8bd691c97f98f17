"""One way to declare a setting: a dataclass field with its default, a one-line help and a check.

agent.Config (the hyperparameters), env.EnvConfig (the grid world's rules) and sea.SeaConfig
(the dynamic sea's two more) are made of such fields. From them train.py makes its flags, and
a checkpoint and summary.json record them; `check_fields` refuses a bad value in one line.

    lr: float = setting(3e-4, "RMSprop learning rate", ABOVE_0)
    def __post_init__(self): check_fields(self)
"""

import numbers
import sys
import types
from dataclasses import field, fields

if sys.version_info < (3, 10):  # the settings' `int | None` would fail with a TypeError
    sys.exit("this code needs Python 3.10 or later (it uses `int | None`); this is Python "
             + ".".join(map(str, sys.version_info[:3])))  # fmt: skip

# What a field accepts: (test, the words an error message uses).
ABOVE_0 = (lambda v: v > 0, "above 0")
AT_LEAST_0 = (lambda v: v >= 0, "0 or more")
AT_LEAST_1 = (lambda v: v >= 1, "1 or more")
IN_0_1 = (lambda v: 0 <= v <= 1, "between 0 and 1")
IN_0_1_OPEN_0 = (lambda v: 0 < v <= 1, "above 0 and at most 1")
IN_0_1_OPEN_1 = (lambda v: 0 <= v < 1, "at least 0 and below 1")
TWO_SIZES = (
    lambda v: len(v) == 2 and all(isinstance(h, numbers.Integral) and h > 0 for h in v),
    "two whole numbers above 0",
)


def setting(default, help, check=None, choices=None):
    """A settings field: its default, a one-line help (train.py's --help), and what it accepts:
    `check` a (test, words) pair, or `choices` a tuple of the values allowed. A field whose
    default is None also accepts None (the flag's value "none")."""
    return field(default=default, metadata={"help": help, "check": check, "choices": choices})


def base_type(f):
    """The type of one value of field f (float for `float | None`)."""
    kind = f.type
    if isinstance(kind, types.UnionType):
        kind = next(t for t in kind.__args__ if t is not type(None))
    return kind


def problem(f, value):
    """Why `value` does not fit field f, in words, or None if it does."""
    meta, kind = f.metadata, base_type(f)
    if value is None:
        return None if f.default is None else "must not be none"
    if meta["choices"] is not None:
        return None if value in meta["choices"] else f"must be one of {', '.join(meta['choices'])}"
    if kind is int and (isinstance(value, bool) or not isinstance(value, numbers.Integral)):
        return "must be a whole number"
    if kind is float and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
        return "must be a number"
    check = meta["check"]
    try:
        fits = check is None or bool(check[0](value))
    except TypeError:  # a value of the wrong kind (a string for the hidden sizes, say)
        fits = False
    return None if fits else f"must be {check[1]}"


def check_fields(settings):
    """ValueError naming every field of the dataclass instance `settings` whose value is bad."""
    check_values(type(settings), {f.name: getattr(settings, f.name) for f in fields(settings)})


def check_values(settings_class, values):
    """ValueError naming every value of `values` ({name: value}) that its field of
    settings_class refuses; names that are not its fields are not checked."""
    bad = []
    for f in fields(settings_class):
        if f.name in values:
            why = problem(f, values[f.name])
            if why is not None:
                bad.append(f"{f.name}={values[f.name]!r} ({why})")
    if bad:
        raise ValueError(f"invalid setting(s): {'; '.join(bad)}")


def names(settings_class):
    """The field names of a settings dataclass, in order."""
    return tuple(f.name for f in fields(settings_class))
