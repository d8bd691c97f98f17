"""Where a student's code runs when it is graded: a sandbox, and limits set from outside.

A submission is untrusted code. It runs in a process of its own (lab/worker.py) started here,
inside bubblewrap (the sandbox Flatpak uses) where it is installed, else in the same Linux
namespaces made with util-linux's `unshare` and a root of its own (enclose() below): its own
user, process, network, IPC and mount namespaces, so that it sees only its submission's folder
(read-only), a read-only Python with its packages, a private empty /tmp and a fresh /proc; no
network, none of the teacher's files, no other submission, no grader's output. The limits are
the kernel's (setrlimit, through util-linux's `prlimit`), set before the sandbox starts, so the
student's code cannot lift them: CPU seconds, memory, processes, file size, open files, no core
dumps. As root the process also drops to a user of its own. Killing the sandbox's first process
ends every process in it (its PID namespace dies).

    kind = available()                 # "bubblewrap 0.8.0", "unshare (util-linux 2.38.1)" or None
    proc = start(work, kind, [python, "-I", "lab/worker.py", "3", "4"], pass_fds=(3, 4))
"""

import os
import resource
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

MEMORY = 2 * 2**30  # bytes of address space: NumPy and a tree of 2^20 leaves need far less
PROCESSES = 32  # the sandbox's own (bubblewrap takes two); a fork bomb stops here
FILE_SIZE = 16 * 2**20  # bytes of any one file it writes (its /tmp is also capped)
OPEN_FILES = 256
INSIDE = "/submission"  # where the submission's folder is seen inside the sandbox
FIRST_UID = 200_000  # as root: each sandbox's user is one that no one else has


KINDS = ("bubblewrap", "unshare")  # strongest first


def available(only=None):
    """The strongest sandbox this machine runs ('bubblewrap <version>', else
    'unshare (util-linux <version>)', else None), or only the one of KINDS named `only`."""
    if not sys.platform.startswith("linux"):
        return None
    for program, probe in (("bwrap", ["--unshare-all", "--ro-bind", "/", "/", "true"]),
                           ("unshare", [*namespaces(), "true"])):  # fmt: skip
        path = shutil.which(program)
        if path is None or only not in (None, "bubblewrap" if program == "bwrap" else program):
            continue
        try:
            works = subprocess.run([path, *probe], capture_output=True, timeout=20)
            version = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=20)
        except (OSError, subprocess.TimeoutExpired):
            continue
        if works.returncode == 0:
            said = version.stdout.strip().splitlines()[0] if version.stdout.strip() else program
            return said if program == "bwrap" else f"unshare ({said.split(' from ')[-1]})"
    return None


def namespaces():
    """`unshare`'s arguments for the namespaces a sandbox needs (a user namespace too unless
    this is root, who can make the others without one)."""
    user = [] if os.geteuid() == 0 else ["--user", "--map-root-user"]
    return [*user, "--mount", "--pid", "--fork", "--kill-child", "--net", "--ipc", "--uts"]


def describe(kind):
    """The grade's first line: which sandbox holds the students' code."""
    if kind is None:
        return ("sandbox: none (--unsafe): the students' code runs as this user, in a process "
                "of its own with limits, and can read what this user can")  # fmt: skip
    return (f"sandbox: {kind}: each submission in its own user, process, network and mount "
            "namespaces, seeing its own files, a read-only Python and an empty /tmp")  # fmt: skip


def python_places():
    """What a sandbox shows of this machine, read-only and at the same paths: the system's
    programs and shared libraries, and the running Python with its packages; a list of
    ("link", target, path) for a merged /usr's links and ("dir", path) for folders."""
    places = []
    for top in ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32"):
        path = Path(top)
        if path.is_symlink():  # a merged /usr: /lib -> usr/lib
            places.append(("link", os.readlink(path), top))
        elif path.is_dir():
            places.append(("dir", top))
    pythons = {sys.prefix, sys.base_prefix, sys.exec_prefix, os.path.dirname(sys.executable),
               os.path.dirname(os.path.realpath(sys.executable))}  # fmt: skip
    places += [("dir", p) for p in sorted(pythons)
               if not p.startswith(("/usr/", "/bin", "/lib")) and os.path.isdir(p)]
    return places


def bind_python():
    """bubblewrap's arguments that show python_places() read-only."""
    args, made = [], set()
    for place in python_places():
        if place[0] == "link":
            args += ["--symlink", place[1], place[2]]
            continue
        for parent in reversed(Path(place[1]).parents[:-1]):  # bubblewrap would make them 0700
            if parent not in made:
                args += ["--perms", "0755", "--dir", str(parent)]
                made.add(parent)
        args += ["--ro-bind", place[1], place[1]]
    return args


def enclose(work, uid, command):
    """The sandbox without bubblewrap: run as the first process of `unshare`'s namespaces
    (namespaces()), it builds a root of its own on a fresh tmpfs, with what bubblewrap would
    show (python_places(), the submission read-only at INSIDE, an empty /tmp, a fresh /proc,
    /dev's null, zero and random devices), enters it and becomes `command` with no privilege
    left: as root, the user `uid`; in a user namespace, a root without capabilities."""

    def mount(*args):
        subprocess.run(["mount", *args], check=True, capture_output=True)

    new = tempfile.mkdtemp(prefix="root-", dir=os.path.dirname(work))  # the grade removes it
    mount("-t", "tmpfs", "-o", "size=64m,mode=0755", "tmpfs", new)

    def bind(source, inside, read_only=True):
        target = new + inside
        if os.path.isdir(source):
            os.makedirs(target, mode=0o755, exist_ok=True)
        else:
            os.makedirs(os.path.dirname(target), mode=0o755, exist_ok=True)
            open(target, "w").close()
        mount("--rbind", source, target)
        if read_only:
            mount("-o", "remount,bind,ro", target)

    os.makedirs(new + "/tmp")  # first, so that a Python inside /tmp is bound over it
    mount("-t", "tmpfs", "-o", "size=64m,mode=1777", "tmpfs", new + "/tmp")
    for place in python_places():
        if place[0] == "link":
            os.symlink(place[1], new + place[2])
        else:
            bind(place[1], place[1])
    bind(work, INSIDE)
    for device in ("null", "zero", "random", "urandom"):
        bind(f"/dev/{device}", f"/dev/{device}", read_only=False)
    os.makedirs(new + "/proc")
    mount("-t", "proc", "proc", new + "/proc")  # this namespace's processes only
    os.chroot(new)
    os.chdir(INSIDE)
    os.execv("/usr/bin/setpriv", dropped(uid if os.getuid() == 0 else None) + list(command))


def dropped(uid):
    """setpriv's command that runs what follows it with no capability (none survives its exec)
    and, given a `uid`, as that user and group, with no other group."""
    user = [] if uid is None else [f"--reuid={uid}", f"--regid={uid}", "--clear-groups"]
    return ["setpriv", *user, "--no-new-privs", "--inh-caps=-all", "--bounding-set=-all"]


def own_processes():
    """How many processes this user runs now (the process limit counts them all)."""
    uid, count = os.getuid(), 0
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            count += f"Uid:\t{uid}\t" in status.read_text()
        except OSError:
            pass
    return count


def limits(cpu_seconds, processes):
    """The kernel's limits of a sandbox, which every process in it inherits and none can
    raise: {name: (soft, hard)}, a name as `prlimit` and `resource` (RLIMIT_<NAME>) call it."""
    return {"cpu": (cpu_seconds, cpu_seconds + 1), "as": (MEMORY, MEMORY),
            "fsize": (FILE_SIZE, FILE_SIZE), "nofile": (OPEN_FILES, OPEN_FILES), "core": (0, 0),
            "nproc": (processes, processes)}  # fmt: skip


def prlimit(cpu_seconds, processes):
    """util-linux's `prlimit` command that sets limits() before what follows it."""
    return ["prlimit", *(f"--{name}={soft}:{hard}" for name, (soft, hard)
                         in limits(cpu_seconds, processes).items()), "--"]  # fmt: skip


def setting_limits(cpu_seconds, processes):
    """What the sandbox's first process does before it becomes the sandbox where there is no
    `prlimit` command: limits() set by the process itself, between fork and exec."""

    def apply():
        for name, both in limits(cpu_seconds, processes).items():
            resource.setrlimit(getattr(resource, f"RLIMIT_{name.upper()}"), both)

    return apply


def start(work, kind, command, pass_fds, cpu_seconds, slot=0):
    """Start `command` (a list, its program a path) in the submission folder `work`, in the
    sandbox `kind` (None: no sandbox, only the limits), its output to a pipe; the Popen.

    As root, bubblewrap makes the namespaces as root and the command then drops to a user of
    its own (setpriv), which no file outside the sandbox belongs to and whose process count is
    the sandbox's alone; as anyone else, bubblewrap's own user namespace does the same."""
    work = str(Path(work).resolve())
    env = {"PATH": "/usr/bin:/bin", "HOME": "/tmp", "LANG": "C.UTF-8", "PYTHONDONTWRITEBYTECODE": "1",
           "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}  # fmt: skip
    root = os.geteuid() == 0
    processes = PROCESSES if root else own_processes() + PROCESSES
    uid = str(FIRST_UID + (os.getpid() * 16 + slot) % 1_000_000)
    if kind is None:
        prefix, cwd = [], work
    elif kind.startswith("unshare"):
        prefix = ["unshare", *namespaces(), sys.executable, "-I", __file__, "enclose", work,
                  uid if root else "-", "--"]  # fmt: skip
        cwd = "/"
    else:
        user = (["--unshare-ipc", "--unshare-pid", "--unshare-net", "--unshare-uts",
                 "--unshare-cgroup-try"] if root else ["--unshare-all", "--uid", "65534",
                                                       "--gid", "65534"])  # fmt: skip
        prefix = ["bwrap", *user, "--die-with-parent", "--new-session", "--clearenv",
                  "--size", str(64 * 2**20), "--tmpfs", "/tmp", *bind_python(),
                  "--ro-bind", work, INSIDE, "--chdir", INSIDE, "--proc", "/proc", "--dev", "/dev"]
        for k, v in env.items():
            prefix += ["--setenv", k, v]
        if root:
            prefix += dropped(uid)
        cwd = "/"
    set_limits = None
    if shutil.which("prlimit"):  # util-linux sets them: no Python runs between fork and exec
        prefix = [*prlimit(cpu_seconds, processes), *prefix]
    else:
        set_limits = setting_limits(cpu_seconds, processes)
    return subprocess.Popen(prefix + list(command), cwd=cwd, env=env, pass_fds=pass_fds,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, start_new_session=True,
                            preexec_fn=set_limits)  # fmt: skip


if __name__ == "__main__" and sys.argv[1:2] == ["enclose"]:  # start()'s way into the sandbox
    enclose(sys.argv[2], None if sys.argv[3] == "-" else int(sys.argv[3]), sys.argv[5:])
