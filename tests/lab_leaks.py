"""The lab's leak rule: no code of an exercise to do shows anywhere in a student copy.

Code is compared by its tokens, not its characters: every expression of a fenced solution body
(a right-hand side, a returned value, a condition, a call, a subscript, an arithmetic or a
comparison, however short) is a unit, and a unit leaks if its tokens appear, in order and
next to each other, in any text file of the copy: in code, in a string or a failure message, in
a comment, in a docstring, in Markdown prose. Spaces, line breaks and quotes do not hide it.
A unit of six tokens or more also leaks with its names changed (`x - x.mean(axis=1)` is the same
expression as `a - a.mean(axis=1)`): local names are replaced by one placeholder, while
attributes, keyword arguments, called functions, NumPy and Python's own names are kept.

A unit that the solution's modules also show outside the fences of the exercises to do is
scaffolding (the copy holds it anyway, so it tells nothing): it is not looked for.

    found = leaks(copy_dir, todo={1, 2, 3})   # [(exercise, file, unit)]
"""

import ast
import builtins
import io
import keyword
import re
import tokenize
from pathlib import Path

TOKEN = re.compile(
    r"[A-Za-z_]\w*|\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+|\*\*=?|//=?|>>=?|<<=?|->|[-+*/%@&|^<>=!:]=|\S"
)
KEEP = set(dir(builtins)) | set(keyword.kwlist) | {"np", "self", "math"}
RENAMED_MIN = 9  # tokens: below this a renamed unit (`? if ? is None else ?`) is an idiom
UNIT_NODES = (ast.BinOp, ast.Compare, ast.BoolOp, ast.UnaryOp, ast.Call, ast.Subscript,
              ast.IfExp, ast.GeneratorExp, ast.ListComp, ast.SetComp, ast.DictComp)  # fmt: skip


def tokens(text):
    """The tokens of any text: names, numbers, operators and single marks."""
    return TOKEN.findall(text)


def renamed(toks):
    """toks with every local name replaced by '?' (see the module's docstring)."""
    out = []
    for i, t in enumerate(toks):
        name = t[0].isalpha() or t[0] == "_"
        after_dot = i > 0 and toks[i - 1] == "."
        kwarg = i + 1 < len(toks) and toks[i + 1] == "=" and i > 0 and toks[i - 1] in "(,"
        called = i + 1 < len(toks) and toks[i + 1] == "("
        out.append("?" if name and not (t in KEEP or after_dot or kwarg or called) else t)
    return out


def joined(toks):
    return "\x00" + "\x00".join(toks) + "\x00"


def _code_tokens(text):
    """[(start, end, string)] of a Python file's code tokens (no comments, no layout)."""
    skip = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
            tokenize.ENDMARKER, tokenize.ENCODING}  # fmt: skip
    return [(t.start, t.end, t.string) for t in
            tokenize.generate_tokens(io.StringIO(text).readline) if t.type not in skip]  # fmt: skip


def _units(text, fences):
    """{n: [tokens]} of the expressions inside the fences (n, first line, last line), and the
    tokens of the code outside them."""
    code = _code_tokens(text)
    tree = ast.parse(text)
    inside = lambda a, b: [(n, f, l) for n, f, l in fences if f < a and b < l]  # noqa: E731
    units = {}
    for node in ast.walk(tree):
        if not isinstance(node, ast.expr) or not hasattr(node, "end_lineno"):
            continue
        where = inside(node.lineno, node.end_lineno)
        if not where:
            continue
        if isinstance(node, UNIT_NODES) and not ingredient(node):
            start, end = (node.lineno, node.col_offset), (node.end_lineno, node.end_col_offset)
            toks = tokens(" ".join(s for a, b, s in code if a >= start and b <= end))
            if len(toks) > 1:
                units.setdefault(where[0][0], []).append((toks, structured(node)))
    cut = {line for _, f, l in fences for line in range(f, l + 1)}
    outside = tokens(" ".join(s for a, _, s in code if a[0] not in cut and not _string(s)))
    return units, outside


def structured(node):
    """Whether a unit has enough structure to be looked for with its names changed: an
    operator and at least one more operation (a bare call with its arguments renamed,
    np.argmax(?, axis=1), is an idiom)."""
    ops = [n for n in ast.walk(node) if isinstance(n, UNIT_NODES)]
    operator = any(isinstance(n, (ast.BinOp, ast.Compare, ast.BoolOp)) for n in ops)
    return operator and len(ops) >= 2


def _chain(node):
    """A name or a chain of attributes (self.v, np.lib.stride_tricks)."""
    while isinstance(node, ast.Attribute):
        node = node.value
    return isinstance(node, ast.Name)


def ingredient(node):
    """An expression the hints and docstrings may name, being no answer: a look-up (a name
    indexed by a name or a number: MOVES[action], a.shape[1]), a function called on names alone
    (self.q_values(obs)), size arithmetic on one name (2 * R + 1, the shape a docstring states),
    or a test for None."""
    if isinstance(node, ast.Compare) and all(isinstance(o, (ast.Is, ast.IsNot)) for o in node.ops):
        return True  # x is None: a test every function makes of its optional arguments
    if isinstance(node, ast.Subscript):
        return _chain(node.value) and (_chain(node.slice) or isinstance(node.slice, ast.Constant))
    if isinstance(node, ast.Call):
        return _chain(node.func) and not node.keywords and all(_chain(a) for a in node.args)
    if isinstance(node, (ast.BinOp, ast.UnaryOp)):
        leaves = [n for n in ast.walk(node) if isinstance(n, (ast.Name, ast.Attribute))]
        names = {ast.unparse(n) for n in leaves if not isinstance(n, ast.Name) or
                 not any(isinstance(m, ast.Attribute) and m.value is n for m in leaves)}
        arithmetic = all(isinstance(n, (ast.BinOp, ast.UnaryOp, ast.Constant, ast.Name,
                                        ast.Attribute, ast.Load, ast.operator, ast.unaryop))
                         for n in ast.walk(node))  # fmt: skip
        return arithmetic and len({n for n in names if not any(n.startswith(m + ".")
                                                             for m in names)}) <= 1
    return False


def _string(s):
    return s[:1] in "'\"" or s[:2].lower() in ("f'", 'f"', "r'", 'r"', "b'", 'b"')


def answer_units(root, sources, find_exercises, todo=None):
    """{n: [(tokens, renamed or None)]}: the units of the exercises in `todo` (all if None) that
    the sources do not show outside those fences; renamed is None below RENAMED_MIN tokens."""
    units, outside, outside_renamed = {}, [], []
    for name in sources:
        path = Path(root) / name
        if not path.exists():
            continue
        text = path.read_text()
        fences = [(n, f, l) for n, _, _, _, f, l in find_exercises(text, name)
                  if todo is None or n in todo]  # fmt: skip
        found, rest = _units(text, fences)
        for n, toks in found.items():
            units.setdefault(n, []).extend(toks)
        outside.append(joined(rest))
        outside_renamed.append(joined(renamed(rest)))
    plain, alike = "".join(outside), "".join(outside_renamed)
    table = {}
    for n, all_toks in units.items():
        kept, seen = [], set()
        for toks, rich in all_toks:
            if joined(toks) in plain or tuple(toks) in seen:
                continue
            seen.add(tuple(toks))
            other = renamed(toks)
            rich = rich and len(toks) >= RENAMED_MIN and joined(other) not in alike
            kept.append((toks, other if rich else None))
        table[n] = kept
    return table


def leaks(dest, units):
    """[(n, file, unit text)]: each unit of `units` (answer_units) that a text file in `dest`
    shows, as tokens or with its names changed."""
    found = []
    for path in sorted(Path(dest).rglob("*")):
        if not path.is_file():
            continue
        try:
            toks = tokens(path.read_text())
        except UnicodeDecodeError:
            continue  # the golden data: numbers, not code
        plain, alike, have = joined(toks), joined(renamed(toks)), set(toks) | {"?"}
        rel = path.relative_to(dest).as_posix()
        for n, kept in units.items():
            for toks_, other in kept:
                if have.issuperset(toks_) and joined(toks_) in plain or (
                    other and have.issuperset(other) and joined(other) in alike
                ):  # the sets first: most files lack some token of most units
                    found.append((n, rel, " ".join(toks_)))
    return found
