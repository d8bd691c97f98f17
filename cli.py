"""Command-line building blocks: a parser whose errors are one line, and checked number types.

A user's bad input (a negative step count, a learning rate of "fast") gets one line on stderr
and exit status 2, never a traceback.

    p = Parser(); p.add_argument("--steps", type=count); p.add_argument("--gamma", type=fraction)
"""

import argparse
import math


class Parser(argparse.ArgumentParser):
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
positive = number(float, 0.0, low_open=True)
fraction = number(float, 0.0, 1.0, what="between 0 and 1")
rate = number(float, 0.0, 1.0, low_open=True, what="above 0 and at most 1")
