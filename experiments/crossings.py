"""How often a reader following a command to `loop.train` crosses from one module to another.

Runs train.py's main with `loop.train` stubbed (it stops the run when called) and traces every
call and return with sys.setprofile. Each event is charged to a module of the repository, as
a reader following the glue would see it:
- the small helpers (study/cli.py, settings.py) are folded into the module that called them;
- a paper module or one of beyond/ (chart, env, agent, network, sumtree, loop, plots, beyond/*) is
  read as one concept: what it calls inside itself or below it is charged to it;
- the standard library and NumPy are not the repository's: they are charged to their caller.
Consecutive events of one module are one visit; the crossings are the visits less one.

    python experiments/crossings.py --map 2 --algo dueling
    # 9 crossings: train -> study/recipe -> env -> study/recipe -> agent -> ...
"""

import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as train.py sets it, before numpy loads

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

HELPERS = {"study/cli", "settings"}  # folded into their caller
CONCEPTS = {"chart", "env", "agent", "network", "sumtree", "loop", "plots"}  # read as one, with beyond/*


class Reached(Exception):
    """Raised by the stub of loop.train: the command has reached the loop."""


MODULES = {}  # a code object's file name -> its module, or None (looked up once a file)


def module_of(frame):
    """'study/recipe' for a frame of study/recipe.py, None for one outside the repository
    (or code made at run time: a dataclass's __init__ is charged to its caller), or installed
    in a virtual environment inside it (.ci/run's .venv)."""
    name = frame.f_code.co_filename
    if name not in MODULES:
        try:
            path = None if name.startswith("<") else Path(name).resolve().relative_to(ROOT)
        except ValueError:
            path = None
        # the project's own files: not experiments/, nor a virtual environment inside the checkout
        keep = path is not None and path.parts[0] != "experiments"
        keep = keep and "site-packages" not in path.parts
        MODULES[name] = str(path.with_suffix("")) if keep else None
    return MODULES[name]


def charged(frame):
    """The module a reader is in when `frame` runs: the innermost module of the repository on
    the stack that is not a helper, unless a concept module lies outside it."""
    stack = []
    while frame is not None:
        stack.append(module_of(frame))
        frame = frame.f_back
    where = None
    for module in reversed(stack):  # from the outermost frame in
        if module is None or module in HELPERS:
            continue
        if where in CONCEPTS or (where or "").startswith("beyond/"):
            break
        where = module
    return where


def visits(argv):
    """The modules visited, in order, from train.main(argv) until loop.train is called."""
    import train

    def stub(*args, **kwargs):
        sys.setprofile(None)  # the loop is reached: what follows is not the way to it
        raise Reached

    seen = []

    def profile(frame, event, arg):
        if event not in ("call", "return") or module_of(frame) is None:
            return  # code outside the repository never changes where the reader is
        where = charged(frame if event == "call" else frame.f_back)
        if where is not None and (not seen or seen[-1] != where):
            seen.append(where)

    train.train = stub
    sys.setprofile(profile)
    try:
        train.main(argv)
    except Reached:
        pass
    finally:
        sys.setprofile(None)
    assert seen and seen[-1] == "train", f"the trace did not end in train.py: {seen[-3:]}"
    return seen + ["loop"]


def main():
    import tempfile

    argv = sys.argv[1:] or ["--map", "2", "--algo", "dueling"]
    with tempfile.TemporaryDirectory() as out:  # the output directory is made before training
        path = visits(argv + ["--quiet"] + ([] if "--out" in argv else ["--out", out]))
    print(f"{len(path) - 1} crossings: " + " -> ".join(path))


if __name__ == "__main__":
    main()
