"""Golden cases for the lab: seeded random inputs that take every path of each exercise's
solution, with the outputs the solution gives them, stored as data in tests/golden/exN.npz.

    python tests/golden.py          # regenerate every file from the solution
    python tests/golden.py 3 5      # only exercises 3 and 5
    python tests/golden.py --hidden # the teacher's hidden cases (another seed), which grade runs

The hand-computed tests in tests/test_exercises.py teach one case each; the golden cases try the
paths they do not take: several parameters, every edge of non-square maps, n-step targets,
capacities that are not powers of two, scalar and array inputs, consecutive calls,
mid-schedule epsilon and beta, both branches of every `if`. test_exN_golden_cases runs the
stored inputs through the code and names the first case that differs, in words: its inputs,
what was expected, what came. The files hold numbers (compressed NumPy arrays), never code: like
a hand-computed example, a case says what comes out, not how.

For each exercise N: make_exN(rng) draws the inputs (a list of cases, each a dict of arrays) and
run_exN(case) calls the exercise's code on them and returns its outputs (a dict of arrays), both
in tests/golden_runs.py, the act half that the grade runs in the student's process; here,
describe_exN(case) says the inputs in words, and first_mismatch compares. This file imports
none of the student's code: the grade's trusted side reads the stored outputs with it. Floats are compared with a relative tolerance of
1e-9, so that a documented alternative form with other rounding passes (exercise 1: adding the
difference on the way up instead of recomputing each sum); everything else must be equal.
"""

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the teaching modules, when run as a script

DATA = HERE / "golden"
HIDDEN = HERE / "golden_hidden"  # the teacher's: more cases, drawn with another seed, never copied
HIDDEN_EXERCISES = tuple(range(1, 13))
SEED = 2023  # the golden cases' own seed (rng = default_rng([SEED, n]) for exercise n)
RTOL, ATOL = 1e-9, 1e-12


def fmt(x, digits=3):
    """A short text of a number or an array: 0.123, [0.1 0.2], (1, 2)."""
    a = np.asarray(x)
    if a.dtype.kind == "f":
        a = np.round(a, digits)
    if a.ndim == 0:
        return str(a.item())
    text = np.array2string(a, separator=" ", threshold=40, max_line_width=10_000)
    return " ".join(text.split())  # one line: a message is read on one


def listed(case, name):
    """The list stored as name.0, name.1, ... in a case."""
    return [case[f"{name}.{j}"] for j in range(int(case[f"n_{name}"]))]


def put_list(case, name, items):
    case[f"n_{name}"] = np.array(len(items))
    for j, item in enumerate(items):
        case[f"{name}.{j}"] = np.asarray(item)


# ------------------------------------------------------------------ exercise 1: tree update


def call_ex1(kind, idx, p):
    """The call of one kind, in words."""
    if kind == "scalar":
        return f"update({int(idx)}, {fmt(p)})"
    if kind == "add":
        return f"_set(np.asarray({int(idx)}), {fmt(p)}) (as add does)"
    if kind == "no-dedupe":
        return f"_set({fmt(idx)}, {fmt(p)}, dedupe=False)"
    return f"update({fmt(idx)}, {fmt(p)})"


def describe_ex1(case):
    capacity = int(case["capacity"])
    size = 1 << math.ceil(math.log2(capacity)) if capacity > 1 else 1
    calls = [call_ex1(*c) for c in zip(case["kinds"], listed(case, "idx"), listed(case, "p"))]
    return f"SumTree({capacity}) ({size} leaf slots, leaves at nodes[{size}:]), then " + "; ".join(
        f"call {j + 1}: {c}" for j, c in enumerate(calls)
    )


# ------------------------------------------------------------------ exercise 2: tree find


def describe_ex2(case):
    return (
        f"priorities {fmt(case['p'], 2)} (total {case['p'].sum():g}), values "
        f"{fmt(case['values'])}, scalar value {float(case['scalar']):g}"
    )


# ------------------------------------------------------------------ exercise 3: PER (Eqs. 5-6)


def describe_ex3(case):
    words = []
    for op, arg in zip(case["ops"], listed(case, "args")):
        if op == "sample":
            words.append(f"sample({int(arg[0, 0])})")
        else:
            kind = op.split(":")[1]
            words.append(f"update_priorities({fmt(arg[0].astype(int))}, {fmt(arg[1])} as {kind})")
    return (
        f"a PrioritizedReplayBuffer of capacity {int(case['capacity'])} holding "
        f"{int(case['n_stored'])} transitions (all at priority 1), alpha {float(case['alpha']):g}, "
        f"beta {float(case['beta']):g}, beta_increment {float(case['beta_increment']):g}, "
        f"priority_eps {float(case['priority_eps']):g}, rng seed {int(case['seed'])}; then "
        + "; ".join(words)
    )


# ------------------------------------------------------------------ exercise 4: backward


def describe_ex4(case):
    return (
        f"x {case['x'].shape} {fmt(case['x'])}, W {case['W'].shape}, dout {case['dout'].shape}; "
        f"relu_backward(dout {case['relu_dout'].shape}, x)"
    )


# ------------------------------------------------------------------ exercise 5: dueling


def describe_ex5(case):
    return f"v {fmt(case['v'])}, a {fmt(case['a'])}, dq {fmt(case['dq'])}"


# ------------------------------------------------------------------ exercise 6: RMSprop


def describe_ex6(case):
    names = [str(n) for n in case["names"]]
    shapes = ", ".join(f"{n} {case[f'init {n}'].shape}" for n in names)
    return (
        f"RMSprop over {len(names)} parameter(s) ({shapes}), lr {float(case['lr']):g}, rho "
        f"{float(case['rho']):g}, eps {float(case['eps']):g}, {int(case['n_steps'])} step(s) "
        "with the stored gradients"
    )


# ------------------------------------------------------------------ exercise 7: epsilon-greedy


def describe_ex7(case):
    start, end, decay, env_steps = case["epsilon"]
    eps = start + min(1.0, env_steps / decay) * (end - start)
    calls = [
        f"act(greedy={bool(g)}) with the coin random() = {c:.3f} and the integer draw u = {u:.3f}"
        for g, c, u in zip(case["greedy"], case["coin"], case["u"])
    ]
    return (
        f"a plain DQNAgent (seed {int(case['seed'])}, {int(case['obs_dim'])} inputs, "
        f"{int(case['n_actions'])} actions) at env step {int(env_steps)} of an epsilon schedule "
        f"{start:g} -> {end:g} over {int(decay)} steps (epsilon = {eps:.3f}); " + "; ".join(calls)
    )


# ------------------------------------------------------------------ exercise 8: TD target


def describe_ex8(case):
    return (
        f"a plain DQNAgent (seed {int(case['seed'])}, {int(case['n_actions'])} actions, double="
        f"{bool(case['double'])}, gamma {float(case['gamma']):g}, n_step {int(case['n_step'])}) "
        f"whose target network is its online one plus seeded noise; reward {fmt(case['reward'])}, "
        f"done {fmt(case['done'])}, next_obs {case['next_obs'].shape}"
    )


# ------------------------------------------------------------------ exercise 9: env step


def row_ex9(expected, got):
    """One move of the table in words: the call, what was expected, what came."""
    r, c, action = (int(x) for x in expected[:3])
    name = ("up", "down", "left", "right")[action]
    said = [f"(({int(x[3])}, {int(x[4])}), {x[5]:g}, {bool(x[6])})" for x in (expected, got)]
    return f"move(({r}, {c}), {action}: {name}) should give {said[0]}, gave {said[1]}"


def describe_ex9(case):
    return (
        f"GridWorld(collision={str(case['collision'])!r}, edge={str(case['edge'])!r}) on the "
        f"map '{' / '.join(str(case['map']).splitlines())}' (rows from the top)"
    )


# ------------------------------------------------------------------ exercise 10: vessels


def row_ex10(expected, got):
    """One call of the table in words: the call, what was expected, what came."""
    r0, c0, r1, c1, phase = (int(x) for x in expected[:5])
    said = [
        f"(({int(x[6])}, {int(x[7])}), {x[8]:g}, {bool(x[9])}, {bool(x[10])})"
        for x in (expected, got)
    ]
    return (
        f"settle(u0=({r0}, {c0}), u1=({r1}, {c1}), phase={phase}, reward={expected[5]:g}) should "
        f"give (cell, reward, terminated, vessel hit) = {said[0]}, gave {said[1]}"
    )


def describe_ex10(case):
    tracks = listed(case, "tracks")
    words = [" -> ".join(f"({r},{c})" for r, c in t) for t in tracks]
    period = math.lcm(*(len(t) for t in tracks))
    return (
        f"vessels on the tracks {'; '.join(words)} (each repeats; the sea's period is {period}), "
        f"G at {tuple(int(x) for x in case['goal'])}"
    )


# ------------------------------------------------------------------ exercise 11: the window


def describe_ex11(case):
    return (
        f"GridWorld(obs='local', window={int(case['window'])}).window(rows, cols) for every cell "
        f"of the map '{' / '.join(str(case['map']).splitlines())}' (rows from the top); "
        "windows[r, c] is the window around cell (r, c)"
    )


# ------------------------------------------------------------------ exercise 12: rules of the road
STEPS = np.array([(-1, 0), (1, 0), (0, -1), (0, 1)])  # env.py's moves UP, DOWN, LEFT, RIGHT
COURSES = np.array([(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)])
KIND_NAMES = ("head-on", "give-way", "stand-on", "overtaking", "none")
RULE_CODES = (None, "13", "14", "15", "17")  # forbidden's answer as an index
SCENARIOS = 30  # per golden case


def describe_ex12(case):
    return (f"{len(case['usv'])} scenarios of the USV (cell, heading index 0-3 = UP, DOWN, LEFT, "
            "RIGHT) and a vessel (cell, course index of COURSES, pace, the step it leaves at, the "
            "safe distance); outputs: encounter's kind (0 head-on, 1 give-way, 2 stand-on, 3 "
            "overtaking, 4 none) and forbidden's rule for an obligation (kind, h0, freed), a move "
            "(step index, 4 = STAY), the vessel's next cell and bow (0 none, 1 Rule 13, 2 Rule 14, "
            "3 Rule 15, 4 Rule 17)")  # fmt: skip


# ------------------------------------------------------------------ storing and comparing
def save(n, cases, outputs, data=DATA):
    """data/exN.npz: case i's inputs as 'i:in:name', its outputs as 'i:out:name'."""
    arrays = {"n_cases": np.array(len(cases)), "numpy": np.array(np.__version__)}
    for i, (case, out) in enumerate(zip(cases, outputs)):
        arrays.update({f"{i}:in:{k}": np.asarray(v) for k, v in case.items()})
        arrays.update({f"{i}:out:{k}": np.asarray(v) for k, v in out.items()})
    data.mkdir(exist_ok=True)
    np.savez_compressed(data / f"ex{n}.npz", **arrays)


def load(n, data=DATA):
    """[(inputs, expected outputs)] of exercise n's golden cases, in their stored order."""
    with np.load(Path(data) / f"ex{n}.npz", allow_pickle=False) as data:
        cases = [({}, {}) for _ in range(int(data["n_cases"]))]
        for key in data.files:
            if key not in ("n_cases", "numpy"):
                i, part, name = key.split(":", 2)
                cases[int(i)][part == "out"][name] = data[key]
    return cases


def regenerated(n, data=DATA):
    """'' if exercise n has at least 20 cases in `data` and the code run on their stored inputs
    gives their stored outputs to 1e-12 (the solution, in the teacher's repository), else the
    first case that does not, in words."""
    stored = load(n, data)
    if len(stored) < 20:
        return f"exercise {n} has {len(stored)} golden cases in {data.name}, fewer than 20"
    import golden_runs  # the solution's code: the teacher's repository only

    run = getattr(golden_runs, f"run_ex{n}")
    for i, (inputs, expected) in enumerate(stored):
        if not (inputs and expected):
            return f"exercise {n}, case {i + 1} is empty"
        got = run(inputs)
        for name, value in expected.items():
            if value.dtype.kind in "fc":
                same = np.allclose(np.asarray(got[name], dtype=float), value, rtol=1e-12,
                                   atol=1e-12)  # fmt: skip
            else:
                same = np.array_equal(np.asarray(got[name]), value)
            if not same:
                return f"exercise {n}, case {i + 1} of {data.name}, {name}: run tests/golden.py"
    return ""


def drawn_with(n):
    """The NumPy version whose generators drew exercise n's stored inputs."""
    with np.load(DATA / f"ex{n}.npz", allow_pickle=False) as data:
        return str(data["numpy"])


def difference(expected, got, row=None):
    """'' if got matches expected, else what differs, in words (row(expected, got) says a row of
    a table of calls)."""
    got = np.asarray(got)
    if got.shape != expected.shape:
        return f"the shape {expected.shape} was expected, {got.shape} came"
    if expected.dtype.kind in "fc":
        try:
            same = np.isclose(got.astype(float), expected, rtol=RTOL, atol=ATOL)
        except (TypeError, ValueError):
            return f"numbers were expected, {got.dtype} came"
    else:
        same = got == expected
    if np.all(same):
        return ""
    if row is not None:
        k = int(np.argmin(same.all(axis=1)))
        return row(expected[k], got[k])
    k = tuple(np.argwhere(~same)[0])
    where = ", ".join(str(int(i)) for i in k)
    first = (
        f"{int(np.sum(~same))} of {expected.size} entries differ, the first at [{where}]: "
        f"expected {fmt(expected[k], 6)}, got {fmt(got[k], 6)}"
    )
    if expected.size <= 24:
        return f"expected {fmt(expected, 6)}, got {fmt(got, 6)}; {first}"
    return first


def first_mismatch(n, run, data=DATA):
    """'' if run(case), the code's outputs of exercise n on a stored case's inputs, gives every
    golden case in `data` its stored outputs, else the first case that differs, in words."""
    describe = globals()[f"describe_ex{n}"]
    row = globals().get(f"row_ex{n}")
    cases, hidden = load(n, data), Path(data) == Path(HIDDEN)
    for i, (case, expected) in enumerate(cases):
        where = f"golden case {i + 1} of {len(cases)} for exercise {n}: {describe(case)}"
        if hidden:  # the hidden cases' values stay the teacher's: the feedback names the case only
            where = f"hidden golden case {i + 1} of {len(cases)} for exercise {n}"
        try:
            got = run(case)
        except NotImplementedError:
            raise
        except Exception as e:  # the student's code failed on this input: say which input
            return f"{where}. It raised {type(e).__name__}: {e}"
        for name, value in expected.items():
            if name not in got:
                return f"{where}. It gave no {name}"
            diff = difference(value, got[name], row)
            if diff:
                return f"{where}. {name}: " + ("not the solution's (its values are not shown)"
                                               if hidden else diff)  # fmt: skip
    return ""


EXERCISES = tuple(range(1, 13))


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if (HERE.parent / ".student-copy").exists():
        sys.exit("tests/golden.py: a student copy: golden cases come from the solution only")
    hidden = "--hidden" in argv
    todo = [int(a) for a in argv if a != "--hidden"] or list(
        HIDDEN_EXERCISES if hidden else EXERCISES
    )
    for n in todo:
        seed, data = ([SEED, n, 1], HIDDEN) if hidden else ([SEED, n], DATA)
        import golden_runs

        cases = getattr(golden_runs, f"make_ex{n}")(np.random.default_rng(seed))
        outputs = [getattr(golden_runs, f"run_ex{n}")(case) for case in cases]
        save(n, cases, outputs, data)
        print(f"exercise {n}: {len(cases)} golden cases -> {data / f'ex{n}.npz'}")


if __name__ == "__main__":
    main()
